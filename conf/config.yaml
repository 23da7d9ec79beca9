# Root of the composed configuration. Each group is one choice; presets in `experiment/`.
defaults:
  # _self_ first: group options and the experiment preset override the values below.
  - _self_
  - paths: default
  - tracking: sqlite
  - world: default
  - dataset: procedural
  - datamodule: default
  - model: sensemapnet
  - loss: mse
  - optimizer: adam
  - trainer: cpu
  - callbacks: default
  - evaluation: default
  - lama: default
  - explorer: frontier
  - predictor: torch
  - task: train
  - experiment: null

seed: 0
# true: ImageNet backbones (VGG16 loss, LPIPS AlexNet, FID Inception) from $TORCH_HOME/hub/checkpoints;
# false: seeded random backbones, runs tagged weights=random (uncalibrated numbers).
pretrained: true
# "demo" or "paper": which scale a run belongs to; reports group by it.
scale: custom
# Extra MLflow tags for the run (`+tags.<key>=<value>`). `purpose: explorer` marks a model trained
# outside the study's budget: the report's model tables leave it out (the explore task does not prefer
# it: it takes the study's own model, by scale, loss and input size).
tags: {}

hydra:
  job:
    chdir: false
  run:
    dir: ${paths.root}/outputs/${task.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: ${paths.root}/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    mlflow_sweep:
      _target_: sensemap_bench.tracking.sweep.SweepParentRun
  help:
    app_name: sensemap_bench
    header: |
      sensemap_bench: reproduce and extend "Mapping at First Sense" (SenseMap).
      Every job is one MLflow run; a multirun (-m) is a parent run with one child per job.
    footer: |
      Examples:
        python -m sensemap_bench -m model=unet,sensemapnet loss=mse,mix
        python -m sensemap_bench task=build_dataset experiment=demo
        python -m sensemap_bench --cfg job

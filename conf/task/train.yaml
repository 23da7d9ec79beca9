name: train
run:
  _target_: sensemap_bench.tasks.train.run
  _partial_: true
# Rerunning the same command continues a killed/failed run from its last checkpoint, into the same
# MLflow run (checkpoints in ${paths.root}/outputs/checkpoints/<run_key>/).
resume: true
# auto: model=lama_fourier trains with LaMa's protocol (conf/lama), every other model with `loss=`;
# supervised / lama force one.
protocol: auto
# Speed switches (sensemap_bench/train/speed.py): intra-op threads, auto = the cores the load average
# leaves free (a busy shared CPU: 1), null = torch's; NHWC weights/activations, auto = with bf16 only
# (no faster in fp32 here).
threads: auto
channels_last: auto

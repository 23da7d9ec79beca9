# The training callbacks (the checkpoint folder and the MLflow run are given when they are built).
# best.ckpt follows this validation metric; last.ckpt is rewritten every epoch (resume).
checkpoint:
  _target_: sensemap_bench.train.checkpoints.RunCheckpoint
  monitor: val/loss
  mode: min
# metrics, learning rates and a PNG grid (gt | obs | pred) of the first `grid_samples` validation maps
# every `grid_every` epochs, to the job's MLflow run
tracking:
  _target_: sensemap_bench.train.callbacks.MlflowTracking
  grid_every: 1
  grid_samples: 4

# Training on this machine's CPUs (the default). Lightning Trainer settings plus the paper's optimiser.
defaults:
  - lama: default
  - _self_

name: cpu
accelerator: cpu
devices: 1
# Lightning's distribution settings (trainer=ddp sets them for data-parallel training)
strategy: auto
num_nodes: 1
sync_batchnorm: false
precision: 32-true
max_epochs: 4
batch_size: 8
num_workers: 0
# drop the last, smaller training batch (a batch of 1 breaks BatchNorm at the 1×1 bottleneck of small crops)
drop_last: true
accumulate_grad_batches: 1
# norm clipping for the supervised models (null: none, as in the paper); LaMa clips at lama.grad_clip
gradient_clip_val: null
deterministic: true
# auto: model=lama_fourier trains with LaMa's protocol (trainer.lama), every other model with `loss=`;
# supervised / lama force one.
protocol: auto
# Adam; lr for the first `switch_fraction` of the epochs, lr_late after (paper: 1e-3 / 1e-4, half).
optimizer:
  lr: 1.0e-3
  lr_late: 1.0e-4
  switch_fraction: 0.5
  betas: [0.9, 0.999]
  weight_decay: 0.0
# best.ckpt follows this validation metric
checkpoint:
  monitor: val/loss
  mode: min
# validation metrics every epoch (SSIM, MSE, IoU/F1 always; LPIPS/FID cost an ImageNet net each)
val_lpips: false
val_fid: false
# PNG grid (gt | obs | pred) of the first `grid_samples` validation maps every `grid_every` epochs
grid_every: 1
grid_samples: 4
# test-split evaluation at the end of training
test:
  lpips: true
  fid: true
  latency_reps: 10
  max_batches: null
limit_train_batches: null
limit_val_batches: null
log_every_n_steps: 10
progress_bar: false

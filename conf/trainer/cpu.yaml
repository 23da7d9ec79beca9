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
# auto: bf16-mixed where this CPU has fast bf16 (AMX / avx512_bf16, confirmed by a cached measured
# probe, sensemap_bench.hardware.fast_bf16), else 32-true. Speed switches: sensemap_bench/train/speed.py.
precision: auto
# intra-op threads: auto = the cores the load average leaves free (a busy shared CPU: 1); null = torch's
threads: auto
# NHWC weights/activations; auto = with bf16 only (no faster in fp32 here)
channels_last: auto
# keep each decoded sample in memory after its first read (identical tensors, no PNG decode per epoch)
cache_decoded: true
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
  # one fused Adam kernel per step (same update up to float rounding); false: torch's foreach default
  fused: true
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

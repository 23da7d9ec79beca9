# The Lightning Trainer on this machine's CPUs (the default), built from this node (its callbacks,
# checkpoint plugin and root folder are given by task=train).
_target_: lightning.pytorch.Trainer
accelerator: cpu
devices: 1
# Lightning's distribution settings (trainer=ddp sets them for data-parallel training)
strategy: auto
num_nodes: 1
sync_batchnorm: false
# auto: bf16-mixed where this CPU has fast bf16 (AMX / avx512_bf16, confirmed by a cached measured
# probe, sensemap_bench.hardware.fast_bf16), else 32-true. Speed switches: sensemap_bench/train/speed.py.
precision: auto
max_epochs: 4
accumulate_grad_batches: 1
# norm clipping for the supervised models (null: none, as in the paper); LaMa clips at lama.grad_clip
gradient_clip_val: null
deterministic: true
limit_train_batches: null
limit_val_batches: null
log_every_n_steps: 10
enable_progress_bar: false

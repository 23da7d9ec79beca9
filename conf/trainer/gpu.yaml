# The paper's training on one GPU: 300 epochs, bf16 autocast (the lr drop after epoch 150 is the
# optimizer's). experiment=paper adds the GPU-sized batch, loader workers and image cadence.
defaults:
  - cpu
  - _self_

accelerator: gpu
devices: 1
precision: bf16-mixed
max_epochs: 300
deterministic: false
log_every_n_steps: 50

# Adam and the paper's step schedule (sensemap_bench/train/schedule.py, `adam_schedule`): lr for the
# first `switch_fraction` of the epochs, lr_late after (paper: 1e-3 / 1e-4, half). A partial: the
# module calls it with its parameters and the number of epochs.
_target_: sensemap_bench.train.schedule.adam_schedule
_partial_: true
lr: 1.0e-3
lr_late: 1.0e-4
switch_fraction: 0.5
betas: [0.9, 0.999]
weight_decay: 0.0
# one fused Adam kernel per step (same update up to float rounding); false: torch's foreach default
fused: true

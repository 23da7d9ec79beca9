# Data-parallel training (Lightning DDP): `devices` processes per node x `num_nodes` nodes, one
# gradient all-reduce per step (NCCL on GPUs, gloo on CPUs: Lightning's choice per accelerator).
# Everything else (epochs, precision) as the single-GPU trainer. The effective batch is
# datamodule.batch_size x devices x num_nodes.
#   one node, 4 GPUs:  python -m sensemap_bench trainer=ddp trainer.devices=4
#   SLURM, 2 nodes x 4 GPUs: -m hydra/launcher=slurm hydra.launcher.nodes=2
#       hydra.launcher.gpus_per_node=4 hydra.launcher.tasks_per_node=4 trainer=ddp trainer.devices=4
#       trainer.num_nodes=2   (SLURM starts one task per GPU; Lightning reads SLURM's environment)
#   CPU check (tests): trainer=ddp trainer.accelerator=cpu trainer.precision=32-true
#       trainer.sync_batchnorm=false   (SyncBatchNorm is GPU-only)
# Lightning re-launches the command once per extra local device; for a local multirun (-m) that would
# re-run the sweep, so sweeps with DDP go through hydra/launcher=slurm (or strategy=ddp_spawn).
# Only rank 0 logs to MLflow (sensemap_bench.tracking: other ranks get a no-op run handle).
defaults:
  - gpu
  - _self_

devices: 2
num_nodes: 1
strategy: ddp
sync_batchnorm: true

# A SLURM cluster through submitit: one array job, one array task per Hydra job.
# Site settings come from the environment so one config serves every cluster, e.g.
#   SLURM_PARTITION=gpu SLURM_ACCOUNT=lab python -m sensemap_bench -m hydra/launcher=slurm ...
# or directly: hydra.launcher.partition=gpu hydra.launcher.gpus_per_node=4 hydra.launcher.timeout_min=720.
# DDP over several GPUs: trainer=ddp with tasks_per_node = gpus_per_node (one task per GPU; Lightning
# reads SLURM's environment), nodes = trainer.num_nodes.
# On pre-emption SLURM sends SIGTERM (runs end KILLED) / USR1 `signal_delay_s` before the time limit;
# resubmitted jobs continue their run with task.resume=true.
# Extends the plugin's `submitit_slurm` schema (see local_parallel.yaml for why it is not named so).
defaults:
  - submitit_slurm
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 240
cpus_per_task: 8
gpus_per_node: 1
tasks_per_node: 1
mem_gb: 32
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
partition: ${oc.env:SLURM_PARTITION,null}
qos: ${oc.env:SLURM_QOS,null}
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: ${oc.env:SLURM_ACCOUNT,null}
signal_delay_s: 120
max_num_timeout: 3
additional_parameters: {}
# at most this many array tasks run at once (sbatch --array=0-N%array_parallelism)
array_parallelism: 16
setup: null

# submitit's local executor: the same engine as the SLURM launcher, run as processes on this
# machine (used by the tests for real). Job logs and pickles go to `.submitit/` in the sweep dir.
# Extends the plugin's `submitit_local` schema (see local_parallel.yaml for why it is not named so).
defaults:
  - submitit_local
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 60
cpus_per_task: 1
gpus_per_node: 0
tasks_per_node: 1
mem_gb: 4
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false

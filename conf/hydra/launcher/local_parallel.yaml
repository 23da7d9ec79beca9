# Local parallel jobs on this machine (Hydra's joblib launcher; loky worker processes).
# Extends the plugin's own `joblib` option (its schema, first in the defaults list; a file named like it
# would be matched to it implicitly, which Hydra 1.1+ deprecates); every field is spelled out here
# (tests/scale checks the keys against the plugin's schema).
# Each job is a separate process with its own MLflow client; sqlite writes retry on "database is
# locked" (sensemap_bench/tracking/store.py). Use `hydra.launcher.n_jobs=N` to change parallelism.
defaults:
  - joblib
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: 4
backend: null
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r

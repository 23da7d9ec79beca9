# Embedded MLflow store: an sqlite file in the project root, artifacts beside it.
# MLFLOW_TRACKING_URI overrides the default; tracking.uri=... overrides both.
uri: ${oc.env:MLFLOW_TRACKING_URI,sqlite:///mlflow.db}
artifact_root: ${paths.root}/mlartifacts
experiment: sensemap-bench
# false: a sqlite path whose folder does not exist is an error (a typo), true: create the folder.
create_dirs: false

# `make report`: rebuild the paper's tables and figures from the MLflow store, one report per study.
name: report
run:
  _target_: sensemap_bench.tasks.report.run
  _partial_: true
# The study (= scale tag, e.g. demo or paper) to report; null: the run's `scale` when an experiment
# preset set it, else every study found in the store.
study: null
# Base of the MLflow UI the run links point at (`make ui` serves http://127.0.0.1:5000).
ui_base: ${oc.env:MLFLOW_UI_BASE,http://127.0.0.1:5000}
# null: the checkout's reports/paper_values.yaml (else the copy packaged in the wheel).
paper_values: null
reports_dir: ${paths.reports}
qualitative: true
max_images: 8
# the claims' "lightweight" check times the four Table 5 models in this run at the study's model input
# side (the demo reads its crops at datamodule.resize; null: 640, the paper's); false: not judged
claims_latency: true
claims_latency_px: ${oc.select:datamodule.resize,null}

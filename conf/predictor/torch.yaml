# How a trained model runs for the explorer (task=explore) and task=evaluate; the deployed form is what
# both time (sensemap_bench/models/deploy.py). `predictor=onnxruntime` or `predictor.backend=onnxruntime`
# (likewise openvino).
backend: torch
# auto | fp32 | bf16 (torch, openvino) | int8 (onnxruntime: static QDQ; openvino: NNCF; both calibrated
# on training crops); auto: bf16 on torch/openvino where hardware.fast_bf16() says it pays, else fp32
precision: auto
# intra-op threads; null = the usable cores shared out over the parallel workers
threads: null
# int8: training crops that calibrate the activation ranges, and where to read them when the model comes
# without its run (a dataset folder); by run id they come from the run's own dataset
calibration_crops: 32
calibration_root: null

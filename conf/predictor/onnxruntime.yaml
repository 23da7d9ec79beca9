# The exported ONNX graph under onnxruntime's CPU provider (same settings as predictor=torch otherwise).
defaults:
  - torch
  - _self_
backend: onnxruntime

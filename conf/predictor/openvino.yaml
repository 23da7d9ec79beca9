# The exported ONNX graph compiled by OpenVINO's CPU plugin (same settings as predictor=torch otherwise;
# needs the `openvino` extra). precision: auto (bf16 where hardware.fast_bf16(), else fp32) | fp32 |
# bf16 | int8 (NNCF post-training quantisation calibrated on training crops: the fast form on CPUs
# without VNNI/AMX, benchmarks/onboard.py).
defaults:
  - torch
  - _self_
backend: openvino

# @package _global_
# CPU minutes: the whole study at demo scale (`make demo`). The models are the paper's, full size;
# what shrinks is the data (128-px crops read at 64 px) and the training budget, so numbers are a
# smoke-level reproduction, not paper-comparable (and backbones are random: weights=random).
defaults:
  # Table 6's SenseMap explorers predict through the exported ONNX graph under onnxruntime: the
  # deployed form a robot runs, and at 64 px about 1.8x faster per step than torch eager on a CPU
  # without AMX (the model is 86 % of a torch episode's time; benchmarks/onboard.py measures both)
  - override /predictor: onnxruntime
scale: demo
pretrained: false
# Dataset (issue 4): 128×128 crops (L = 64 px = 4 m at 0.0625 m/px) from procedural plans, ~3 min on 2 cores.
world:
  lidar:
    range_px: 64
dataset:
  samples: 2000
datamodule:
  resize: 64
  # Training (issue 14): every Table 4/5 model sees 4 x 60 batches x 8 = 1,920 training samples (each
  # epoch a random 60-batch share of the training set); the explorers use the hybrid-loss models themselves.
  batch_size: 8
trainer:
  max_epochs: 4
  limit_train_batches: 60
  limit_val_batches: 2
evaluation:
  test:
    max_batches: 4
    latency_reps: 5

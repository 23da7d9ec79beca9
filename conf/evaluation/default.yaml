# What a trained model is scored with (sensemap_bench/train/evaluation.py, sensemap_bench/metrics).
# `pretrained` follows the global key (ImageNet or seeded random LPIPS/FID backbones).
# Every validation epoch: SSIM, MSE, IoU/F1 always; LPIPS/FID cost an ImageNet net each.
val:
  _target_: sensemap_bench.metrics.MapMetrics
  pretrained: ${oc.select:pretrained,true}
  seed: ${seed}
  lpips: false
  fid: false
# The test split at the end of training, and task=evaluate (the device follows trainer.accelerator).
test:
  _target_: sensemap_bench.train.evaluation.EvalSettings
  pretrained: ${oc.select:pretrained,true}
  seed: ${seed}
  lpips: true
  fid: true
  latency_reps: 10
  max_batches: null

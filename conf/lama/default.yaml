# LaMa's training protocol (big-lama config) for model=lama_fourier (task.protocol: auto picks it):
# LamaWeights, the discriminator and the perceptual network of sensemap_bench/train/lama.py.
l1_known: 10.0
l1_missing: 0.0
perceptual: 30.0
adversarial: 10.0
r1: 0.001
feature_matching: 100.0
lr_g: 1.0e-3
lr_d: 1.0e-4
grad_clip: 1.0
# false: constant learning rates (LaMa); true: the paper's drop to a tenth after the switch epoch
schedule: false
discriminator:
  _target_: baselines.lama_fourier.PatchDiscriminator
  in_channels: 1
  ndf: 64
  n_layers: 4
# LaMa's perceptual network is an ADE20k-segmentation ResNet50 (weights unavailable offline): this
# substitute is recorded in the run tag `lama.perceptual`. reduction sum = LaMa's sum over layers.
perceptual_network:
  _target_: sensemap_bench.train.losses.PerceptualLoss
  network: vgg16
  layers: null
  reduction: sum
  pretrained: ${oc.select:pretrained,true}
  seed: ${seed}

# @package _global_
# Dataset (issue 4; issue 13): the real KTH floors only. Sec. 3 (source line 135): SenseMapDataset was
# simulated on the KTH dataset, in a simulator adapted from HouseExpo; `dataset=kth_houseexpo` stays a
# choice. Procedural plans when ../shared/data is absent (the dataset id then names the fallback).
defaults:
  - override /dataset: kth
  # Training (issue 6): 300 epochs, bf16 autocast on one GPU, lr 1e-3 then 1e-4 after epoch 150.
  - override /trainer: gpu
# The paper's settings (640×640 crops, 23,049 samples, 300 epochs): for a GPU.
scale: paper
# World (issue 4): the resolution and sensing range at which the crops' statistics come nearest the
# paper's Tables 1-3 (sensemap_bench/data/README.md, "Fidelity"). The crop is 2L = 640 px with
# L = 320 px = 4 m; the LiDAR reaches 180 px = 2.25 m (0.56 L). The published observations see about
# a third of a mostly free crop (observed free 26% of the crop, ground-truth free 77%, at most 55% seen
# even where the crop is 98% free), which a sensor reaching L (a disc of 79% of the crop) cannot give.
world:
  meters_per_pixel: 0.0125
  crop_half_px: 320
  lidar:
    range_px: 180
dataset:
  # paper line 254: 23,049 samples
  samples: 23049
  # KTH has 162 distinct floors: 30 starts x 5 crops (the _common episode sampling, which sets the
  # coverage) give up to 24,300 crops, enough for 23,049; each start's crops do not depend on how
  # many starts there are, so a build with fewer starts is a subset of this one
  starts_per_map: 30
# Training on the GPU (issue 6): 16 crops a batch read by 8 loader processes, a prediction grid every
# 10 epochs and LPIPS every validation epoch.
datamodule:
  batch_size: 16
  num_workers: 8
callbacks:
  tracking:
    grid_every: 10
evaluation:
  val:
    lpips: true

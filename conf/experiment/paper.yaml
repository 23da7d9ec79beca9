# @package _global_
# Dataset (issue 4): the paper's real KTH + HouseExpo plans (procedural when ../shared/data is absent).
defaults:
  - override /dataset: kth_houseexpo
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
  samples: 23049

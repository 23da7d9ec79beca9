# Build settings shared by every dataset choice (not a choice itself: it has no `source`).
# A dataset is identified by a hash of these settings, its source and the world's resolution, LiDAR
# and robot (sensemap_bench/data/identity.py), and built into ${paths.datasets}/<name>-<hash>/.
defaults:
  - /explorer@policy: _classic
  - /episode@episode: default
  - _self_

# Side of the robot-centred crop, px; null = 2L = 2 * world.crop_half_px (the LiDAR range, paper Eq. 2).
crop_size: null
# Pairs to keep (train + test); maps are simulated in order until there are this many.
samples: 23049
# A crop after the scan of steps offset, offset + k, ... (at most samples_per_episode per start).
# Many short episodes (5 starts × 5 crops, 2.25 m apart) rather than a few long ones: early crops of
# an exploration are what a predictor meets most, and they give the paper's coverage (mean 0.34).
sample_offset: 0
sample_every_k: 3
samples_per_episode: 5
starts_per_map: 5
# Split by map: share of maps in train (paper: 75/25).
train_ratio: 0.75
seed: ${seed}
# Width (px) of an obstacle frame drawn around every observation crop; 0 = off (the published
# observations appear to carry a 2-px one: Table 1's minimum obstacle count is 5,120 = 4 × 640 × 2).
frame_px: 0
# The policy that drives the robot while crops are taken: the classic frontier rules
# (explorer/_classic.yaml, from the defaults list above).
# Episode limits/motion (episode/default.yaml); max_steps follows the sampling. 0.75 m steps (the
# explorer's default is 0.25 m): the scans in between would add little to a crop and every step costs
# a re-plan (paper preset: 23,049 crops in ~17 minutes on two cores).
episode:
  step_m: 0.75
  # the builder's rules before issue 19 (episode/default.yaml says what the explorer episodes use):
  # at EpisodeSettings' defaults, so the dataset ids and bytes stay what they were
  ban_expire_steps: null
  exact_collision: false
# Processes simulating maps (not part of the dataset's identity).
workers: 2

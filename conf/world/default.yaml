# World simulator (issue 3). Units: metres, seconds, pixels of the rasterised map. The keys and their
# types are the schema's (sensemap_bench/world/config.py, WorldConfig): every task reads them there.
# 16 px/m (0.0625 m/px): L = 320 px is a 20 m LiDAR range and the 2L = 640 px crop covers 40 m x 40 m.
# (HouseExpo's pseudoSLAM configs use meter2pixel 4 (config.yaml) and 25 (config_exploration.yaml);
# 16 px/m keeps HouseExpo's slit walls at one cell and a 0.9 m door at 14 px.)
defaults:
  - schema
  - _self_

meters_per_pixel: 0.0625
# obstacle cells drawn around every rasterised plan (dataset crops and exploration maps alike)
pad_px: 8
robot:
  radius_m: 0.2           # HouseExpo pseudoSLAM robotRadius
  linear_speed_mps: 0.5
  angular_speed_rps: 1.0
# the sensor of the dataset's crops and of the exploration episodes (instantiated, seeded per episode)
lidar:
  _target_: sensemap_bench.world.lidar.Lidar
  beams: 720              # 0.5 deg angular resolution
  range_px: 320           # L; 20 m at 0.0625 m/px
  noise_std_px: 0.0
  seed: ${seed}
  fill_spacing_px: 0.35   # gap fill: interpolating rays at most this far apart (px)
crop_half_px: ${.lidar.range_px}  # local crop side 2L (paper Eq. 2)

# SenseMap explorer (paper Alg. 1, Sec. 4.4): frontiers on the fused predicted map M_PROB.
name: sensemap
_target_: sensemap_bench.explore.sensemap_explorer.SenseMapExplorer
min_cluster_m: 0.25
goal_tolerance_m: 0.1
frontier_connectivity: 8
# drive the any-angle shortcut of each grid path, not its cell-centre staircase (explore/smoothing.py)
smooth_paths: true
# Eq. 6 fusion weight of a new prediction
alpha: 0.25
# free below tau, obstacle above nu, uncertain between
tau: 0.1
nu: 0.5
# Eq. 7 cluster cost w_prob * |0.5 - M_PROB| + w_dis * distance [m] (distance is path length in
# pixels times meters_per_pixel, so the weights do not change with the map resolution)
w_prob: 10.0
w_dis: 1.0
# predict after every predict_every-th scan
predict_every: 1
# the reconstructed map: M_PROB < binarize_at is free
binarize_at: 0.5
# side of the robot-centred crop fed to the model, map pixels; null = 2L = 2 * world.crop_half_px
crop_px: null
predictor:
  # the trained model: an MLflow run id or a checkpoint path; both null = latest finished train run
  # of model_name (at scale, when set) in the tracking store, runs tagged purpose=explorer first
  run_id: null
  checkpoint: null
  model_name: sensemapnet
  scale: null
  # true: the ground truth as the model (perfect predictor; an upper bound)
  oracle: false

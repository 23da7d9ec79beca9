# SenseMap explorer (paper Alg. 1, Sec. 4.4): frontiers on the fused predicted map M_PROB.
defaults:
  - _classic
  - _self_
name: sensemap
_target_: sensemap_bench.explore.sensemap_explorer.SenseMapExplorer
# drive the any-angle shortcut of each grid path, not its cell-centre staircase (explore/smoothing.py)
smooth_paths: true
# keep a waypoint while an uncertain cell of M_PROB lies within this many metres of it (0: while it
# is a frontier cell); the rule and its measured effect: explorer/frontier.yaml
keep_target_m: 0.0
# Eq. 6 fusion weight of a new prediction
alpha: 0.25
# free below tau, obstacle above nu, uncertain between
tau: 0.1
nu: 0.5
# Eq. 7 cluster cost w_prob * |0.5 - M_PROB| + w_dis * distance [m] (distance is path length in
# pixels times meters_per_pixel, so the weights do not change with the map resolution)
w_prob: 10.0
w_dis: 1.0
# C.dis of Eq. 7: "path" = path length to the cluster's waypoint (ours), "centroid" = straight-line
# distance from the robot to the cluster centroid (the paper, source line 233). Measured side by side
# (issue 13; demo maps, 3 test maps x 2 starts, oracle predictor, same starts): path 597.4 s, rho 0.941;
# centroid 695.0 s, rho 0.935 (RA 1.000 both). Path is the default: a centroid behind a wall looks
# near but is far to drive.
distance: path
# true: after every fusion and scan, reset the cells the LiDAR saw to what it saw (ours, not in Alg. 2);
# false: M_PROB is Eq. 6 alone (Alg. 2 as written). Measured as above: with false no cell falls below
# tau = 0.1 before ~6 fusions, so all 6 episodes stop at t = 0 (no frontier; rho 0.066 from the first
# scan) against 597.4 s / rho 0.941 with true. True is the default.
observed_override: true
# predict after every predict_every-th scan
predict_every: 1
# the reconstructed map: M_PROB < binarize_at is free
binarize_at: 0.5
# side of the robot-centred crop fed to the model, map pixels; null = 2L = 2 * world.crop_half_px
crop_px: null
predictor:
  # the trained model (set at the top, conf/predictor: predictor.run_id / .checkpoint / .oracle): an MLflow
  # run id or a checkpoint path; both null = the newest finished train
  # run of model_name with this run's scale (or `scale`, when set), loss `loss` and the input side
  # this config's dataset trains at. A model of another scale, loss or size is an error, never resized.
  run_id: ${predictor.run_id}
  checkpoint: ${predictor.checkpoint}
  model_name: sensemapnet
  scale: null
  # Table 6 explores with the scale comparison's models, trained with the hybrid loss (paper Sec. 5.3,
  # source line 378)
  loss: mix
  # true: the ground truth as the model (perfect predictor; an upper bound)
  oracle: ${predictor.oracle}

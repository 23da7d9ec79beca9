# Exploration benchmark (paper Table 6): `maps` test maps x `starts` seeded starts, one explorer per run.
# Compare: python -m sensemap_bench -m task=explore explorer=frontier,sensemap
name: explore
run:
  _target_: sensemap_bench.tasks.explore.run
  _partial_: true
# paper: 10 maps x 50 starts, maps from the dataset's test split
maps: 10
# test: the first `maps` maps of the dataset's test split; all: every map of the source (users' own folders)
split: test
# a CSV of starts instead of `starts` seeded samples: header map_id,x_m,y_m or map_id,x_px,y_px
# [,theta_rad|theta_deg] (sensemap_bench/explore/map_inputs.py)
starts_file: null
starts: 50
seed: ${seed}
workers: 2
progress: true
# final-map PNGs for the first `pngs` episodes
pngs: 4
episode:
  step_m: 0.25
  # simulated seconds; more than 2x the paper's frontier mean (2,335.56 s, Table 6, source line 432), so
  # the baseline finishes by exploring; episodes that still hit a limit are counted (episodes_hit_limit)
  max_time_s: 5000.0
  max_steps: 20000
  linear_speed_mps: ${world.robot.linear_speed_mps}
  angular_speed_rps: ${world.robot.angular_speed_rps}
  inflation_margin_px: 1.0
  ban_radius_px: 3.0
  curve_dt_s: 10.0
  # stop once coverage reaches this (null: until no frontier is left or a limit is hit)
  coverage_target: null

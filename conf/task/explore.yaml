# Exploration benchmark (paper Table 6): `maps` test maps x `starts` seeded starts, one explorer per run.
# Compare: python -m sensemap_bench -m task=explore explorer=frontier,sensemap
defaults:
  - /episode@episode: default  # task.episode: limits and motion of every episode
  - _self_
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

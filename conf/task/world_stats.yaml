# Layout statistics: procedural generator vs HouseExpo vs KTH (a missing source is skipped).
defaults:
  - /source@sources.procedural: procedural
  - /source@sources.houseexpo: houseexpo
  - /source@sources.kth: kth
  - _self_
name: world_stats
run:
  _target_: sensemap_bench.tasks.world_stats.run
  _partial_: true
sources:
  procedural:
    n_plans: 90
  houseexpo:
    split: train
    limit: 1000

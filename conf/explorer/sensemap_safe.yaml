# SenseMap that never ends a mission on a prediction alone (sensemap_bench/explore/safe_explorer.py):
# the prediction picks the frontier while the fused map has reachable ones; then the classic frontier
# rules on the observation map until none is left (or task.episode.coverage_target is met).
defaults:
  - sensemap
  - _self_
name: sensemap_safe
_target_: sensemap_bench.explore.safe_explorer.SafeSenseMapExplorer

# Classic frontier explorer (Yamauchi): nearest reachable frontier cluster by path length.
defaults:
  - _classic
  - _self_
name: frontier
# drive the any-angle shortcut of each grid path, not its cell-centre staircase (explore/smoothing.py)
smooth_paths: true

# Classic frontier explorer (Yamauchi): nearest reachable frontier cluster by path length.
defaults:
  - _classic
  - _self_
name: frontier
# drive the any-angle shortcut of each grid path, not its cell-centre staircase (explore/smoothing.py)
smooth_paths: true
# keep a waypoint while an uncertain cell lies within this many metres of it (0: while it is a frontier
# cell, its 3x3 window). Measured (issue 19; demo maps, 3 test maps x 2 starts, frontier, with
# task.episode.exact_collision): 0.0 -> t(rho 0.9) 797 s, 446 plans, turn share 0.312; 1.0 -> 745 s,
# 225 plans, 0.285 (rho 1.000 both). Five KTH floors, 600 s, mean rho: frontier 0.204 -> 0.190,
# oracle SenseMap 0.322 -> 0.357 (re-plans / 600 s: 437 -> 155, 639 -> 135). Not both gain: 0 stays.
keep_target_m: 0.0

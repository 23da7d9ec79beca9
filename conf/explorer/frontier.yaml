# Classic frontier explorer (Yamauchi): nearest reachable frontier cluster by path length.
name: frontier
_target_: baselines.frontier.FrontierExplorer
# clusters shorter than this are LiDAR speckle, not places to drive to
min_cluster_m: 0.25
# a waypoint counts as reached within this distance
goal_tolerance_m: 0.1
# frontier cell = free cell with an unknown 4- or 8-neighbour
frontier_connectivity: 8
# drive the any-angle shortcut of each grid path, not its cell-centre staircase (explore/smoothing.py)
smooth_paths: true

# The classic frontier rules every explorer starts from (not a choice itself: it has no `name`). The
# dataset builder drives its episodes with exactly these (dataset/_common.yaml, `policy`).
_target_: baselines.frontier.FrontierExplorer
# clusters shorter than this are LiDAR speckle, not places to drive to
min_cluster_m: 0.25
# a waypoint counts as reached within this distance
goal_tolerance_m: 0.1
# frontier cell = free cell with an unknown 4- or 8-neighbour
frontier_connectivity: 8

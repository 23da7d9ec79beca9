# Episode limits and motion (sensemap_bench.explore.episode.EpisodeSettings; distances in metres):
# the exploration task's episodes (task.episode) and the dataset builder's (dataset.episode) alike.
step_m: 0.25
# simulated seconds; more than 2x the paper's frontier mean (2,335.56 s, Table 6, source line 432), so
# the baseline finishes by exploring; episodes that still hit a limit are counted (episodes_hit_limit)
max_time_s: 5000.0
max_steps: 20000
linear_speed_mps: ${world.robot.linear_speed_mps}
angular_speed_rps: ${world.robot.angular_speed_rps}
inflation_margin_px: 1.0
ban_radius_px: 3.0
# a banned waypoint gets another try after this many steps, and every ban is lifted once before the
# episode would end with no reachable frontier; a second failure there is for good (null: bans are
# for good; the dataset builder's rule, dataset/_common.yaml). Measured (issue 19): with the bound
# collision test below, a seeded map that permanent bans end at rho 0.73 is explored to 0.99
# (tests/explore/test_collision_and_bans.py).
ban_expire_steps: 100
# exact disk-on-true-map collision test (false: the clearance bound, up to 0.71 px too strict, which
# the dataset builder keeps, dataset/_common.yaml). Measured (issue 19): every one of the 98
# collisions of a demo-map frontier episode was false (the disk cleared every obstacle cell centre by
# >= 3.29 px, radius 3.2 px) and each banned a waypoint; on the KTH floors (demo world) one frontier
# episode ended at rho 0.004 after 15 of them. With true: no collision, demo maps rho 0.989 -> 1.000.
exact_collision: true
curve_dt_s: 10.0
# stop once coverage reaches this (null: until no frontier is left or a limit is hit)
coverage_target: null

# ROS map_server maps (every *.yaml under `root`, e.g. maps a robot recorded), each at its own
# resolution, rescaled to the world's.
_target_: sensemap_bench.world.sources.RosMapSource
root: ${paths.data}/rosmaps
# none: the map's free cells as they are (SLAM maps: the outside is unknown = obstacle);
# border: free space connected to the image border is outside (drawings with a white background)
outside: none
# auto: a <image stem>.mask.png / .mask.npy beside the image (nonzero = inside) is applied; none: ignored
mask: auto

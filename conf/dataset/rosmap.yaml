# Crops from ROS map_server maps (source/rosmap.yaml). Explore on them: task=explore dataset=rosmap
# dataset.source.root=<dir> task.split=all (README: "Exploring your own maps").
defaults:
  - _common
  - /source@source: rosmap
  - _self_
name: rosmap

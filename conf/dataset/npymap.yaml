# Crops from numpy occupancy grids (source/npymap.yaml).
defaults:
  - _common
  - /source@source: npymap
  - _self_
name: npymap

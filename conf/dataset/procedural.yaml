# Crops from the procedural floor-plan generator (offices, hospital wings, apartments): no data needed.
defaults:
  - _common
  - /source@source: procedural
  - _self_
name: procedural

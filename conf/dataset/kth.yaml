# Crops from the real KTH campus floors (../shared/data/kth_floorplans).
defaults:
  - _common
  - /source@source: kth
  # A fresh clone without ../shared/data builds this instead (the dataset id then names it).
  - /source@fallback.source: procedural
  - _self_
name: kth
fallback:
  name: procedural

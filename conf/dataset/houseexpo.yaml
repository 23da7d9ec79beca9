# Crops from the real HouseExpo houses (../shared/data/houseexpo).
defaults:
  - _common
  - /source@source: houseexpo
  - _self_
name: houseexpo

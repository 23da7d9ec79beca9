# The paper's mix: KTH floors and HouseExpo houses, interleaved map by map. When a source folder is
# missing (a fresh clone without ../shared/data), the `fallback` dataset is built instead.
defaults:
  - _common
  - /source@parts.kth: kth
  - /source@parts.houseexpo: houseexpo
  - /source@fallback.source: procedural
  - _self_
name: kth_houseexpo
# the sources in the order they are interleaved (`parts` only names them: it is not part of the id)
source:
  - ${..parts.kth}
  - ${..parts.houseexpo}
fallback:
  name: procedural

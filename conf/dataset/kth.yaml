# Crops from the real KTH campus floors (../shared/data/kth_floorplans; byte-identical copies dropped).
defaults:
  - _common
  - _self_
name: kth
source:
  _target_: sensemap_bench.world.sources.KTHSource
  root: ${paths.shared_data}/kth_floorplans/xml
  limit: null
# A fresh clone without ../shared/data builds this instead (the dataset id then names it).
fallback:
  name: procedural
  source:
    _target_: sensemap_bench.world.sources.ProceduralSource
    n_plans: 2000
    seed: ${seed}
    kinds: [office, hospital, apartment]

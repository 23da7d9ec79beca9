# The real HouseExpo houses (../shared/data/houseexpo; ids in sorted, i.e. random hex, order).
_target_: sensemap_bench.world.sources.HouseExpoSource
root: ${paths.shared_data}/houseexpo
split: null
limit: null

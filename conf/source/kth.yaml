# The real KTH campus floors (../shared/data/kth_floorplans; byte-identical copies dropped).
_target_: sensemap_bench.world.sources.KTHSource
root: ${paths.shared_data}/kth_floorplans/xml
limit: null

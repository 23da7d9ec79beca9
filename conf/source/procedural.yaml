# The procedural floor-plan generator (offices, hospital wings, apartments): no data needed.
_target_: sensemap_bench.world.sources.ProceduralSource
n_plans: 2000
seed: ${seed}
kinds: [office, hospital, apartment]

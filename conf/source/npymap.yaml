# Numpy occupancy grids (every *.npy under `root`; *.mask.npy are masks), as peer benchmarks publish
# their worlds. Row 0 is the top; all maps share `resolution`; rescaled to the world's.
_target_: sensemap_bench.world.sources.NpyMapSource
root: ${paths.data}/npymaps
# metres per array cell
resolution: 0.05
# cells with one of these values are free; everything else (walls, unknown) is obstacle
free_values: [0]
# instead: cells with a value below this are free (e.g. occupancy probabilities); null = use free_values
free_below: null
# as for source/rosmap.yaml: none | border (free space touching the border is outside)
outside: none
mask: auto

# Tables 1–3 of the paper for the configured dataset (built first if missing), beside the paper's values.
name: stats
run:
  _target_: sensemap_bench.tasks.stats.run
  _partial_: true
# Frame widths to report: 0 = as stored; w > 0 = as if a w-pixel obstacle frame were drawn (the
# published data seems to carry a 2-pixel one, see the dataset docs).
frames: [0, 2]
workers: ${dataset.workers}
contact_sheet: 8
out_dir: ${paths.reports}/${scale}
progress: true
# true: decode and hash every file against the manifest first (the cheap checks run on every load)
verify: false

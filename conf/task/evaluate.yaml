# @package _global_
# python -m sensemap_bench task=evaluate run_id=<training run id> [pretrained=true] [evaluation.test.fid=false]
# Re-tests a training run's checkpoint into a new, linked run (see sensemap_bench/tasks/evaluate.py).
task:
  name: evaluate
  run:
    _target_: sensemap_bench.tasks.evaluate.run
    _partial_: true
  resume: false
  # best | last
  checkpoint: best
run_id: ???

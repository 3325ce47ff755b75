# @package _global_
# Base of the debug configs: no checkpoints, errors surface at once, small runs.
task_name: debug
callbacks: null
logger: null
trainer:
  max_epochs: 1
  detect_anomaly: true
data:
  num_workers: 0

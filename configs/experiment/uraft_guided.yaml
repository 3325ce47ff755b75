# @package _global_
# Training the pipeline model=uraft_guided (U-RAFT guiding DIS, configs/model/uraft_guided.yaml) unsupervised:
#   python train.py experiment=uraft_guided guide=<uraft_phantom run>/checkpoints/best.ckpt
defaults:
  - uraft_phantom
  - override /model: uraft_guided
  - override /loss: us
  - _self_
task_name: uraft_guided
tags: [uraft, pipeline]
guide: ${usflow.required:'guide=<uraft_phantom run>/checkpoints/best.ckpt'}
trainer:
  max_steps: 600
  val_check_interval: 200
loss:
  beta: 0.5         # chosen on the validation split among 0.85 (the thesis's), 0.7, 0.5 (docs/registration.md)
  blur_sigmas: []   # DIS already captures the large displacements; full-resolution similarity only

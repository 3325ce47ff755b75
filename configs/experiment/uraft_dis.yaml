# @package _global_
# U-RAFT refining DIS: RAFT starts from OpenCV DIS's flow and learns, unsupervised (loss=us|cyclic|fa_cyclic),
# a full-resolution correction of it (src/usflow/models/raft.py, init_method), fine-tuned from a trained
# U-RAFT (from scratch it did not beat DIS in 1200 steps; docs/registration.md). experiment=uraft_guided, which
# `make uraft` uses, builds on it (guided DIS instead of plain DIS):
#   python train.py experiment=uraft_dis model.net.pretrained=<uraft_phantom run>/checkpoints/best.ckpt
defaults:
  - uraft_finetune
  - _self_
task_name: uraft_dis
tags: [uraft, dis_init]
model:
  name: uraft_${loss.kind}_dis
  net:
    init_method: dis
loss:
  beta: 0.5         # chosen on the validation split among 0.85 (the thesis's), 0.7, 0.5 (docs/registration.md)
  blur_sigmas: []   # DIS already captures the large displacements; full-resolution similarity only

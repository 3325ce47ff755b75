# @package _global_
# U-RAFT guiding DIS: a trained U-RAFT (frozen, the "guide") gives the large-scale shape of the compression,
# DIS started from its smoothed flow matches the speckle within that basin, and this network — initialised
# from the guide's weights — learns, unsupervised, a correction of the result (src/usflow/models/raft.py).
#   python train.py experiment=uraft_guided model.net.guide=<uraft_phantom run>/checkpoints/best.ckpt
defaults:
  - uraft_dis
  - _self_
task_name: uraft_guided
tags: [uraft, guided_dis]
model:
  name: uraft_${loss.kind}_guided
  net:
    guide: ${usflow.required:'model.net.guide=<uraft_phantom run>/checkpoints/best.ckpt'}
    pretrained: ${.guide}
    guide_sigma: 16.0   # a guided network as the guide (make uraft's third stage) uses 8
    # DIS's variational smoothness weight (preset 20): the lowest validation EPE among 20, 30, 40, 60, 80, 120
    # that keeps validation SSIM at or above plain DIS's (docs/registration.md). finest_scale null: the
    # preset's half resolution; make uraft's third stage matches at full resolution (0) with weight 80,
    # and ends with two variational-refinement steps (model.net.final_refinement, Makefile).
    init_options: {variational_alpha: 40.0, finest_scale: null}

# @package _global_
# make uraft-chain's last stage, the pipeline uraft+dis+vr (weights/uraft_dis_vr_chain.pt): as experiment=uraft_guided,
# guided by a guided pipeline (smoothed by 8 px), DIS at full resolution, and the network's flow through two
# steps of OpenCV's variational refinement (a brightness-only smoothing step, then one with OpenCV's data
# terms), which change what the pipeline outputs, not what the network learns:
#   python train.py experiment=uraft_chain guide=<uraft_guided run>/checkpoints/best.ckpt
defaults:
  - uraft_guided
  - _self_
task_name: uraft_chain
model:
  name: uraft+dis+vr
  net:
    stages:   # replaces model=uraft_guided's list
      - {_target_: usflow.registration.frozen_registrar, checkpoint: "${guide}"}
      - {_target_: usflow.baselines.FlowSmoothing, sigma: 8.0}
      - {_target_: usflow.baselines.DISRegistrar, preset: medium, finest_scale: 0, variational_alpha: 80.0}
      - {_target_: usflow.models.raft.RAFTRegistrar, variant: raft_small, pretrained: "${guide}", num_iters: 6}
      - {_target_: usflow.baselines.VariationalRefinementRegistrar, alpha: 20.0, gamma: 0.0, iterations: 10}
      - {_target_: usflow.baselines.VariationalRefinementRegistrar, alpha: 12.0}

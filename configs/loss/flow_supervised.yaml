# @package _global_
# RAFT's supervised sequence loss (L1 over every iteration, gamma decay), for pairs with a known flow:
# used with data=synthetic_warps for pre-training (experiment=uraft_pretrain), never on the phantom's flow.
defaults:
  - override /model: uraft   # these losses train U-RAFT unless another model is chosen
loss:
  _target_: usflow.losses.supervised.SupervisedFlowLoss
  gamma: 0.8

# @package _global_
# RAFT's supervised sequence loss (L1 over every iteration, gamma decay), for pairs with a known flow:
# used with data=synthetic_warps for pre-training (experiment=uraft_pretrain), never on the phantom's flow.
loss:
  _target_: usflow.losses.supervised.SupervisedFlowLoss
  gamma: 0.8

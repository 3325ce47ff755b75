# @package _global_
# Stage 2 of U-RAFT without downloadable weights: unsupervised fine-tuning (loss=us|cyclic|fa_cyclic) on
# the real force pairs, from a synthetic-warp pre-trained checkpoint (experiment=uraft_pretrain):
#   python train.py experiment=uraft_finetune model.net.pretrained=<pretrain run>/checkpoints/last.ckpt
defaults:
  - uraft_phantom
  - override /loss: us
  - _self_
task_name: uraft_finetune
tags: [uraft, finetune]
model:
  name: uraft_${loss.kind}_synthinit
  net:
    # a usflow checkpoint of experiment=uraft_pretrain, or a torchvision RAFT state dict
    pretrained: ${usflow.required:'model.net.pretrained=<pretrain run>/checkpoints/last.ckpt'}
  optimizer:
    lr: 1.0e-4
  scheduler:
    max_lr: 1.0e-4
trainer:
  max_steps: 600
  val_check_interval: 200

# @package _global_
# Unsupervised fine-tuning (loss=us|cyclic|fa_cyclic) on the force pairs from given weights: a torchvision
# RAFT state dict (the thesis starts from KITTI) or a usflow checkpoint (e.g. experiment=uraft_pretrain):
#   python train.py experiment=uraft_finetune model.net.pretrained=<file>
defaults:
  - uraft_phantom
  - override /loss: us
  - _self_
task_name: uraft_finetune
tags: [uraft, finetune]
model:
  name: uraft_${loss.kind}_finetuned
  net:
    # a usflow checkpoint of experiment=uraft_pretrain, or a torchvision RAFT state dict
    pretrained: ${usflow.required:'model.net.pretrained=<run>/checkpoints/best.ckpt'}
  optimizer:
    lr: 1.0e-4
  scheduler:
    max_lr: 1.0e-4
trainer:
  max_steps: 600
  val_check_interval: 200

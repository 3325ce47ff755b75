# Multi-GPU data parallel: python train.py trainer=ddp trainer.devices=4
defaults:
  - default
strategy: ddp
accelerator: gpu
devices: 2
num_nodes: 1
sync_batchnorm: true

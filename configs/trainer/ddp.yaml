# Data parallel: python train.py trainer=ddp trainer.devices=4 (GPUs, NCCL), trainer.accelerator=cpu for CPU
# processes (gloo); trainer.num_nodes=N on a cluster. Each process trains on its own share of every epoch
# (usflow.data.sampling); validation and test run whole on every process, and process 0 writes the results.
defaults:
  - default
strategy: ddp
accelerator: auto
devices: 2
num_nodes: 1
sync_batchnorm: true

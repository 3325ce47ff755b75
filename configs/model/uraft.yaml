# U-RAFT: torchvision RAFT + spatial-transformer warp, trained unsupervised (loss=us|cyclic|fa_cyclic); the
# network alone (combinations with classical steps are pipelines: model=uraft_guided, configs/experiment/).
# model.net.pretrained=PATH starts from a local torchvision RAFT state dict (the thesis starts from KITTI)
# or a usflow checkpoint (experiment=uraft_pretrain: pre-training on generated textures, docs/registration.md).
_target_: usflow.tasks.registration.RegistrationTask
name: uraft_${oc.select:loss.kind,untrained}
net:
  _target_: usflow.models.raft.RAFTRegistrar
  variant: raft_small
  pretrained: null
  num_iters: 6   # update iterations, in training and (unless overridden) at test
loss: ${loss}
# RAFT's own recipe (AdamW + OneCycle, clip 1); the thesis used SGD lr 1e-4, batch 12, 150 epochs from KITTI
optimizer:
  _target_: torch.optim.AdamW
  _partial_: true
  lr: 2.0e-4
  weight_decay: 1.0e-5
scheduler:
  _target_: torch.optim.lr_scheduler.OneCycleLR
  _partial_: true
  max_lr: 2.0e-4
  pct_start: 0.05
  anneal_strategy: linear

# FlowNetS (Dosovitskiy et al. 2015) at reduced width, trained unsupervised with U-RAFT's losses: a network
# baseline (python train.py model=flownet loss=us|cyclic|fa_cyclic). Its 5 scales, coarsest first, are scored
# like RAFT's iterations (FlowNet's multi-scale loss); src/usflow/models/flownet.py.
# model.net.pretrained=PATH starts from a local usflow checkpoint or weights file of a FlowNet of the same width.
_target_: usflow.tasks.registration.RegistrationTask
name: flownet_${oc.select:loss.kind,untrained}
net:
  _target_: usflow.models.flownet.FlowNetRegistrar
  width: 0.25   # channel multiplier of FlowNetS: 2.4 M parameters (1 = the paper's 38 M)
  pretrained: null
loss: ${loss}
# as model/uraft.yaml: AdamW + OneCycle; FlowNet itself trained with Adam at lr 1e-4
optimizer:
  _target_: torch.optim.AdamW
  _partial_: true
  lr: 1.0e-4
  weight_decay: 1.0e-5
scheduler:
  _target_: torch.optim.lr_scheduler.OneCycleLR
  _partial_: true
  max_lr: 1.0e-4
  pct_start: 0.05
  anneal_strategy: linear

# U-RAFT: torchvision RAFT + spatial-transformer warp, trained unsupervised (loss=us|cyclic|fa_cyclic).
# model.net.pretrained=PATH starts from a local torchvision RAFT state dict (the thesis starts from KITTI)
# or a usflow checkpoint (experiment=uraft_pretrain: synthetic-warp pre-training, docs/registration.md).
_target_: usflow.tasks.registration.RegistrationTask
name: uraft_${oc.select:loss.kind,untrained}
net:
  _target_: usflow.models.raft.RAFTRegistrar
  variant: raft_small
  pretrained: null
  num_iters: 8
  init_method: null   # dis | farneback: refine that classical flow instead of starting from zero
  init_options: {}    # its constructor's arguments, e.g. {variational_alpha: 40} for dis
  guide: null         # a trained U-RAFT checkpoint, frozen: its smoothed flow seeds init_method (experiment=uraft_guided)
  guide_sigma: 8.0    # px, Gaussian smoothing of the guide's flow
  output_sigma: 0.0   # px, Gaussian smoothing of every output flow (and of what the loss scores)
  final_refinement: null  # steps of OpenCV variational refinement of the output (not of what the loss scores),
                          # e.g. [{alpha: 20, gamma: 0}, {alpha: 12}]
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

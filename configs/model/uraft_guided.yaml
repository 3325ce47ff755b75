# U-RAFT guiding DIS, a pipeline (usflow.pipeline.Pipeline; experiment=uraft_guided trains it): a trained
# network, frozen (the guide) → its flow smoothed (16 px) → DIS started there, matching the speckle within
# the guide's basin → a network initialised from the guide's weights, refining DIS's flow. That last network
# is the pipeline's one learned stage: training scores its iterations. `guide`: a usflow checkpoint or
# weights file (a network, or a pipeline whose last network then starts the learned stage).
_target_: usflow.tasks.registration.RegistrationTask
name: uraft+dis+uraft_${oc.select:loss.kind,untrained}
net:
  _target_: usflow.pipeline.Pipeline
  stages:
    - {_target_: usflow.registration.frozen_registrar, checkpoint: "${guide}"}
    - {_target_: usflow.baselines.FlowSmoothing, sigma: 16.0}
    # DIS's variational smoothness weight (preset 20): the lowest validation EPE among 20, 30, 40, 60, 80, 120
    # that kept validation SSIM at or above plain DIS's (docs/registration.md, phantom version 1)
    - {_target_: usflow.baselines.DISRegistrar, preset: medium, finest_scale: null, variational_alpha: 40.0}
    - {_target_: usflow.models.raft.RAFTRegistrar, variant: raft_small, pretrained: "${guide}", num_iters: 6}
loss: ${loss}
# as model/uraft.yaml: RAFT's own recipe (AdamW + OneCycle, clip 1)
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

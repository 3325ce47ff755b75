# Phy-UGen (thesis Section 5.2.1): a dual PhyDNet over images and U-RAFT flows, conditioned on the force step,
# trained by Eqs 5.2-5.5 and PhyDNet's moment loss. `python train.py model=phyugen` runs configs/recipes/phyugen.yaml
# (data=palpation_sequences, its callbacks and schedule); `recipe=null` with your own data and trainer settings.
_target_: usflow.tasks.synthesis.SynthesisTask
name: phyugen
net:
  _target_: usflow.models.phyugen.PhyUGen
  nf: 16                 # encoder width: latents of 2·nf channels at a quarter of the image size
  kernel_size: 7         # PhyCell's derivative filters (7x7: 49 moment-constrained filters)
  lstm_hidden: [32]      # the residual branch's ConvLSTM layers (the last must equal 2·nf)
  action_scale_n: 2.0    # the force step plane is a_t+1 / this
  flow_scale_px: 8.0     # flows enter and leave the flow branch divided by this
  flow_increment: false  # true: the flow branch decodes the flow's change over the force step (u' = u_t + delta)
loss:
  _target_: usflow.losses.synthesis.SynthesisLoss
  alpha: 0.5             # Eq 5.2: image branch vs flow branch
  beta: 0.85             # Eq 5.2: SSIM vs MSE (U-RAFT's value)
  gamma: 0.9             # Eq 5.4: flow MSE vs smoothness
  flow_weight: 0.05      # L_flow (px²) relative to L_image
moment_weight: 1.0       # PhyDNet's moment loss
teacher_forcing: 1.0     # the probability of a true input at epoch 0 ...
teacher_forcing_decay: 0.01   # ... minus this per epoch (PhyDNet: linear decay)
max_step_n: 1.0          # generation: force steps of at most this (training steps are 0.1-1.5 N)
optimizer:               # the thesis: Adam, lr 1e-3, batch 4
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3
scheduler: null

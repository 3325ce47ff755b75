# @package _global_
# U-RAFT unsupervised loss "cyclic" (thesis Eq 4.3); beta weighs 1-MS-SSIM against smoothness,
# gamma is RAFT's per-iteration decay.
defaults:
  - override /model: uraft   # these losses train U-RAFT unless another model is chosen
loss:
  _target_: usflow.losses.registration.UnsupervisedRegistrationLoss
  kind: cyclic
  beta: 0.85
  gamma: 0.8
  blur_sigmas: []   # the thesis's loss; experiment=uraft_phantom adds blurred scales (docs/registration.md)
  known_motion_weight: 0.0   # the thesis's loss; > 0 adds self-supervision on known-motion pairs (needs data.known_motion)
  teacher_weight: 0.0   # the thesis's loss; > 0 distils a teacher registrar's flows (needs data.teacher)
  warm_start_probability: 0.0   # the thesis's training (from zero flow); > 0 warm-starts the known-motion pairs from their flow + an error
  warm_start_px: 4.0   # the largest such error, px
  warm_start_chain: 0   # > 0: that many passes of the network's own from that start first (no gradient), as along a video
  mask_out_of_view: false   # the thesis's loss; true blanks pixels whose source left the image in the similarity term

# SLERP + FF fused with a fixed gain K = 0.5 I (Eqs 3.8-3.9, thesis value).
defaults:
  - _base
  - _self_
name: SLERP+FF (K=0.5)
orientation: hybrid
gain:
  _target_: usflow.robot.hybrid.FixedGain
  k: 0.5

# SLERP + FF fused with K = (I + R)^-1, R estimated online from the force noise (Eqs 3.8-3.9).
defaults:
  - _base
  - _self_
name: SLERP+FF (K var)
orientation: hybrid
gain:
  _target_: usflow.robot.hybrid.NoiseAdaptiveGain
  trend_s: 0.2
  window_s: 0.5
  initial_variance_n2: 1.0

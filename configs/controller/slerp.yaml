# SLERP orientation (Eqs 3.1-3.4), force along the probe (Eq 3.5).
defaults:
  - _base
  - _self_
name: SLERP
orientation: slerp

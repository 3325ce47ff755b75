# Force-feedback orientation (Eqs 3.6-3.7), force along the probe (Eq 3.5).
defaults:
  - _base
  - _self_
name: FF
orientation: ff

# A classical pipeline built like any hybrid (usflow.pipeline.Pipeline, each stage warm-starting the next):
# DIS → DIS at full resolution → variational refinement alone. The stage values are placeholders (the
# registrars' defaults) until bench/tune_baselines.py chooses them on validation.
_target_: usflow.tasks.registration.RegistrationTask
name: classical_chain
net:
  _target_: usflow.pipeline.Pipeline
  stages:
    - _target_: usflow.baselines.DISRegistrar
      preset: medium
    - _target_: usflow.baselines.DISRegistrar
      preset: medium
      finest_scale: 0
    - _target_: usflow.baselines.VariationalRefinementRegistrar
      alpha: 20.0
      delta: 5.0
      gamma: 10.0
      iterations: 5
loss: ${loss}
optimizer: null
scheduler: null

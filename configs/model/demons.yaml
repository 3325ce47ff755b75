# SimpleITK Demons (symmetric forces; variant=diffeomorphic for diffeomorphic demons), multi-resolution.
_target_: usflow.tasks.registration.RegistrationTask
name: demons
net:
  _target_: usflow.baselines.demons.DemonsRegistrar
  variant: symmetric
  iterations: 50
  smoothing_sigma: 2.0
  levels: 3
loss: ${loss}
optimizer: null
scheduler: null

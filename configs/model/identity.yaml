# Zero flow: what "no registration" scores.
_target_: usflow.tasks.registration.RegistrationTask
name: identity
net:
  _target_: usflow.baselines.IdentityRegistrar
loss: ${loss}
optimizer: null
scheduler: null

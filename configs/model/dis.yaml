# OpenCV Dense Inverse Search flow (no trainable parameters).
_target_: usflow.tasks.registration.RegistrationTask
name: dis
net:
  _target_: usflow.baselines.DISRegistrar
  preset: medium
  finest_scale: null   # null: the preset's (1, half resolution); 0 = full resolution (docs/registration.md)
loss: ${loss}
optimizer: null
scheduler: null

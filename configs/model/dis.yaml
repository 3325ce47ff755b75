# OpenCV Dense Inverse Search flow (no trainable parameters).
_target_: usflow.tasks.registration.RegistrationTask
name: dis
net:
  _target_: usflow.baselines.DISRegistrar
  preset: medium
loss: ${loss}
optimizer: null
scheduler: null

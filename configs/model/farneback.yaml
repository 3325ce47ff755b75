# OpenCV Farneback dense flow behind the registration interface (no trainable parameters).
_target_: usflow.tasks.registration.RegistrationTask
name: farneback
net:
  _target_: usflow.baselines.FarnebackRegistrar
  pyr_scale: 0.5
  levels: 4
  winsize: 21
  iterations: 5
  poly_n: 7
  poly_sigma: 1.5
loss: ${loss}
optimizer: null
scheduler: null

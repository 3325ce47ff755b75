# The shipped network run both ways, its two flows averaged into one inverse-consistent flow
# (usflow.inverse_consistent.InverseConsistent): up to twice the network's time per pair (1.6x at 256 px on 2
# threads, docs/benchmarks.md), nothing classical. Reported
# under its own name: the network run both ways is not the network alone (the ckpt_path rows).
_target_: usflow.tasks.registration.RegistrationTask
name: uraft_inverse_consistent
net:
  _target_: usflow.inverse_consistent.InverseConsistent
  registrar:
    _target_: usflow.registration.load_registrar
    checkpoint: ${paths.root_dir}/weights/uraft.pt
loss: ${loss}
optimizer: null
scheduler: null

registration_figures:
  _target_: usflow.tasks.callbacks.RegistrationFigures
  n_pairs: 2

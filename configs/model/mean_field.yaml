# The image-blind prior: the mean training ground-truth flow at the nearest force (it never looks at the images).
# Fitted when the config is instantiated, on the train split of this run's data config (data.train_pairs).
_target_: usflow.tasks.registration.RegistrationTask
name: mean_field
net:
  _target_: usflow.baselines.mean_field.MeanFieldPrior.fit_on
  data: ${data}
  split: train
  resolution_n: 0.1   # N; training pairs are grouped by deformed force rounded to this step
  tolerance_n: 1.0    # N; a pair whose reference force is further from the training one is refused
loss: ${loss}
optimizer: null
scheduler: null

# Force-conditioned synthesis (Phy-UGen, K_const; thesis Section 5.2.1): palpation frames in rising force with a
# registrar's flows. Train: the 2–10 N part of the training locations (one window of 10 frames each on the
# phantom default); val / test: whole other locations, generated from their 2 N / 10 N pair.
defaults:
  - _phantom_default
  - /dataset@default_dataset: palpation
  - _self_
_target_: usflow.data.datamodules.SynthesisDataModule
registrar:           # whose flows Phy-UGen learns from and K_const scales: the U-RAFT network alone
  _target_: usflow.registration.load_registrar
  checkpoint: ${paths.root_dir}/weights/uraft.pt
image_size: 128      # the synthesis resolution (Phy-UGen's latent is a quarter of it); 256 by config
train_window: {length: 10, stride: 1, force_max_n: 10.5}
pair: {reference_force_n: 2.0, deformed_force_n: 10.0, tolerance_n: 1.0}

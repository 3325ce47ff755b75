# The embedded default: a phantom dataset generated on first use under default_root (root: null).
# Point root at a folder in the usflow format (data/README.md) to use real or other data.
root: null
default_dataset:
  n_sequences: 30
  image_size: 256
  seed: 0
  splits: {train: 0.7, val: 0.1, test: 0.2}
default_root: ${paths.data_dir}/phantom_${.default_dataset.kind}_n${.default_dataset.n_sequences}_${.default_dataset.image_size}px_seed${.default_dataset.seed}
batch_size: 4
num_workers: 0

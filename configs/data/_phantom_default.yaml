# Where the data comes from (the benchmark's data protocol: src/usflow/data/generate.py).
# root: null = the embedded phantom default: train and val simulated on first use under default_root, test
# from the fresh test set (reserved locations, the same for every data seed) under fresh_test_root. Every
# choice is made on val; the test set is only reported. Point root at a folder in the usflow format
# (data/README.md) to use real or other data; its test split is the test set unless test_root is set.
root: null
test_root: null        # a dataset whose test split is the test set (e.g. generate.py fresh_test=true)
seed: 0                # data seed: which locations the phantom default simulates (train.py seed= only seeds training)
data_dir: ${paths.data_dir}
default_root: null     # null = <data_dir>/phantom_v<simulator version>_<kind>_n<n>_<size>px_seed<seed>
default_dataset:       # generate_dataset kwargs (kind and sequence_kwargs from the dataset group)
  n_sequences: 30
  image_size: 256
  splits: {train: 0.7, val: 0.3}
fresh_test_root: null  # null = <data_dir>/phantom_v<simulator version>_<kind>_fresh_test_n<n>_<size>px
fresh_test_locations: 24
batch_size: 4
num_workers: 0

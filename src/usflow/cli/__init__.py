"""What the root entry points (train.py, eval.py, generate.py) run, given a composed Hydra config."""

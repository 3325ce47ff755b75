# Phy-UGen's training: what `python train.py model=phyugen` runs (train.yaml `recipe: auto`; `recipe=null` trains
# the one job with your own data and trainer settings). One stage, in <paths.output_dir>/training; rerunning the
# command resumes it from its last.ckpt. seconds_per_step: measured on this project's 2-core machine.
stages:
  - name: training
    overrides: [experiment=phyugen]
    seconds_per_step: 4.3    # bench/bench_phyugen.py --threads 2, alone (docs/benchmarks.md): 900 steps in ~65 min
    setup_minutes: 3.0       # U-RAFT's flows of the training windows and the validation pairs

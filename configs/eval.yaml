# python eval.py task=registration [data.root=DIR] [ckpt_path=...]
# python eval.py task=respiratory|needle [video.root=DIR] [ckpt_path=...]   (the video applications, below)
# python eval.py task=synthesis [synthesis.checkpoint=PHYUGEN.ckpt] [synthesis.data.root=DIR]   (K_const / K_var)
# python eval.py task=segmentation segmentation.runs=<multirun dir>   (Table 5.1 from the seg_table51 runs)
# python eval.py task=registration_unlabeled data.root=DIR [rows=[dis,farneback]] [ckpt_path=weights/uraft.pt]   (real clips: no ground truth)
defaults:
  - data: palpation_pairs
  - model@methods.identity: identity
  - model@methods.mean_field: mean_field   # the image-blind prior, fitted on the train split
  - model@methods.farneback: farneback
  - model@methods.farneback_by_epe: farneback
  - model@methods.farneback_by_criterion: farneback
  - model@methods.dis: dis
  - model@methods.dis_by_epe: dis
  - model@methods.dis_by_criterion: dis
  - model@methods.demons: demons
  - model@methods.demons_by_epe: demons
  - model@methods.demons_by_criterion: demons
  - model@methods.classical_chain_by_epe: classical_chain
  - model@methods.classical_chain_by_criterion: classical_chain
  - model@methods.uraft_inverse_consistent: uraft_inverse_consistent   # weights/uraft.pt both ways
  - dataset@video.datasets.respiratory: respiratory   # the simulator settings of the default video test sets
  - dataset@video.datasets.needle: needle
  - data@synthesis.data: palpation_sequences   # task=synthesis: test locations and the registrar of K_const
  - loss: none
  - trainer: cpu
  - logger: csv
  - callbacks: eval
  - paths: default
  - hydra: default
  - debug: null
  - _self_   # last: the values below override the groups'

task_name: eval
task: registration   # which experiment's table to write: registration | registration_unlabeled | respiratory | needle | synthesis | segmentation
ckpt_path: null      # trained U-RAFT checkpoint(s): a path or [a.ckpt, b.ckpt]; each adds a row per pair set
ckpt_names: null   # one table name per ckpt_path (null: as trained), e.g. [uraft_us_seed1,uraft_us_seed2]: seeds merge into one row (mean, std)
ckpt_num_iters: null   # RAFT update iterations at test; null = as trained (more did not help on the phantom)
seed: 12345
rows: null   # the configured methods to run, e.g. [identity,dis_by_epe] (null: all; []: none, only ckpt_path); checkpoints are always added
compare_to: dis_by_epe   # <task>_differences.md: each method's EPE minus this method's, over locations (null: none)
data:
  feature_radius: 8   # SIFT maps for the F-SSIM column
# Each tuned family at its defaults and at the settings bench/tune_baselines.py chose on the validation
# locations (2 N → 10 N), by ground-truth EPE and by the unsupervised criterion (usflow.eval.criteria);
# docs/registration.md has the commands and the validation tables.
methods:
  farneback_by_epe: {name: farneback_by_epe, net: {levels: 3, winsize: 21, poly_n: 7}}
  farneback_by_criterion: {name: farneback_by_criterion, net: {levels: 3, winsize: 21, poly_n: 7}}
  dis_by_epe: {name: dis_by_epe, net: {finest_scale: 0, variational_alpha: 80.0, variational_iterations: 20}}
  dis_by_criterion: {name: dis_by_criterion, net: {finest_scale: 0, variational_alpha: 10.0, variational_iterations: 20}}
  demons_by_epe: {name: demons_by_epe, net: {variant: symmetric, iterations: 200, smoothing_sigma: 3.0}}
  demons_by_criterion: {name: demons_by_criterion, net: {variant: symmetric, iterations: 200, smoothing_sigma: 1.0}}
  classical_chain_by_epe:
    name: classical_chain_by_epe
    net:
      stages:
        - {_target_: usflow.baselines.DISRegistrar, preset: medium}
        - {_target_: usflow.baselines.DISRegistrar, preset: medium, finest_scale: 0, variational_alpha: 40.0}
        - {_target_: usflow.baselines.VariationalRefinementRegistrar, alpha: 20.0, delta: 5.0, gamma: 10.0, iterations: 5}
  classical_chain_by_criterion:
    name: classical_chain_by_criterion
    net:
      stages:
        - {_target_: usflow.baselines.DISRegistrar, preset: medium}
        - {_target_: usflow.baselines.DISRegistrar, preset: medium, finest_scale: 0, variational_alpha: 10.0}
        - {_target_: usflow.baselines.VariationalRefinementRegistrar, alpha: 5.0, delta: 5.0, gamma: 10.0, iterations: 5}

# task=respiratory | task=needle: force-free video datasets (python generate.py dataset=respiratory|needle ...)
video:
  root: null          # the dataset; null: the default fresh test set of the task's kind, simulated on first use
  split: test
  max_sequences: null
  n_locations: {respiratory: 6, needle: 12}   # the default fresh test sets (root=null), with image_size and datasets
  image_size: 256
  # configured methods (above) to run; every ckpt_path network or pipeline is added. The tuned settings were
  # chosen on the palpation validation locations (no choice is made on these videos).
  rows: [identity, farneback, farneback_by_criterion, dis, dis_by_criterion]
respiratory:
  warm_start: true        # each frame starts from the previous frame's flow (methods that take one)
  restart_when_worse: false  # with warm_start: also from zero each frame, keeping the better-matching flow (2 passes a frame)
  measure_with: farneback # re-registers the compensated frames to the first (the same registrar for every row)
  band_bpm: [4.0, 60.0]   # where the spectrum's peak is searched
  write_video: true       # first sequence: an mp4 and an image strip of the compensation per method
needle:
  gap: 5                  # frames between the annotated frame and the target frame (as the thesis)

# task=registration_unlabeled: cfg.rows of the methods above (null: all that register images alone) and every
# ckpt_path, on the consecutive frames of each sequence of data.root (any usflow dataset, e.g. python import.py),
# scored inside region.png (the whole frame without one) without ground truth (src/usflow/eval/unlabeled.py)
unlabeled:
  split: test          # the split of data.root whose sequences are evaluated
  chain_length: 10     # K: the drift column chains K consecutive flows (windows every K frames) against frame t+K → t
  image_size: null     # null: register at the stored size; a height in px: frames resampled by area (the region
                       # nearest), e.g. 256 for speed on large real frames; px columns are then in resampled pixels

# task=synthesis: images and masks at each force from every test location's 2 N / 10 N pair (thesis Section 5.3.1)
synthesis:
  checkpoint: null       # a trained Phy-UGen (train.py model=phyugen): adds the K_var rows
  split: test            # the fresh test locations of the phantom default (or synthesis.data.root's test split)
  forces: [2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22]   # columns: each location's frame nearest each force ...
  tolerance_n: 1.0       # ... within this
  highlight_n: [16, 22]  # the tables' last column: the mean over these forces (the thesis's K_var finding)
  example_forces: [2, 6, 10, 14, 18, 22]   # the example grid (Fig 5.7)

# task=segmentation: Table 5.1 and Fig 5.8 from python train.py -m experiment=seg_table51 ... (thesis Section 5.3.2)
segmentation:
  runs: null             # the multirun folder(s) of those runs: a path or [a, b]; searched for run folders
  test_root: ${paths.data_dir}/phantom_v2_scanning_paired_fresh_test_n24_256px   # Fig 5.8's test image comes from here
  figure_seed: 0         # Fig 5.8 shows the networks of this training seed ...
  figure_sets: [d2, d2_d10_kvar]   # ... of these training sets, one panel each
  figure_force_n: 18.0   # the frame nearest this force (N) of the first test sequence

# K_const images (Eq 5.1: the registrar's 2 N → 10 N flow scaled to each force) and their
# masks at new forces, from every location of a source dataset: python generate.py dataset=synthetic_kconst
# source=DIR out_dir=DIR (source=null: the phantom default's training locations)
defaults:
  - palpation@source_dataset   # source=null: the phantom default simulated with these settings
  - _self_
kind: synthetic_kconst
registrar:            # the pairs' flows: the U-RAFT network alone
  _target_: usflow.registration.load_registrar
  checkpoint: ${paths.root_dir}/weights/uraft.pt
splits: [train]       # the source's splits to export (the same split names are written)
forces: [4, 6, 8, 12, 14, 16, 18, 20, 22]
image_size: null         # null: the source's size
pair: {reference_force_n: 2.0, deformed_force_n: 10.0, tolerance_n: 1.0}

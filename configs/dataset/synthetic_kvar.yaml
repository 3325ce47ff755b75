# K_var images (Phy-UGen rolled out from each 2 N / 10 N pair; needs checkpoint=PHYUGEN.ckpt) and their
# masks at new forces, from every location of a source dataset: python generate.py dataset=synthetic_kvar
# source=DIR out_dir=DIR checkpoint=CKPT (source=null: the phantom default's training locations)
defaults:
  - palpation@source_dataset   # source=null: the phantom default simulated with these settings
  - _self_
kind: synthetic_kvar
registrar:            # the pairs' flows: the U-RAFT network alone
  _target_: usflow.registration.load_registrar
  checkpoint: ${paths.root_dir}/weights/uraft.pt
splits: [train]       # the source's splits to export (the same split names are written)
forces: [4, 6, 8, 12, 14, 16, 18, 20, 22]
image_size: 128          # Phy-UGen's training size
branch: image            # image: the image branch's I'_img (the thesis's K_var); flow: warp(I_2N, u'), the image the masks move with
pair: {reference_force_n: 2.0, deformed_force_n: 10.0, tolerance_n: 1.0}

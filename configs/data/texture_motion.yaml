# Known-motion pairs of generated ultrasound-like textures for pre-training (src/usflow/data/textures.py):
# no frame of any dataset, no simulator physics; zero motion, shifts and smooth warps whose flow is known by
# construction. Validation and test use the force pairs, as in data=palpation_pairs.
defaults:
  - palpation_pairs
  - _self_
_target_: usflow.data.datamodules.TextureMotionDataModule
train_crop: 128
train_length: 20000   # pairs per epoch (a pair is drawn afresh from its index)
texture_seed: 0
jitter: 0.15          # photometric jitter of each image: gamma exp(±j), gain 1 ± j, offset ± j/4
fluid_probability: 0.0  # how often a texture has one large anechoic (fluid) region

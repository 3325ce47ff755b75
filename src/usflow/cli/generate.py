"""``python generate.py dataset=palpation out_dir=DIR ...``: write a phantom dataset."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from usflow.data.generate import generate_dataset


def generate(cfg: DictConfig):
    """Simulate and write the dataset ``cfg`` describes; return its folder."""
    out = generate_dataset(
        cfg.out_dir,
        kind=cfg.dataset.kind,
        n_sequences=cfg.n_sequences,
        image_size=cfg.image_size,
        seed=cfg.seed,
        splits=OmegaConf.to_container(cfg.splits),
        sequence_kwargs=OmegaConf.to_container(cfg.dataset.sequence_kwargs),
    )
    print(f"dataset written to: {out}")
    return out

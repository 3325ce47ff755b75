"""``python generate.py dataset=palpation out_dir=DIR ...``: write a phantom dataset, or (``fresh_test=true``)
the fresh test set of reserved locations."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from usflow.data.generate import generate_dataset, generate_fresh_test_set


def generate(cfg: DictConfig):
    """Simulate and write the dataset ``cfg`` describes; return its folder."""
    sequence_kwargs = OmegaConf.to_container(cfg.dataset.sequence_kwargs)
    if cfg.fresh_test:
        out = generate_fresh_test_set(
            cfg.out_dir,
            kind=cfg.dataset.kind,
            n_locations=cfg.n_locations,
            image_size=cfg.image_size,
            sequence_kwargs=sequence_kwargs,
        )
    else:
        out = generate_dataset(
            cfg.out_dir,
            kind=cfg.dataset.kind,
            n_sequences=cfg.n_sequences,
            image_size=cfg.image_size,
            seed=cfg.seed,
            splits=OmegaConf.to_container(cfg.splits),
            sequence_kwargs=sequence_kwargs,
        )
    print(f"dataset written to: {out}")
    return out

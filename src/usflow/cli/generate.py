"""``python generate.py dataset=palpation out_dir=DIR ...``: write a phantom dataset, or (``fresh_test=true``)
the fresh test set of reserved locations; ``dataset=synthetic_kconst|synthetic_kvar``: synthetic images at new
forces from a source dataset's 2 N / 10 N pairs."""

from __future__ import annotations

from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from usflow.data.generate import default_dataset_name, generate_dataset, generate_fresh_test_set

SYNTHETIC = ("synthetic_kconst", "synthetic_kvar")


def generate(cfg: DictConfig):
    """Simulate and write the dataset ``cfg`` describes; return its folder."""
    if cfg.dataset.kind in SYNTHETIC:
        out = _synthetic(cfg)
    elif cfg.fresh_test:
        out = generate_fresh_test_set(
            cfg.out_dir,
            kind=cfg.dataset.kind,
            n_locations=cfg.n_locations,
            image_size=cfg.image_size,
            sequence_kwargs=OmegaConf.to_container(cfg.dataset.sequence_kwargs),
            workers=cfg.workers,
        )
    else:
        out = generate_dataset(
            cfg.out_dir,
            kind=cfg.dataset.kind,
            n_sequences=cfg.n_sequences,
            image_size=cfg.image_size,
            seed=cfg.seed,
            splits=OmegaConf.to_container(cfg.splits),
            sequence_kwargs=OmegaConf.to_container(cfg.dataset.sequence_kwargs),
            workers=cfg.workers,
        )
    print(f"dataset written to: {out}")
    return out


def _synthetic(cfg: DictConfig) -> Path:
    """K_const or K_var images of ``cfg.source`` (:func:`usflow.data.synthetic_export.export_synthetic`)."""
    from usflow.data.synthetic_export import export_synthetic
    from usflow.synthesis import ConstantStiffness
    from usflow.synthesis.variable_stiffness import load_variable_stiffness

    settings = cfg.dataset
    if settings.kind == "synthetic_kvar":
        if not cfg.checkpoint:
            raise ValueError("checkpoint: dataset=synthetic_kvar needs a trained Phy-UGen (checkpoint=PATH, "
                             "python train.py model=phyugen)")
        generator = load_variable_stiffness(cfg.checkpoint, branch=settings.branch)
        record = {"checkpoint": str(Path(cfg.checkpoint).resolve())}
    else:
        generator, record = ConstantStiffness(), {}
    source = cfg.source
    if source is None:
        default = {"kind": settings.source_dataset.kind,
                   "sequence_kwargs": OmegaConf.to_container(settings.source_dataset.sequence_kwargs)}
        source = generate_dataset(Path(cfg.paths.data_dir) / default_dataset_name(**default), reuse=True, **default)
    return export_synthetic(cfg.out_dir, source, generator, instantiate(settings.registrar),
                            splits=list(settings.splits), forces=list(settings.forces), image_size=settings.image_size,
                            pair=OmegaConf.to_container(settings.pair), record=record)

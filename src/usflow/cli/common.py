"""Building Lightning objects from config, shared by train and eval."""

from __future__ import annotations

import logging
from pathlib import Path

import lightning as L
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf, open_dict

log = logging.getLogger("usflow")


def _required(setting: str):
    """``${usflow.required:'key=VALUE'}`` in a config: a value the user must give on the command line."""
    raise ValueError(f"this configuration needs {setting} on the command line")


OmegaConf.register_new_resolver("usflow.required", _required, replace=True)


def compose_config(config_dir: str | Path, name: str, overrides: list[str], output_dir: str | Path) -> DictConfig:
    """``<config_dir>/<name>.yaml`` with ``overrides``, as its entry point would see it, writing to
    ``output_dir`` without changing the working directory (Hydra's runtime config set; for scripts and tests)."""
    GlobalHydra.instance().clear()  # composing inside a running entry point (a recipe's stages)
    with initialize_config_dir(config_dir=str(config_dir), version_base="1.3"):
        cfg = compose(config_name=name, overrides=overrides, return_hydra_config=True)
    HydraConfig().set_config(cfg)
    with open_dict(cfg):
        cfg.paths.output_dir = str(output_dir)
        del cfg.hydra
    return cfg


def instantiate_group(cfg: DictConfig | None) -> list:
    """A config group of named ``_target_`` entries (callbacks, loggers) → list of objects."""
    return [instantiate(entry) for entry in (cfg or {}).values() if entry and "_target_" in entry]


def build_trainer(cfg: DictConfig) -> L.Trainer:
    """The Lightning trainer of ``cfg.trainer`` with the configured loggers and callbacks; ``trainer.max_steps``
    must be -1 (no limit: ``max_epochs`` decides) or at least 1."""
    steps = cfg.trainer.get("max_steps", -1)
    if isinstance(steps, bool) or not isinstance(steps, int) or not (steps == -1 or steps >= 1):
        raise ValueError(f"trainer.max_steps={steps!r}: expected a number of steps >= 1, or -1 for no limit")
    return instantiate(
        cfg.trainer, logger=instantiate_group(cfg.get("logger")) or False, callbacks=instantiate_group(cfg.get("callbacks"))
    )

"""Building Lightning objects from config, shared by train and eval."""

from __future__ import annotations

import logging

import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger("usflow")


def _required(setting: str):
    """``${usflow.required:'key=VALUE'}`` in a config: a value the user must give on the command line."""
    raise ValueError(f"this configuration needs {setting} on the command line")


OmegaConf.register_new_resolver("usflow.required", _required, replace=True)


def instantiate_group(cfg: DictConfig | None) -> list:
    """A config group of named ``_target_`` entries (callbacks, loggers) → list of objects."""
    return [instantiate(entry) for entry in (cfg or {}).values() if entry and "_target_" in entry]


def build_trainer(cfg: DictConfig) -> L.Trainer:
    return instantiate(
        cfg.trainer, logger=instantiate_group(cfg.get("logger")) or False, callbacks=instantiate_group(cfg.get("callbacks"))
    )

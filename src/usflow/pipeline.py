"""A registration pipeline: registrars run in order, each stage's flow the next stage's warm start.

``Pipeline([DISRegistrar(), VariationalRefinementRegistrar(alpha=12.0)])`` is one registrar whose output is
the last stage's flow. Combinations of methods live here, never inside one method's options, and a
pipeline is reported under its own name (``docs/registration.md``). The stages are recorded in
:attr:`Pipeline.config` as ``{"target": class path, "kwargs": stage config}`` records, so a checkpoint or
weights file rebuilds the pipeline (:func:`usflow.registration.load_registrar`).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence

import torch
from torch import nn

from usflow.baselines.base import Registrar, check_flow_init, check_pair_batch

__all__ = ["Pipeline", "stage_record", "build_stage"]


def stage_record(stage: Registrar) -> dict:
    """How to rebuild one stage: its class path and its ``config`` (constructor keyword arguments)."""
    cls = type(stage)
    if not hasattr(stage, "config"):
        raise ValueError(f"pipeline stage {cls.__name__}: has no `config` to record (needed to rebuild it)")
    return {"target": f"{cls.__module__}.{cls.__qualname__}", "kwargs": dict(stage.config)}


def build_stage(record: Mapping) -> Registrar:
    """The registrar a :func:`stage_record` describes."""
    if not isinstance(record, Mapping) or "target" not in record:
        raise ValueError(f"pipeline stage: expected a registrar or a {{target, kwargs}} record, got {record!r}")
    module_name, _, class_name = str(record["target"]).rpartition(".")
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError, ValueError):
        raise ValueError(f"pipeline stage: no registrar class {record['target']!r}") from None
    if not (isinstance(cls, type) and issubclass(cls, Registrar)):
        raise ValueError(f"pipeline stage: {record['target']!r} is not a Registrar")
    return cls(**dict(record.get("kwargs") or {}))


class Pipeline(Registrar):
    """``forward(deformed, reference, flow_init=None)`` → the last stage's flow ``(B, 2, H, W)``.

    ``stages``: registrars (or their records), at least one. Stage 0 starts from ``flow_init`` (or from its own
    default, usually zero); stage ``k`` starts from stage ``k − 1``'s flow. Every stage but the first must take
    a warm start (``flow_init``).
    """

    def __init__(self, *, stages: Sequence[Registrar | Mapping]):
        super().__init__()
        if isinstance(stages, (Mapping, str)) or not isinstance(stages, Sequence) or not stages:
            raise ValueError(f"stages: expected a non-empty list of registrars, got {stages!r}")
        built = [s if isinstance(s, Registrar) else build_stage(s) for s in stages]
        self.stages = nn.ModuleList(built)
        self.config = {"stages": [stage_record(s) for s in built]}

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None) -> torch.Tensor:
        check_pair_batch(deformed, reference)
        check_flow_init(flow_init, deformed)
        flow = flow_init
        for stage in self.stages:
            flow = stage(deformed, reference) if flow is None else stage(deformed, reference, flow_init=flow)
        return flow

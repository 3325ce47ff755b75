"""A registration pipeline: registrars run in order, each stage's flow the next stage's warm start.

``Pipeline(stages=[DISRegistrar(), VariationalRefinementRegistrar(alpha=12.0)])`` is one registrar whose output
is the last stage's flow. Combinations of methods live here, never inside one method's options, and a
pipeline is reported under its own name (``docs/registration.md``). The stages are recorded in
:attr:`Pipeline.config` as :func:`usflow.registration.registrar_record` records, so a checkpoint or weights
file rebuilds the pipeline (:func:`usflow.registration.load_registrar`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from torch import nn

from usflow.baselines.base import Registrar, check_flow_init, check_pair_batch
from usflow.registration import build_registrar, registrar_record

__all__ = ["Pipeline"]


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
        built = [s if isinstance(s, Registrar) else build_registrar(s) for s in stages]
        self.stages = nn.ModuleList(built)
        self.config = {"stages": [registrar_record(s) for s in built]}

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None) -> torch.Tensor:
        check_pair_batch(deformed, reference)
        check_flow_init(flow_init, deformed)
        flow = flow_init
        for stage in self.stages:
            flow = stage(deformed, reference) if flow is None else stage(deformed, reference, flow_init=flow)
        return flow

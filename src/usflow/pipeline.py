"""A registration pipeline: registrars run in order, each stage's flow the next stage's warm start.

``Pipeline(stages=[DISRegistrar(), VariationalRefinementRegistrar(alpha=12.0)])`` is one registrar whose output
is the last stage's flow. Combinations of methods live here, never inside one method's options, and a
pipeline is reported under its own name (``docs/registration.md``). The stages are recorded in
:attr:`Pipeline.config` as :func:`usflow.registration.registrar_record` records, so a checkpoint or weights
file rebuilds the pipeline (:func:`usflow.registration.load_registrar`).

Training a pipeline trains its one *learned stage*: the stage with trainable parameters (a network; frozen
networks, e.g. :func:`usflow.registration.frozen_registrar`, are not). The losses score that stage's
:meth:`Pipeline.iterations`, started from the stages before it (run without gradient); the stages after it
change what the pipeline outputs, not what the network learns.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from torch import nn

from usflow.baselines.base import Registrar, check_flow_init, check_pair_batch
from usflow.registration import build_registrar, registrar_record

__all__ = ["Pipeline"]


class Pipeline(Registrar):
    """``forward(deformed, reference, flow_init=None, **conditions)`` → the last stage's flow ``(B, 2, H, W)``.

    ``stages``: registrars (or their records), at least one. Stage 0 starts from ``flow_init`` (or from its own
    default, usually zero); stage ``k`` starts from stage ``k − 1``'s flow. Every stage but the first must take
    a warm start (``flow_init``). ``conditions`` (batch entries such as forces) are those of all stages; each
    stage gets the ones it names.
    """

    def __init__(self, *, stages: Sequence[Registrar | Mapping]):
        super().__init__()
        if isinstance(stages, (Mapping, str)) or not isinstance(stages, Sequence) or not stages:
            raise ValueError(f"stages: expected a non-empty list of registrars, got {stages!r}")
        built = [s if isinstance(s, Registrar) else build_registrar(s) for s in stages]
        self.stages = nn.ModuleList(built)
        self.conditions = tuple(dict.fromkeys(c for s in built for c in s.conditions))
        self.config = {"stages": [registrar_record(s) for s in built]}

    def forward(
        self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None, **conditions: torch.Tensor
    ) -> torch.Tensor:
        return self._run(self.stages, deformed, reference, flow_init, conditions)

    def iterations(self, deformed: torch.Tensor, reference: torch.Tensor, **conditions: torch.Tensor) -> list[torch.Tensor]:
        """The learned stage's flows ``(B, 2, H, W)``, one per update iteration (the sequence losses score
        them), started from the flow of the stages before it (no gradient through those)."""
        k = self.learned_stage
        with torch.no_grad():
            flow_init = self._run(self.stages[:k], deformed, reference, None, conditions)
        stage = self.stages[k]
        if not hasattr(stage, "iterations"):
            return [stage(deformed, reference, flow_init=flow_init)]
        return stage.iterations(deformed, reference, flow_init=flow_init)

    @property
    def learned_stage(self) -> int:
        """Index of the one stage with trainable parameters; a clear error with none or several."""
        learned = [k for k, s in enumerate(self.stages) if s.trainable]
        if len(learned) != 1:
            names = [type(self.stages[k]).__name__ for k in learned]
            raise ValueError(f"stages: training a pipeline needs exactly one stage with trainable parameters, got {', '.join(names) or 'none'}")
        return learned[0]

    def train(self, mode: bool = True) -> "Pipeline":
        """Train mode reaches the learned stage only: frozen stages stay in eval mode."""
        super().train(mode)
        for stage in self.stages:
            if not stage.trainable:
                stage.eval()
        return self

    @staticmethod
    def _run(stages, deformed, reference, flow_init, conditions) -> torch.Tensor | None:
        """``stages`` in order from ``flow_init``; ``None`` when there is no stage and no ``flow_init``."""
        check_pair_batch(deformed, reference)
        check_flow_init(flow_init, deformed)
        flow = flow_init
        for stage in stages:
            own = {c: conditions[c] for c in stage.conditions}
            flow = stage(deformed, reference, **own) if flow is None else stage(deformed, reference, flow_init=flow, **own)
        return flow

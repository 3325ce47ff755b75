"""An inverse-consistent registrar: any registrar run both ways, its two answers averaged into one.

A registrar ``R`` gives ``u = R(deformed, reference)`` and, for the swapped pair, ``v = R(reference, deformed)``.
If both were exact, ``v`` would undo ``u``: ``u(x) + v(x + u(x)) = 0`` (:func:`usflow.flow.compose`). In general
they disagree by the round trip ``e = compose(v, u)``; :class:`InverseConsistent` returns ``u − e / 2``, i.e.
``(u(x) − v(x + u(x))) / 2``, and the same registrar asked the other way returns the matching half. This is
the symmetric estimate of consistent registration (Christensen and Johnson, IEEE TMI 2001; ANTs' SyN keeps its
two halves for the same reason): a pattern that ``R`` reports whatever the images (a learnt template) enters ``u``
and ``v`` alike and cancels, so two identical frames give exactly zero motion when the pattern is constant and
nearly zero otherwise; errors that differ between the two directions are halved in variance.

It runs ``R`` on both directions as one batch, at up to twice ``R``'s time (U-RAFT at 256 px on 2 threads: 1.6
times, docs/benchmarks.md), and it is reported under its own name (e.g. ``uraft_inverse_consistent``): the
network run both ways is not the network alone. Nothing classical runs unless ``R`` is classical.
"""

from __future__ import annotations

from collections.abc import Mapping

import torch

from usflow.baselines.base import Registrar, check_pair_batch
from usflow.flow import compose
from usflow.registration import build_registrar, registrar_record

__all__ = ["InverseConsistent"]


class InverseConsistent(Registrar):
    """``forward(deformed, reference)`` ``(B, 1, H, W)`` each → ``(B, 2, H, W)``: ``registrar``'s flow made
    inverse-consistent with its flow of the swapped pair (module docstring).

    ``registrar``: a :class:`~usflow.baselines.base.Registrar` (e.g. ``load_registrar("weights/uraft.pt")``) or
    its :func:`usflow.registration.registrar_record`. One that takes conditions (e.g. forces, which swap meaning
    with the pair) is refused. Starts from zero both ways: it takes no warm start, so a video tracker registers
    each frame afresh with it.
    """

    def __init__(self, *, registrar: Registrar | Mapping):
        super().__init__()
        built = registrar if isinstance(registrar, Registrar) else build_registrar(registrar)
        if built.conditions:
            raise ValueError(f"registrar: expected one that registers images alone, got {type(built).__name__} taking "
                             f"{', '.join(built.conditions)} (their meaning swaps with the pair)")
        self.registrar = built
        self.config = {"registrar": registrar_record(built)}

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
        check_pair_batch(deformed, reference)
        both = self.registrar(torch.cat([deformed, reference]), torch.cat([reference, deformed]))
        forward, backward = both.split(len(deformed))
        return forward - 0.5 * compose(backward, forward)

"""K_var: Phy-UGen (:class:`usflow.models.phyugen.PhyUGen`) rolled out from a location's 2 N / 10 N pair.

The model steps along force: each step takes the image and flow at ``F_t`` and the force step
``a_t+1 = F_t+1 − F_t``. To reach the requested forces it walks a grid from ``F_r`` through every requested force,
with steps no longer than ``max_step_n`` (the training sequences' spacing: larger steps were never seen). It sees
only what K_const sees: the true ``I_r`` (with zero flow) at ``F_r`` and the true ``I_d`` with the registrar's flow
``u_d,r`` at ``F_d``; at every other grid force it is fed its own prediction. A requested force's image is the
image branch's ``I'_img``, its flow the flow branch's ``u'``, and its mask the reference mask warped by ``u'``
(the thesis's K_var masks); ``branch="flow"`` returns ``warp(I_r, u')`` as the image instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import torch

from usflow.models.phyugen import PhyUGen
from usflow.synthesis.location import ForcePair, Synthesis, warp_mask
from usflow.torch_files import load_torch_file

__all__ = ["ForceGrid", "force_grid", "VariableStiffness", "load_variable_stiffness"]

BRANCHES = ("image", "flow")


class ForceGrid(NamedTuple):
    """The forces a rollout visits, ``forces`` ``(T,)`` float32 N, rising; ``observed`` ``(T,)`` bool (the reference at
    step 0 and the deformed frame at step ``deformed``); ``requested`` ``(N,)`` long: the step of each requested force."""

    forces: torch.Tensor
    observed: torch.Tensor
    requested: torch.Tensor
    deformed: int


def force_grid(force_reference: float, force_deformed: float, forces: Sequence[float], max_step_n: float) -> ForceGrid:
    """The :class:`ForceGrid` from ``force_reference`` through ``force_deformed`` and every requested force, in steps
    of at most ``max_step_n``."""
    if not max_step_n > 0:
        raise ValueError(f"max_step_n: expected a positive force step in N, got {max_step_n}")
    forces = [float(f) for f in forces]
    below = [f for f in forces if f < force_reference]
    if below:
        raise ValueError(f"forces: K_var rolls forward from the reference force {force_reference} N; got {below[0]} N")
    stops = sorted({float(force_reference), float(force_deformed), *forces})
    grid = [stops[0]]
    for stop in stops[1:]:
        n = max(1, math.ceil((stop - grid[-1]) / max_step_n - 1e-9))
        start = grid[-1]
        grid += [start + (stop - start) * k / n for k in range(1, n)] + [stop]
    deformed = grid.index(float(force_deformed))
    observed = torch.zeros(len(grid), dtype=torch.bool)
    observed[[0, deformed]] = True
    requested = torch.tensor([grid.index(f) for f in forces], dtype=torch.long)
    return ForceGrid(torch.tensor(grid, dtype=torch.float32), observed, requested, deformed)


class VariableStiffness:
    """``generate(pair, forces)`` → :class:`~usflow.synthesis.location.Synthesis` from a trained Phy-UGen (module
    docstring); ``branch``: "image" (the image branch's images, the thesis's K_var) or "flow" (``warp(I_r, u')``)."""

    def __init__(self, model: PhyUGen, *, max_step_n: float = 1.0, branch: str = "image"):
        if branch not in BRANCHES:
            raise ValueError(f"branch: expected one of {', '.join(BRANCHES)}, got {branch!r}")
        self.model = model.eval()
        self.max_step_n = float(max_step_n)
        self.branch = branch
        self.name = "kvar" if branch == "image" else "kvar_flow_branch"

    @torch.no_grad()
    def generate(self, pair: ForcePair, forces: Sequence[float] | torch.Tensor) -> Synthesis:
        requested_forces = torch.as_tensor(forces, dtype=torch.float64).reshape(-1)
        grid = force_grid(pair.force_reference, pair.force_deformed, requested_forces.tolist(), self.max_step_n)
        device = next(self.model.parameters()).device
        images = torch.zeros(1, len(grid.forces), *pair.reference.shape)
        flows = torch.zeros(1, len(grid.forces), 2, *pair.reference.shape[-2:])
        images[0, 0] = pair.reference
        images[0, grid.deformed], flows[0, grid.deformed] = pair.deformed, pair.flow
        out = self.model.rollout(images=images.to(device), flows=flows.to(device), forces=grid.forces[None].to(device),
                                 observed=grid.observed.to(device))
        # rollout outputs start at grid step 1; step 0 is the reference itself (zero flow)
        all_images = torch.cat([images[:, :1].to(device), out.images if self.branch == "image" else out.warped], dim=1)[0]
        all_flows = torch.cat([flows[:, :1].to(device), out.flows], dim=1)[0]
        picked_images = all_images[grid.requested].clamp(0.0, 1.0).cpu()
        picked_flows = all_flows[grid.requested].cpu()
        masks = None if pair.reference_mask is None else warp_mask(pair.reference_mask, picked_flows)
        return Synthesis(forces=requested_forces.float(), images=picked_images, flows=picked_flows, masks=masks)


def load_variable_stiffness(checkpoint: str | Path, *, branch: str = "image") -> VariableStiffness:
    """K_var from a Phy-UGen training checkpoint (``train.py model=phyugen``) or weights file: the network rebuilt
    from the ``generator`` record :class:`~usflow.tasks.synthesis.SynthesisTask` writes, with its rollout step."""
    ckpt = load_torch_file(checkpoint, argument="checkpoint", expected="a Phy-UGen checkpoint (train.py model=phyugen)")
    if not isinstance(ckpt, dict) or "generator" not in ckpt or "state_dict" not in ckpt:
        raise ValueError(f"checkpoint={checkpoint}: not a Phy-UGen checkpoint (no 'generator' entry)")
    record = ckpt["generator"]
    model = PhyUGen(**record["kwargs"])
    model.load_state_dict({k.removeprefix("net."): v for k, v in ckpt["state_dict"].items() if k.startswith("net.")})
    return VariableStiffness(model, max_step_n=record["max_step_n"], branch=branch)

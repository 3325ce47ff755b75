"""Phy-UGen: a physics-inspired ultrasound image generator over force-indexed sequences (thesis Section 5.2.1,
Fig 5.2).

Two PhyDNet branches (:mod:`usflow.models.phydnet`; Le Guen & Thome, CVPR 2020, github.com/vincent-leguen/PhyDNet)
step along a sequence of frames ``I_1 … I_N`` taken at forces ``F_1 … F_N``:

* the image branch reads the frame ``I_t``;
* the flow branch reads the displacement field ``u_{t,1}`` of ``I_t`` from ``I_1`` (``I_t(x) ≈ I_1(x + u(x))``,
  e.g. by U-RAFT), divided by ``flow_scale_px``.

Both are action-conditioned: the force step ``a_{t+1} = F_{t+1} − F_t`` (N), divided by ``action_scale_n``, is
a constant plane concatenated to each branch's input. The physics aggregator, a 3x3 convolution ``C``, mixes
the flow branch's physical latent into the image branch's, ``h^p = h^p_img + C(h^p_flow − h^p_img)``. The image
``I'_{t+1,img}`` is decoded from ``h^p`` concatenated with the image branch's residual latent ``h^r_img``:
``σ(D_img(fuse([D_p,img(h^p), D_r,img(h^r_img)])))``, ``fuse`` a 1x1 convolution; the flow ``u'_{t+1}`` is the
flow branch's own PhyDNet decoding of its latents, times ``flow_scale_px`` (with ``flow_increment``, that
decoding is the flow's change over the force step: ``u'_{t+1} = u_t + Δ``). Each branch's recurrent state is its
own (the aggregated ``h^p`` feeds the decoder only). Warping ``I_1`` by ``u'_{t+1}`` gives the second image
estimate ``I'_{t+1,flow}`` of the thesis's Eq 5.2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import torch
from torch import nn

from usflow.flow import warp
from usflow.models.phydnet import DOWNSAMPLING, PhyCell, PhyDNet, PhyDNetState


class PhyUGenState(NamedTuple):
    """The recurrent state of :class:`PhyUGen`: one :class:`PhyDNetState` per branch."""

    image: PhyDNetState
    flow: PhyDNetState


class PhyUGenStep(NamedTuple):
    """One step's predictions: ``image`` ``(B, 1, H, W)`` in [0, 1] (``I'_{t+1,img}``), ``flow``
    ``(B, 2, H, W)`` in px (``u'_{t+1}``, from the sequence's first frame), and the new ``state``."""

    image: torch.Tensor
    flow: torch.Tensor
    state: PhyUGenState


class PhyUGenRollout(NamedTuple):
    """Predictions for frames 1 … T−1 of a sequence: ``images`` ``(B, T−1, 1, H, W)`` (``I'_{t,img}``),
    ``flows`` ``(B, T−1, 2, H, W)`` px (``u'_t``) and ``warped`` ``(B, T−1, 1, H, W)``, the first frame
    warped by each predicted flow (``I'_{t,flow}``)."""

    images: torch.Tensor
    flows: torch.Tensor
    warped: torch.Tensor


class PhyUGen(nn.Module):
    """Dual-PhyDNet generator: :meth:`step` predicts the next frame and flow from the current ones and the force
    step; :meth:`rollout` runs it along a sequence, each step reading the true frame where it is observed and
    the previous prediction elsewhere.

    ``nf``, ``kernel_size``, ``lstm_hidden``: each branch's :class:`PhyDNet` (``lstm_hidden[-1] == 2·nf``);
    ``action_scale_n``: newtons per unit of the action plane; ``flow_scale_px``: pixels per unit of the flow
    branch's input and output; ``flow_increment``: the flow branch's decoding is the flow's change over the force
    step, ``u'_{t+1} = u_t + Δ`` (a zero decoding keeps the current flow), instead of the next flow itself (the
    thesis's PhyDNet form, the default). The defaults have 531,497 parameters; one step on a batch of 4 frames of
    128 x 128 took about 0.2 s forward and 0.5 s forward and backward on one CPU thread (measured on a shared
    machine).

    ``config``: the keyword arguments that rebuild it (plain Python values, for checkpoints).

    The aggregator ``C`` starts at zero, so that training starts from the image branch's own physics and the
    flow branch's is mixed in only as far as it helps. The 1x1 convolution that fuses the decoded physical and
    residual latents before the image decoder starts as their sum, PhyDNet's own combination.
    """

    def __init__(
        self,
        *,
        nf: int = 16,
        kernel_size: int = 7,
        lstm_hidden: Sequence[int] = (32,),
        action_scale_n: float = 2.0,
        flow_scale_px: float = 8.0,
        flow_increment: bool = False,
    ):
        super().__init__()
        self.action_scale_n = _check_positive_float(action_scale_n, "action_scale_n")
        self.flow_scale_px = _check_positive_float(flow_scale_px, "flow_scale_px")
        if not isinstance(flow_increment, bool):
            raise ValueError(f"flow_increment: expected true or false, got {flow_increment!r}")
        self.flow_increment = flow_increment
        branch = {"nf": nf, "kernel_size": kernel_size, "lstm_hidden": lstm_hidden}
        # the keyword arguments that rebuild it (no weights)
        self.config = {**branch, "lstm_hidden": list(lstm_hidden), "action_scale_n": self.action_scale_n,
                       "flow_scale_px": self.flow_scale_px, "flow_increment": flow_increment}
        self.image_branch = PhyDNet(in_channels=2, out_channels=1, **branch)
        self.flow_branch = PhyDNet(in_channels=3, out_channels=2, **branch)
        latent = 2 * nf
        self.aggregator = nn.Conv2d(latent, latent, 3, padding=1)
        nn.init.zeros_(self.aggregator.weight)
        nn.init.zeros_(self.aggregator.bias)
        self.fuse = nn.Conv2d(2 * latent, latent, 1)
        with torch.no_grad():
            identity = torch.eye(latent)[:, :, None, None]
            self.fuse.weight.copy_(torch.cat([identity, identity], dim=1))
            self.fuse.bias.zero_()

    def step(
        self,
        image: torch.Tensor,
        flow: torch.Tensor,
        force_step: torch.Tensor,
        state: PhyUGenState | None = None,
    ) -> PhyUGenStep:
        """``image`` ``(B, 1, H, W)`` in [0, 1] (``I_t``), ``flow`` ``(B, 2, H, W)`` px (``u_{t,1}``),
        ``force_step`` ``(B,)`` N (``a_{t+1} = F_{t+1} − F_t``), ``state`` ``None`` on the first step; ``H``
        and ``W`` divisible by 4 → :class:`PhyUGenStep` (``I'_{t+1,img}``, ``u'_{t+1}``, the new state)."""
        _check_step_inputs(image, flow, force_step)
        batch, _, height, width = image.shape
        action = (force_step.to(image.dtype) / self.action_scale_n).view(batch, 1, 1, 1).expand(batch, 1, height, width)
        physical_image, residual_image, image_state = self.image_branch.encode(
            torch.cat([image, action], dim=1), None if state is None else state.image
        )
        physical_flow, residual_flow, flow_state = self.flow_branch.encode(
            torch.cat([flow / self.flow_scale_px, action], dim=1), None if state is None else state.flow
        )
        physical = physical_image + self.aggregator(physical_flow - physical_image)
        branch = self.image_branch
        decoded = torch.cat([branch.physical_decoder(physical), branch.residual_decoder(residual_image)], dim=1)
        next_image = torch.sigmoid(branch.decoder(self.fuse(decoded)))
        next_flow = self.flow_branch.decode(physical_flow, residual_flow) * self.flow_scale_px
        if self.flow_increment:
            next_flow = flow + next_flow
        return PhyUGenStep(image=next_image, flow=next_flow, state=PhyUGenState(image=image_state, flow=flow_state))

    def rollout(
        self, images: torch.Tensor, flows: torch.Tensor, forces: torch.Tensor, observed: torch.Tensor
    ) -> PhyUGenRollout:
        """Run :meth:`step` along a sequence of ``T ≥ 2`` frames.

        ``images`` ``(B, T, 1, H, W)`` in [0, 1] (frame 0 is ``I_1``), ``flows`` ``(B, T, 2, H, W)`` px from
        frame 0, ``forces`` ``(B, T)`` N, ``observed`` bool ``(T,)`` or ``(B, T)``, true at frame 0. Step
        ``t`` reads the true frame and flow ``t`` where ``observed[..., t]``, else step ``t − 1``'s
        predictions, and predicts frame ``t + 1`` from the force step ``forces[:, t + 1] − forces[:, t]``:
        all observed is teacher forcing; observed only at known forces generates the rest.
        """
        observed = _check_rollout_inputs(images, flows, forces, observed)
        batch, length, _, height, width = images.shape
        state = None
        image, flow = images[:, 0], flows[:, 0]
        predicted_images, predicted_flows = [], []
        for t in range(length - 1):
            if t > 0:
                known = observed[:, t].view(batch, 1, 1, 1)
                image = torch.where(known, images[:, t], predicted_images[-1])
                flow = torch.where(known, flows[:, t], predicted_flows[-1])
            prediction = self.step(image, flow, forces[:, t + 1] - forces[:, t], state)
            state = prediction.state
            predicted_images.append(prediction.image)
            predicted_flows.append(prediction.flow)
        predicted_flows = torch.stack(predicted_flows, dim=1)
        first = images[:, :1].expand(batch, length - 1, 1, height, width)
        warped = warp(first.reshape(-1, 1, height, width), predicted_flows.reshape(-1, 2, height, width))
        return PhyUGenRollout(
            images=torch.stack(predicted_images, dim=1),
            flows=predicted_flows,
            warped=warped.reshape(batch, length - 1, 1, height, width),
        )

    def physics_cells(self) -> list[PhyCell]:
        """The PhyCells of both branches (image, flow), for :func:`usflow.models.phydnet.moment_loss`."""
        return [*self.image_branch.physics_cells(), *self.flow_branch.physics_cells()]


def _check_step_inputs(image: torch.Tensor, flow: torch.Tensor, force_step: torch.Tensor) -> None:
    if image.ndim != 4 or image.shape[1] != 1:
        raise ValueError(f"image: expected (B, 1, H, W), got shape {tuple(image.shape)}")
    batch, _, height, width = image.shape
    if height % DOWNSAMPLING or width % DOWNSAMPLING:
        raise ValueError(f"image: expected H and W divisible by {DOWNSAMPLING}, got {height} x {width}")
    if flow.shape != (batch, 2, height, width):
        raise ValueError(f"flow: expected (B, 2, H, W) = {(batch, 2, height, width)}, got {tuple(flow.shape)}")
    if force_step.shape != (batch,):
        raise ValueError(f"force_step: expected (B,) = ({batch},), got shape {tuple(force_step.shape)}")


def _check_rollout_inputs(
    images: torch.Tensor, flows: torch.Tensor, forces: torch.Tensor, observed: torch.Tensor
) -> torch.Tensor:
    """``observed`` as a ``(B, T)`` bool tensor on the images' device, after checking every input."""
    if images.ndim != 5 or images.shape[2] != 1 or images.shape[1] < 2:
        raise ValueError(f"images: expected (B, T, 1, H, W) with T ≥ 2, got shape {tuple(images.shape)}")
    batch, length, _, height, width = images.shape
    if flows.shape != (batch, length, 2, height, width):
        raise ValueError(f"flows: expected (B, T, 2, H, W) = {(batch, length, 2, height, width)}, "
                         f"got {tuple(flows.shape)}")
    if forces.shape != (batch, length):
        raise ValueError(f"forces: expected (B, T) = {(batch, length)}, got shape {tuple(forces.shape)}")
    if not isinstance(observed, torch.Tensor) or observed.dtype != torch.bool or observed.shape not in (
        (length,),
        (batch, length),
    ):
        raise ValueError(f"observed: expected a bool tensor ({length},) or {(batch, length)}, "
                         f"got {_describe(observed)}")
    observed = observed.to(images.device).expand(batch, length)
    if not observed[:, 0].all():
        raise ValueError("observed: expected frame 0 to be observed in every sequence")
    return observed


def _check_positive_float(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
    return float(value)


def _describe(value) -> str:
    return f"{value.dtype} of shape {tuple(value.shape)}" if isinstance(value, torch.Tensor) else type(value).__name__

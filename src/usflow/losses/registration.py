"""Unsupervised registration losses of U-RAFT (thesis Eqs 4.1–4.4), for any iterative flow network.

``L_us(I_d, I'_d, u) = β (1 − MS-SSIM(I_d, I'_d)) + (1 − β) L_smooth(u)``, ``I'_d = warp(I_r, u)``,
``u = net(I_d, I_r)`` (Eq 4.1–4.2).
``cyclic`` (Eq 4.3) adds ``L_us(I_r, I'_r, u_rd')`` with ``u_rd' = net(I_r, I'_d)``, ``I'_r = warp(I'_d, u_rd')``.
``fa_cyclic`` (Eq 4.4) is the cyclic loss on images multiplied by SIFT feature maps (``features_reference``
/ ``features_deformed`` in the batch, computed by the data pipeline): I_d and I'_d use the deformed
image's map, I_r and I'_r the reference's.

Every iteration's flow is scored, weighted by ``γ^(N−1−i)`` (RAFT's sequence loss), normalised so the
weights sum to 1.

``blur_sigmas`` (usflow's addition, default none = the thesis's loss): the similarity term is averaged
over the images as they are and Gaussian-blurred copies (σ in px). The gradient of a warped speckle
image only points the right way within about a speckle grain (2–3 px); blurred copies widen that
capture range, which a network trained from scratch (no KITTI weights) needs for the 15–30 px
displacements of 10–22 N compressions.

``known_motion_weight`` (usflow's addition, default 0 = the thesis's loss): adds that weight times RAFT's L1
sequence error on the batch's known-motion pair (``known_*`` entries, :mod:`usflow.data.known_motion`: a
training image and a copy moved by a flow drawn by the data pipeline, zero and pure shifts included). It is
self-supervision — the flow is known by construction, never the simulator's ground truth — and it keeps the
network from answering every pair with the compression's typical shape.

``mask_out_of_view`` (usflow's addition, default off = the thesis's loss): pixels whose source ``x + u(x)`` lies
outside the source image (tissue that entered the field of view, e.g. pushed up from below the image by the
compression) are blanked in both images of the similarity term, as the feature maps of fa_cyclic blank
featureless pixels: there is nothing in the source image to match them (the mask follows the flow, without
gradient).

``warm_start_probability`` (usflow's addition, default 0 = every pair from zero flow, the thesis's training):
with that probability per batch, the known-motion pair's iterations start from its known flow plus a smooth
random error of up to ``warm_start_px`` (each pair its own amplitude, uniform in [0, ``warm_start_px``]), and the
same sequence error asks the network to correct it. Video tracking starts each frame from the previous frame's
flow (:class:`usflow.streaming.StreamingRegistrar`); a network trained from zero flow only has never learnt to
pull a wrong start back, and its error can grow from frame to frame. ``warm_start_chain`` (default 0): a
warm-started known pair is first registered that many times without gradient, each pass from the previous pass's
flow, and the sequence error is taken on the pass after: the network learns to correct the starts its own answers
make, as each frame of a video starts from the answer to the previous one (a network whose answer, given as its
start, moves a little each time drifts along a video).

``teacher_weight`` (usflow's addition, default 0): adds that weight times RAFT's L1 sequence error against the
batch's teacher flows (``teacher_flow`` where ``teacher_valid``, :mod:`usflow.data.teacher`): a slower
registrar's flows of the whole pairs, distilled into the network (SMURF-style self-supervision; pseudo-labels,
never the ground truth).
"""

from __future__ import annotations

import torch
from torch import nn

from usflow.filters import gaussian_smooth
from usflow.flow import source_inside, warp
from usflow.losses.similarity import ms_ssim_loss
from usflow.losses.smoothness import second_order_smoothness

KINDS = ("us", "cyclic", "fa_cyclic")


class UnsupervisedRegistrationLoss(nn.Module):
    """``loss(net=..., batch=...)`` → ``{"loss", "similarity", "smoothness"[, "cycle"]}`` (scalars).

    ``net`` must offer ``iterations(deformed, reference) → list of (B, 2, H, W)`` (e.g.
    :class:`usflow.models.raft.RAFTRegistrar`); a plain registrar is treated as one iteration.
    """

    def __init__(
        self,
        *,
        kind: str = "us",
        beta: float = 0.85,
        gamma: float = 0.8,
        blur_sigmas: tuple[float, ...] = (),
        known_motion_weight: float = 0.0,
        teacher_weight: float = 0.0,
        mask_out_of_view: bool = False,
        warm_start_probability: float = 0.0,
        warm_start_px: float = 4.0,
        warm_start_chain: int = 0,
    ):
        super().__init__()
        if not 0.0 <= warm_start_probability <= 1.0 or warm_start_px < 0:
            raise ValueError(f"warm_start_probability, warm_start_px: expected a probability and px >= 0, got "
                             f"{warm_start_probability}, {warm_start_px}")
        if warm_start_probability > 0 and known_motion_weight == 0:
            raise ValueError("warm_start_probability > 0 warm-starts the known-motion pairs: set known_motion_weight > 0")
        self.warm_start_probability, self.warm_start_px = float(warm_start_probability), float(warm_start_px)
        if warm_start_chain < 0 or int(warm_start_chain) != warm_start_chain:
            raise ValueError(f"warm_start_chain: expected a whole number of passes >= 0, got {warm_start_chain}")
        self.warm_start_chain = int(warm_start_chain)
        for name, weight in (("known_motion_weight", known_motion_weight), ("teacher_weight", teacher_weight)):
            if weight < 0:
                raise ValueError(f"{name}: expected a weight >= 0, got {weight}")
        self.known_motion_weight = float(known_motion_weight)
        self.teacher_weight = float(teacher_weight)
        self.mask_out_of_view = bool(mask_out_of_view)
        if kind not in KINDS:
            raise ValueError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
        if not 0.0 <= beta <= 1.0:
            raise ValueError(f"beta: expected a weight in [0, 1], got {beta}")
        check_decay(gamma)
        if any(s <= 0 for s in blur_sigmas):
            raise ValueError(f"blur_sigmas: expected positive widths in px, got {blur_sigmas}")
        self.kind, self.beta, self.gamma = kind, beta, gamma
        self.blur_sigmas = tuple(float(s) for s in blur_sigmas)

    def forward(self, *, net, batch: dict) -> dict[str, torch.Tensor]:
        i_d, i_r = batch["deformed"], batch["reference"]
        m_d, m_r = self._feature_maps(batch)
        flows_dr = iteration_flows(net, i_d, i_r)
        forward_terms = self._sequence(i_d, i_r, flows_dr, m_d)
        out = {"similarity": forward_terms[0], "smoothness": forward_terms[1]}
        out["loss"] = self.beta * forward_terms[0] + (1 - self.beta) * forward_terms[1]
        if self.kind != "us":
            reconstructed_d = warp(i_r, flows_dr[-1])
            flows_rd = iteration_flows(net, i_r, reconstructed_d)
            sim, smooth = self._sequence(i_r, reconstructed_d, flows_rd, m_r)
            out["cycle"] = self.beta * sim + (1 - self.beta) * smooth
            out["loss"] = out["loss"] + out["cycle"]
        if self.known_motion_weight > 0:
            out["known_motion"] = self._known_motion(net, batch)
            out["loss"] = out["loss"] + self.known_motion_weight * out["known_motion"]
        if self.teacher_weight > 0:
            if "teacher_flow" not in batch:
                raise KeyError("teacher_weight > 0 needs teacher flows in the batch: set data.teacher (a registrar config)")
            out["teacher"] = sequence_flow_error(flows_dr, batch["teacher_flow"], batch["teacher_valid"], self.gamma)
            out["loss"] = out["loss"] + self.teacher_weight * out["teacher"]
        return out

    def _known_motion(self, net, batch) -> torch.Tensor:
        """RAFT's sequence L1 error on the known-motion pair, from zero flow or (``warm_start_probability``) from
        the known flow with an error added, after ``warm_start_chain`` passes of the network's own from there."""
        if "known_flow" not in batch:
            raise KeyError("known_motion_weight > 0 needs known-motion pairs in the batch: set data.known_motion (e.g. {})")
        pair, start = (batch["known_deformed"], batch["known_reference"]), None
        if self.warm_start_probability > 0 and float(torch.rand(())) < self.warm_start_probability:
            start = batch["known_flow"] + smooth_random_error(batch["known_flow"], self.warm_start_px)
            with torch.no_grad():
                for _ in range(self.warm_start_chain):
                    start = iteration_flows(net, *pair, flow_init=start)[-1]
        flows = iteration_flows(net, *pair, flow_init=start)
        return sequence_flow_error(flows, batch["known_flow"], batch["known_valid"], self.gamma)

    def _sequence(self, target, source, flows, feature_map):
        """Weighted over iterations: (1 − MS-SSIM(target·M, warp(source, u)·M), L_smooth(u)); M: the feature map
        and, with ``mask_out_of_view``, the pixels whose source is in view (else all ones)."""
        weights = sequence_weights(len(flows), self.gamma)
        similarity = smoothness = 0.0
        scales = [(target, source)] + [(gaussian_smooth(target, s), gaussian_smooth(source, s)) for s in self.blur_sigmas]
        for w, flow in zip(weights, flows):
            mask = feature_map
            if self.mask_out_of_view:
                in_view = source_inside(flow.detach())[:, None].to(flow.dtype)
                mask = in_view if mask is None else mask * in_view
            for scale_target, scale_source in scales:
                reconstructed = warp(scale_source, flow)
                if mask is not None:
                    reconstructed, scale_target = reconstructed * mask, scale_target * mask
                similarity = similarity + w * ms_ssim_loss(scale_target, reconstructed) / len(scales)
            smoothness = smoothness + w * second_order_smoothness(flow)
        return similarity, smoothness

    def _feature_maps(self, batch):
        if self.kind != "fa_cyclic":
            return None, None
        if "features_deformed" not in batch or "features_reference" not in batch:
            raise KeyError("fa_cyclic loss needs SIFT feature maps in the batch: set data.feature_radius (e.g. 8)")
        return batch["features_deformed"], batch["features_reference"]


def check_decay(gamma: float) -> None:
    """RAFT's per-iteration decay must lie in (0, 1]."""
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma: expected a decay in (0, 1], got {gamma}")


def sequence_weights(n: int, gamma: float) -> torch.Tensor:
    """RAFT's per-iteration weights ``γ^(n−1−i)``, ``(n,)``, normalised to sum to 1."""
    weights = torch.tensor([gamma ** (n - 1 - i) for i in range(n)])
    return weights / weights.sum()


def sequence_flow_error(flows: list[torch.Tensor], target: torch.Tensor, valid: torch.Tensor | None, gamma: float) -> torch.Tensor:
    """RAFT's sequence loss: ``Σ_i w_i · mean over valid pixels of ‖u_i − target‖₁`` (:func:`sequence_weights`);
    ``flows``: ``(B, 2, H, W)`` per iteration, ``target`` ``(B, 2, H, W)``, ``valid`` ``(B, H, W)`` bool or ``None``."""
    valid = torch.ones_like(target[:, 0], dtype=torch.bool) if valid is None else valid
    weight = valid.float()
    count = weight.sum().clamp(min=1.0)
    loss = 0.0
    for w, flow in zip(sequence_weights(len(flows), gamma), flows):
        loss = loss + w * ((flow - target).abs().sum(dim=1) * weight).sum() / count
    return loss


def iteration_flows(net, deformed, reference, flow_init: torch.Tensor | None = None) -> list[torch.Tensor]:
    """Every iteration's flow ``(B, 2, H, W)`` of ``net`` (one, for a registrar without ``iterations``), from
    ``flow_init`` ``(B, 2, H, W)`` when given, else from zero."""
    start = {} if flow_init is None else {"flow_init": flow_init}
    if hasattr(net, "iterations"):
        return net.iterations(deformed, reference, **start)
    return [net(deformed, reference, **start)]


def smooth_random_error(flow: torch.Tensor, max_px: float, grid: int = 3) -> torch.Tensor:
    """A smooth random field shaped like ``flow`` ``(B, 2, H, W)``: bicubic from a ``grid`` × ``grid`` Gaussian
    lattice, each pair scaled so that its largest |component| is uniform in [0, ``max_px``] (no gradient)."""
    b = flow.shape[0]
    lattice = torch.randn(b, 2, grid, grid, device=flow.device)
    field = nn.functional.interpolate(lattice, size=flow.shape[-2:], mode="bicubic", align_corners=True)
    peak = field.abs().amax(dim=(1, 2, 3), keepdim=True).clamp(min=1e-6)
    return (field / peak * torch.rand(b, 1, 1, 1, device=flow.device) * max_px).to(flow.dtype)

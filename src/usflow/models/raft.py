"""RAFT (torchvision) as a registrar for grayscale ultrasound, with a warm start (``flow_init``).

torchvision's modules are reused as they are (feature/context encoders, correlation pyramid, update
block, mask predictor); only the iteration loop is re-composed so it can start from a given flow,
which torchvision's own ``forward`` cannot. Inside the wrapper, grayscale ``[0, 1]`` images become
3-channel ``[-1, 1]``, and inputs are padded (replicate) to multiples of 8 and at least
``min_size`` px (RAFT gives NaNs on very small inputs); flows are cropped back.

RAFT's ``flow(image1=I_d, image2=I_r)`` satisfies ``I_d(x) ≈ I_r(x + u(x))``: the project convention.

``init_method`` ("dis" or "farneback", with ``init_options`` for its constructor): when no ``flow_init`` is
given, RAFT starts from that classical method's flow instead of zero (computed without gradient), so the
network learns — and at test applies — a refinement of it.

``guide`` (a trained U-RAFT, frozen): its flow, Gaussian-smoothed by ``guide_sigma`` px, is the warm start
of the classical method (or, without ``init_method``, the initial flow itself). A network trained from
zero finds the large-scale shape of a compression (where tissue under a collapsing vessel went) but is
noisy at the speckle scale; a classical method started there is speckle-precise within that basin;
the refinement corrects what is left (docs/registration.md).

``final_refinement``: steps of OpenCV's variational refinement at full resolution applied in order to the
network's final flow, each a dict of :class:`~usflow.baselines.opencv.VariationalRefinementRegistrar`
options (e.g. ``[{alpha: 20, gamma: 0, iterations: 10}, {alpha: 12}]``: a brightness-only smoothing step,
then a step with OpenCV's data terms that matches the speckle the network's smooth flow leaves unmatched;
docs/registration.md). It is applied by ``forward`` only — the losses score :meth:`iterations` — so it
changes what the network outputs (validation, test, :func:`usflow.register`), not what it learns.

``output_sigma``: every iteration's flow is Gaussian-smoothed by that much before it is returned (and
scored by the loss): tissue deformation is smooth at the speckle scale, the photometric evidence is not.

All of this is part of the network's recorded configuration, so checkpoints rebuild it (the guide's
weights travel in the state dict).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn
from torchvision.models.optical_flow import raft_large, raft_small
from torchvision.models.optical_flow._utils import make_coords_grid, upsample_flow

from usflow.baselines.base import Registrar, check_flow_init, check_pair_batch
from usflow.baselines.opencv import DISRegistrar, FarnebackRegistrar, VariationalRefinementRegistrar
from usflow.filters import gaussian_smooth
from usflow.registration import load_registrar
from usflow.torch_files import load_torch_file

VARIANTS = {"raft_small": raft_small, "raft_large": raft_large}
INITIALISERS = {"dis": DISRegistrar, "farneback": FarnebackRegistrar}


class RAFTRegistrar(Registrar):
    """``forward(deformed, reference, flow_init=None)`` → final flow ``(B, 2, H, W)``;
    :meth:`iterations` → the flow of every update iteration (for sequence losses)."""

    def __init__(
        self,
        *,
        variant: str = "raft_small",
        pretrained: str | None = None,
        num_iters: int = 12,
        min_size: int = 128,
        init_method: str | None = None,
        init_options: dict | None = None,
        guide: str | Path | dict | None = None,
        guide_sigma: float = 8.0,
        output_sigma: float = 0.0,
        final_refinement: list[dict] | None = None,
    ):
        super().__init__()
        if variant not in VARIANTS:
            raise ValueError(f"variant: expected one of {', '.join(VARIANTS)}, got {variant!r}")
        if num_iters < 1:
            raise ValueError(f"num_iters: expected >= 1, got {num_iters}")
        if init_method is not None and init_method not in INITIALISERS:
            raise ValueError(f"init_method: expected null or one of {', '.join(INITIALISERS)}, got {init_method!r}")
        self.variant = variant
        self.num_iters = num_iters
        self.min_size = min_size
        if guide_sigma < 0 or output_sigma < 0:
            raise ValueError(f"guide_sigma, output_sigma: expected widths >= 0 px, got {guide_sigma} and {output_sigma}")
        init_options = dict(init_options or {})
        if init_options and not init_method:
            raise ValueError(f"init_options: {init_options} given without an init_method")
        self.initialiser = INITIALISERS[init_method](**init_options) if init_method else None
        self.guide = _frozen_guide(guide)
        self.guide_sigma, self.output_sigma = guide_sigma, output_sigma
        # rebuilds it (no weights path; a guide's weights are in the state dict)
        self.config = {
            "variant": variant, "num_iters": num_iters, "min_size": min_size, "init_method": init_method,
            "init_options": init_options, "guide": None if self.guide is None else self.guide.config, "guide_sigma": guide_sigma,
            "output_sigma": output_sigma, "final_refinement": None,  # set below
        }
        self.set_final_refinement(final_refinement)
        self.raft = VARIANTS[variant](weights=None, progress=False)
        # Near-black ultrasound regions (lumens, shadows, masked images) drive activations subnormal,
        # which makes RAFT ~50x slower on CPUs; flushing them to zero changes no result that matters.
        torch.set_flush_denormal(True)
        if pretrained:
            load_raft_weights(self.raft, pretrained, variant)

    def set_final_refinement(self, steps: list[dict] | None) -> None:
        """Replace the final refinement by ``steps`` (see the module docstring), recorded in :attr:`config`."""
        self.final_refiners = final_refiners(steps)
        self.config["final_refinement"] = [dict(step) for step in steps or []]

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None) -> torch.Tensor:
        """The last iteration's flow ``(B, 2, H, W)``, through the final refinement steps if there are any."""
        flow = self.iterations(deformed, reference, flow_init=flow_init)[-1]
        for refiner in self.final_refiners:
            flow = refiner(deformed, reference, flow_init=flow)
        return flow

    def train(self, mode: bool = True) -> "RAFTRegistrar":
        super().train(mode)
        if self.guide is not None:
            self.guide.eval()  # frozen, normalisation statistics included
        return self

    def iterations(
        self,
        deformed: torch.Tensor,
        reference: torch.Tensor,
        *,
        num_iters: int | None = None,
        flow_init: torch.Tensor | None = None,
    ) -> list[torch.Tensor]:
        """Flows ``(B, 2, H, W)`` after each of ``num_iters`` updates, from ``flow_init`` ``(B, 2, H, W)`` if
        given, else from the guide's and/or ``init_method``'s flow, else from zero."""
        check_pair_batch(deformed, reference)
        check_flow_init(flow_init, deformed)
        if flow_init is None:
            flow_init = self._initial_flow(deformed, reference)
        h, w = deformed.shape[-2:]
        pad = _padding(h, w, self.min_size)
        image1 = _to_raft_input(deformed, pad)
        image2 = _to_raft_input(reference, pad)
        init = F.pad(flow_init, pad, mode="replicate") if flow_init is not None else None
        flows = self._refine(image1, image2, num_iters or self.num_iters, init)
        left, _, top, _ = pad
        return [gaussian_smooth(f[..., top : top + h, left : left + w], self.output_sigma) for f in flows]

    @torch.no_grad()
    def _initial_flow(self, deformed: torch.Tensor, reference: torch.Tensor) -> torch.Tensor | None:
        """The warm start when none is given ``(B, 2, H, W)``: the guide's smoothed flow, refined by the
        classical ``init_method`` when there is one; ``None`` (start from zero) without either."""
        seed = None
        if self.guide is not None:
            seed = gaussian_smooth(self.guide(deformed, reference), self.guide_sigma)
        if self.initialiser is not None:
            return self.initialiser(deformed, reference, flow_init=seed)
        return seed

    def _refine(self, image1: torch.Tensor, image2: torch.Tensor, num_iters: int, flow_init: torch.Tensor | None) -> list[torch.Tensor]:
        """torchvision RAFT's forward, with coordinates starting at ``coords0 + flow_init / 8``.

        The iterations' change of coordinates is upsampled (RAFT's convex upsampling) and added to the
        full-resolution ``flow_init``: a warm start keeps the detail of the initial flow that the 1/8
        resolution of the update operator cannot represent (with no update, the output is ``flow_init``).
        """
        raft = self.raft
        b, _, h, w = image1.shape
        fmap1, fmap2 = torch.chunk(raft.feature_encoder(torch.cat([image1, image2], dim=0)), chunks=2, dim=0)
        raft.corr_block.build_pyramid(fmap1, fmap2)
        context_out = raft.context_encoder(image1)
        hidden_size = raft.update_block.hidden_state_size
        hidden_state, context = torch.split(context_out, [hidden_size, context_out.shape[1] - hidden_size], dim=1)
        hidden_state, context = torch.tanh(hidden_state), F.relu(context)
        coords0 = make_coords_grid(b, h // 8, w // 8).to(fmap1.device)
        coords_start = coords0
        if flow_init is not None:
            coords_start = coords0 + F.interpolate(flow_init, size=(h // 8, w // 8), mode="bilinear", align_corners=False) / 8.0
        coords1 = coords_start.clone()
        flows = []
        for _ in range(num_iters):
            coords1 = coords1.detach()  # as in RAFT: no gradient through the coordinate branch
            corr = raft.corr_block.index_pyramid(centroids_coords=coords1)
            hidden_state, delta = raft.update_block(hidden_state, context, corr, coords1 - coords0)
            coords1 = coords1 + delta
            up_mask = None if raft.mask_predictor is None else raft.mask_predictor(hidden_state)
            change = upsample_flow(flow=coords1 - coords_start, up_mask=up_mask)
            flows.append(change if flow_init is None else flow_init + change)
        return flows


def final_refiners(steps: list[dict] | None) -> nn.ModuleList:
    """The refinement steps, each a dict of :class:`VariationalRefinementRegistrar` options, built in order;
    anything but a list of dicts, or an option out of range, is a clear error."""
    if isinstance(steps, (Mapping, str)) or not all(isinstance(step, Mapping) for step in steps or []):
        raise ValueError(f"final_refinement: expected a list of refinement steps (dicts), got {steps!r}")
    return nn.ModuleList(VariationalRefinementRegistrar(**step) for step in steps or [])


def _frozen_guide(guide: str | Path | dict | None) -> RAFTRegistrar | None:
    """The guide network, frozen: from a usflow checkpoint or weights file (training), or from its recorded
    configuration (rebuilding a checkpoint, whose state dict then supplies the weights)."""
    if guide is None:
        return None
    if isinstance(guide, (str, Path)):
        net = load_registrar(guide)
        if not isinstance(net, RAFTRegistrar):
            raise ValueError(f"model.net.guide={guide}: expected a U-RAFT checkpoint, got a {type(net).__name__}")
    else:
        net = RAFTRegistrar(**dict(guide))
    for p in net.parameters():
        p.requires_grad_(False)
    return net.eval()


CHECKPOINT_PREFIX = "net.raft."  # RAFT's parameters in a usflow training checkpoint (RegistrationTask.net.raft)


def load_raft_weights(raft: torch.nn.Module, path: str | Path, variant: str) -> None:
    """Load RAFT weights from a local file (never a download): a torchvision state dict or a usflow
    training checkpoint of a RAFT registrar (e.g. ``experiment=uraft_pretrain``); clear errors otherwise."""
    state = load_torch_file(path, argument="model.net.pretrained", expected=f"a torchvision {variant} state dict or usflow checkpoint")
    state = state.get("state_dict", state) if isinstance(state, dict) else state
    if not isinstance(state, dict):
        raise ValueError(f"model.net.pretrained={path}: expected a state dict, got {type(state).__name__}")
    if any(k.startswith(CHECKPOINT_PREFIX) for k in state):
        state = {k[len(CHECKPOINT_PREFIX) :]: v for k, v in state.items() if k.startswith(CHECKPOINT_PREFIX)}
    result = raft.load_state_dict(state, strict=False)
    if result.missing_keys or result.unexpected_keys:
        raise ValueError(
            f"model.net.pretrained={path}: does not match {variant} "
            f"({len(result.missing_keys)} missing, {len(result.unexpected_keys)} unexpected keys, "
            f"e.g. {(result.missing_keys or result.unexpected_keys)[0]!r})"
        )


def _padding(h: int, w: int, min_size: int) -> tuple[int, int, int, int]:
    """(left, right, top, bottom) so that both sides are multiples of 8 and at least ``min_size``."""
    def total(n):
        target = max(n, min_size)
        return -(-target // 8) * 8 - n

    ph, pw = total(h), total(w)
    return pw // 2, pw - pw // 2, ph // 2, ph - ph // 2


def _to_raft_input(image: torch.Tensor, pad: tuple[int, int, int, int]) -> torch.Tensor:
    """``(B, 1, H, W)`` in [0, 1] → padded ``(B, 3, H', W')`` in [-1, 1]."""
    x = F.pad(image.float() * 2.0 - 1.0, pad, mode="replicate")
    return x.expand(-1, 3, -1, -1)

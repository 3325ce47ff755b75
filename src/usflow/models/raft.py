"""RAFT (torchvision) as a registrar for grayscale ultrasound, with a warm start (``flow_init``).

torchvision's modules are reused as they are (feature/context encoders, correlation pyramid, update
block, mask predictor); only the iteration loop is re-composed so it can start from a given flow,
which torchvision's own ``forward`` cannot. Inside the wrapper, grayscale ``[0, 1]`` images become
3-channel ``[-1, 1]``, and inputs are padded (replicate) to multiples of 8 and at least
``min_size`` px (RAFT gives NaNs on very small inputs); flows are cropped back.

RAFT's ``flow(image1=I_d, image2=I_r)`` satisfies ``I_d(x) ≈ I_r(x + u(x))``: the project convention.

This is the network and nothing else: one RAFT pass, from ``flow_init`` or from zero. Combinations with
classical methods, smoothing or other networks are :class:`usflow.pipeline.Pipeline` stages.
"""

from __future__ import annotations

import copy
import re
from pathlib import Path

import torch
import torch.nn.functional as F
from torchvision.models.optical_flow import raft_large, raft_small
from torchvision.models.optical_flow._utils import make_coords_grid, upsample_flow

from usflow.baselines.base import Registrar, check_flow_init, check_pair_batch
from usflow.data.resample import resample_flows, resample_frames
from usflow.torch_files import describe_torch_file, load_state_dict_exactly, load_torch_file

VARIANTS = {"raft_small": raft_small, "raft_large": raft_large}


class RAFTRegistrar(Registrar):
    """``forward(deformed, reference, flow_init=None)`` → final flow ``(B, 2, H, W)``;
    :meth:`iterations` → the flow of every update iteration (for sequence losses).

    ``pretrained``: a local torchvision RAFT state dict, or a usflow checkpoint or weights file whose network
    is (or whose pipeline ends in) a RAFT of this variant (:func:`load_raft_weights`); never a download.
    ``num_iters``: update iterations (at most); ``min_size``: inputs are padded to at least this many px per side.
    ``stop_below_px``: adaptive iterations: stop once an update moves every pair of the batch by less than this
    many px on average (full resolution); ``None`` runs all ``num_iters``. Online tracking from a warm start
    converges in a few updates.
    ``input_scale``: the frames are resampled by this factor (bicubic) before the pass and its flow back to the
    frames' size and px (area average when the frames were enlarged): at 2, RAFT's 1/8-resolution update works at
    1/4 of the frames' pixels, for about four times the time per pair (``stop_below_px`` then counts the resampled
    frames' px); 1, the default, runs the frames as they are.

    Under autocast (bf16 / fp16), the correlation volume, its lookups and the coordinates stay in float32: RAFT's
    correlation dot products and coordinate sums lose sub-pixel precision in half precision.
    """

    def __init__(self, *, variant: str = "raft_small", pretrained: str | None = None, num_iters: int = 12, min_size: int = 128,
                 stop_below_px: float | None = None, input_scale: float = 1.0):
        super().__init__()
        if variant not in VARIANTS:
            raise ValueError(f"variant: expected one of {', '.join(VARIANTS)}, got {variant!r}")
        self.variant = variant
        self.min_size = min_size
        self._set_iterations({"variant": variant, "min_size": min_size}, num_iters, stop_below_px)
        self._set_input_scale(input_scale)
        self.raft = VARIANTS[variant](weights=None, progress=False)
        # Near-black ultrasound regions (lumens, shadows, masked images) drive activations subnormal,
        # which makes RAFT ~50x slower on CPUs; flushing them to zero changes no result that matters.
        torch.set_flush_denormal(True)
        if pretrained:
            load_raft_weights(self.raft, pretrained, variant)

    def with_iterations(self, num_iters: int, stop_below_px: float | None = None) -> "RAFTRegistrar":
        """The same network (weights shared, not copied) running ``num_iters`` update iterations (adaptive with
        ``stop_below_px``, as in the constructor)."""
        other = copy.copy(self)
        other._set_iterations(self.config, num_iters, stop_below_px)
        return other

    def with_input_scale(self, input_scale: float) -> "RAFTRegistrar":
        """The same network (weights shared, not copied) run on the frames resampled by ``input_scale``."""
        other = copy.copy(self)
        other.config = dict(self.config)
        other._set_input_scale(input_scale)
        return other

    def _set_input_scale(self, input_scale: float) -> None:
        """Validate and set :attr:`input_scale`; :attr:`config` records it when it is not 1 (files written before
        it existed rebuild the same network)."""
        if isinstance(input_scale, bool) or not isinstance(input_scale, (int, float)) or not input_scale > 0:
            raise ValueError(f"input_scale: expected a positive factor, got {input_scale!r}")
        self.input_scale = float(input_scale)
        self.config.pop("input_scale", None)
        if self.input_scale != 1.0:
            self.config["input_scale"] = self.input_scale

    def _set_iterations(self, config: dict, num_iters: int, stop_below_px: float | None) -> None:
        """Validate and set the iteration settings, and :attr:`config` (what rebuilds the network, no weights
        path): ``config`` with them."""
        if num_iters < 1:
            raise ValueError(f"num_iters: expected >= 1, got {num_iters}")
        if stop_below_px is not None and not stop_below_px > 0:
            raise ValueError(f"stop_below_px: expected a positive number of px or null, got {stop_below_px}")
        self.num_iters, self.stop_below_px = num_iters, stop_below_px
        self.config = {**{k: v for k, v in config.items() if k != "stop_below_px"}, "num_iters": num_iters}
        if stop_below_px is not None:
            self.config["stop_below_px"] = stop_below_px

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None) -> torch.Tensor:
        """The last iteration's flow ``(B, 2, H, W)``."""
        return self.iterations(deformed, reference, flow_init=flow_init)[-1]

    def iterations(
        self,
        deformed: torch.Tensor,
        reference: torch.Tensor,
        *,
        num_iters: int | None = None,
        flow_init: torch.Tensor | None = None,
        deformed_features: torch.Tensor | None = None,
        reference_features: torch.Tensor | None = None,
    ) -> list[torch.Tensor]:
        """Flows ``(B, 2, H, W)`` after each of ``num_iters`` updates (fewer when :attr:`stop_below_px` stops them),
        from ``flow_init`` ``(B, 2, H, W)`` if given, else from zero. ``deformed_features`` / ``reference_features``: :meth:`encode` of that image (a
        video's fixed frame is encoded once); ``None`` encodes it here."""
        check_pair_batch(deformed, reference)
        check_flow_init(flow_init, deformed)
        frame_size = deformed.shape[-2:]
        deformed = self._network_frames(deformed)
        h, w = deformed.shape[-2:]
        if flow_init is not None:
            flow_init = resample_flows(flow_init, (h, w))  # into the network's px (unchanged at input_scale 1)
        pad = _padding(h, w, self.min_size)
        image1 = _to_raft_input(deformed, pad)
        fmap1, fmap2 = deformed_features, reference_features
        # the reference is resampled and padded only when its features are not given (a video's cached frame)
        image2 = _to_raft_input(self._network_frames(reference), pad) if fmap2 is None else None
        if fmap1 is None and fmap2 is None:
            fmap1, fmap2 = torch.chunk(self.raft.feature_encoder(torch.cat([image1, image2], dim=0)), chunks=2, dim=0)
        fmap1 = self.raft.feature_encoder(image1) if fmap1 is None else fmap1
        fmap2 = self.raft.feature_encoder(image2) if fmap2 is None else fmap2
        if fmap1.shape != fmap2.shape:
            raise ValueError(f"deformed_features / reference_features: expected encode() of these images, got shapes "
                             f"{tuple(fmap1.shape)} and {tuple(fmap2.shape)}")
        init = F.pad(flow_init, pad, mode="replicate") if flow_init is not None else None
        flows = self._refine(image1, fmap1, fmap2, num_iters or self.num_iters, init)
        left, _, top, _ = pad
        return [resample_flows(f[..., top : top + h, left : left + w], frame_size) for f in flows]

    def _network_frames(self, image: torch.Tensor) -> torch.Tensor:
        """Frames ``(B, 1, H, W)`` as the network sees them: resampled by :attr:`input_scale` (unchanged at 1)."""
        if self.input_scale == 1.0:
            return image
        return resample_frames(image, _scaled_size(*image.shape[-2:], self.input_scale))

    def encode(self, image: torch.Tensor) -> torch.Tensor:
        """RAFT's features ``(B, C, H'/8, W'/8)`` of ``image`` ``(B, 1, H, W)`` (padded as :meth:`iterations` pads),
        to pass as ``deformed_features`` or ``reference_features`` when many pairs share one frame. The encoder
        normalises each image on its own (instance norm), so they are the features a joint pass computes."""
        if image.ndim != 4 or image.shape[1] != 1:
            raise ValueError(f"image: expected (B, 1, H, W), got {tuple(image.shape)}")
        image = self._network_frames(image)
        pad = _padding(*image.shape[-2:], self.min_size)
        return self.raft.feature_encoder(_to_raft_input(image, pad))

    def _refine(self, image1: torch.Tensor, fmap1: torch.Tensor, fmap2: torch.Tensor, num_iters: int,
                flow_init: torch.Tensor | None) -> list[torch.Tensor]:
        """torchvision RAFT's forward from the two feature maps, with coordinates starting at ``coords0 + flow_init / 8``.

        The iterations' change of coordinates is upsampled (RAFT's convex upsampling) and added to the
        full-resolution ``flow_init``: a warm start keeps the detail of the initial flow that the 1/8
        resolution of the update operator cannot represent (with no update, the output is ``flow_init``).
        """
        raft = self.raft
        b, _, h, w = image1.shape
        with _full_precision(fmap1.device):
            raft.corr_block.build_pyramid(fmap1.float(), fmap2.float())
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
            with _full_precision(coords1.device):
                corr = raft.corr_block.index_pyramid(centroids_coords=coords1)
            hidden_state, delta = raft.update_block(hidden_state, context, corr, coords1 - coords0)
            coords1 = coords1 + delta.float()
            up_mask = None if raft.mask_predictor is None else raft.mask_predictor(hidden_state)
            change = upsample_flow(flow=coords1 - coords_start, up_mask=None if up_mask is None else up_mask.float())
            flows.append(change if flow_init is None else flow_init + change)
            if self.stop_below_px is not None and bool((8.0 * delta.float().norm(dim=1).mean(dim=(1, 2)) < self.stop_below_px).all()):
                break  # every pair's mean update (1/8-resolution px × 8) is below the tolerance
        return flows


def iteration_variants(name: str, net: torch.nn.Module, counts: list[int]) -> dict[str, torch.nn.Module]:
    """``{name: net}``, and when ``net`` is a :class:`RAFTRegistrar` the same network at each of ``counts`` update
    iterations, named ``"<name> (<k> iterations)"`` (for benchmarks that compare iteration counts)."""
    variants = {name: net}
    if isinstance(net, RAFTRegistrar):
        variants.update({f"{name} ({k} iterations)": net.with_iterations(k) for k in counts})
    return variants


# RAFT's parameters in a usflow checkpoint: RegistrationTask.net.raft, or a pipeline's stage k (net.stages.<k>.raft)
CHECKPOINT_RAFT = re.compile(r"^net\.(?:stages\.(\d+)\.)?raft\.")


def load_raft_weights(raft: torch.nn.Module, path: str | Path, variant: str) -> None:
    """Load RAFT weights from a local file (never a download): a torchvision state dict, or a usflow checkpoint
    or weights file of a RAFT registrar (e.g. ``experiment=uraft_pretrain``) or of a pipeline, whose last RAFT
    stage is taken; clear errors otherwise."""
    expected = f"a torchvision {variant} state dict or a usflow checkpoint of a RAFT"
    contents = load_torch_file(path, argument="model.net.pretrained", expected=expected)
    state = contents.get("state_dict", contents) if isinstance(contents, dict) else contents
    if not isinstance(state, dict):
        raise ValueError(f"model.net.pretrained={path}: expected a state dict, got {type(state).__name__}")
    owners = {m.group(1) for k in state if (m := CHECKPOINT_RAFT.match(k))}  # None: the net itself; "k": stage k
    if owners:
        last = None if None in owners else max(owners, key=int)
        prefix = "net.raft." if last is None else f"net.stages.{last}.raft."
        state = {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)}
    elif state is not contents:  # a usflow checkpoint of another network
        raise ValueError(f"model.net.pretrained={path}: expected {expected} ('net.raft.' weights), "
                         f"got {describe_torch_file(contents)} without them")
    load_state_dict_exactly(raft, state, argument="model.net.pretrained", path=path, expected=variant)


def _full_precision(device: torch.device):
    """No autocast inside: the block runs in float32 whatever the caller's autocast."""
    return torch.autocast(device_type=device.type, enabled=False)


def _padding(h: int, w: int, min_size: int) -> tuple[int, int, int, int]:
    """(left, right, top, bottom) so that both sides are multiples of 8 and at least ``min_size``."""
    def total(n):
        target = max(n, min_size)
        return -(-target // 8) * 8 - n

    ph, pw = total(h), total(w)
    return pw // 2, pw - pw // 2, ph // 2, ph - ph // 2


def _scaled_size(h: int, w: int, scale: float) -> tuple[int, int]:
    """``(h, w)`` times ``scale``, rounded, at least 1 px."""
    return max(1, round(h * scale)), max(1, round(w * scale))


def _to_raft_input(image: torch.Tensor, pad: tuple[int, int, int, int]) -> torch.Tensor:
    """``(B, 1, H, W)`` in [0, 1] → padded ``(B, 3, H', W')`` in [-1, 1]."""
    x = F.pad(image.float() * 2.0 - 1.0, pad, mode="replicate")
    return x.expand(-1, 3, -1, -1)

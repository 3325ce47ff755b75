"""FlowNetS as a registrar for grayscale ultrasound: an unsupervised baseline trained with U-RAFT's losses.

FlowNetS (Dosovitskiy et al., "FlowNet: Learning Optical Flow with Convolutional Networks", ICCV 2015): the
two images stacked as input channels, a strided convolutional encoder (conv1 … conv6: 7x7, 5x5 and 3x3
kernels, LeakyReLU 0.1), and a refinement decoder whose levels each concatenate a deconvolution of the level
below, the encoder's features of the same resolution (skip connection) and the upsampled flow predicted
below. Flows are predicted at 1/64, 1/32, 1/16, 1/8 and 1/4 of the input size; the finest is upsampled
bilinearly to full resolution. As in the paper, predictions are in full-resolution pixels divided by
:data:`FLOW_SCALE` (its 20), at every scale.

Inside the wrapper the deformed and reference images (in that order, as RAFT's ``image1``, ``image2``)
become the 2 input channels in [-1, 1], padded (replicate) to multiples of 64 px; flows are cropped back.
The output satisfies ``deformed(x) ≈ reference(x + u(x))``: the project convention (:mod:`usflow.flow`).

This is the network and nothing else; combinations with other methods are :class:`usflow.pipeline.Pipeline`
stages.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from usflow.baselines.base import Registrar, check_flow_init, check_pair_batch
from usflow.flow import compose, warp
from usflow.torch_files import describe_torch_file, load_state_dict_exactly, load_torch_file

FLOW_SCALE = 20.0  # predictions are flows in px / FLOW_SCALE (FlowNet's scaling of its training targets)
# FlowNetS's encoder, one stride-2 level each (conv1 … conv6): (channels at width 1, kernel, followed by a
# stride-1 3x3 convolution: conv3_1 … conv6_1)
ENCODER = ((64, 7, False), (128, 5, False), (256, 5, True), (512, 3, True), (512, 3, True), (1024, 3, True))
DECODER = (512, 256, 128, 64)  # deconv5 … deconv2 channels at width 1
STRIDE = 2 ** len(ENCODER)  # inputs are padded to multiples of this
PREDICTION_INIT_STD = 1e-4  # prediction layers start this small: an untrained net outputs near-zero flow


class FlowNetRegistrar(Registrar):
    """``forward(deformed, reference, flow_init=None)`` → final flow ``(B, 2, H, W)``;
    :meth:`iterations` → the flow of every decoder scale, coarsest first (FlowNet's multi-scale loss through
    the sequence-weighted losses of :mod:`usflow.losses.registration`).

    ``width``: channel multiplier of FlowNetS (1 is the paper's 38 M parameters); the default 0.25 has
    2,433,274 parameters. ``pretrained``: a local usflow checkpoint or weights file whose network is (or whose
    pipeline ends in) a FlowNet of this width (:func:`load_flownet_weights`); never a download.

    ``flow_init`` ``(B, 2, H, W)``, a warm start: the reference is warped by it, the network predicts the
    residual flow ``r`` between the deformed image and that warped reference, and the output is their
    composition ``u = r + warp(flow_init, r)`` (:func:`usflow.flow.compose`); for a constant ``flow_init`` that
    is ``flow_init + r``. FlowNet has no iterative refinement of its own.
    """

    def __init__(self, *, width: float = 0.25, pretrained: str | None = None):
        super().__init__()
        if isinstance(width, bool) or not isinstance(width, (int, float)) or not math.isfinite(width) or width <= 0:
            raise ValueError(f"width: expected a positive channel multiplier, got {width!r}")
        self.width = float(width)
        self.config = {"width": self.width}  # rebuilds it (no weights path)
        self.flownet = FlowNetS(width=self.width)
        if pretrained:
            load_flownet_weights(self, pretrained)

    def forward(self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None) -> torch.Tensor:
        """The finest scale's flow ``(B, 2, H, W)``."""
        return self.iterations(deformed, reference, flow_init=flow_init)[-1]

    def iterations(
        self, deformed: torch.Tensor, reference: torch.Tensor, flow_init: torch.Tensor | None = None
    ) -> list[torch.Tensor]:
        """Flows ``(B, 2, H, W)`` in px of the 5 decoder scales (1/64 … 1/4), each bilinearly upsampled to full
        resolution, coarsest first. With a warm start ``flow_init`` ``(B, 2, H, W)``, each is ``flow_init``
        composed with that scale's residual (the class docstring)."""
        check_pair_batch(deformed, reference)
        check_flow_init(flow_init, deformed)
        if flow_init is not None:
            reference = warp(reference, flow_init)
        h, w = deformed.shape[-2:]
        pad = _padding(h, w)
        images = torch.cat([_to_flownet_input(deformed, pad), _to_flownet_input(reference, pad)], dim=1)
        left, _, top, _ = pad
        flows = [_full_resolution(p, images.shape[-2:])[..., top : top + h, left : left + w] for p in self.flownet(images)]
        return flows if flow_init is None else [compose(flow_init, r) for r in flows]


class FlowNetS(nn.Module):
    """``(B, 2, H, W)`` stacked images, ``H`` and ``W`` multiples of 64 → flow predictions ``(B, 2, H/s, W/s)``
    for ``s`` = 64, 32, 16, 8, 4 (coarsest first), in px / :data:`FLOW_SCALE`."""

    def __init__(self, *, width: float):
        super().__init__()
        enc = [max(1, round(c * width)) for c, _, _ in ENCODER]
        dec = [max(1, round(c * width)) for c in DECODER]
        self.encoder = nn.ModuleList(
            _encoder_level(c_in, c_out, kernel, refine) for c_in, c_out, (_, kernel, refine) in zip([2, *enc], enc, ENCODER)
        )
        # input channels of each prediction (and deconvolution): conv6_1's, then each decoder level's
        # concatenation of the encoder's skip, the deconvolved level below and its upsampled flow
        below = [enc[-1], *(skip + d + 2 for skip, d in zip(enc[-2:-6:-1], dec))]
        self.deconvs = nn.ModuleList(_leaky(nn.ConvTranspose2d(c_in, d, 4, stride=2, padding=1)) for c_in, d in zip(below, dec))
        self.upsample_flows = nn.ModuleList(nn.ConvTranspose2d(2, 2, 4, stride=2, padding=1, bias=False) for _ in dec)
        self.predictions = nn.ModuleList(_prediction(c) for c in below)

    def forward(self, images: torch.Tensor) -> list[torch.Tensor]:
        features = []
        x = images
        for level in self.encoder:
            x = level(x)
            features.append(x)
        flow = self.predictions[0](x)
        flows = [flow]
        skips = features[-2:-6:-1]  # conv5_1, conv4_1, conv3_1, conv2
        for skip, deconv, upsample_flow, predict in zip(skips, self.deconvs, self.upsample_flows, self.predictions[1:]):
            x = torch.cat([skip, deconv(x), upsample_flow(flow)], dim=1)
            flow = predict(x)
            flows.append(flow)
        return flows


def _encoder_level(c_in: int, c_out: int, kernel: int, refine: bool) -> nn.Sequential:
    """One stride-2 convolution (``kernel`` x ``kernel``), then a stride-1 3x3 one if ``refine``."""
    layers = [_leaky(nn.Conv2d(c_in, c_out, kernel, stride=2, padding=kernel // 2))]
    if refine:
        layers.append(_leaky(nn.Conv2d(c_out, c_out, 3, padding=1)))
    return nn.Sequential(*layers)


def _leaky(layer: nn.Module) -> nn.Sequential:
    """``layer`` followed by FlowNet's LeakyReLU (slope 0.1)."""
    return nn.Sequential(layer, nn.LeakyReLU(0.1))


def _prediction(c_in: int) -> nn.Conv2d:
    """A 3x3 flow prediction layer, initialised near zero (an untrained net predicts near-zero flow)."""
    layer = nn.Conv2d(c_in, 2, 3, padding=1)
    nn.init.normal_(layer.weight, std=PREDICTION_INIT_STD)
    nn.init.zeros_(layer.bias)
    return layer


# FlowNet's parameters in a usflow checkpoint: RegistrationTask.net.flownet, or a pipeline's stage k
CHECKPOINT_FLOWNET = re.compile(r"^net\.(?:stages\.(\d+)\.)?flownet\.")


def load_flownet_weights(net: FlowNetRegistrar, path: str | Path) -> None:
    """Load a FlowNet from a local usflow checkpoint or weights file (never a download): its network, or its
    pipeline's last FlowNet stage; clear errors otherwise."""
    expected = "a usflow checkpoint or weights file of a FlowNet"
    contents = load_torch_file(path, argument="model.net.pretrained", expected=expected)
    state = contents.get("state_dict") if isinstance(contents, dict) else None
    owners = {m.group(1) for k in state if (m := CHECKPOINT_FLOWNET.match(k))} if isinstance(state, dict) else set()
    if not owners:
        raise ValueError(f"model.net.pretrained={path}: expected {expected} (no 'net.flownet.' weights), "
                         f"got {describe_torch_file(contents)}")
    prefix = "net." if None in owners else f"net.stages.{max(owners, key=int)}."
    state = {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix + "flownet.")}
    load_state_dict_exactly(net, state, argument="model.net.pretrained", path=path,
                            expected=f"a FlowNet of width {net.width}")


def _padding(h: int, w: int) -> tuple[int, int, int, int]:
    """(left, right, top, bottom) so that both sides are multiples of :data:`STRIDE`."""
    ph, pw = -h % STRIDE, -w % STRIDE
    return pw // 2, pw - pw // 2, ph // 2, ph - ph // 2


def _to_flownet_input(image: torch.Tensor, pad: tuple[int, int, int, int]) -> torch.Tensor:
    """``(B, 1, H, W)`` in [0, 1] → padded ``(B, 1, H', W')`` in [-1, 1]."""
    return F.pad(image.float() * 2.0 - 1.0, pad, mode="replicate")


def _full_resolution(prediction: torch.Tensor, size: torch.Size) -> torch.Tensor:
    """A prediction ``(B, 2, h, w)`` in px / :data:`FLOW_SCALE` → the flow ``(B, 2, *size)`` in px (bilinear)."""
    return F.interpolate(prediction, size=tuple(size), mode="bilinear", align_corners=False) * FLOW_SCALE

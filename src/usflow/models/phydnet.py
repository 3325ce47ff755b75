"""PhyDNet: a recurrent video predictor whose latent dynamics split into a physical and a residual part.

Le Guen & Thome, "Disentangling Physical Dynamics from Unknown Factors for Unsupervised Video Prediction",
CVPR 2020; the authors' code is github.com/vincent-leguen/PhyDNet (``models/models.py``,
``constrain_moments.py``, ``main.py``), which this module follows.

A frame ``x_t`` is encoded by ``E`` (two stride-2 levels: 1/4 resolution, ``2·nf`` channels) into a latent
that two specific encoders ``E_p``, ``E_r`` map to the inputs of two recurrent cells:

* :class:`PhyCell`, the physical branch: a prediction ``h̃ = h + F(h)`` by a bank of ``k²`` convolution
  filters constrained to approximate the partial derivatives ``∂^i_y ∂^j_x`` (``i, j < k``), followed by a
  Kalman-style correction towards the encoded observation, ``h' = h̃ + K ⊙ (x − h̃)``, with a learnt gain
  ``K``;
* :class:`ConvLSTM`, the residual branch: what the PDE part does not explain.

The next frame is ``D(D_p(h^p) + D_r(h^r))``. The derivative constraint is the moment loss
(:func:`moment_loss`): a ``k x k`` filter applied as a cross-correlation (``F.conv2d``) computes, to leading
order, ``Σ m[i, j] ∂^i_y ∂^j_x f``, where ``m`` is its moment matrix (:func:`moment_matrix`, PDE-Net's and
PhyDNet's ``K2M``); filter ``n = i·k + j`` is pushed to the one-hot moments of ``∂^i_y ∂^j_x``
(:func:`moment_targets`).

Unlike the reference code, the recurrent state is passed explicitly (:class:`PhyDNetState`) rather than kept
on the modules; every convolution starts from LeCun normal weights and zero biases.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

GROUPS = 16  # GroupNorm groups of PhyDNet's encoder and decoder blocks (fewer where the channels are not a multiple)
LEAKY_SLOPE = 0.2  # LeakyReLU slope of PhyDNet's dcgan blocks
DOWNSAMPLING = 4  # FrameEncoder's two stride-2 levels


def moment_matrix(kernels: torch.Tensor) -> torch.Tensor:
    """Moment matrices ``(..., k, k)`` of filters ``(..., k, k)`` (``k`` odd):
    ``m[i, j] = Σ_{u,v} k[u, v] · (u − c)^i / i! · (v − c)^j / j!``, ``c = (k − 1) // 2``, ``u`` the row.

    Applied with ``F.conv2d`` (a cross-correlation), a filter with moments ``m`` computes
    ``Σ m[i, j] ∂^i_y ∂^j_x f`` to leading order (exactly for polynomials of degree < k). Computed in float64;
    returned in the input's dtype.
    """
    if not isinstance(kernels, torch.Tensor) or not kernels.is_floating_point() or kernels.ndim < 2:
        raise ValueError(f"kernels: expected a floating tensor (..., k, k), got {_describe(kernels)}")
    size = kernels.shape[-1]
    if kernels.shape[-2] != size or size % 2 == 0:
        raise ValueError(f"kernels: expected square filters of odd size (..., k, k), got shape {tuple(kernels.shape)}")
    basis = _moment_basis(size).to(kernels.device)
    return torch.einsum("iu,...uv,jv->...ij", basis, kernels.double(), basis).to(kernels.dtype)


@lru_cache
def _moment_basis(size: int) -> torch.Tensor:
    """``(k, k)`` float64: ``M[i, u] = (u − c)^i / i!``, so that ``moment_matrix(K) = M K Mᵀ``."""
    offsets = torch.arange(size, dtype=torch.float64) - (size - 1) // 2
    orders = torch.arange(size)
    factorials = torch.tensor([math.factorial(i) for i in range(size)], dtype=torch.float64)
    return offsets[None, :] ** orders[:, None] / factorials[:, None]


def moment_targets(size: int = 7) -> torch.Tensor:
    """``(size², size, size)``: filter ``n = i·size + j`` has moment 1 at ``(i, j)`` and 0 elsewhere (it is to
    compute ``∂^i_y ∂^j_x``); PhyDNet's ``constraints``."""
    _check_positive_int(size, "size")
    return torch.eye(size * size).reshape(size * size, size, size)


def moment_loss(cell: PhyCell) -> torch.Tensor:
    """Scalar: the MSE between the moment matrices of ``cell.derivatives.weight`` ``(k², C, k, k)`` and
    :func:`moment_targets`, per input channel, averaged over the ``C`` channels (PhyDNet's ``main.py`` sums
    them; the mean keeps the scale independent of the latent width)."""
    weight = cell.derivatives.weight  # (k², C, k, k)
    moments = moment_matrix(weight.transpose(0, 1))  # (C, k², k, k)
    targets = moment_targets(weight.shape[-1]).to(moments)
    return F.mse_loss(moments, targets.expand_as(moments))


class PhyCell(nn.Module):
    """The physical cell: ``forward(x, hidden)`` with the encoded observation ``x`` and the hidden state
    ``hidden``, both ``(B, C, h, w)``, → the next hidden state ``(B, C, h, w)``.

    Prediction ``h̃ = hidden + F(hidden)``, ``F`` = ``derivatives`` (Conv k x k, C → k²) → ``norm``
    (GroupNorm(k, k²)) → ``combine`` (Conv 1x1, k² → C), then correction ``h̃ + K ⊙ (x − h̃)`` with the gain
    ``K = σ(gate([x, hidden]))`` (Conv 3x3, 2C → C). The ``k²`` filters of ``derivatives`` are the ones
    :func:`moment_loss` constrains.
    PhyDNet (``k = 7``) normalises its 49 filters in 7 groups; here ``k`` groups for every ``k``.
    """

    def __init__(self, *, input_dim: int, kernel_size: int = 7):
        super().__init__()
        _check_positive_int(input_dim, "input_dim")
        _check_odd_kernel(kernel_size, "kernel_size")
        filters = kernel_size * kernel_size
        self.derivatives = _lecun(nn.Conv2d(input_dim, filters, kernel_size, padding=kernel_size // 2))
        self.norm = nn.GroupNorm(kernel_size, filters)
        self.combine = _lecun(nn.Conv2d(filters, input_dim, 1))
        self.gate = _lecun(nn.Conv2d(2 * input_dim, input_dim, 3, padding=1))

    def forward(self, x: torch.Tensor, hidden: torch.Tensor) -> torch.Tensor:
        if x.ndim != 4 or x.shape != hidden.shape or x.shape[1] != self.gate.out_channels:
            raise ValueError(f"PhyCell: expected x and hidden (B, {self.gate.out_channels}, h, w) of one shape, "
                             f"got {tuple(x.shape)} and {tuple(hidden.shape)}")
        prediction = hidden + self.combine(self.norm(self.derivatives(hidden)))
        gain = torch.sigmoid(self.gate(torch.cat([x, hidden], dim=1)))
        return prediction + gain * (x - prediction)


class ConvLSTMCell(nn.Module):
    """``forward(x, state)``: ``x`` ``(B, input_dim, h, w)``, ``state`` ``(h, c)`` each
    ``(B, hidden_dim, h, w)`` or ``None`` (zeros) → the new ``(h, c)``.

    One convolution of ``[x, h]`` gives the gates in the order i, f, o, g; ``c' = f ⊙ c + i ⊙ g``,
    ``h' = o ⊙ tanh(c')``.
    """

    def __init__(self, *, input_dim: int, hidden_dim: int, kernel_size: int = 3):
        super().__init__()
        _check_positive_int(input_dim, "input_dim")
        _check_positive_int(hidden_dim, "hidden_dim")
        _check_odd_kernel(kernel_size, "kernel_size")
        self.hidden_dim = hidden_dim
        self.conv = _lecun(nn.Conv2d(input_dim + hidden_dim, 4 * hidden_dim, kernel_size, padding=kernel_size // 2))

    def forward(
        self, x: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        if state is None:
            zeros = x.new_zeros(x.shape[0], self.hidden_dim, *x.shape[-2:])
            state = (zeros, zeros)
        h, c = state
        i, f, o, g = torch.split(self.conv(torch.cat([x, h], dim=1)), self.hidden_dim, dim=1)
        c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
        return torch.sigmoid(o) * torch.tanh(c), c


class ConvLSTM(nn.Module):
    """Stacked :class:`ConvLSTMCell` s, one per entry of ``hidden_dims``, each layer's ``h`` the next one's
    input. ``forward(x, state)``: ``x`` ``(B, input_dim, h, w)``, ``state`` one ``(h, c)`` per layer or
    ``None`` (zeros) → (the top layer's ``h`` ``(B, hidden_dims[-1], h, w)``, the new state)."""

    def __init__(self, *, input_dim: int, hidden_dims: Sequence[int] = (64,), kernel_size: int = 3):
        super().__init__()
        hidden_dims = _check_widths(hidden_dims, "hidden_dims")
        self.cells = nn.ModuleList(
            ConvLSTMCell(input_dim=c_in, hidden_dim=c_out, kernel_size=kernel_size)
            for c_in, c_out in zip([input_dim, *hidden_dims[:-1]], hidden_dims)
        )

    def forward(
        self, x: torch.Tensor, state: list[tuple[torch.Tensor, torch.Tensor]] | None = None
    ) -> tuple[torch.Tensor, list[tuple[torch.Tensor, torch.Tensor]]]:
        if state is not None and len(state) != len(self.cells):
            raise ValueError(f"state: expected one (h, c) per layer ({len(self.cells)}), got {len(state)}")
        new_state = []
        for layer, cell in enumerate(self.cells):
            x, c = cell(x, None if state is None else state[layer])
            new_state.append((x, c))
        return x, new_state


class FrameEncoder(nn.Module):
    """PhyDNet's general encoder ``E``: ``(B, in_channels, H, W)``, ``H`` and ``W`` divisible by 4 →
    ``(B, 2·nf, H/4, W/4)`` (dcgan blocks: stride 2 to ``nf``, stride 1, stride 2 to ``2·nf``)."""

    def __init__(self, *, in_channels: int, nf: int):
        super().__init__()
        _check_positive_int(in_channels, "in_channels")
        _check_positive_int(nf, "nf")
        self.in_channels = in_channels
        self.blocks = nn.Sequential(_conv_block(in_channels, nf, 2), _conv_block(nf, nf, 1), _conv_block(nf, 2 * nf, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim != 4 or x.shape[1] != self.in_channels or x.shape[-2] % DOWNSAMPLING or x.shape[-1] % DOWNSAMPLING:
            raise ValueError(f"x: expected (B, {self.in_channels}, H, W) with H and W divisible by {DOWNSAMPLING}, "
                             f"got shape {tuple(x.shape)}")
        return self.blocks(x)


class FrameDecoder(nn.Module):
    """PhyDNet's general decoder ``D``: ``(B, 2·nf, h, w)`` → ``(B, out_channels, 4h, 4w)``, raw (no output
    activation): transposed dcgan blocks (stride 2 to ``nf``, stride 1), then a stride-2 transposed 3x3
    convolution to ``out_channels``."""

    def __init__(self, *, out_channels: int, nf: int):
        super().__init__()
        _check_positive_int(out_channels, "out_channels")
        _check_positive_int(nf, "nf")
        self.blocks = nn.Sequential(
            _upconv_block(2 * nf, nf, 2),
            _upconv_block(nf, nf, 1),
            _lecun(nn.ConvTranspose2d(nf, out_channels, 3, stride=2, padding=1, output_padding=1)),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.blocks(x)


class LatentEncoder(nn.Module):
    """PhyDNet's ``encoder_specific``: two stride-1 dcgan blocks, ``(B, channels, h, w)`` → the same shape."""

    def __init__(self, *, channels: int):
        super().__init__()
        _check_positive_int(channels, "channels")
        self.blocks = nn.Sequential(_conv_block(channels, channels, 1), _conv_block(channels, channels, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.blocks(x)


class LatentDecoder(nn.Module):
    """PhyDNet's ``decoder_specific``: two stride-1 transposed dcgan blocks, ``(B, channels, h, w)`` → the same
    shape."""

    def __init__(self, *, channels: int):
        super().__init__()
        _check_positive_int(channels, "channels")
        self.blocks = nn.Sequential(_upconv_block(channels, channels, 1), _upconv_block(channels, channels, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.blocks(x)


class PhyDNetState(NamedTuple):
    """The recurrent state of :class:`PhyDNet`: the PhyCell's hidden state ``(B, 2·nf, H/4, W/4)`` and the
    ConvLSTM's ``(h, c)`` per layer; ``None`` for either starts it at zeros (the first step)."""

    physical: torch.Tensor | None = None
    residual: list[tuple[torch.Tensor, torch.Tensor]] | None = None


class PhyDNet(nn.Module):
    """One PhyDNet step: ``forward(x, state)`` with the frame ``x`` ``(B, in_channels, H, W)`` (``H``, ``W``
    divisible by 4) and the state (:class:`PhyDNetState` or ``None``) → (the raw next-frame prediction
    ``(B, out_channels, H, W)``, the new state). The caller applies its output map (e.g. a sigmoid).

    ``nf``: the width of the frame encoder (latents have ``2·nf`` channels at 1/4 resolution; PhyDNet: 32);
    ``kernel_size``: the PhyCell's derivative filters (``k²`` of them; PhyDNet: 7); ``lstm_hidden``: the
    ConvLSTM's layer widths, the last equal to ``2·nf`` (PhyDNet: 128, 128, 64).
    """

    def __init__(
        self,
        *,
        in_channels: int,
        out_channels: int,
        nf: int = 16,
        kernel_size: int = 7,
        lstm_hidden: Sequence[int] = (32,),
    ):
        super().__init__()
        _check_positive_int(nf, "nf")
        latent = 2 * nf
        lstm_hidden = _check_widths(lstm_hidden, "lstm_hidden")
        if lstm_hidden[-1] != latent:
            raise ValueError(f"lstm_hidden: expected the last width to equal 2·nf = {latent}, got {lstm_hidden}")
        self.encoder = FrameEncoder(in_channels=in_channels, nf=nf)
        self.physical_encoder = LatentEncoder(channels=latent)
        self.residual_encoder = LatentEncoder(channels=latent)
        self.phycell = PhyCell(input_dim=latent, kernel_size=kernel_size)
        self.convlstm = ConvLSTM(input_dim=latent, hidden_dims=lstm_hidden)
        self.physical_decoder = LatentDecoder(channels=latent)
        self.residual_decoder = LatentDecoder(channels=latent)
        self.decoder = FrameDecoder(out_channels=out_channels, nf=nf)

    def forward(self, x: torch.Tensor, state: PhyDNetState | None = None) -> tuple[torch.Tensor, PhyDNetState]:
        physical, residual, state = self.encode(x, state)
        return self.decode(physical, residual), state

    def encode(
        self, x: torch.Tensor, state: PhyDNetState | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, PhyDNetState]:
        """``x`` ``(B, in_channels, H, W)`` → (the physical latent ``h^p``, the residual latent ``h^r``, both
        ``(B, 2·nf, H/4, W/4)``, the new state)."""
        if state is None:
            state = PhyDNetState()
        features = self.encoder(x)
        observation = self.physical_encoder(features)
        hidden = torch.zeros_like(observation) if state.physical is None else state.physical
        physical = self.phycell(observation, hidden)
        residual, lstm_state = self.convlstm(self.residual_encoder(features), state.residual)
        return physical, residual, PhyDNetState(physical=physical, residual=lstm_state)

    def decode(self, physical: torch.Tensor, residual: torch.Tensor) -> torch.Tensor:
        """Latents ``(B, 2·nf, h, w)`` → the raw frame ``D(D_p(physical) + D_r(residual))``
        ``(B, out_channels, 4h, 4w)``."""
        return self.decoder(self.physical_decoder(physical) + self.residual_decoder(residual))

    def physics_cells(self) -> list[PhyCell]:
        """The PhyCells whose filters :func:`moment_loss` constrains (one)."""
        return [self.phycell]


def _conv_block(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    """PhyDNet's ``dcgan_conv``: Conv 3x3 (``stride``) → GroupNorm → LeakyReLU(0.2)."""
    return nn.Sequential(
        _lecun(nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1)), _group_norm(c_out), nn.LeakyReLU(LEAKY_SLOPE)
    )


def _upconv_block(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    """PhyDNet's ``dcgan_upconv``: transposed Conv 3x3 (``stride``; doubles the size when 2) → GroupNorm →
    LeakyReLU(0.2)."""
    layer = nn.ConvTranspose2d(c_in, c_out, 3, stride=stride, padding=1, output_padding=stride - 1)
    return nn.Sequential(_lecun(layer), _group_norm(c_out), nn.LeakyReLU(LEAKY_SLOPE))


def _group_norm(channels: int) -> nn.GroupNorm:
    """PhyDNet's GroupNorm(16, ·); gcd(16, channels) groups where ``channels`` is not a multiple of 16."""
    return nn.GroupNorm(math.gcd(GROUPS, channels), channels)


def _lecun(layer: nn.Conv2d | nn.ConvTranspose2d) -> nn.Conv2d | nn.ConvTranspose2d:
    """``layer`` with LeCun normal weights (std 1/sqrt(fan_in), as torch counts it) and zero bias."""
    nn.init.kaiming_normal_(layer.weight, nonlinearity="linear")
    if layer.bias is not None:
        nn.init.zeros_(layer.bias)
    return layer


def _check_positive_int(value, name: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name}: expected a positive integer, got {value!r}")


def _check_odd_kernel(value, name: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1 or value % 2 == 0:
        raise ValueError(f"{name}: expected a positive odd integer, got {value!r}")


def _check_widths(widths, name: str) -> tuple[int, ...]:
    """``widths`` as a non-empty tuple of positive integers."""
    if isinstance(widths, (str, bytes)) or not isinstance(widths, Sequence) or not widths:
        raise ValueError(f"{name}: expected a non-empty sequence of positive integers, got {widths!r}")
    for width in widths:
        _check_positive_int(width, name)
    return tuple(widths)


def _describe(value) -> str:
    return f"{value.dtype} of shape {tuple(value.shape)}" if isinstance(value, torch.Tensor) else type(value).__name__

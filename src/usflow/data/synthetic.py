"""Synthetic-warp pairs: unlabelled frames warped by random smooth deformations with a known flow.

The thesis starts U-RAFT from RAFT weights trained on synthetic optical-flow data (FlyingChairs →
KITTI). Those weights cannot be downloaded here, and ultrasound speckle is far from them anyway, so
usflow offers the same idea on the user's own frames: take any frame (no label, no ground truth),
draw a random smooth deformation ``u``, and make the pair ``(reference = frame, deformed =
warp(frame, u))`` whose flow is ``u`` by construction. A network pre-trained on such pairs
(``experiment=uraft_pretrain data=synthetic_warps``) is then fine-tuned by the unsupervised U-RAFT losses on the real pairs
(``experiment=uraft_finetune model.net.pretrained=CKPT``). On the phantom default it learnt the synthetic
task but did not transfer within a CPU budget (docs/registration.md, "What was tried").

The random deformation (:func:`random_smooth_flow`, displacements in px) is the sum of

* an affine part about the image centre: scales ``1 ± scale_x`` (columns) and ``1 ± scale_y`` (rows),
  rotation ``± rotation_deg``, translation ``± translation_px`` (probe compression is close to a
  vertical scale: at 22 N the phantom's deepest rows come from 40–50 px further down);
* a smooth random field: ``N(0, field_px²)`` displacements on a ``grid × grid`` lattice, bicubic-upsampled;
* ``n_bumps`` local radial contractions / expansions (Gaussian, radius 8–40 px, ``± bump_px``): a
  collapsing or re-filling vessel;

all scaled by one factor ``√U(0, 1)`` (large displacements, like the 15–45 px of 10–22 N, are the
common case; small ones still occur), and halved until the field does not fold (Jacobian determinant
> 0.2 everywhere).

Photometric changes between the two images, because real pairs never match exactly: speckle
decorrelates as scatterers move relative to the beam (on the phantom, even the true flow leaves a
normalised cross-correlation of only 0.8 at 4 N, 0.6 at 10 N and 0.5 at 22 N). ``decorrelation``: the
deformed image is multiplied by ``1 + a·n``, ``n`` a unit-variance speckle-sized noise field (Gaussian
σ 1.5 px lateral, 0.8 px axial), ``a ~ U(0, decorrelation)``; speckle is multiplicative, so dark
lumens and shadows stay dark (``a`` = 0.5 brings the correlation down to ≈ 0.55). ``noise``: a gain,
a mild blur of the deformed image and independent Gaussian noise on both.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from usflow.data.datasets import check_crop_size, crop_item
from usflow.data.format import SequenceInfo
from usflow.flow import flow_to_torch, jacobian_determinant, source_inside, warp


@dataclass(frozen=True)
class WarpDistribution:
    """Ranges of the random deformation (see the module docstring); lengths in px of the full frame."""

    scale_x: float = 0.15
    scale_y: float = 0.35
    rotation_deg: float = 4.0
    translation_px: float = 25.0
    field_px: float = 8.0
    grid: int = 4
    n_bumps: int = 2
    bump_px: float = 10.0
    decorrelation: float = 0.5
    noise: float = 0.03

    def __post_init__(self):
        for name in ("scale_x", "scale_y", "rotation_deg", "translation_px", "field_px", "bump_px", "decorrelation", "noise"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: expected >= 0, got {getattr(self, name)}")
        if self.grid < 2:
            raise ValueError(f"grid: expected >= 2 control points per side, got {self.grid}")
        if self.n_bumps < 0:
            raise ValueError(f"n_bumps: expected >= 0, got {self.n_bumps}")


def random_smooth_flow(height: int, width: int, rng: np.random.Generator, spec: WarpDistribution = WarpDistribution()) -> np.ndarray:
    """A random non-folding smooth displacement field ``(H, W, 2)`` float32 (project convention)."""
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
    centred = np.stack([xs - (width - 1) / 2, ys - (height - 1) / 2], axis=-1)
    angle = np.deg2rad(rng.uniform(-spec.rotation_deg, spec.rotation_deg))
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    matrix = rotation @ np.diag(1.0 + rng.uniform([-spec.scale_x, -spec.scale_y], [spec.scale_x, spec.scale_y]))
    flow = centred @ (matrix - np.eye(2)).T.astype(np.float32) + rng.uniform(-spec.translation_px, spec.translation_px, size=2)
    coarse = rng.normal(0.0, spec.field_px, size=(spec.grid, spec.grid, 2)).astype(np.float32)
    flow = flow + cv2.resize(coarse, (width, height), interpolation=cv2.INTER_CUBIC)
    for _ in range(spec.n_bumps):
        centre = rng.uniform([0, 0], [width, height])
        radius = rng.uniform(8.0, 40.0)
        offset = np.stack([xs, ys], axis=-1) - centre
        weight = np.exp(-(offset**2).sum(-1) / (2 * radius**2))[..., None]
        flow = flow + rng.uniform(-spec.bump_px, spec.bump_px) * offset / radius * weight
    flow = (flow * np.sqrt(rng.uniform(0.0, 1.0))).astype(np.float32)
    while jacobian_determinant(flow).min() <= 0.2:
        flow *= 0.5
    return flow


class SyntheticWarpDataset(Dataset):
    """``length`` random synthetic-warp pairs drawn from every frame of ``sequences`` (images only).

    Each item: ``reference``, ``deformed`` ``(1, S, S)`` float32 in [0, 1], ``flow`` ``(2, S, S)``
    (``deformed(x) ≈ reference(x + flow(x))`` exactly, before the photometric changes) and ``valid``
    ``(S, S)`` bool (the true source lies inside the full frame); ``S`` = ``crop_size`` (a random window
    of the warped full frame) or the frame size. Item ``i`` is random but reproducible from
    ``(seed, i)``; ``length`` is the epoch (make it larger than a run's steps × batch for no repeats).
    """

    def __init__(
        self,
        sequences: list[SequenceInfo],
        *,
        length: int = 20000,
        crop_size: int | None = None,
        distribution: WarpDistribution = WarpDistribution(),
        seed: int = 0,
    ):
        self.frames = [(s, i) for s, seq in enumerate(sequences) for i in range(len(seq))]
        if not self.frames:
            raise ValueError("synthetic warps need at least one frame (the split is empty)")
        if length < 1:
            raise ValueError(f"length: expected >= 1 pairs per epoch, got {length}")
        if crop_size is not None:
            check_crop_size(crop_size, sequences[0].load_image(0).shape)
        self.sequences = sequences
        self.length = length
        self.crop_size = crop_size
        self.distribution = distribution
        self.seed = seed

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int) -> dict:
        rng = np.random.default_rng([self.seed, index])
        s, i = self.frames[int(rng.integers(len(self.frames)))]
        reference = self.sequences[s].load_image(i)
        h, w = reference.shape
        flow = random_smooth_flow(h, w, rng, self.distribution)
        deformed = decorrelate_speckle(warp(reference, flow), rng, self.distribution.decorrelation)
        deformed = _photometric(deformed, rng, self.distribution.noise)
        reference = _photometric(reference, rng, self.distribution.noise, blur=False)
        item = pair_tensors(reference, deformed, flow)
        if self.crop_size:
            top, left = (int(rng.integers(0, n - self.crop_size + 1)) for n in (h, w))
            item = crop_item(item, top, left, self.crop_size)
        return item


def random_ellipse(height: int, width: int, rng: np.random.Generator, semi_axes: tuple[float, float]) -> np.ndarray:
    """``(height, width)`` bool: inside an ellipse centred anywhere in the image, axis-aligned, its semi-axes each a
    fraction ``U(*semi_axes)`` of the image's side along it."""
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float64)
    cy, cx = rng.uniform(0, 1, size=2) * (height, width)
    ry, rx = rng.uniform(*semi_axes, size=2) * (height, width)
    return ((ys - cy) / ry) ** 2 + ((xs - cx) / rx) ** 2 < 1


def pair_tensors(reference: np.ndarray, deformed: np.ndarray, flow: np.ndarray, valid: np.ndarray | None = None) -> dict:
    """A pair with a known flow as a training item: ``reference``, ``deformed`` ``(H, W)`` → ``(1, H, W)``
    tensors, ``flow`` ``(H, W, 2)`` → ``(2, H, W)``, ``valid`` ``(H, W)`` bool (``None``: the pixels whose source
    ``x + flow(x)`` lies inside the image)."""
    return {
        "reference": torch.from_numpy(reference)[None],
        "deformed": torch.from_numpy(deformed)[None],
        "flow": flow_to_torch(flow),
        "valid": torch.from_numpy(source_inside(flow) if valid is None else valid),
    }


def decorrelate_speckle(image: np.ndarray, rng: np.random.Generator, amplitude: float) -> np.ndarray:
    """``image · max(0, 1 + a·n)``: a partial re-draw of the speckle, ``a ~ U(0, amplitude)`` (module docstring)."""
    if amplitude == 0:
        return image
    n = cv2.GaussianBlur(rng.standard_normal(image.shape).astype(np.float32), (0, 0), sigmaX=1.5, sigmaY=0.8)
    n /= max(float(n.std()), 1e-6)
    return (image * np.clip(1.0 + rng.uniform(0.0, amplitude) * n, 0.0, None)).astype(np.float32)


def _photometric(image: np.ndarray, rng: np.random.Generator, noise: float, *, blur: bool = True) -> np.ndarray:
    """Gain, optional mild blur and Gaussian noise of std ``noise``, clipped to [0, 1]."""
    out = image * rng.uniform(1.0 - 2 * noise, 1.0 + 2 * noise)
    if blur and noise > 0:
        out = cv2.GaussianBlur(out, (0, 0), rng.uniform(0.3, 1.0))
    out = out + rng.normal(0.0, noise, size=image.shape)
    return np.clip(out, 0.0, 1.0).astype(np.float32)

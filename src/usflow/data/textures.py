"""Generated ultrasound-like textures: images for pre-training that are not the phantom's physics.

The thesis starts U-RAFT from RAFT weights trained on synthetic optical-flow data (FlyingChairs → KITTI); they
cannot be downloaded here. Pre-training on warps of the phantom's own frames teaches the phantom's look, and
a network trained on one anatomy learns its typical motion (docs/registration.md). These images share only
what every B-mode image has: fully developed speckle (a complex Gaussian scatterer field blurred by a
band-pass point-spread function, then envelope-detected and log-compressed) over a random echogenicity map.
Nothing here comes from :mod:`usflow.sim` — no anatomy, no beam model, no compression mechanics — so a
network that learns to register them has to read speckle and edges, not recognise a scene.

The echogenicity map (linear amplitude scale) is the product of

* a smooth log-normal background (Gaussian-filtered noise, σ of a sixth to a third of the side);
* 1–6 layers: boundaries ``y = a + b·x + c·sin(2π x / period + φ)`` with their own level each;
* 0–4 ellipses, dark (a lumen, ×0.02–0.3) or bright (an inclusion, ×1.5–4);
* 0–3 specular lines (thin bright curves), each with probability ½ casting an acoustic shadow below;
* with probability ``fluid_probability`` (0 unless asked), one large anechoic region — fluid, as a bladder, a
  cyst or a vessel in long axis fills a good part of a clinical frame — an ellipse with semi-axes of 15–50 %
  of the side at ×0.003–0.03, where the image holds little but noise and motion can only be inferred from
  the tissue around it;

and the speckle is drawn at that amplitude, blurred by a random PSF (axial σ 0.5–1.5 px modulated at
0.1–0.35 cycles/px, lateral σ 0.7–2.5 px), attenuated with depth, log-compressed over a random dynamic range
(35–65 dB) and scaled to [0, 1].
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import gaussian_filter
from scipy.signal import fftconvolve
from torch.utils.data import Dataset

from usflow.data.known_motion import FLUID_SEMI_AXES, KnownMotion, as_known_motion, known_motion_pair
from usflow.data.synthetic import WarpDistribution, pair_tensors, random_ellipse

# the motion of pre-training pairs (px of a 160 px texture): identical frames and sub-pixel shifts as often
# as the known-answer checks ask, smooth warps from sub-pixel to about 30 px for the rest
PRETRAINING_MOTION = KnownMotion(
    p_zero=0.15, p_shift=0.2, shift_px=4.0, noise=0.02,
    warps=WarpDistribution(scale_x=0.1, scale_y=0.3, rotation_deg=4.0, translation_px=10.0, field_px=5.0, grid=4,
                           n_bumps=2, bump_px=8.0, decorrelation=0.4, noise=0.0),
)


def random_ultrasound_texture(size: int, rng: np.random.Generator, *, fluid_probability: float = 0.0) -> np.ndarray:
    """One generated B-mode-like image ``(size, size)`` float32 in [0, 1] (module docstring)."""
    if size < 16:
        raise ValueError(f"size: expected at least 16 px, got {size}")
    _check_fluid_probability(fluid_probability)
    amplitude = _echogenicity(size, rng)
    if fluid_probability > 0 and rng.uniform() < fluid_probability:  # no draw at 0: earlier textures unchanged
        amplitude = amplitude * _fluid_region(size, rng)
    scatterers = (rng.standard_normal((size, size)) + 1j * rng.standard_normal((size, size))) * amplitude
    envelope = np.abs(fftconvolve(scatterers, _point_spread(rng), mode="same"))
    depth = np.arange(size, dtype=np.float64)[:, None] / size
    envelope *= np.exp(-rng.uniform(0.0, 1.5) * depth)
    decibels = 20.0 * np.log10(envelope / envelope.max() + 1e-6)
    dynamic_range = rng.uniform(35.0, 65.0)
    return np.clip(1.0 + decibels / dynamic_range, 0.0, 1.0).astype(np.float32)


def _echogenicity(size: int, rng: np.random.Generator) -> np.ndarray:
    """Random echogenicity map ``(size, size)``, linear amplitude (module docstring)."""
    ys, xs = np.mgrid[0:size, 0:size].astype(np.float64)
    background = gaussian_filter(rng.standard_normal((size, size)), sigma=size * rng.uniform(1 / 6, 1 / 3))
    amplitude = np.exp(0.6 * background / max(background.std(), 1e-9))
    boundaries = np.sort(rng.uniform(0, size, size=int(rng.integers(0, 6))))
    for top in boundaries:
        slope = rng.uniform(-0.3, 0.3)
        wave = rng.uniform(0, 0.08 * size) * np.sin(2 * np.pi * xs / rng.uniform(0.5, 2.0) / size + rng.uniform(0, 2 * np.pi))
        below = ys > top + slope * (xs - size / 2) + wave
        amplitude = np.where(below, amplitude * rng.lognormal(0.0, 0.6), amplitude)
    for _ in range(int(rng.integers(0, 5))):
        cy, cx = rng.uniform(0, size, size=2)
        ry, rx = rng.uniform(0.03, 0.2, size=2) * size
        inside = ((ys - cy) / ry) ** 2 + ((xs - cx) / rx) ** 2 < 1
        level = rng.uniform(0.02, 0.3) if rng.uniform() < 0.6 else rng.uniform(1.5, 4.0)
        amplitude = np.where(inside, amplitude * level, amplitude)
    for _ in range(int(rng.integers(0, 4))):
        depth, slope, curve = rng.uniform(0.1, 0.9) * size, rng.uniform(-0.4, 0.4), rng.uniform(-2, 2) / size
        left, right = np.sort(rng.uniform(0, size, size=2))
        centre = depth + slope * (xs - size / 2) + curve * (xs - size / 2) ** 2
        across = (xs >= left) & (xs <= right)
        amplitude = amplitude * (1 + rng.uniform(3, 12) * np.exp(-((ys - centre) ** 2) / 1.0) * across)
        if rng.uniform() < 0.5:
            amplitude = np.where(across & (ys > centre + 1.5), amplitude * rng.uniform(0.05, 0.4), amplitude)
    return amplitude


def _check_fluid_probability(fluid_probability: float) -> None:
    if not 0.0 <= fluid_probability <= 1.0:
        raise ValueError(f"fluid_probability: expected a probability in [0, 1], got {fluid_probability}")


def _fluid_region(size: int, rng: np.random.Generator) -> np.ndarray:
    """Echogenicity factor ``(size, size)``: 1, and ×0.003–0.03 inside one large random ellipse (anechoic fluid)."""
    return np.where(random_ellipse(size, size, rng, FLUID_SEMI_AXES), rng.uniform(0.003, 0.03), 1.0)


def _point_spread(rng: np.random.Generator) -> np.ndarray:
    """A complex analytic point-spread function: Gaussian envelope, axial carrier (module docstring)."""
    axial, lateral = rng.uniform(0.5, 1.5), rng.uniform(0.7, 2.5)
    frequency = rng.uniform(0.1, 0.35)
    half_y, half_x = int(np.ceil(3 * axial)), int(np.ceil(3 * lateral))
    y, x = np.mgrid[-half_y : half_y + 1, -half_x : half_x + 1].astype(np.float64)
    return np.exp(-0.5 * ((y / axial) ** 2 + (x / lateral) ** 2)) * np.exp(2j * np.pi * frequency * y)


def photometric_jitter(image: np.ndarray, rng: np.random.Generator, strength: float) -> np.ndarray:
    """Gamma ``exp(±strength)``, gain ``1 ± strength`` and offset ``± strength / 4`` drawn independently,
    clipped to [0, 1]: two frames of one scan never share exposure exactly. ``image`` ``(H, W)`` in [0, 1]."""
    if strength == 0:
        return image
    gamma = np.exp(rng.uniform(-strength, strength))
    out = np.clip(image, 0.0, 1.0) ** gamma * rng.uniform(1 - strength, 1 + strength) + rng.uniform(-strength, strength) / 4
    return np.clip(out, 0.0, 1.0).astype(np.float32)


class TextureMotionDataset(Dataset):
    """``length`` known-motion pairs on generated textures: each item a texture of ``size + 2·margin`` px,
    a copy moved by a flow drawn by :func:`usflow.data.known_motion.known_motion_pair` with ``motion``
    (zero, a shift, or a smooth warp; independent noise on each image), both jittered photometrically
    (:func:`photometric_jitter`, ``jitter``), cropped to the central ``size`` px: the margin supplies what
    moves into the crop, ``valid`` marks the pixels whose source lies inside the crop. ``fluid_probability``:
    how often a texture has a large anechoic region (:func:`random_ultrasound_texture`).

    Items as :class:`usflow.data.synthetic.SyntheticWarpDataset`'s: ``reference``, ``deformed`` ``(1, S, S)``
    float32, ``flow`` ``(2, S, S)`` (``deformed(x) ≈ reference(x + flow(x))``) and ``valid`` ``(S, S)`` bool.
    Item ``i`` is reproducible from ``(seed, i)``.
    """

    def __init__(self, *, length: int = 20000, size: int = 128, margin: int = 16, motion: KnownMotion = PRETRAINING_MOTION,
                 jitter: float = 0.15, fluid_probability: float = 0.0, seed: int = 0):
        if length < 1:
            raise ValueError(f"length: expected >= 1 pairs per epoch, got {length}")
        if size < 16 or margin < 0:
            raise ValueError(f"size, margin: expected >= 16 and >= 0 px, got {size}, {margin}")
        if jitter < 0:
            raise ValueError(f"jitter: expected >= 0, got {jitter}")
        _check_fluid_probability(fluid_probability)
        self.length, self.size, self.margin, self.motion, self.jitter, self.seed = length, size, margin, motion, jitter, seed
        self.fluid_probability = fluid_probability

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int) -> dict:
        rng = np.random.default_rng([self.seed, index])
        texture = random_ultrasound_texture(self.size + 2 * self.margin, rng, fluid_probability=self.fluid_probability)
        pair = known_motion_pair(texture, rng, self.motion)
        inner = slice(self.margin, self.margin + self.size)
        reference, deformed = (photometric_jitter(pair[k][inner, inner], rng, self.jitter) for k in ("reference", "deformed"))
        return pair_tensors(reference, deformed, np.ascontiguousarray(pair["flow"][inner, inner]))


class WithTexturePairs(Dataset):
    """``dataset``'s items, each with a known-motion pair of a generated texture under the known-motion keys
    (:data:`usflow.data.known_motion.KEYS`) in place of one made from the item's own crop: the pre-training
    task rehearsed while fine-tuning on one kind of anatomy. The texture pair is drawn from ``textures`` at a
    random index from torch's generator (a seeded run draws the same pairs)."""

    def __init__(self, dataset: Dataset, textures: TextureMotionDataset):
        self.dataset = dataset
        self.textures = textures

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index: int) -> dict:
        item = dict(self.dataset[index])
        pair = self.textures[int(torch.randint(0, len(self.textures), ()))]
        item.update(as_known_motion(pair))
        return item

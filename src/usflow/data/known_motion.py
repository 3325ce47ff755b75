"""Known-motion pairs for self-supervision: a training image and a copy of it moved by a flow drawn here.

A network trained only by photometric losses on compressions that look alike at every location can learn
the compression's typical shape instead of reading the motion from the images (a template): it then reports
motion between two identical frames. Each training item therefore gets a second pair made from its own
reference image alone:

* ``known_reference``: the image with independent noise;
* ``known_deformed``: the image moved by a flow ``v`` (``deformed(x) = image(x + v(x))``), with other noise;
* ``known_flow`` ``(2, S, S)`` = ``v`` and ``known_valid`` ``(S, S)`` (``v``'s source lies inside the image).

``v`` is zero (probability ``p_zero``: two noisy copies of one frame), a constant sub-pixel shift
(``p_shift``, each axis uniform in ±``shift_px``), or else a random smooth deformation
(:func:`usflow.data.synthetic.random_smooth_flow` with ``warps``, its speckle partly re-drawn). With probability
``p_fluid`` (0 unless asked) the image first gets one large anechoic region (:func:`with_fluid_region`): clinical
frames often hold fluid (bladder, cysts, vessels in long axis) where the two images share nothing but independent
noise, so ``v`` there can only come from the tissue around it — and is zero between two copies of a frame.
With ``zoom_max`` above 1 the image is first magnified by a factor uniform in [1, ``zoom_max``] and cropped back to
its size (:func:`magnified`): the same tissue as a scanner whose speckle spans more pixels would show it, ``v`` in the
magnified image's pixels.
``v`` is known by construction — it is not the simulator's ground truth, and the same pairs can be made from real scans. The
loss (:class:`usflow.losses.registration.UnsupervisedRegistrationLoss`, ``known_motion_weight``) asks the network
for ``v``: a flow that depends on what moved, not on the anatomy.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np
import torch
from scipy.ndimage import gaussian_filter
from torch.utils.data import Dataset

from usflow.data.synthetic import (WarpDistribution, decorrelate_speckle, pair_tensors, random_ellipse,
                                   random_smooth_flow)
from usflow.flow import source_inside, warp

FLUID_SEMI_AXES = (0.15, 0.5)  # a fluid region's semi-axes, fractions of the image's sides
KEYS = ("known_reference", "known_deformed", "known_flow", "known_valid")

# small smooth deformations of a training crop: the photometric loss covers the large compressions
SMALL_WARPS = WarpDistribution(scale_x=0.05, scale_y=0.1, rotation_deg=2.0, translation_px=6.0, field_px=3.0,
                               grid=4, n_bumps=1, bump_px=4.0, decorrelation=0.2, noise=0.0)


@dataclass(frozen=True)
class KnownMotion:
    """How the known motion ``v`` is drawn (module docstring); ``noise``: the largest std of the independent
    Gaussian noise added to each image, in [0, 1] grey units (0.01 ≈ 2.5 of 255 levels); ``warps``: a
    :class:`WarpDistribution`, or a dict of the settings that differ from :data:`SMALL_WARPS`; ``p_fluid``: how
    often the image gets a large anechoic region before it is moved (:func:`with_fluid_region`); ``zoom_max``: the
    largest magnification of the image before it is moved (:func:`magnified`; 1: none)."""

    p_zero: float = 0.25
    p_shift: float = 0.25
    shift_px: float = 4.0
    noise: float = 0.01
    warps: WarpDistribution = field(default_factory=lambda: SMALL_WARPS)
    p_fluid: float = 0.0
    zoom_max: float = 1.0

    def __post_init__(self):
        if min(self.p_zero, self.p_shift) < 0 or self.p_zero + self.p_shift > 1:
            raise ValueError(f"p_zero, p_shift: expected probabilities summing to <= 1, got {self.p_zero}, {self.p_shift}")
        if not 0.0 <= self.p_fluid <= 1.0:
            raise ValueError(f"p_fluid: expected a probability in [0, 1], got {self.p_fluid}")
        if not 1.0 <= self.zoom_max <= 4.0:
            raise ValueError(f"zoom_max: expected a magnification from 1 (none) to 4, got {self.zoom_max}")
        if self.shift_px < 0 or self.noise < 0:
            raise ValueError(f"shift_px, noise: expected >= 0, got {self.shift_px}, {self.noise}")
        if isinstance(self.warps, dict):  # settings given in a config change SMALL_WARPS, the rest stay
            object.__setattr__(self, "warps", replace(SMALL_WARPS, **self.warps))


def known_motion_pair(image: np.ndarray, rng: np.random.Generator, motion: KnownMotion = KnownMotion()) -> dict[str, np.ndarray]:
    """One pair from an ``(H, W)`` float image in [0, 1]: ``reference``, ``deformed`` ``(H, W)``, ``flow``
    ``(H, W, 2)`` (``v``, project convention) and ``valid`` ``(H, W)`` bool."""
    h, w = image.shape
    if motion.zoom_max > 1:  # no draw at 1: earlier pairs unchanged
        image = magnified(image, rng, rng.uniform(1.0, motion.zoom_max))
    if motion.p_fluid > 0 and rng.uniform() < motion.p_fluid:  # no draw at 0: earlier pairs unchanged
        image = with_fluid_region(image, rng)
    draw = rng.uniform()
    if draw < motion.p_zero:
        flow = np.zeros((h, w, 2), np.float32)
    elif draw < motion.p_zero + motion.p_shift:
        flow = np.broadcast_to(rng.uniform(-motion.shift_px, motion.shift_px, size=2), (h, w, 2)).astype(np.float32)
    else:
        flow = random_smooth_flow(h, w, rng, motion.warps)
    deformed = image.astype(np.float32)  # zero motion: the very same image
    if flow.any():
        deformed = decorrelate_speckle(warp(deformed, flow), rng, motion.warps.decorrelation)

    def noisy(a: np.ndarray) -> np.ndarray:
        return np.clip(a + rng.normal(0.0, rng.uniform(0.0, motion.noise), size=a.shape), 0.0, 1.0).astype(np.float32)

    return {"reference": noisy(image), "deformed": noisy(deformed), "flow": flow, "valid": source_inside(flow)}


def magnified(image: np.ndarray, rng: np.random.Generator, factor: float) -> np.ndarray:
    """A random ``(H, W)`` window of ``image`` ``(H, W)`` in [0, 1] magnified ``factor`` (>= 1) times (bicubic,
    clipped to [0, 1])."""
    h, w = image.shape
    big = cv2.resize(image.astype(np.float32), (max(w, round(w * factor)), max(h, round(h * factor))), interpolation=cv2.INTER_CUBIC)
    top, left = (int(rng.integers(0, n - m + 1)) for n, m in zip(big.shape, (h, w)))
    return np.clip(big[top:top + h, left:left + w], 0.0, 1.0)


def with_fluid_region(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``image`` ``(H, W)`` in [0, 1] (log-compressed B-mode) with one large random ellipse made anechoic: its
    grey levels lowered by ``U(0.5, 1)`` (30–65 dB of a 60 dB display), clipped at 0, the edge blurred by the
    point-spread function's scale (σ 1.5 px). Speckle brighter than the drop stays faintly visible inside."""
    h, w = image.shape
    region = gaussian_filter(random_ellipse(h, w, rng, FLUID_SEMI_AXES).astype(np.float32), 1.5)
    return np.clip(image - rng.uniform(0.5, 1.0) * region, 0.0, 1.0).astype(np.float32)


class KnownMotionDataset(Dataset):
    """``dataset``'s items, each with a known-motion pair made from its ``reference`` (:data:`KEYS`; module
    docstring) or, with probability ``image_probability``, from a crop of other scanner images ``images``
    (:class:`usflow.data.image_crops.ImageCrops`, the item's crop size). Random from torch's generator, so a seeded
    training run draws the same pairs."""

    def __init__(self, dataset: Dataset, motion: KnownMotion = KnownMotion(), *, images=None, image_probability: float = 0.0):
        if not 0.0 <= image_probability <= 1.0 or (image_probability > 0 and images is None):
            raise ValueError(f"image_probability: expected a probability in [0, 1] (above 0 only with images), got {image_probability}")
        self.dataset = dataset
        self.motion = motion
        self.images, self.image_probability = images, image_probability

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index: int) -> dict:
        item = dict(self.dataset[index])
        rng = np.random.default_rng(int(torch.randint(0, 2**62, ())))
        image = item["reference"][0].numpy()
        if self.image_probability > 0 and rng.uniform() < self.image_probability:  # no draw at 0: pairs unchanged
            image = self.images.draw(rng)
        pair = known_motion_pair(image, rng, self.motion)
        item.update(as_known_motion(pair_tensors(pair["reference"], pair["deformed"], pair["flow"], pair["valid"])))
        return item


def as_known_motion(pair: dict) -> dict:
    """A training pair's ``reference``, ``deformed``, ``flow``, ``valid`` under the known-motion keys (:data:`KEYS`)."""
    return {key: pair[key.removeprefix("known_")] for key in KEYS}

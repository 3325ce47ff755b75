"""Registration checks whose answer is known on any image, real scans included.

From one frame: two identical copies (the answer is zero motion), two copies with independent noise (zero),
a copy shifted by a constant sub-pixel vector, and a copy moved by a smooth warp. A network that reports
motion between identical frames has learnt a typical motion (a template), not registration. Unlike flow
error, these checks need no ground truth from the scanner, so they can be run on real data and used to
choose between networks.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.ndimage import gaussian_filter

from usflow.flow import flow_to_numpy, source_inside, warp

CHECKS = ("identical_px", "noisy_copies_px", "shift_error_px", "warp_error_px")
AXES = {"lateral": 0, "axial": 1}  # flow component of each image axis: x (columns), y (rows, depth)
# anechoic pixels: the frame blurred by this many px (speckle's dark grains are not fluid) is below this grey
ANECHOIC_SIGMA_PX = 3.0
ANECHOIC_BELOW = 0.05


def smooth_warp(shape: tuple[int, int], rng: np.random.Generator, max_px: float) -> np.ndarray:
    """A smooth random displacement field ``(H, W, 2)`` float32 whose largest |component| is ``max_px``
    (independent Gaussian noise per channel, blurred by a sixth of the image side)."""
    h, w = shape
    field = gaussian_filter(rng.standard_normal((h, w, 2)), sigma=(h / 6, w / 6, 0))
    return (field / np.abs(field).max() * max_px).astype(np.float32)


@torch.no_grad()
def known_motion_checks(
    registrar,
    image: np.ndarray,
    *,
    noise_grey: float = 2.0,
    shift_px: tuple[float, float] = (2.0, -1.0),
    warp_px: float = 4.0,
    margin: int = 8,
    seed: int = 0,
) -> dict[str, float]:
    """Mean errors in px of ``registrar`` (``(deformed, reference)`` ``(1, 1, H, W)`` → ``(1, 2, H, W)``) on
    pairs made from ``image`` ``(H, W)`` (uint8, or float in [0, 1]):

    * ``identical_px``: mean |u| between two identical copies;
    * ``noisy_copies_px``: mean |u| between two copies with independent Gaussian noise of ``noise_grey``
      grey levels (of 255);
    * ``shift_error_px``: mean |u − s| for a copy moved by the constant ``shift_px`` = (dx, dy);
    * ``warp_error_px``: mean |u − v| for a copy moved by a smooth warp ``v`` of at most ``warp_px``.

    Errors are averaged over pixels ``margin`` px inside the image whose moved source lies inside it.
    """
    reference = _unit_frame(image)
    rng = np.random.default_rng(seed)
    inner = _inner(reference.shape, margin)

    def noisy(a: np.ndarray) -> np.ndarray:
        return a + rng.normal(0.0, noise_grey / 255.0, a.shape).astype(np.float32)

    zero = np.zeros((*reference.shape, 2), np.float32)
    shift = _constant(reference.shape, shift_px)
    smooth = smooth_warp(reference.shape, rng, warp_px)
    flows = {  # each check's flow, and the truth it is measured against
        "identical_px": (_registered(registrar, reference, reference), zero),
        "noisy_copies_px": (_registered(registrar, noisy(reference), noisy(reference)), zero),
        "shift_error_px": (_registered(registrar, warp(reference, shift), reference), shift),
        "warp_error_px": (_registered(registrar, warp(reference, smooth), reference), smooth),
    }
    return {name: _mean_error(flow, truth, inner) for name, (flow, truth) in flows.items()}


@torch.no_grad()
def own_start_errors(registrar, image: np.ndarray, *, passes: int = 12, warp_px: float = 4.0, margin: int = 8,
                     seed: int = 0) -> list[float]:
    """Mean errors |u − v| in px of ``passes`` registrations of one pair: a copy of ``image`` ``(H, W)`` moved by a
    smooth warp ``v`` of at most ``warp_px`` (:func:`smooth_warp`, from ``seed``) and ``image``; the first pass
    from zero flow, each next one started from the previous pass's flow (``registrar(deformed, reference,
    flow_init=...)``, ``(1, 2, H, W)``).

    A registrar that matches the images returns its answer when given it as its start, and the errors stay flat;
    one that moves its answer a little each time drifts along a video, whose frames each start from the previous
    frame's flow (:class:`usflow.streaming.StreamingRegistrar`). Pixels ``margin`` px inside the image whose
    source lies inside it."""
    if passes < 1:
        raise ValueError(f"passes: expected at least 1, got {passes}")
    reference = _unit_frame(image)
    truth = smooth_warp(reference.shape, np.random.default_rng(seed), warp_px)
    inner = _inner(reference.shape, margin)
    deformed, fixed = _batch(warp(reference, truth)), _batch(reference)
    flows = [registrar(deformed, fixed)]
    for _ in range(passes - 1):
        flows.append(registrar(deformed, fixed, flow_init=flows[-1]))
    return [_mean_error(flow_to_numpy(flow[0]), truth, inner) for flow in flows]


@torch.no_grad()
def shift_error_parts(registrar, image: np.ndarray, *, shift_px: tuple[float, float] = (2.0, -1.0),
                      margin: int = 8) -> dict[str, float]:
    """The parts of :func:`known_motion_checks`' ``shift_error_px`` for a copy of ``image`` ``(H, W)`` moved by
    the constant ``shift_px`` = (dx, dy), over the same pixels:

    * ``bias_px``: |median flow − shift| — the shift misread as a whole (a dead zone shrinks it towards zero);
    * ``spread_px``: mean |u − median flow| — how far the flow strays from being constant, where the truth is;
    * ``spread_follows_identical``: the correlation (each component about its mean; NaN if either is constant)
      of that departure ``u − median`` with the flow the registrar reports between two identical copies of
      ``image``: near 1, the flow strays in the pattern it invents without motion (a template); near 0, noise.

    The shift error is at most ``bias_px + spread_px`` (triangle inequality): the larger part says which to fix."""
    reference = _unit_frame(image)
    flow, keep = _shifted_flow(registrar, reference, shift_px, margin)
    median = np.median(flow, axis=0)
    departure = flow - median
    invented = _registered(registrar, reference, reference)[keep]
    departure_c, invented_c = departure - departure.mean(axis=0), invented - invented.mean(axis=0)  # per component
    norms = np.sqrt((departure_c ** 2).sum() * (invented_c ** 2).sum())
    follows = float((departure_c * invented_c).sum() / norms) if norms > 0 else np.nan
    return {"bias_px": float(np.linalg.norm(median - np.asarray(shift_px, np.float32))),
            "spread_px": float(np.linalg.norm(departure, axis=-1).mean()),
            "spread_follows_identical": follows}


@torch.no_grad()
def identical_motion_by_echo(registrar, image: np.ndarray, *, anechoic_below: float = ANECHOIC_BELOW,
                             margin: int = 8) -> dict[str, float]:
    """Where the motion reported between two identical copies of ``image`` ``(H, W)`` lies: mean |u| over the
    anechoic pixels (the frame blurred by σ :data:`ANECHOIC_SIGMA_PX` is darker than ``anechoic_below``, in [0, 1]
    grey: fluid, shadow, the black outside a sector) and over the rest, ``margin`` px inside the image.

    There the two images hold nothing to match, so a registrar that reads motion from the images has only the
    tissue around to go by (zero here); motion reported there comes from what it has learnt dark regions do.
    Returns ``anechoic_share`` (of the pixels), ``anechoic_px`` and ``echoic_px`` (NaN where a part is empty)."""
    reference = _unit_frame(image)
    inner = _inner(reference.shape, margin)
    anechoic = (gaussian_filter(reference, ANECHOIC_SIGMA_PX) < anechoic_below) & inner
    magnitude = np.linalg.norm(_registered(registrar, reference, reference), axis=-1)
    mean = lambda keep: float(magnitude[keep].mean()) if keep.any() else np.nan  # noqa: E731
    return {"anechoic_share": float(anechoic.sum() / inner.sum()), "anechoic_px": mean(anechoic),
            "echoic_px": mean(inner & ~anechoic)}


@torch.no_grad()
def shift_gain(registrar, image: np.ndarray, shift_px: float, axis: str, *, margin: int = 8) -> float:
    """Median reported motion along ``axis`` ("lateral": x, "axial": y) divided by ``shift_px``, for a copy of
    ``image`` ``(H, W)`` moved by a constant ``shift_px`` along that axis (1: the shift read exactly; below 1:
    shrunk towards zero motion, e.g. by a prior learnt from compressions that move tissue mostly axially).
    Pixels ``margin`` px inside the image whose source lies inside it."""
    flow, _ = _shifted_flow(registrar, _unit_frame(image), _along(axis, shift_px), margin)
    return float(np.median(flow[:, AXES[axis]]) / shift_px)


@torch.no_grad()
def translation_error(registrar, image: np.ndarray, shift_px: float, axis: str, *, margin: int = 8) -> float:
    """Mean |u − s| in px for a copy of ``image`` ``(H, W)`` moved by a constant ``shift_px`` along ``axis``
    ("lateral": x, "axial": y), over the pixels ``margin`` px inside the image whose source lies inside it: the
    shift error of :func:`known_motion_checks` at another size of motion. Read over several sizes: an error
    that grows in proportion to the shift is a gain (the motion read a fixed share too short or too long); one
    that stays flat is a floor of the registrar's precision, whatever the motion."""
    flow, _ = _shifted_flow(registrar, _unit_frame(image), _along(axis, shift_px), margin)
    return float(np.linalg.norm(flow - np.asarray(_along(axis, shift_px), np.float32), axis=-1).mean())


def _along(axis: str, shift_px: float) -> tuple[float, float]:
    """The shift (dx, dy) of ``shift_px`` along ``axis``; one line naming both if either is off."""
    if axis not in AXES or shift_px == 0:
        raise ValueError(f"axis, shift_px: expected one of {', '.join(AXES)} and a non-zero shift, got {axis!r}, {shift_px}")
    vector = [0.0, 0.0]
    vector[AXES[axis]] = shift_px
    return vector[0], vector[1]


def _shifted_flow(registrar, reference: np.ndarray, shift_px: tuple[float, float], margin: int) -> tuple[np.ndarray, np.ndarray]:
    """The flow ``(N, 2)`` that ``registrar`` reports for ``reference`` ``(H, W)`` moved by the constant ``shift_px``
    = (dx, dy), at the ``N`` pixels ``margin`` px inside the image whose source lies inside it; and that mask ``(H, W)``."""
    shift = _constant(reference.shape, shift_px)
    keep = _inner(reference.shape, margin) & source_inside(shift)
    return _registered(registrar, warp(reference, shift), reference)[keep], keep


def _unit_frame(image: np.ndarray) -> np.ndarray:
    """``image`` ``(H, W)`` (uint8, or float in [0, 1]) as float32 in [0, 1]."""
    image = np.asarray(image)
    frame = image.astype(np.float32) / (255.0 if image.dtype == np.uint8 else 1.0)
    if frame.ndim != 2:
        raise ValueError(f"image: expected one 2-D grayscale frame (H, W), got shape {frame.shape}")
    return frame


def _constant(shape: tuple[int, int], shift_px: tuple[float, float]) -> np.ndarray:
    """The constant displacement field ``(H, W, 2)`` float32 of ``shift_px`` = (dx, dy)."""
    return np.broadcast_to(np.asarray(shift_px, np.float32), (*shape, 2)).copy()


def _inner(shape: tuple[int, int], margin: int) -> np.ndarray:
    """``(H, W)`` bool: the pixels at least ``margin`` px inside the image."""
    inner = np.zeros(shape, bool)
    inner[margin:-margin, margin:-margin] = True
    return inner


def _mean_error(flow: np.ndarray, truth: np.ndarray, inner: np.ndarray) -> float:
    """Mean |flow − truth| px of two ``(H, W, 2)`` flows over the ``inner`` ``(H, W)`` pixels whose source under
    ``truth`` lies inside the image."""
    return float(np.linalg.norm(flow - truth, axis=-1)[inner & source_inside(truth)].mean())


def _registered(registrar, deformed: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``registrar``'s flow ``(H, W, 2)`` of two ``(H, W)`` frames in [0, 1] (clipped there)."""
    return flow_to_numpy(registrar(_batch(deformed), _batch(reference))[0])


def _batch(frame: np.ndarray) -> torch.Tensor:
    """A ``(H, W)`` frame as a ``(1, 1, H, W)`` float32 tensor, clipped to [0, 1]."""
    return torch.from_numpy(np.clip(frame, 0, 1).astype(np.float32))[None, None]

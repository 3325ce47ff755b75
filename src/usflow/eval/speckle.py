"""Speckle grain size of a B-mode image: the widths of its autocorrelation peak.

Used to calibrate the simulator's point-spread function against real frames (``bench/phantom_calibration.py``)
and applicable to any scanner's images.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

__all__ = ["speckle_widths"]


def speckle_widths(image: np.ndarray, *, background_sigma_px: float = 4.0) -> tuple[float, float]:
    """Full widths at half maximum (px) ``(axial, lateral)`` of the autocorrelation of ``image`` ``(H, W)``.

    The local mean (a Gaussian of ``background_sigma_px``) is removed first, so anatomy larger than a few grains
    (layers, lumens) does not widen the peak; the widths are read along the image axes (rows = depth) by linear
    interpolation of the normalised autocorrelation through 0.5.
    """
    image = np.asarray(image, dtype=float)
    if image.ndim != 2 or min(image.shape) < 16:
        raise ValueError(f"image: expected a 2-D image of at least 16 px per side, got shape {image.shape}")
    if background_sigma_px <= 0:
        raise ValueError(f"background_sigma_px: expected a width > 0 px, got {background_sigma_px}")
    detail = image - gaussian_filter(image, background_sigma_px)
    if detail.std() <= 1e-9 * max(float(np.abs(image).max()), 1.0):
        raise ValueError("image: constant after removing its local mean; no speckle to measure")
    spectrum = np.abs(np.fft.fft2(detail)) ** 2
    correlation = np.fft.fftshift(np.real(np.fft.ifft2(spectrum)))
    cy, cx = np.array(correlation.shape) // 2
    correlation /= correlation[cy, cx]
    return _half_width(correlation[cy:, cx]), _half_width(correlation[cy, cx:])


def _half_width(profile: np.ndarray) -> float:
    """Twice the distance (px) at which a profile starting at 1 first falls to 0.5."""
    below = np.flatnonzero(profile <= 0.5)
    if below.size == 0:
        return float("nan")
    k = int(below[0])
    return 2.0 * (k - 1 + (profile[k - 1] - 0.5) / (profile[k - 1] - profile[k]))

"""Respiratory motion: tracked displacement, the breathing rate from its spectrum, and compensation (thesis 4.4.2).

Every frame ``i`` of a clip is registered to the first with the first frame as the deformed image,
``v_i = register(reference=frame_i, deformed=frame_0)``, so that ``warp(frame_i, v_i) ≈ frame_0`` is the
compensated frame (:func:`usflow.register_sequence` with ``fixed_role="deformed"``).

- The breathing rate is the peak of the spectrum of the tracked motion at pixels chosen from the first image
  alone (:func:`tracking_region`: the most textured pixels just above the brightest horizontal line, the pleura
  or diaphragm), so it needs no ground truth. The signal is the motion's signed projection on its principal
  direction (:func:`motion_signal`); the magnitude ``|v|`` the thesis transforms has twice the breathing frequency
  whenever the first frame is mid-breath.
- Displacement before and after compensation, two ways: by ground truth, the motion left between the
  compensated frame and the first, ``|compose(u_i, v_i)|`` with ``u_i`` the true flow frame 0 → i (before: ``|u_i|``);
  and by re-registration, the mean ``|flow|`` a fixed measuring registrar finds between each compensated frame and
  the first (before: between the frame itself and the first), over the tissue above that line.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d, uniform_filter

from usflow.flow import compose

__all__ = ["Spectrum", "breathing_rate", "bright_line_row", "tracking_region", "tissue_region", "motion_signal",
           "mean_magnitude", "residual_displacement"]


@dataclass(frozen=True)
class Spectrum:
    """The power spectrum of a motion signal: ``freqs_bpm`` (F,) cycles per minute, ``power`` (F,), and the
    peak within the searched band, ``rate_bpm``."""

    freqs_bpm: np.ndarray
    power: np.ndarray
    rate_bpm: float


def breathing_rate(signal: np.ndarray, frame_rate_hz: float, *, band_bpm: tuple[float, float] = (4.0, 60.0),
                   zero_pad: int = 8) -> Spectrum:
    """Peak frequency (breaths/min) of ``signal`` ``(T,)`` sampled at ``frame_rate_hz``, within ``band_bpm``.

    The signal is detrended (linear), Hann-windowed and zero-padded ``zero_pad``-fold, and the peak is refined
    by parabolic interpolation of the log power; a clip of ``T / frame_rate_hz`` s resolves about
    ``60 / duration`` breaths/min."""
    x = np.asarray(signal, np.float64)
    if x.ndim != 1 or len(x) < 8 or not np.isfinite(x).all():
        raise ValueError(f"signal: expected a finite 1-D series of at least 8 samples, got shape {x.shape}")
    if not frame_rate_hz > 0:
        raise ValueError(f"frame_rate_hz: expected > 0, got {frame_rate_hz}")
    lo, hi = band_bpm
    if not 0 <= lo < hi:
        raise ValueError(f"band_bpm: expected (low, high) with 0 <= low < high, got {band_bpm}")
    t = np.arange(len(x))
    x = x - np.polyval(np.polyfit(t, x, 1), t)
    n = zero_pad * len(x)
    power = np.abs(np.fft.rfft(x * np.hanning(len(x)), n=n)) ** 2
    freqs_bpm = np.fft.rfftfreq(n, d=1.0 / frame_rate_hz) * 60.0
    inside = np.flatnonzero((freqs_bpm >= lo) & (freqs_bpm <= hi))
    if len(inside) == 0:
        raise ValueError(f"band_bpm={band_bpm}: no frequency of a {len(x)}-sample clip at {frame_rate_hz} Hz lies in it")
    k = int(inside[np.argmax(power[inside])])
    rate = freqs_bpm[k]
    if 0 < k < len(power) - 1 and power[k] > 0:
        a, b, c = np.log(power[k - 1 : k + 2] + 1e-300)
        denom = a - 2 * b + c
        if denom < 0:
            rate += 0.5 * (a - c) / denom * (freqs_bpm[1] - freqs_bpm[0])
    return Spectrum(freqs_bpm, power, float(rate))


def bright_line_row(image: np.ndarray, *, smooth_px: float = 2.0, skip_top: float = 0.1) -> int:
    """Row of the brightest horizontal structure of ``image`` ``(H, W)`` (the pleural line, or the diaphragm),
    from the smoothed row means, below the top ``skip_top`` of the image (skin and probe contact)."""
    img = np.asarray(image, np.float64)
    profile = gaussian_filter1d(img.mean(axis=1), smooth_px)
    start = int(skip_top * len(profile))
    return start + int(np.argmax(profile[start:]))


def tissue_region(image: np.ndarray, *, margin_px: int = 3) -> np.ndarray:
    """(H, W) bool: the rows above the bright line (:func:`bright_line_row`) less ``margin_px``: tissue that moves
    with breathing (below the pleura of an aerated lung there is only reverberation)."""
    h, w = np.asarray(image).shape
    region = np.zeros((h, w), bool)
    region[: max(bright_line_row(image) - margin_px, 1)] = True
    return region


def tracking_region(image: np.ndarray, *, band_px: int = 32, window_px: int = 9, top_fraction: float = 0.25) -> np.ndarray:
    """(H, W) bool: pixels to track for the breathing rate, chosen from ``image`` alone: within ``band_px`` rows
    above the bright line (the pleura), the ``top_fraction`` with the most local texture (standard deviation in a
    ``window_px`` window), where a registrar's flow is best determined."""
    img = np.asarray(image, np.float64)
    row = bright_line_row(img)
    band = np.zeros(img.shape, bool)
    band[max(row - band_px, 0) : max(row - 2, 1)] = True
    local_std = np.sqrt(np.maximum(uniform_filter(img**2, window_px) - uniform_filter(img, window_px) ** 2, 0))
    threshold = np.quantile(local_std[band], 1.0 - top_fraction)
    return band & (local_std >= threshold)


def motion_signal(flows: np.ndarray, region: np.ndarray) -> np.ndarray:
    """The signed motion ``(T,)`` of ``region``: each frame's mean flow vector over the region ``(T, 2)`` projected on
    its principal direction over the clip (the sign follows the first direction's largest component)."""
    mean = np.nanmean(flows[:, region], axis=1)  # (T, 2)
    centred = mean - mean.mean(axis=0)
    direction = np.linalg.svd(centred, full_matrices=False)[2][0]
    direction = direction * np.sign(direction[np.argmax(np.abs(direction))])
    return centred @ direction


def mean_magnitude(flows: np.ndarray, region: np.ndarray | None = None) -> np.ndarray:
    """Mean ``|flow|`` per frame ``(T,)`` of flows ``(T, H, W, 2)`` over ``region`` (H, W) and finite pixels."""
    mag = np.linalg.norm(flows, axis=-1)
    if region is not None:
        mag = np.where(region, mag, np.nan)
    return np.nanmean(mag.reshape(len(mag), -1), axis=1)


def residual_displacement(compensating: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Mean true displacement ``(T,)`` between each compensated frame and the first: ``|compose(u_i, v_i)|`` over
    pixels where it is defined, for the estimated compensating flows ``v_i`` ``(T, H, W, 2)`` and the true flows
    ``u_i`` (frame 0 → i, NaN where undefined) ``(T, H, W, 2)``. With ``v = 0`` it is the motion itself, ``|u_i|``."""
    residual = np.stack([compose(u, v) for u, v in zip(truth.astype(np.float32), compensating.astype(np.float32))])
    return mean_magnitude(residual)

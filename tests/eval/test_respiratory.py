"""Respiratory analysis: the rate from the spectrum, the tracked region, and compensation measured by ground truth."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from usflow import register_sequence, warp
from usflow.eval.respiratory import (breathing_rate, bright_line_row, mean_magnitude, motion_signal, residual_displacement,
                                     tissue_region, tracking_region)


def _breathing(rate_bpm, seconds=60.0, fps=5.0, jitter=0.04, seed=0):
    """A breathing-like signal: phase advancing at a rate that wanders by ``jitter``, varying amplitude, noise."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fps)
    rate = rate_bpm / 60.0 * (1 + jitter * np.sin(2 * np.pi * np.arange(n) / n * 3 + rng.uniform(0, 6)))
    phase = 2 * np.pi * np.cumsum(rate) / fps
    amplitude = 3.0 * (1 + 0.2 * np.sin(2 * np.pi * np.arange(n) / n * 2))
    return amplitude * (1 - np.cos(phase)) / 2 + rng.normal(0, 0.2, n) + 0.01 * np.arange(n)


@pytest.mark.parametrize("rate", [8.0, 17.0, 29.0])
def test_rate_of_a_jittered_sinusoid(rate):
    spectrum = breathing_rate(_breathing(rate), 5.0)
    assert abs(spectrum.rate_bpm - rate) < 0.6
    assert spectrum.freqs_bpm.shape == spectrum.power.shape


def test_rate_bad_input():
    with pytest.raises(ValueError, match="signal: expected a finite 1-D series"):
        breathing_rate(np.array([1.0, np.nan] * 10), 5.0)
    with pytest.raises(ValueError, match="frame_rate_hz: expected > 0"):
        breathing_rate(np.ones(20), 0.0)
    with pytest.raises(ValueError, match=r"band_bpm: expected \(low, high\)"):
        breathing_rate(np.ones(20), 5.0, band_bpm=(30, 10))


def _lung_like(size=96, line=60, seed=0):
    """Speckle above a bright horizontal line at row ``line``, dark below it: (H, W) float in [0, 1]."""
    rng = np.random.default_rng(seed)
    img = gaussian_filter(rng.random((size, size)), 1.0) * 0.5
    img[line - 1 : line + 2] = 1.0
    img[line + 2 :] *= 0.2
    return np.clip(img, 0, 1)


def test_regions_come_from_the_image():
    img = _lung_like()
    assert abs(bright_line_row(img) - 60) <= 1
    tissue = tissue_region(img)
    assert tissue[:55].all() and not tissue[60:].any()
    region = tracking_region(img, band_px=20)
    rows = np.flatnonzero(region.any(axis=1))
    assert rows.min() >= 40 and rows.max() < 60 and 0 < region.sum() < 0.5 * 20 * 96


def test_motion_signal_is_signed():
    t = np.linspace(0, 4 * np.pi, 50)
    flows = np.zeros((50, 8, 8, 2), np.float32)
    flows[..., 1] = np.sin(t)[:, None, None]  # axial motion, both directions
    signal = motion_signal(flows, np.ones((8, 8), bool))
    assert abs(abs(np.corrcoef(signal, np.sin(t))[0, 1]) - 1) < 1e-6
    np.testing.assert_allclose(mean_magnitude(flows), np.abs(np.sin(t)), atol=1e-6)


def test_compensation_reduces_the_true_displacement():
    size = 96
    rng = np.random.default_rng(1)
    base = gaussian_filter(rng.random((size, size)), 1.5)
    base = (base - base.min()) / np.ptp(base)
    yy = np.linspace(0, 1, size)[:, None] * np.ones((1, size))
    truth = []  # frame 0 → i: depth-dependent axial motion, up to 3 px
    for a in [0.0, 1.0, 2.0, 3.0, 2.0]:
        u = np.zeros((size, size, 2), np.float32)
        u[..., 1] = a * yy
        u[..., 0] = 0.3 * a
        truth.append(u)
    truth = np.stack(truth)
    truth[:, 80:] = np.nan  # undefined below a line, as below the pleura
    frames = np.stack([warp(base, np.nan_to_num(u)) for u in truth])
    frames = (frames * 255).round().astype(np.uint8)
    v = register_sequence(frames, method="dis", fixed_role="deformed", warm_start=True)
    before = residual_displacement(np.zeros_like(v), truth)
    after = residual_displacement(v, truth)
    # no compensation leaves the motion itself (bilinear sampling drops the row beside the undefined band)
    edge = truth.copy()
    edge[:, 79] = np.nan
    np.testing.assert_allclose(before, mean_magnitude(edge), atol=1e-5)
    assert after[3] < 0.3 * before[3] and np.isfinite(after).all()

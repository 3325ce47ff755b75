"""Speckle widths: the autocorrelation FWHM of a known grain size, along each axis."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from usflow.eval.speckle import speckle_widths


def _speckle(sigma_axial, sigma_lateral, seed=0, size=256):
    rng = np.random.default_rng(seed)
    field = rng.standard_normal((size, size)) + 1j * rng.standard_normal((size, size))
    smooth = gaussian_filter(field.real, (sigma_axial, sigma_lateral)) + 1j * gaussian_filter(field.imag, (sigma_axial, sigma_lateral))
    return np.abs(smooth)


def test_wider_grains_give_wider_peaks_on_their_own_axis():
    axial, lateral = speckle_widths(_speckle(1.0, 2.0))
    assert lateral > 1.6 * axial
    wide_axial, wide_lateral = speckle_widths(_speckle(2.0, 2.0))
    assert wide_axial > 1.5 * axial and wide_lateral == pytest.approx(lateral, rel=0.15)


def test_a_gaussian_grain_has_its_predicted_width():
    # envelope of complex Gaussian noise smoothed by σ: intensity-like autocorrelation FWHM ≈ 2√(2 ln 2)·σ
    axial, _ = speckle_widths(_speckle(2.0, 2.0, seed=1), background_sigma_px=16.0)
    assert axial == pytest.approx(2 * np.sqrt(2 * np.log(2)) * 2.0, rel=0.2)


def test_bad_images_are_refused():
    with pytest.raises(ValueError, match="image"):
        speckle_widths(np.zeros((8, 8)))
    with pytest.raises(ValueError, match="constant"):
        speckle_widths(np.ones((64, 64)))

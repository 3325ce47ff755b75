"""Point-spread function of the linear array, sampled on the image grid.

Pulse-echo PSF in the complex (IQ, baseband) domain: ``h(x, z) = exp(−x²/2σx(z)²) · exp(−z²/2σz²) ·
exp(i·2k0·z)``. The carrier term is carried by each scatterer (its echo phase ``exp(−i·2k0·y)`` at its
depth ``y``, see :mod:`usflow.sim.bmode`), so the kernels here are the real Gaussian envelopes:

* axial: a Gaussian transducer response of fractional bandwidth ``B`` (−6 dB, one way) at ``f0``; transmit
  times receive narrows the pulse-echo spectrum by √2, ``σf = B f0 / (2√(2 ln 2) √2)``, and the envelope in
  depth (two-way travel) has ``σz = c / (4π σf)``: FWHM 0.25 mm at 7.5 MHz and B = 50 %;
* lateral: narrowest at the transmit focus ``zf``, growing like a Gaussian beam,
  ``σx(z) = σx0 √(1 + ((z − zf)/zR)²)``, one kernel per image row.

Scatterers are splatted bilinearly onto the pixel grid, so the effective PSF is the Gaussian convolved with
the bilinear hat (variance ``Δ²/6`` per axis). Every kernel is normalised to unit *speckle energy*
(``E_f Σ ((1−f)k_j + f k_{j−1})² = 1`` over the sub-pixel offset ``f``): diffuse echoes of a unit-power
scatterer field then have unit mean intensity at every depth and image size.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from usflow.sim.config import PhantomConfig

__all__ = ["FWHM", "axial_sigma_mm", "lateral_sigma_mm", "resolution_cell_mm2", "PointSpread", "point_spread", "specular_amplitude"]

FWHM = 2.0 * np.sqrt(2.0 * np.log(2.0))  # full width at half maximum of a unit-σ Gaussian


def axial_sigma_mm(config: PhantomConfig) -> float:
    """σ (mm) of the axial pulse-echo envelope."""
    sigma_f = config.fractional_bandwidth * config.center_freq_mhz / (FWHM * np.sqrt(2.0))  # MHz, pulse-echo
    return config.speed_of_sound_m_s * 1e-3 / (4.0 * np.pi * sigma_f)  # c in mm/µs


def lateral_sigma_mm(depth_mm: np.ndarray, config: PhantomConfig) -> np.ndarray:
    """σ (mm) of the lateral beam profile at depths ``depth_mm``."""
    sigma0 = config.lateral_fwhm_focus_mm / FWHM
    return sigma0 * np.sqrt(1.0 + ((np.asarray(depth_mm) - config.focus_depth_mm) / config.rayleigh_range_mm) ** 2)


def resolution_cell_mm2(config: PhantomConfig) -> float:
    """Area (mm²) of the effective resolution cell at the focus: axial × lateral FWHM, bilinear splat included."""
    pixel_var = config.pixel_spacing_mm**2 / 6.0
    axial = FWHM * np.sqrt(axial_sigma_mm(config) ** 2 + pixel_var)
    lateral = FWHM * np.sqrt(float(lateral_sigma_mm(config.focus_depth_mm, config)) ** 2 + pixel_var)
    return float(axial * lateral)


def _gaussian_kernel(sigma_px: float, half_width: int) -> np.ndarray:
    """Gaussian on ``[-half_width, half_width]`` normalised to unit speckle energy under bilinear splatting."""
    k = np.exp(-0.5 * (np.arange(-half_width, half_width + 1) / sigma_px) ** 2)
    energy = (2.0 / 3.0) * np.sum(k * k) + (1.0 / 3.0) * np.sum(k[1:] * k[:-1])
    return k / np.sqrt(energy)


@dataclass(frozen=True)
class PointSpread:
    """Discrete PSF of one config.

    axial: (2R+1,) kernel along depth; lateral: (H, 2Q+1) one kernel per image row (zero beyond each row's
    own half-width ``lateral_half[r]``); pad: margin (pixels) of the splat grid, ``>= max(R, Q)``.
    """

    axial: np.ndarray
    lateral: np.ndarray
    lateral_half: np.ndarray
    pad: int


@lru_cache(maxsize=8)
def point_spread(config: PhantomConfig) -> PointSpread:
    """The discrete PSF of ``config`` (cached)."""
    dx = config.pixel_spacing_mm
    sigma_z = axial_sigma_mm(config) / dx
    half_z = max(1, int(np.ceil(3.0 * sigma_z)))
    axial = _gaussian_kernel(sigma_z, half_z)
    depth = (np.arange(config.image_size) + 0.5) * dx
    sigma_x = lateral_sigma_mm(depth, config) / dx
    half_x = np.maximum(1, np.ceil(3.0 * sigma_x).astype(int))
    q = int(half_x.max())
    lateral = np.zeros((config.image_size, 2 * q + 1))
    for r, (s, hw) in enumerate(zip(sigma_x, half_x)):
        lateral[r, q - hw : q + hw + 1] = _gaussian_kernel(s, hw)
    return PointSpread(axial, lateral, half_x.astype(np.int64), max(half_z, q) + 1)


def specular_amplitude(level_db: float, spacing_mm: float, config: PhantomConfig) -> float:
    """Amplitude of each point of a coherent line reflector (points ``spacing_mm`` apart) whose echo, where
    the line is horizontal, peaks ``level_db`` above the RMS of muscle speckle (0 dB), at the focus."""
    psf = point_spread(config)
    focus_row = min(int(config.focus_depth_mm / config.pixel_spacing_mm), config.image_size - 1)
    coherent_gain = psf.lateral[focus_row].sum() * psf.axial.max() * config.pixel_spacing_mm / spacing_mm
    return float(10.0 ** (level_db / 20.0) / coherent_gain)

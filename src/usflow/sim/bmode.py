"""B-mode image formation: scatterer echoes → IQ → envelope → attenuation, noise, TGC → log compression.

1. Each scatterer at probe-frame position ``(x, y)`` (mm) with amplitude ``s`` echoes ``s · exp(−i·2k0·y)``
   (baseband IQ of a pulse returning from depth ``y``; ``k0 = 2π/λ``). The echoes are splatted bilinearly
   onto a padded pixel grid and convolved with the real PSF envelopes (:mod:`usflow.sim.psf`): axial, then
   lateral with one kernel per depth. This equals RF convolution with a Gaussian-modulated carrier followed
   by demodulation, and sub-wavelength motion of a scatterer changes its phase, so speckle moves and
   decorrelates with the tissue.
2. Round-trip attenuation accumulated along each beam (image column) through the tissue labels of the
   deformed frame, ``10^(−2∫α f dz / 20)`` (bone: acoustic shadow; blood: posterior enhancement).
3. Complex Gaussian electronic noise at the receiver (``noise_db`` re muscle echo), then time-gain
   compensation ``10^(2 α_tgc f z / 20)``; envelope ``|IQ|``.
4. Log compression of ``dynamic_range_db`` onto 0-255, muscle speckle RMS at ``tissue_level_db`` below white.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from usflow.sim.config import PhantomConfig
from usflow.sim.psf import point_spread
from usflow.sim.tissue import TissueType, echo_table

__all__ = ["BModeImager"]


class BModeImager:
    """Image formation for one config. Images are ``(H, W)`` with ``H = W = config.image_size``."""

    def __init__(self, config: PhantomConfig):
        self.config = config
        self.psf = point_spread(config)
        dx = config.pixel_spacing_mm
        n = config.image_size
        pad = self.psf.pad
        self._x_origin = -config.field_of_view_mm / 2 + dx / 2 - pad * dx  # mm, padded column 0
        self._y_origin = dx / 2 - pad * dx  # mm, padded row 0
        self._turns_per_mm = 2.0 / config.wavelength_mm  # 2k0 / 2π
        self._axial = self.psf.axial.astype(np.float32)
        self._lateral = self.psf.lateral.astype(np.float32)
        attenuation = np.zeros(len(TissueType))  # dB per pixel, one way
        for tissue, echo in echo_table(config).items():
            attenuation[tissue] = echo.attenuation_db_cm_mhz * config.center_freq_mhz / 10.0 * dx
        self._attenuation = attenuation
        depth = (np.arange(n) + 0.5) * dx
        self._tgc = 10.0 ** (2.0 * config.tgc_db_cm_mhz * config.center_freq_mhz / 10.0 * depth / 20.0)
        self._noise_sigma = 10.0 ** (config.noise_db / 20.0) / np.sqrt(2.0)  # per IQ component
        self._db_high = -config.tissue_level_db

    def beamform(self, x_mm: np.ndarray, y_mm: np.ndarray, amplitude: np.ndarray) -> np.ndarray:
        """IQ image ``(H, W)`` complex64 of scatterers at probe-frame ``(x_mm, y_mm)`` (1-D, mm), before
        attenuation; points whose PSF misses the image are ignored. Mean intensity of muscle speckle is 1."""
        grid = self.empty_grid()
        _splat_echoes(np.ascontiguousarray(x_mm, dtype=np.float64), np.ascontiguousarray(y_mm, dtype=np.float64),
                      np.ascontiguousarray(amplitude, dtype=np.float32), *self.splat_geometry, PHASOR, grid)
        return self.convolve(grid)

    def empty_grid(self) -> np.ndarray:
        """Zeroed splat grid ``(H + 2·pad, 2·(W + 2·pad))`` float32: the padded complex64 echo image, real and
        imaginary parts interleaved (``grid.view(np.complex64)``)."""
        size = self.config.image_size + 2 * self.psf.pad
        return np.zeros((size, 2 * size), dtype=np.float32)

    @property
    def splat_geometry(self) -> tuple[float, float, float, float]:
        """``(x_origin_mm, y_origin_mm, 1/pixel_mm, turns_per_mm)``: the splat grid's padded pixel (0, 0) and the
        echo phase ``2k0·y`` in turns per mm, as :func:`splat_point` takes them."""
        return self._x_origin, self._y_origin, 1.0 / self.config.pixel_spacing_mm, self._turns_per_mm

    def convolve(self, grid: np.ndarray) -> np.ndarray:
        """IQ image ``(H, W)`` complex64 of a splat grid (:meth:`empty_grid`): axial, then depth-dependent
        lateral PSF."""
        n = self.config.image_size
        iq = np.empty((n, n), dtype=np.complex64)
        _convolve_psf(grid, self._axial, self._lateral, self.psf.lateral_half, self.psf.pad, iq.view(np.float32))
        return iq

    def noise(self, rng: np.random.Generator) -> np.ndarray:
        """Standard normal receiver noise ``(2, H, W)`` float32 (real and imaginary parts)."""
        n = self.config.image_size
        return rng.standard_normal((2, n, n), dtype=np.float32)

    def bmode(self, iq: np.ndarray, labels: np.ndarray, noise: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(image, envelope)``: uint8 B-mode ``(H, W)`` and the float32 envelope after TGC (muscle RMS = 1
        where attenuation is compensated), from IQ ``(H, W)``, tissue labels ``(H, W)`` uint8 of the
        deformed frame and :meth:`noise` ``(2, H, W)``."""
        envelope = np.empty(iq.shape, dtype=np.float32)
        image = np.empty(iq.shape, dtype=np.uint8)
        cfg = self.config
        _finish(iq, labels, self._attenuation, self._tgc, noise, self._noise_sigma,
                self._db_high - cfg.dynamic_range_db, 255.0 / cfg.dynamic_range_db, envelope, image)
        return image, envelope


_PHASOR_STEPS = 4096  # exp(-i·phase) tabulated per 1/4096 turn, linear interpolation: error < 3e-7
PHASOR = np.exp(-2j * np.pi * np.arange(_PHASOR_STEPS + 1) / _PHASOR_STEPS).astype(np.complex128)
"""The echo phase table :func:`splat_point` takes."""


@njit(cache=True, inline="always", fastmath=True)
def splat_point(x, y, amp, x_origin, y_origin, inv_dx, turns_per_mm, phasor, grid):
    """Add the echo ``amp · exp(−i·2k0·y)`` of one scatterer at probe-frame ``(x, y)`` (mm) bilinearly to ``grid``
    (:meth:`BModeImager.empty_grid`; geometry from :attr:`BModeImager.splat_geometry`, ``phasor``:
    :data:`PHASOR`); points whose PSF misses the image are skipped."""
    hp, wp = grid.shape[0], grid.shape[1] // 2
    c = (x - x_origin) * inv_dx
    r = (y - y_origin) * inv_dx
    if not (c >= 0.0 and r >= 0.0 and c < wp - 1 and r < hp - 1):
        return
    j = int(c)
    i = int(r)
    fc = c - j
    fr = r - i
    steps = phasor.size - 1
    turns = y * turns_per_mm  # echo phase 2k0·y in turns
    p = (turns - math.floor(turns)) * steps
    m = int(p)
    e = amp * (phasor[m] + (phasor[m + 1] - phasor[m]) * (p - m))
    er, ei = e.real, e.imag
    top = grid[i, 2 * j : 2 * j + 4]  # (re, im) of columns j, j + 1
    bottom = grid[i + 1, 2 * j : 2 * j + 4]
    t0, t1, t2, t3 = top[0], top[1], top[2], top[3]  # all loads before the stores: no aliasing stalls
    b0, b1, b2, b3 = bottom[0], bottom[1], bottom[2], bottom[3]
    w00, w01, w10, w11 = (1.0 - fr) * (1.0 - fc), (1.0 - fr) * fc, fr * (1.0 - fc), fr * fc
    top[0] = t0 + er * w00  # summed in float64, stored as float32 (a complex64 image)
    top[1] = t1 + ei * w00
    top[2] = t2 + er * w01
    top[3] = t3 + ei * w01
    bottom[0] = b0 + er * w10
    bottom[1] = b1 + ei * w10
    bottom[2] = b2 + er * w11
    bottom[3] = b3 + ei * w11


@njit(cache=True, fastmath=True)
def _splat_echoes(x, y, amp, x_origin, y_origin, inv_dx, turns_per_mm, phasor, grid):
    for n in range(x.size):
        splat_point(x[n], y[n], amp[n], x_origin, y_origin, inv_dx, turns_per_mm, phasor, grid)


@njit(cache=True, fastmath=True)
def _convolve_psf(grid, axial, lateral, lateral_half, pad, out):
    """``out`` (H, 2W): ``grid`` (H + 2·pad, 2(W + 2·pad)) convolved along depth with ``axial`` and along each
    row with its own ``lateral`` kernel (complex rows, real and imaginary parts interleaved, so a lateral shift
    of q pixels is 2q floats); the inner loops run along rows and vectorise."""
    h, w2 = out.shape
    r_ax = axial.size // 2
    q_mid = lateral.shape[1] // 2
    row = np.empty(grid.shape[1], dtype=np.float32)
    acc = np.empty(w2, dtype=np.float64)
    for r in range(h):
        row[:] = 0
        for d in range(-r_ax, r_ax + 1):
            k = axial[d + r_ax]
            src = grid[r + pad + d]
            for c in range(row.size):
                row[c] += k * src[c]
        acc[:] = 0
        hw = lateral_half[r]
        for q in range(-hw, hw + 1):
            k = lateral[r, q_mid + q]
            src = row[2 * (pad + q) : 2 * (pad + q) + w2]
            for c in range(w2):
                acc[c] += k * src[c]
        dst = out[r]
        for c in range(w2):
            dst[c] = acc[c]


@njit(cache=True, fastmath=True)
def _finish(iq, labels, attenuation, tgc, noise, noise_sigma, db_low, scale, envelope, image):
    h, w = iq.shape
    loss = np.zeros(w)  # one-way attenuation (dB) from the probe to the top of the current row
    db_per_neper = 20.0 / math.log(10.0)
    for r in range(h):
        for c in range(w):
            a = attenuation[labels[r, c]]
            amp = math.exp(-(loss[c] + 0.5 * a) / db_per_neper * 2.0)  # round trip to the pixel centre
            loss[c] += a
            re = iq[r, c].real * amp + noise[0, r, c] * noise_sigma
            im = iq[r, c].imag * amp + noise[1, r, c] * noise_sigma
            e = math.sqrt(re * re + im * im) * tgc[r]
            envelope[r, c] = e
            level = (db_per_neper * math.log(max(e, 1e-12)) - db_low) * scale
            image[r, c] = np.uint8(min(max(level + 0.5, 0.0), 255.0))

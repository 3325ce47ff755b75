"""Numba kernels run in every frame of a respiratory clip: the probe-frame positions and beam-weighted amplitudes
of the moved scatterer sets and of the reverberations, the :class:`TissueType` of points, and the ground-truth
flow of the pixels."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from usflow.sim.respiratory.maps import slide_point, wall_point
from usflow.sim.tissue import TissueType

_FAST_WITH_NAN = {"nsz", "arcp", "contract", "afn", "reassoc"}  # specular scatterers have z = NaN


@njit(cache=True, fastmath=_FAST_WITH_NAN)
def move_scatterers(x, y, z, share, amplitude, deep, level, slide, drift, elevation_breath, beam, cutoff,
                    field, interface, out_x, out_y, out_amplitude, start):
    """Probe-frame positions and beam-weighted amplitudes of one scatterer set (body ``x, y`` (N,) float32,
    elevation ``z`` (N,) float32, NaN for specular lines, depth share ``h(Y)`` (N,) float32), written to
    ``out_*[start:]``. The beam weight is ``beam`` (B,) sampled on ``[0, cutoff]`` mm (linear in between);
    diffuse scatterers ``cutoff`` mm or more from the beam are skipped. Returns the end index."""
    m = start
    samples_per_mm = (beam.size - 1) / cutoff
    for n in range(x.size):
        zn = np.float64(z[n])
        weight = 1.0
        if not math.isnan(zn):
            dz = abs(zn - drift - elevation_breath * level * share[n])
            if dz >= cutoff:
                continue
            t = dz * samples_per_mm
            j = int(t)
            weight = beam[j] + (beam[j + 1] - beam[j]) * (t - j)
        px, py = np.float64(x[n]), np.float64(y[n])
        if deep:
            px, py = slide_point(px, py, slide, interface)
        out_x[m], out_y[m] = wall_point(px, py, level, field)
        out_amplitude[m] = amplitude[n] * weight
        m += 1
    return m


@njit(cache=True, fastmath=_FAST_WITH_NAN)
def place_reverberations(x, order, offset, z, amplitude, depth, elevation, beam, cutoff,
                         out_x, out_y, out_amplitude, start):
    """Probe-frame positions and beam-weighted amplitudes of
    :class:`~usflow.sim.respiratory.reverberations._Reverberations` (``x, order, offset, z, amplitude`` (N,)) when
    the pleura lies ``depth`` (N,) mm deep at their ``x`` and the haze is shifted by ``elevation`` mm; written to
    ``out_*[start:]`` as :func:`move_scatterers` does. Returns the end index."""
    m = start
    samples_per_mm = (beam.size - 1) / cutoff
    for n in range(x.size):
        weight = 1.0
        if not math.isnan(z[n]):
            dz = abs(z[n] - elevation)
            if dz >= cutoff:
                continue
            t = dz * samples_per_mm
            j = int(t)
            weight = beam[j] + (beam[j + 1] - beam[j]) * (t - j)
        out_x[m] = x[n]
        out_y[m] = order[n] * depth[n] + offset[n]
        out_amplitude[m] = amplitude[n] * weight
        m += 1
    return m


@njit(cache=True, inline="always")
def _fascia_at(x, x0, step, profile):
    """The fat / muscle boundary's depth at ``x``: ``profile`` sampled every ``step`` from ``x0``, linear."""
    t = min(max((x - x0) / step, 0.0), profile.size - 1.000001)
    j = int(t)
    return profile[j] + (profile[j + 1] - profile[j]) * (t - j)


@njit(cache=True)
def tissue_kernel(x, y, deep, slide, lung, interface, skin, fascia_x0, fascia_step, fascia, ribs, vessels, out):
    """:class:`TissueType` of points ``(x, y)`` (N,) mm into ``out`` (N,) uint8: chest-wall body points, or where
    ``deep`` (N,) bool points below the interface whose body position is ``Σ_{−slide}(x, y)``."""
    for n in range(x.size):
        px, py = x[n], y[n]
        if deep[n]:
            if lung:
                out[n] = _GEL
                continue
            bx, by = slide_point(px, py, -slide, interface)
            label = _MUSCLE
            for v in range(vessels.shape[0]):
                if (bx - vessels[v, 0]) ** 2 + (by - vessels[v, 1]) ** 2 < vessels[v, 2] ** 2:
                    label = _VEIN
            out[n] = label
            continue
        label = _MUSCLE
        if py < 0.0:
            label = _GEL
        elif py < skin:
            label = _SKIN
        elif py < _fascia_at(px, fascia_x0, fascia_step, fascia):
            label = _FAT
        for r in range(ribs.shape[0]):
            if ((px - ribs[r, 0]) / ribs[r, 2]) ** 2 + ((py - ribs[r, 1]) / ribs[r, 3]) ** 2 < 1.0:
                label = _BONE
        out[n] = label


@njit(cache=True)
def flow_kernel(wall_x, wall_y, deep, pixel_x, pixel_y, level, slide, field, interface, inv_dx, size,
                shadow, reference_shadow, lung, out):
    """Ground truth ``out`` (H·W, 2) float32 (pixels) of the pixels ``(pixel_x, pixel_y)`` (H·W,) mm whose
    chest-wall preimage is ``(wall_x, wall_y)``: the reference frame's ``φ`` (``level``) of that point, slid by
    ``slide`` where ``deep``, minus the pixel. NaN where ``shadow`` (H·W,) bool, below the pleura (``lung`` and
    ``deep``), or where the source lies outside the reference image (beyond half a pixel) or on a pixel of
    ``reference_shadow`` (H·W,) bool."""
    last = size - 1
    for p in range(pixel_x.size):
        sx, sy = wall_x[p], wall_y[p]
        if deep[p]:
            sx, sy = slide_point(sx, sy, slide, interface)
        fx, fy = wall_point(sx, sy, level, field)
        u = (fx - pixel_x[p]) * inv_dx
        v = (fy - pixel_y[p]) * inv_dx
        col, row = p % size + u, p // size + v
        bad = shadow[p] or (lung and deep[p]) or not (-0.5 <= col <= last + 0.5 and -0.5 <= row <= last + 0.5)
        if not bad:
            r, c = min(max(int(math.floor(row + 0.5)), 0), last), min(max(int(math.floor(col + 0.5)), 0), last)
            bad = reference_shadow[r * size + c]
        out[p, 0] = np.nan if bad else u
        out[p, 1] = np.nan if bad else v


_GEL, _SKIN, _FAT, _MUSCLE, _VEIN, _BONE = (int(t) for t in (TissueType.GEL, TissueType.SKIN, TissueType.FAT,
                                                            TissueType.MUSCLE, TissueType.VEIN, TissueType.BONE))

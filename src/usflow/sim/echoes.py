"""The scatterers' echoes of one pose, in one pass: each scatterer is moved by the pose's map ``φ``, weighted by
the elevational beam and splatted onto the B-mode grid.

Per scatterer at body ``(X, Y)``, slab position ``z`` (NaN: specular, weight 1) and amplitude ``s``:

1. ``(ξ, Y') = S ∘ T_p ∘ V (X, Y)``: the vessel collapse maps, then the tilted probe's coordinates
   (:meth:`usflow.sim.deformation.Deformation.probe_relative`);
2. ``(x, y) = G(ξ, Y')``: the compression map (:class:`usflow.sim.mechanics.CompressionField`);
3. weight ``exp(−z'²/2σ_e²)`` with ``z' = z (1 + (1 − ν_lat) ε(ξ, Y')) − offset``: the tissue's out-of-plane
   expansion and the probe's elevational offset (:class:`usflow.sim.scene.PhantomScene`);
4. ``s · weight`` splatted at ``(x, y)`` with its echo phase (:func:`usflow.sim.bmode.splat_point`).

The same arithmetic as applying those steps one after the other, without the arrays in between.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from usflow.sim.bmode import PHASOR, BModeImager, splat_point
from usflow.sim.collapse import collapse_constants, collapse_point
from usflow.sim.deformation import Deformation
from usflow.sim.mechanics import compress_point_with_strain

__all__ = ["ElevationBeam", "splat_scatterer_echoes"]

# fast math without the no-NaN assumption: specular scatterers are marked by z = NaN
_FAST_WITH_NAN = {"nsz", "arcp", "contract", "afn", "reassoc"}


@dataclass(frozen=True)
class ElevationBeam:
    """Elevational beam of one pose: Gaussian of ``sigma_mm``, centred ``offset_mm`` from the slab's centre;
    tissue squeezed by strain ``ε`` expands out of plane by ``expansion · ε`` (``expansion = 1 − ν_lat``)."""

    sigma_mm: float
    offset_mm: float
    expansion: float


def splat_scatterer_echoes(phi: Deformation, scatterers: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                           beam: ElevationBeam, imager: BModeImager) -> np.ndarray:
    """Splat grid (:meth:`BModeImager.empty_grid`) of the scatterers ``(x, y, z, amplitude)`` (each (N,) float32,
    body mm) at pose ``phi``; :meth:`BModeImager.convolve` turns it into the IQ image."""
    x, y, z, amplitude = (np.ascontiguousarray(a, dtype=np.float32) for a in scatterers)
    field = phi.compression
    grid = imager.empty_grid()
    _move_weight_splat(x, y, z, amplitude, collapse_constants(phi.collapse_params), phi.probe_x_mm, phi.tilt_slope,
                       field.uy, field.ux, field.strain, field.xi0_mm, field.spacing_mm,
                       beam.sigma_mm, beam.offset_mm, beam.expansion, *imager.splat_geometry, PHASOR, grid)
    return grid


# Not cached: it inlines kernels of bmode, collapse and mechanics, and numba's cache would not see their edits
# (it checks only this file). Compiling it takes about 2 s, once per process.
@njit(cache=False, fastmath=_FAST_WITH_NAN)
def _move_weight_splat(x, y, z, amplitude, collapse, probe_x, slope, uy, ux, strain, xi0, h,
                       sigma, offset, expansion, x_origin, y_origin, inv_dx, turns_per_mm, phasor, grid):
    for n in range(x.size):
        px, py = collapse_point(np.float64(x[n]), np.float64(y[n]), collapse)
        xi = px - probe_x + slope * py
        image_x, image_y, epsilon = compress_point_with_strain(xi, py, uy, ux, strain, xi0, h)
        zn = np.float64(z[n])
        if math.isnan(zn):
            weight = np.float32(1.0)
        else:
            moved = zn * (1.0 + expansion * epsilon) - offset
            weight = np.float32(math.exp(-0.5 * (moved / sigma) ** 2))
        splat_point(image_x, image_y, amplitude[n] * weight, x_origin, y_origin, inv_dx, turns_per_mm, phasor, grid)

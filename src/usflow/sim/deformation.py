"""The forward map ``φ`` of one probe pose and its inverse.

``φ = G ∘ S ∘ T_p ∘ V`` maps body coordinates ``(X, Y)`` (mm, undeformed, no force) to the probe frame
``(x, y)`` (mm; ``x`` lateral from the probe centre, ``y`` depth below the probe face):

* ``V``: the vessel collapse maps (:mod:`usflow.sim.collapse`), one per vessel, composed in anatomy order;
* ``T_p``: ``X ↦ X − probe_x`` (probe-relative lateral coordinate);
* ``S``: the probe's rocking tilt, ``ξ ↦ ξ + Y tan(tilt)``: the beams run along the tilted probe axis while the
  skin stays on the face (a shear, exact inverse, determinant 1);
* ``G``: the compression map (:mod:`usflow.sim.mechanics`), in the tilted probe's frame.

Each vessel's factors are set so that the *total* lumen deformation — its own map, the earlier vessels'
maps and ``G`` together — follows the tube law: the lumen's final width and height are ``S_x · 2a`` and
``S_y · 2b`` (measured through the full map on the lumen's axes). Veins, with low pressure and a compliant
wall, flatten; arteries resist the compression of the tissue around them. Every stage is a bijection that
never folds, hence so is ``φ``; ``inverse`` is exact for ``G`` and Newton-accurate (1e-13) for ``V``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from usflow.sim.anatomy import Anatomy
from usflow.sim.collapse import collapse_forward, collapse_inverse, valid_factor_range
from usflow.sim.config import PhantomConfig
from usflow.sim.location import Location
from usflow.sim.mechanics import (
    CompressionField,
    boussinesq_influence,
    compression_field,
    lumen_scales,
    probe_pressure_kpa,
    tube_law_area,
)

__all__ = ["Deformation", "build_deformation"]


@dataclass(frozen=True)
class Deformation:
    """``φ`` for probe force ``force_n`` (N) at lateral position ``probe_x_mm`` (mm).

    tilt_slope: ``tan(tilt)`` of ``S``; compression: the map ``G``; collapse_params: (n_vessels, 7) vessel maps
    (:mod:`usflow.sim.collapse`); lumen_area_ratio: (n_vessels,) tube-law area ratio ``A/A0`` of each vessel
    (1 = relaxed).
    """

    force_n: float
    probe_x_mm: float
    tilt_slope: float
    compression: CompressionField
    collapse_params: np.ndarray
    lumen_area_ratio: np.ndarray

    def forward(self, x_mm: np.ndarray, y_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body points (1-D, mm) → probe-frame points (mm)."""
        xi, y = self.probe_relative(x_mm, y_mm)
        return self.compression.forward(xi, y)

    def probe_relative(self, x_mm: np.ndarray, y_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body points (1-D, mm) → ``S ∘ T_p ∘ V``: the tilted probe's coordinates before compression."""
        x, y = collapse_forward(x_mm, y_mm, self.collapse_params)
        return x - self.probe_x_mm + self.tilt_slope * y, y

    def inverse(self, x_mm: np.ndarray, y_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Probe-frame points (1-D, mm) → body points (mm). Fastest for points in raster order."""
        xi, y = self.compression.inverse(x_mm, y_mm)
        return collapse_inverse(xi + self.probe_x_mm - self.tilt_slope * y, y, self.collapse_params)


@lru_cache(maxsize=256)
def _point_influence(xi_mm: float, depth_mm: float, width_mm: float, elevation_mm: float, heel_toe: float) -> float:
    """``σ_zz / p̄`` at one point (:func:`boussinesq_influence`): force-independent, so cached across a sequence."""
    return float(boussinesq_influence(xi_mm, depth_mm, width_mm, elevation_mm, heel_toe))


def build_deformation(anatomy: Anatomy, config: PhantomConfig, location: Location, force_n: float,
                      probe_x_mm: float) -> Deformation:
    """``φ`` of one pose: compression field, then each vessel's collapse factors (see module doc)."""
    field = compression_field(anatomy, config, location, force_n, probe_x_mm)
    pressure = probe_pressure_kpa(force_n, location.probe_width_mm, config.probe_elevation_mm)
    slope = location.tilt_slope
    lo, hi = valid_factor_range(config.collapse_support)
    lo, hi = lo + 0.05, hi - 0.1  # stay clear of the folding limit
    t_c = config.collapse_support**2
    params = np.zeros((0, 7))
    ratios = []
    for v in anatomy.vessels:
        mech = location.vein if v.kind == "vein" else location.artery
        stress = pressure * _point_influence(v.x_mm - probe_x_mm + slope * v.y_mm, v.y_mm, location.probe_width_mm,
                                             config.probe_elevation_mm, location.heel_toe)
        ratios.append(tube_law_area(stress, mech))
        s_x, s_y = lumen_scales(ratios[-1], mech.widening)
        # lumen centre and axis end points through the earlier vessels' maps, then through G
        px = np.array([v.x_mm, v.x_mm - v.a_mm, v.x_mm + v.a_mm, v.x_mm, v.x_mm])
        py = np.array([v.y_mm, v.y_mm, v.y_mm, v.y_mm - v.b_mm, v.y_mm + v.b_mm])
        bx, by = collapse_forward(px, py, params)
        gx, gy = field.forward(bx - probe_x_mm + slope * by, by)
        a_body, b_body = (bx[2] - bx[1]) / 2, (by[4] - by[3]) / 2
        a_image, b_image = (gx[2] - gx[1]) / 2, (gy[4] - gy[3]) / 2
        A = np.clip(s_x * v.a_mm / a_image - 1.0, lo, hi)
        B = np.clip(s_y * v.b_mm / b_image - 1.0, lo, hi)
        params = np.vstack([params, [bx[0], by[0], a_body, b_body, A, B, t_c]])
    return Deformation(float(force_n), float(probe_x_mm), slope, field, params, np.array(ratios))

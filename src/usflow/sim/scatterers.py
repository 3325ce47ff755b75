"""The fixed scatterer field of one location: diffuse scatterers plus coherent (specular) line reflectors.

Diffuse scatterers are a Poisson point field in a slab of ``elevation_slab_mm`` around the imaging plane, whose
density and strength depend on the tissue (:class:`usflow.sim.config.Echo`): ``n_cell`` equal-strength
scatterers per resolution cell (in-plane density ρ, i.e. ρ / t per mm³ with ``t = √π σ_e`` the effective
thickness of the elevational beam ``exp(−z²/2σ_e²)``), amplitude ``sqrt(10^(dB/10) / (ρ Δ²))`` so that speckle
has mean intensity ``10^(dB/10)`` relative to muscle. Random positions give the echoes uniformly random phases
(random-phasor sum: Rayleigh envelope for many scatterers per cell, sparse spiky speckle for few). Out-of-plane
motion changes which scatterers the elevational beam weights, so speckle decorrelates with it as in tissue.

Specular interfaces (dermis line, fascia, septa, vessel lumen boundaries, bone surface) are dense lines of
equal-amplitude points, ``λ/8`` apart along the curve; the interfaces extend in elevation, so their echo does
not depend on the elevational position (``z`` is NaN for them). Their echoes add coherently where the interface is
perpendicular to the beam and cancel where it is tilted (the echo phase ``2k0·y`` then varies across the
beam) — the angle dependence of specular reflection, e.g. bright top and bottom vessel walls, fainter sides.
A depth jitter of ``interface_roughness_mm`` (rough interface) turns part of the echo diffuse, so tilted
interfaces stay visible as thin bright speckled lines.

All points are in body coordinates (mm) and move with the tissue (:mod:`usflow.sim.deformation`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usflow.sim.anatomy import Anatomy
from usflow.sim.config import PhantomConfig
from usflow.sim.psf import resolution_cell_mm2, specular_amplitude
from usflow.sim.tissue import TissueType, echo_table

__all__ = ["ScattererField", "generate_scatterers"]

_SCATTERER_LATERAL_MARGIN_MM = 5.0  # beyond the widest probe position plus half the field of view


@dataclass(frozen=True)
class ScattererField:
    """Point scatterers sorted by ``x_mm``: body positions (N,) float32 mm, elevational positions ``z_mm`` (N,)
    float32 (NaN: a specular interface, the same at every elevation), amplitudes (N,) float32."""

    x_mm: np.ndarray
    y_mm: np.ndarray
    z_mm: np.ndarray
    amplitude: np.ndarray

    def window(self, x_min_mm: float, x_max_mm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Views ``(x, y, z, amplitude)`` of the scatterers with ``x_min_mm <= x < x_max_mm``."""
        i0, i1 = np.searchsorted(self.x_mm, np.array([x_min_mm, x_max_mm], dtype=self.x_mm.dtype))
        return self.x_mm[i0:i1], self.y_mm[i0:i1], self.z_mm[i0:i1], self.amplitude[i0:i1]


def _scatterer_half_width_mm(config: PhantomConfig) -> float:
    """Lateral half-width (mm) of the scatterer field around X = 0."""
    return config.lateral_extent_mm + config.field_of_view_mm / 2 + _SCATTERER_LATERAL_MARGIN_MM


def generate_scatterers(anatomy: Anatomy, config: PhantomConfig, seed: int) -> ScattererField:
    """Diffuse and specular scatterers of ``anatomy`` (same seed → identical field)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5CA7]))
    diffuse = _diffuse(anatomy, config, rng)
    lines = _specular(anatomy, config, rng)
    x, y, z, amp = (np.concatenate([d, s]) for d, s in zip(diffuse, lines))
    order = np.argsort(x, kind="stable")
    return ScattererField(*(np.ascontiguousarray(v[order], dtype=np.float32) for v in (x, y, z, amp)))


def _diffuse(anatomy: Anatomy, config: PhantomConfig, rng: np.random.Generator):
    half = _scatterer_half_width_mm(config)
    depth = config.field_of_view_mm + config.depth_margin_mm
    cell = resolution_cell_mm2(config)
    table = echo_table(config)
    density = np.zeros(len(TissueType))  # scatterers per mm²
    amplitude = np.zeros(len(TissueType))
    for tissue, echo in table.items():
        density[tissue] = echo.scatterers_per_cell / cell
        amplitude[tissue] = 10.0 ** (echo.echogenicity_db / 20.0) / np.sqrt(density[tissue] * config.pixel_spacing_mm**2)
    slab = config.elevation_slab_mm
    beam_thickness = np.sqrt(np.pi) * config.elevation_sigma_mm  # ∫ exp(−z²/σ²) dz: effective thickness
    n = rng.poisson(density.max() * 2 * half * depth * slab / beam_thickness)
    x = rng.uniform(-half, half, n)
    y = rng.uniform(0.0, depth, n)
    labels = anatomy.labels(x, y)
    keep = rng.random(n) < density[labels] / density.max()  # thinning to each tissue's density
    x, y, labels = x[keep], y[keep], labels[keep]
    z = rng.uniform(-slab / 2, slab / 2, x.size)
    return x, y, z, amplitude[labels]


def _specular(anatomy: Anatomy, config: PhantomConfig, rng: np.random.Generator):
    spacing = config.wavelength_mm / 8.0
    half = _scatterer_half_width_mm(config)
    xs, ys, amps = [], [], []

    def add(x, y, level_db, keep_types=None):  # keep_types: tissues the interface may run through
        keep = np.ones(x.size, dtype=bool) if keep_types is None else np.isin(anatomy.labels(x, y), keep_types)
        y = y + rng.normal(0.0, config.interface_roughness_mm, y.size)  # rough on the wavelength scale
        xs.append(x[keep])
        ys.append(y[keep])
        amps.append(np.full(int(keep.sum()), specular_amplitude(level_db, spacing, config)))

    def along_x(x0, x1):
        return _stratified(rng, x0, x1, (x1 - x0) / spacing)

    soft = (TissueType.SKIN, TissueType.FAT, TissueType.FASCIA, TissueType.MUSCLE)
    x = along_x(-half, half)
    skin, fat = anatomy.layer_depths(x)
    add(x, skin, config.dermis_line_db, soft)
    add(x, fat, config.fascia_db, soft)
    if anatomy.deep_fascia_mm is not None:
        add(x, np.interp(x, anatomy.profile_x_mm, anatomy.deep_fascia_mm), config.deep_fascia_db, soft)
    for x0, y0, x1, y1 in anatomy.septa:
        sx = along_x(x0, x1)
        add(sx, y0 + (sx - x0) * (y1 - y0) / (x1 - x0), config.septa_db, (TissueType.FAT,))
    for v in anatomy.vessels:
        perimeter = np.pi * (3 * (v.a_mm + v.b_mm) - np.sqrt((3 * v.a_mm + v.b_mm) * (v.a_mm + 3 * v.b_mm)))
        theta = _stratified(rng, 0.0, 2 * np.pi, perimeter / spacing)
        level = config.vein_wall_db if v.kind == "vein" else config.artery_wall_db
        add(v.x_mm + v.a_mm * np.cos(theta), v.y_mm + v.b_mm * np.sin(theta), level)
    if anatomy.bone is not None:
        b = anatomy.bone
        theta = _stratified(rng, np.pi, 2 * np.pi, np.pi * b.radius_mm / spacing)  # upper half (y < centre)
        add(b.x_mm + b.radius_mm * np.cos(theta), b.y_mm + b.radius_mm * np.sin(theta), config.bone_db)
    x = np.concatenate(xs)
    return x, np.concatenate(ys), np.full(x.size, np.nan), np.concatenate(amps)


def _stratified(rng: np.random.Generator, lo: float, hi: float, count: float) -> np.ndarray:
    """About ``count`` samples of [lo, hi), one uniformly placed in each of equal slots (jittered grid)."""
    n = max(int(count), 1)
    return lo + (np.arange(n) + rng.random(n)) * ((hi - lo) / n)

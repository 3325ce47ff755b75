"""Scatterer sets of a respiratory clip in body coordinates (:class:`_Scatterers`): Poisson diffuse speckle,
specular lines, jittered-grid sampling, and the chest-wall set (:func:`wall_scatterers`) and the set below the
interface (:func:`deep_scatterers`), generated once per clip."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usflow.sim.config import Echo, PhantomConfig
from usflow.sim.psf import resolution_cell_mm2, specular_amplitude
from usflow.sim.respiratory.anatomy import Anatomy
from usflow.sim.respiratory.maps import depth_share, interface_depth
from usflow.sim.tissue import TissueType


@dataclass(frozen=True)
class _Scatterers:
    """One scatterer set in body coordinates: ``x, y, z, share, amplitude`` (N,) float32 (``z`` NaN: specular;
    ``share``: ``h(Y)``); deep: the set lies below the interface (it slides)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    share: np.ndarray
    amplitude: np.ndarray
    deep: bool


def _diffuse(rng: np.random.Generator, config: PhantomConfig, box: tuple[float, float, float, float], half_slab: float,
             tissue, echoes: dict[int, Echo]) -> tuple[np.ndarray, ...]:
    """Poisson diffuse scatterers ``(x, y, z, amplitude)`` in ``box = (x0, x1, y0, y1)`` mm and ``|z| < half_slab``,
    density and strength of ``echoes[tissue(x, y)]`` (no scatterers in other tissues), calibrated as in
    :mod:`usflow.sim.scatterers`: ``n_cell`` per resolution cell in the plane, mean intensity ``10^(dB/10)``."""
    cell = resolution_cell_mm2(config)
    density = np.zeros(256)
    strength = np.zeros(256)
    for label, echo in echoes.items():
        density[label] = echo.scatterers_per_cell / cell
        strength[label] = 10.0 ** (echo.echogenicity_db / 20.0) / math.sqrt(density[label] * config.pixel_spacing_mm**2)
    x0, x1, y0, y1 = box
    beam_thickness = math.sqrt(math.pi) * config.elevation_sigma_mm
    n = rng.poisson(density.max() * (x1 - x0) * max(y1 - y0, 0.0) * 2 * half_slab / beam_thickness)
    x, y = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)
    labels = tissue(x, y)
    keep = rng.random(n) < density[labels] / density.max()
    x, y, labels = x[keep], y[keep], labels[keep]
    return x, y, rng.uniform(-half_slab, half_slab, x.size), strength[labels]


def _line(rng: np.random.Generator, config: PhantomConfig, x: np.ndarray, y: np.ndarray, level_db: float,
          roughness_mm: float, keep: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Specular line ``(x, y, z = NaN, amplitude)``: points ``λ/8`` apart (``x, y`` (N,) mm), depth jitter
    ``roughness_mm``, each echo ``level_db`` above muscle speckle where the line is horizontal; ``keep`` (N,)
    bool selects points."""
    keep = np.ones(x.size, dtype=bool) if keep is None else keep
    y = y + rng.normal(0.0, roughness_mm, y.size)
    amplitude = specular_amplitude(level_db, config.wavelength_mm / 8.0, config)
    x, y = x[keep], y[keep]
    return x, y, np.full(x.size, np.nan), np.full(x.size, amplitude)


def stratified(rng: np.random.Generator, lo: float, hi: float, spacing: float) -> np.ndarray:
    """Samples of [lo, hi), one placed uniformly in each slot of width about ``spacing`` (jittered grid)."""
    n = max(int((hi - lo) / spacing), 1)
    return lo + (np.arange(n) + rng.random(n)) * ((hi - lo) / n)


def _upper_half_ellipse(rng: np.random.Generator, cx: float, cy: float, a: float, b: float,
                        spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points of the upper half of the ellipse centred ``(cx, cy)`` with semi-axes ``a, b``, about ``spacing`` apart."""
    half_perimeter = 0.5 * math.pi * (3 * (a + b) - math.sqrt((3 * a + b) * (a + 3 * b)))
    theta = stratified(rng, math.pi, 2 * math.pi, math.pi * spacing / half_perimeter)
    return cx + a * np.cos(theta), cy + b * np.sin(theta)


def _set(parts: list[tuple[np.ndarray, ...]], field: np.ndarray, deep: bool) -> _Scatterers:
    """One :class:`_Scatterers` from ``(x, y, z, amplitude)`` parts."""
    x, y, z, amplitude = (np.concatenate(values) for values in zip(*parts))
    share = depth_share(y, field[2])
    return _Scatterers(*(np.ascontiguousarray(v, dtype=np.float32) for v in (x, y, z, share, amplitude)), deep)


def wall_scatterers(rng, config: PhantomConfig, anatomy: Anatomy, field: np.ndarray, half_width: float,
                    half_slab: float) -> _Scatterers:
    """Chest wall: skin, fat and muscle speckle above the interface; dermis, fascia, intermuscular fascia,
    rib surfaces and the parietal pleura (or the diaphragm's upper surface) as specular lines."""
    depth = float(interface_depth(np.array([-half_width, half_width]), anatomy.interface).max())

    def tissue(x, y):
        labels = anatomy.tissue(x, y, False)
        labels[y >= interface_depth(x, anatomy.interface)] = TissueType.GEL
        return labels

    echoes = {TissueType.SKIN: config.skin_echo, TissueType.FAT: config.fat_echo, TissueType.MUSCLE: config.muscle_echo}
    parts = [_diffuse(rng, config, (-half_width, half_width, 0.0, depth), half_slab, tissue, echoes)]
    spacing, rough = config.wavelength_mm / 8.0, config.interface_roughness_mm
    x = stratified(rng, -half_width, half_width, spacing)
    parts.append(_line(rng, config, x, np.full(x.size, anatomy.skin_mm), config.dermis_line_db, rough))
    fascia, pleura = anatomy.fascia_depth(x), interface_depth(x, anatomy.interface)
    parts.append(_line(rng, config, x, fascia, config.fascia_db, rough))
    if anatomy.muscle_fascia is not None:
        y = fascia + anatomy.muscle_fascia * (pleura - fascia)
        in_muscle = anatomy.tissue(x, y, False) == TissueType.MUSCLE
        parts.append(_line(rng, config, x, y, config.deep_fascia_db, rough, in_muscle))
    y = pleura - 0.15
    parts.append(_line(rng, config, x, y, anatomy.parietal_db, rough, anatomy.tissue(x, y, False) == TissueType.MUSCLE))
    for cx, cy, a, b in anatomy.ribs:
        parts.append(_line(rng, config, *_upper_half_ellipse(rng, cx, cy, a, b, spacing), config.bone_db, rough))
    return _set(parts, field, deep=False)


def deep_scatterers(rng, config: PhantomConfig, anatomy: Anatomy, field: np.ndarray, half_width: float,
                    half_slab: float, bottom: float) -> _Scatterers:
    """Below the interface: the visceral pleura (rough: it shimmers as it slides) over no tissue, or the
    diaphragm over liver speckle and its vessels (with bright walls for some)."""
    spacing = config.wavelength_mm / 8.0
    x = stratified(rng, -half_width, half_width, spacing)
    surface = interface_depth(x, anatomy.interface) + 0.05
    if anatomy.view == "lung":
        return _set([_line(rng, config, x, surface, anatomy.visceral_db, anatomy.lung_roughness_mm)], field, deep=True)

    def tissue(x, y):
        labels = anatomy.tissue(x, y, True)
        labels[y < interface_depth(x, anatomy.interface)] = TissueType.GEL
        return labels

    liver = Echo(config.muscle_echo.scatterers_per_cell, anatomy.liver_db, config.muscle_echo.attenuation_db_cm_mhz)
    top = float(interface_depth(np.linspace(-half_width, half_width, 201), anatomy.interface).min())
    box = (-half_width, half_width, top, bottom)
    echoes = {TissueType.MUSCLE: liver, TissueType.VEIN: config.blood_echo}
    parts = [_diffuse(rng, config, box, half_slab, tissue, echoes),
             _line(rng, config, x, surface, anatomy.visceral_db, config.interface_roughness_mm)]
    for (cx, cy, r), wall in zip(anatomy.vessels, anatomy.vessel_walls):
        if wall:
            theta = stratified(rng, 0.0, 2 * math.pi, spacing / r)
            parts.append(_line(rng, config, cx + r * np.cos(theta), cy + r * np.sin(theta), config.vein_wall_db,
                               config.interface_roughness_mm))
    return _set(parts, field, deep=True)

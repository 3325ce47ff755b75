"""Reverberations of the lung view, fixed in the probe frame (:class:`_Reverberations`): the A-lines at multiples
of the pleura's depth and the subpleural haze, drawn once per clip (:func:`reverberations`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usflow.sim.config import PhantomConfig
from usflow.sim.psf import resolution_cell_mm2, specular_amplitude
from usflow.sim.respiratory.anatomy import Anatomy
from usflow.sim.respiratory.maps import interface_depth
from usflow.sim.respiratory.scatterers import stratified


@dataclass(frozen=True)
class _Reverberations:
    """Echoes of the lung view that do not move with tissue, fixed in the probe frame: a point at lateral ``x``
    lies at depth ``order · y_p(x) + offset``, ``y_p`` the pleura's depth in that frame. A-lines: ``order``
    2, 3, … (probe-pleura round trips), ``offset`` a depth jitter, ``z`` NaN; subpleural haze: ``order`` 1,
    ``offset`` > 0, ``z`` an elevational position weighted by the beam, shifted as the lung slides (the
    pattern changes with sliding). All (N,) float64, sorted by ``x``."""

    x: np.ndarray
    order: np.ndarray
    offset: np.ndarray
    z: np.ndarray
    amplitude: np.ndarray


def reverberations(rng: np.random.Generator, config: PhantomConfig, anatomy: Anatomy, half_width: float,
                   bottom: float, half_slab: float) -> _Reverberations:
    """A-lines down to ``bottom`` mm, each order ``a_line_decay_db`` below the previous one (the first, order 2,
    that much below the visceral pleura), and a faint haze below the pleura (``|z| < half_slab``, 2 scatterers
    per resolution cell, -14 to -6 dB re muscle at the pleura, fading by 0.4-0.8 dB/mm below it); none in the
    subcostal view."""
    if anatomy.view != "lung":
        return _Reverberations(*(np.zeros(0) for _ in range(5)))
    spacing = config.wavelength_mm / 8.0
    x = stratified(rng, -half_width, half_width, spacing)
    shallowest = float(interface_depth(x, anatomy.interface).min()) - 2.0  # the wall moves < 2 mm up
    orders = np.arange(2, int(bottom / shallowest) + 1)
    line_db = anatomy.visceral_db - anatomy.a_line_decay_db * (orders - 1)
    line_amplitude = np.array([specular_amplitude(v, spacing, config) for v in line_db])
    density = 2.0 / resolution_cell_mm2(config)
    beam_thickness = math.sqrt(math.pi) * config.elevation_sigma_mm
    depth = bottom - shallowest
    n = rng.poisson(density * 2 * half_width * depth * 2 * half_slab / beam_thickness)
    offset = rng.uniform(0.3, depth, n)
    haze_db = rng.uniform(-14.0, -6.0) - rng.uniform(0.4, 0.8) * offset
    points = (np.concatenate([np.tile(x, orders.size), rng.uniform(-half_width, half_width, n)]),
              np.concatenate([np.repeat(orders, x.size), np.ones(n)]).astype(np.float64),
              np.concatenate([rng.normal(0.0, anatomy.lung_roughness_mm, x.size * orders.size), offset]),
              np.concatenate([np.full(x.size * orders.size, np.nan), rng.uniform(-half_slab, half_slab, n)]),
              np.concatenate([np.repeat(line_amplitude, x.size),
                              10.0 ** (haze_db / 20.0) / math.sqrt(density * config.pixel_spacing_mm**2)]))
    order = np.argsort(points[0], kind="stable")  # sorted by x: each frame interpolates the pleura's depth at x
    return _Reverberations(*(p[order] for p in points))

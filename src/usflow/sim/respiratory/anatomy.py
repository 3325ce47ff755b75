"""Body-coordinate anatomy of a respiratory clip (mm): :class:`Anatomy` (skin, the fat / muscle fascia, an
optional intermuscular fascia, the interface ``Y_p(X)``, ribs, liver vessels, specular levels, tissue labels of
points) and its random drawing per seed (:func:`draw_anatomy`: fascia profile, ribs, liver vessels)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usflow.sim.config import PhantomConfig
from usflow.sim.respiratory.kernels import tissue_kernel
from usflow.sim.respiratory.maps import interface_depth

PROFILE_STEP_MM = 0.05  # sampling of the fat / muscle boundary along X


@dataclass(frozen=True)
class Anatomy:
    """Body-coordinate anatomy (mm).

    interface: (4,) float64 ``[d, s, 1/R, c]`` of ``Y_p(X)`` (pleura or diaphragm, :func:`interface_depth`);
    skin_mm: dermis depth; fascia_x0_mm, fascia_mm: the fat / muscle boundary's depth (P,) sampled every
    ``PROFILE_STEP_MM`` from ``fascia_x0_mm`` (linear in between); muscle_fascia: share of the way from that
    boundary to ``Y_p`` of an intermuscular fascia, or None; ribs: (R, 4) ellipses ``[x, y, a, b]``; vessels:
    (V, 3) liver vessels ``[x, y, radius]``, vessel_walls: (V,) bool, the vessel has a bright wall;
    parietal_db, visceral_db: specular levels of the chest-wall side and the deep side of the interface (pleura
    or diaphragm); a_line_decay_db: loss per reverberation order; liver_db: liver echogenicity re muscle;
    lung_roughness_mm: depth jitter of the lung surface and the A-lines.
    """

    view: str
    interface: np.ndarray
    skin_mm: float
    fascia_x0_mm: float
    fascia_mm: np.ndarray
    muscle_fascia: float | None
    ribs: np.ndarray
    vessels: np.ndarray
    vessel_walls: np.ndarray
    parietal_db: float
    visceral_db: float
    a_line_decay_db: float
    liver_db: float
    lung_roughness_mm: float

    def fascia_depth(self, x: np.ndarray) -> np.ndarray:
        """Depth (mm) of the fat / muscle boundary at body ``x`` (mm), any shape."""
        grid = self.fascia_x0_mm + PROFILE_STEP_MM * np.arange(self.fascia_mm.size)
        return np.interp(x, grid, self.fascia_mm)

    def tissue(self, x: np.ndarray, y: np.ndarray, deep: np.ndarray | bool) -> np.ndarray:
        """:class:`~usflow.sim.tissue.TissueType` (N,) uint8 of body points ``(x, y)`` (N,) mm in the chest wall
        (skin, fat, muscle, rib) or, where ``deep``, below the interface (lung: GEL, no echo and no attenuation; liver:
        MUSCLE's attenuation; its vessels: VEIN)."""
        x, y = np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(y, dtype=np.float64)
        deep = np.broadcast_to(np.asarray(deep, dtype=bool), x.shape).copy()
        out = np.empty(x.size, dtype=np.uint8)
        tissue_kernel(x, y, deep, 0.0, self.view == "lung", self.interface, self.skin_mm, self.fascia_x0_mm,
                      PROFILE_STEP_MM, self.fascia_mm, self.ribs, self.vessels, out)
        return out


def draw_anatomy(rng: np.random.Generator, config: PhantomConfig, view: str, half_width_mm: float) -> Anatomy:
    """Random anatomy of one clip over ``|X| <= half_width_mm`` (ranges: ``docs/simulator.md``)."""
    lung = view == "lung"
    if lung:
        interface = np.array([rng.uniform(10.0, 20.0), rng.uniform(-0.08, 0.08), 1.0 / rng.uniform(100.0, 300.0),
                              rng.uniform(-20.0, 20.0)])
    else:
        interface = np.array([rng.uniform(12.0, 25.0), rng.uniform(-0.1, 0.1), 1.0 / rng.uniform(40.0, 80.0),
                              rng.uniform(-10.0, 10.0)])
    skin = rng.uniform(*config.skin_thickness_mm)
    fascia_x0 = -half_width_mm - 5.0
    grid = fascia_x0 + PROFILE_STEP_MM * np.arange(int(2 * (half_width_mm + 5.0) / PROFILE_STEP_MM) + 2)
    fascia = _fascia_profile(rng, grid, skin, interface)
    muscle_fascia = rng.uniform(0.35, 0.65) if rng.random() < 0.6 else None
    n_ribs = int(rng.integers(1, 3)) if lung else int(rng.random() < 0.5)
    ribs = _draw_ribs(rng, n_ribs, interface, lambda x: np.interp(x, grid, fascia))
    vessels = np.zeros((0, 3)) if lung else _draw_liver_vessels(rng, interface, config.field_of_view_mm)
    return Anatomy(
        view, interface, skin, fascia_x0, fascia, muscle_fascia, ribs, vessels, rng.random(len(vessels)) < 0.5,
        parietal_db=rng.uniform(6.0, 12.0),
        visceral_db=rng.uniform(24.0, 30.0) if lung else rng.uniform(18.0, 24.0),
        a_line_decay_db=rng.uniform(5.0, 10.0),
        liver_db=rng.uniform(-3.0, 3.0),
        lung_roughness_mm=rng.uniform(0.015, 0.035),
    )


def _fascia_profile(rng: np.random.Generator, x: np.ndarray, skin_mm: float, interface: np.ndarray) -> np.ndarray:
    """Depths (mm) at ``x`` of the fat / muscle boundary: skin plus 1.5 mm to 40 % of the wall of fat, following
    30-70 % of the interface's shape, undulating by 0.2-0.6 mm (wavelength 15-40 mm); at least 0.5 mm below the
    skin and 2 mm above the interface."""
    fat = rng.uniform(1.5, 0.4 * (interface[0] - skin_mm))
    share, amplitude = rng.uniform(0.3, 0.7), rng.uniform(0.2, 0.6)
    k, phase = 2 * np.pi / rng.uniform(15.0, 40.0), rng.uniform(0.0, 2 * np.pi)
    pleura = interface_depth(x, interface)
    y = skin_mm + fat + share * (pleura - interface[0]) + amplitude * np.sin(k * x + phase)
    return np.clip(y, skin_mm + 0.5, pleura - 2.0)


def _draw_ribs(rng: np.random.Generator, n_ribs: int, interface: np.ndarray, fascia_depth) -> np.ndarray:
    """(n_ribs, 4) rib ellipses ``[x, y, a, b]`` (mm) in the muscle (below ``fascia_depth(x)``), 0.5-1.5 mm above
    the interface: two ribs around a 14-22 mm intercostal space, or one rib 8-16 mm beside the centre."""
    half_widths = rng.uniform(5.0, 7.0, n_ribs)
    if n_ribs == 2:
        space, centre = rng.uniform(14.0, 22.0), rng.uniform(-4.0, 4.0)
        centres = centre + np.array([-1.0, 1.0]) * (space / 2 + half_widths)
    else:
        centres = rng.choice([-1.0, 1.0], n_ribs) * rng.uniform(8.0, 16.0, n_ribs)
    ribs = []
    for x, a in zip(centres, half_widths):
        span = np.linspace(x - a, x + a, 9)
        bottom = interface_depth(span, interface).min() - rng.uniform(0.5, 1.5)
        room = bottom - fascia_depth(span).max() - 0.3
        b = max(min(rng.uniform(2.0, 3.5), room / 2), 1.0)
        ribs.append((x, bottom - b, a, b))
    return np.array(ribs, dtype=np.float64).reshape(-1, 4)


def _draw_liver_vessels(rng: np.random.Generator, interface: np.ndarray, fov_mm: float) -> np.ndarray:
    """(V, 3) liver vessels ``[x, y, radius]`` (mm), 0-2, at least 2 mm below the diaphragm, inside the image and
    1 mm or more apart (a draw that breaks this is dropped)."""
    vessels = []
    for _ in range(int(rng.integers(0, 3))):
        r, x = rng.uniform(1.5, 3.5), rng.uniform(-15.0, 15.0)
        top, bottom = float(interface_depth(x, interface)) + r + 2.0, fov_mm - r
        y = rng.uniform(top, max(top, bottom))
        if top < bottom and all(math.hypot(x - vx, y - vy) > r + vr + 1.0 for vx, vy, vr in vessels):
            vessels.append((x, y, r))
    return np.array(vessels, dtype=np.float64).reshape(-1, 3)

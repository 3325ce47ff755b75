"""Random anatomy of one phantom "location": layers, femoral vessels, optional bone.

Body coordinates (mm) of the undeformed tissue: ``X`` lateral along the scan line, ``Y`` depth below the
skin surface (``Y = 0`` touches the probe). The anatomy spans ``|X| <= lateral_extent + FOV/2 + 30`` mm so
that the probe can be placed anywhere in ``|probe_x| <= lateral_extent``.

Layers (top to bottom): skin, subcutaneous fat, superficial fascia, muscle (the blue gel), optionally an
intermuscular fascia. In the muscle: the femoral vein and the femoral artery side by side (centres 12-28 mm
deep), optionally a superficial (saphenous) vein in the fat, a deep (profunda) artery / vein pair further
out, and the femur. Interfaces (dermis line, fascia, septa) are kept as curves for
:mod:`usflow.sim.scatterers`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from usflow.sim.config import PhantomConfig
from usflow.sim.tissue import TissueType

__all__ = ["Vessel", "Bone", "Anatomy", "generate_anatomy"]

_PROFILE_STEP_MM = 0.25  # sampling of the layer-depth profiles along X


@dataclass(frozen=True)
class Vessel:
    """Elliptical vessel in body coordinates (relaxed, no probe force).

    kind: "vein" or "artery"; (x_mm, y_mm): centre; (a_mm, b_mm): lateral / vertical lumen semi-axes;
    wall_mm: wall thickness (the outer boundary is the ellipse with semi-axes a + wall, b + wall).
    """

    kind: str
    x_mm: float
    y_mm: float
    a_mm: float
    b_mm: float
    wall_mm: float

    def __post_init__(self) -> None:
        for name in ("x_mm", "y_mm", "a_mm", "b_mm", "wall_mm"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def outer_radius_mm(self) -> float:
        return max(self.a_mm, self.b_mm) + self.wall_mm


@dataclass(frozen=True)
class Bone:
    """Circular bone cross-section (femur), centre (x_mm, y_mm) and radius (mm)."""

    x_mm: float
    y_mm: float
    radius_mm: float

    def __post_init__(self) -> None:
        for name in ("x_mm", "y_mm", "radius_mm"):
            object.__setattr__(self, name, float(getattr(self, name)))


@dataclass(frozen=True)
class Anatomy:
    """One random location.

    profile_x_mm: (P,) uniform X samples of the layer profiles; skin_bottom_mm, fat_bottom_mm: (P,) depths of
    the dermis / fat and the fat / fascia interfaces; fascia_mm: thickness of the fascia sheets;
    deep_fascia_mm: (P,) top of an intermuscular fascia or None; septa: (S, 4) fat septa segments
    (x0, y0, x1, y1); vessels, bone.
    """

    profile_x_mm: np.ndarray
    skin_bottom_mm: np.ndarray
    fat_bottom_mm: np.ndarray
    fascia_mm: float
    deep_fascia_mm: np.ndarray | None
    septa: np.ndarray
    vessels: tuple[Vessel, ...]
    bone: Bone | None

    def labels(self, x_mm: np.ndarray, y_mm: np.ndarray) -> np.ndarray:
        """:class:`TissueType` (uint8) at body points; ``x_mm``, ``y_mm`` of any equal shape, mm."""
        x = np.ascontiguousarray(x_mm, dtype=np.float64)
        y = np.ascontiguousarray(y_mm, dtype=np.float64)
        out = np.empty(x.shape, dtype=np.uint8)
        _labels_kernel(x.ravel(), y.ravel(), self.profile_x_mm[0], _PROFILE_STEP_MM, self._layer_table,
                       self._vessel_table, self._bone_table, out.ravel())
        return out

    def layer_depths(self, x_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Depths (mm) of the dermis / fat and fat / muscle interfaces at lateral positions ``x_mm``."""
        return (np.interp(x_mm, self.profile_x_mm, self.skin_bottom_mm),
                np.interp(x_mm, self.profile_x_mm, self.fat_bottom_mm))

    @cached_property
    def _layer_table(self) -> np.ndarray:
        """(5, P): bottoms of skin, fat, superficial fascia; top and bottom of the deep fascia (-1: none)."""
        deep = np.full_like(self.skin_bottom_mm, -1.0) if self.deep_fascia_mm is None else self.deep_fascia_mm
        return np.stack([self.skin_bottom_mm, self.fat_bottom_mm, self.fat_bottom_mm + self.fascia_mm,
                         deep, np.where(deep >= 0, deep + self.fascia_mm, -1.0)])

    @cached_property
    def _vessel_table(self) -> np.ndarray:
        rows = [(v.x_mm, v.y_mm, v.a_mm, v.b_mm, v.wall_mm, float(v.kind == "artery")) for v in self.vessels]
        return np.array(rows, dtype=np.float64).reshape(-1, 6)

    @cached_property
    def _bone_table(self) -> np.ndarray:
        b = self.bone
        return np.array([b.x_mm, b.y_mm, b.radius_mm] if b else [0.0, 0.0, 0.0], dtype=np.float64)


def _anatomy_half_width_mm(config: PhantomConfig) -> float:
    """Lateral half-width (mm) of the generated anatomy around X = 0."""
    return config.lateral_extent_mm + config.field_of_view_mm / 2 + 30.0


_GEL, _SKIN, _FAT, _MUSCLE, _VEIN, _ARTERY, _WALL, _BONE, _FASCIA = (int(t) for t in TissueType)  # for the kernel


@njit(cache=True)
def _labels_kernel(x, y, x0, dx, layers, vessels, bone, out):
    n_profile = layers.shape[1]
    for n in range(x.size):
        px = x[n]
        py = y[n]
        if py < 0.0:
            out[n] = _GEL
            continue
        if bone[2] > 0.0 and (px - bone[0]) ** 2 + (py - bone[1]) ** 2 <= bone[2] ** 2:
            out[n] = _BONE
            continue
        label = -1
        for k in range(vessels.shape[0]):
            dxv = px - vessels[k, 0]
            dyv = py - vessels[k, 1]
            if (dxv / vessels[k, 2]) ** 2 + (dyv / vessels[k, 3]) ** 2 <= 1.0:
                label = _ARTERY if vessels[k, 5] > 0.5 else _VEIN
                break
            wall = vessels[k, 4]
            if (dxv / (vessels[k, 2] + wall)) ** 2 + (dyv / (vessels[k, 3] + wall)) ** 2 <= 1.0:
                label = _WALL
                break
        if label >= 0:
            out[n] = label
            continue
        f = min(max((px - x0) / dx, 0.0), n_profile - 1.000001)
        i = int(f)
        f -= i
        g = 1.0 - f
        if py < layers[0, i] * g + layers[0, i + 1] * f:
            out[n] = _SKIN
        elif py < layers[1, i] * g + layers[1, i + 1] * f:
            out[n] = _FAT
        elif py < layers[2, i] * g + layers[2, i + 1] * f or (
            layers[3, i] * g + layers[3, i + 1] * f <= py < layers[4, i] * g + layers[4, i + 1] * f
        ):
            out[n] = _FASCIA
        else:
            out[n] = _MUSCLE


def _smooth_profile(rng: np.random.Generator, x: np.ndarray, mean: float, amplitude: float) -> np.ndarray:
    """``mean`` plus three random sinusoids (wavelengths 25-90 mm), total peak amplitude ≈ ``amplitude``."""
    out = np.full_like(x, mean)
    for weight in (0.6, 0.3, 0.1):
        wavelength = rng.uniform(25.0, 90.0)
        out += amplitude * weight * np.sin(2 * np.pi * x / wavelength + rng.uniform(0, 2 * np.pi))
    return out


def generate_anatomy(seed: int, config: PhantomConfig, centre_x_mm: float = 0.0) -> Anatomy:
    """Random anatomy of location ``seed`` (same seed and config → identical anatomy), its femoral pair and
    femur placed around ``centre_x_mm`` (where the probe palpates the location)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x0A7A]))
    half = _anatomy_half_width_mm(config)
    x = np.arange(-half, half + _PROFILE_STEP_MM / 2, _PROFILE_STEP_MM)
    skin = np.maximum(_smooth_profile(rng, x, rng.uniform(*config.skin_thickness_mm), 0.25), 0.8)
    fat = skin + np.maximum(_smooth_profile(rng, x, rng.uniform(*config.fat_thickness_mm), rng.uniform(0.5, 1.5)), 1.5)
    vessels = _femoral_pair(rng, config, x, fat, centre_x_mm)
    vessels += _optional_vessels(rng, config, x, skin, fat, vessels)
    bone = _bone(rng, config, vessels, centre_x_mm)
    deepest = max(v.y_mm + v.b_mm + v.wall_mm for v in vessels[:2])
    deep_fascia = None
    if rng.random() < 0.6 and deepest + 3.0 < config.field_of_view_mm - 2.0:
        deep_fascia = _smooth_profile(rng, x, rng.uniform(deepest + 3.0, config.field_of_view_mm - 2.0), 1.5)
    return Anatomy(x, skin, fat, rng.uniform(*config.fascia_thickness_mm), deep_fascia, _septa(rng, x, skin, fat),
                   tuple(vessels), bone)


def _min_centre_depth(config: PhantomConfig, b_mm: float) -> float:
    """Shallowest centre keeping the collapse displacement (support ``collapse_support · b``) below the skin."""
    return config.collapse_support * b_mm + 1.0


def _femoral_pair(rng, config: PhantomConfig, x, fat, centre_x_mm: float) -> list[Vessel]:
    """Femoral vein and artery side by side, the pair's midpoint ``vessel_offset_mm`` beside ``centre_x_mm``."""
    lo_depth, hi_depth = config.vessel_depth_mm
    rv = rng.uniform(*config.vein_diameter_mm) / 2
    a, b, wall = rv / np.sqrt(rng.uniform(0.8, 1.0)), rv * np.sqrt(rng.uniform(0.8, 1.0)), rng.uniform(0.4, 0.6)
    ra = rng.uniform(*config.artery_diameter_mm) / 2
    aa, ba, wall_a = ra / np.sqrt(rng.uniform(0.92, 1.0)), ra * np.sqrt(rng.uniform(0.92, 1.0)), rng.uniform(0.9, 1.2)
    side = rng.choice([-1.0, 1.0])
    spacing = a + wall + rng.uniform(1.5, 5.0) + aa + wall_a
    middle = centre_x_mm + rng.uniform(*config.vessel_offset_mm)
    vx, ax = middle - side * spacing / 2, middle + side * spacing / 2

    def depth_floor(cx, semi_b, w):
        return max(float(np.interp(cx, x, fat)) + semi_b + w + 2.0, _min_centre_depth(config, semi_b))

    shallowest = max(lo_depth, depth_floor(vx, b, wall))
    vy = rng.uniform(shallowest, max(shallowest, hi_depth))
    ay = max(float(np.clip(vy + rng.uniform(-5.0, 2.0), lo_depth - 2.0, hi_depth)), depth_floor(ax, ba, wall_a))
    return [Vessel("vein", vx, vy, a, b, wall), Vessel("artery", ax, ay, aa, ba, wall_a)]


def _clear_of(vessel: Vessel, others, gap_mm: float = 2.0) -> bool:
    return all(np.hypot(vessel.x_mm - o.x_mm, vessel.y_mm - o.y_mm) >= vessel.outer_radius_mm + o.outer_radius_mm + gap_mm
               for o in others)


def _optional_vessels(rng, config: PhantomConfig, x, skin, fat, existing: list[Vessel]) -> list[Vessel]:
    """Superficial (saphenous) vein in the fat and a deep artery / vein pair, each with its probability."""
    out: list[Vessel] = []
    span = config.lateral_extent_mm
    if rng.random() < config.saphenous_probability:
        for _ in range(20):
            r, cx = rng.uniform(1.5, 2.5), rng.uniform(-span, span)
            top, bottom = float(np.interp(cx, x, skin)), float(np.interp(cx, x, fat))
            cy = (top + bottom) / 2
            v = Vessel("vein", cx, cy, r * 1.1, r * 0.9, 0.3)
            if bottom - top >= 2 * r + 2.0 and cy >= _min_centre_depth(config, v.b_mm) and _clear_of(v, existing + out, 8.0):
                out.append(v)
                break
    if rng.random() < config.deep_pair_probability:
        for _ in range(20):
            side = rng.choice([-1.0, 1.0])
            cx = existing[0].x_mm + side * rng.uniform(18.0, 45.0)
            cy = rng.uniform(26.0, 34.0)
            rv, ra = rng.uniform(3.0, 4.5), rng.uniform(2.5, 3.5)
            vein = Vessel("vein", cx, cy, rv * 1.05, rv * 0.95, 0.4)
            ax = cx + rng.choice([-1.0, 1.0]) * (rv + ra + rng.uniform(2.0, 4.0) + 1.4)
            artery = Vessel("artery", ax, cy + rng.uniform(-2.0, 2.0), ra, ra, 0.8)
            if _clear_of(vein, existing + out) and _clear_of(artery, existing + out + [vein]):
                out += [vein, artery]
                break
    return out


def _bone(rng, config: PhantomConfig, vessels: list[Vessel], centre_x_mm: float) -> Bone | None:
    if rng.random() >= config.bone_probability:
        return None
    for _ in range(30):
        radius = rng.uniform(10.0, 15.0)
        bone = Bone(centre_x_mm + rng.uniform(-25.0, 25.0), rng.uniform(30.0, 38.0) + radius, radius)
        if all(np.hypot(bone.x_mm - v.x_mm, bone.y_mm - v.y_mm) >= radius + v.outer_radius_mm + 3.0 for v in vessels):
            return bone
    return None


def _septa(rng, x, skin, fat) -> np.ndarray:
    """Short, nearly horizontal connective septa inside the fat: (S, 4) segments (x0, y0, x1, y1)."""
    segments = []
    for _ in range(int(rng.integers(6, 16))):
        x0 = rng.uniform(x[0], x[-1])
        x1 = x0 + rng.uniform(4.0, 15.0)
        frac = rng.uniform(0.25, 0.75)
        top, bottom = np.interp([x0, x1], x, skin), np.interp([x0, x1], x, fat)
        y0, y1 = top + frac * (bottom - top) + rng.uniform(-0.4, 0.4, 2)
        segments.append((x0, y0, x1, y1))
    return np.array(segments, dtype=np.float64)

"""Lung ultrasound video under a static linear probe, with respiratory motion and exact ground truth.

One seed draws a view, an anatomy, a motion field and a breathing schedule; the scatterers are generated once
and moved analytically in every frame, which :class:`~usflow.sim.bmode.BModeImager` beamforms (PSF, attenuation
along the beams, electronic noise, TGC, log compression, all as for the phantom).

Anatomy, in body coordinates ``(X, Y)`` (mm, ``X`` lateral from the probe centre, ``Y`` depth below the skin):
skin, subcutaneous fat and chest-wall muscle (with the dermis line, the fat / muscle fascia and an optional
intermuscular fascia as specular lines) above an interface ``Y_p(X) = d + s·X + ((X − c)² − c²) / 2R``:

* ``view="lung"``: the pleural line (a weak parietal line on the chest-wall side, a bright rough visceral line
  on the lung side) over aerated lung, which shows no tissue; A-lines, reverberations between the probe face
  and the pleura, at ``k`` times its depth in every column (``k = 2, 3, …``), fading by a fixed number of dB per
  order, and a faint subpleural haze, both fixed in the probe frame; 1-2 ribs, ellipses in the muscle just
  above the pleura, with a bright upper surface and an acoustic shadow (bone attenuation along the beam);
* ``view="subcostal"``: a bright domed diaphragm line over liver speckle with 0-2 anechoic vessels, 0-1 rib.

Motion (``b(t)``: breathing level, 0 at end-expiration, one ``sin^(2n)`` bump per breath):

* chest wall ``φ_t(X, Y) = (X, Y) + b(t) · h(Y) · (a_x m_x(X), a_y m_y(X))`` with ``h(Y) = q / (1 + q)``,
  ``q = (Y / L)²``, and smooth lateral modulations ``m(X) = 1 + Σ c_j T_j(X / W)`` (Chebyshev polynomials): the
  probe holds the skin, the wall is pushed against it more with depth (``a_y < 0``, toward the probe), with
  some lateral (craniocaudal) motion;
* below the interface, the lung or liver slides along it by ``σ(t) = S · b(t)``,
  ``Σ_σ(X, Y) = (X + σ, Y + Y_p(X + σ) − Y_p(X))``, then moves with the wall: ``φ_t ∘ Σ_σ(t)``. The sliding
  keeps the interface on itself (no gap, no overlap) and ``Σ_a ∘ Σ_b = Σ_{a+b}``;
* out of plane, each diffuse scatterer moves by ``e(t) = drift(t) + E · b(t) · h(Y)`` and is weighted by the
  elevational beam ``exp(−(z − e)² / 2σ_e²)``, so speckle decorrelates; specular lines extend in elevation.

Ground truth of frame ``i`` at pixel ``x``: ``P = φ_i⁻¹(x)`` by fixed-point iteration; a chest-wall pixel
(``P_Y < Y_p(P_X)``) has ``u = φ_0(P) − x``, a liver pixel ``u = φ_0(Σ_{σ_0 − σ_i}(P)) − x`` (pixels). It is
NaN below the pleura in the lung view, in and below ribs (the shadow), where the source lies outside the first
frame's image or in its rib shadow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from numba import njit
from scipy.optimize import brentq

from usflow.sim.bmode import BModeImager
from usflow.sim.config import Echo, PhantomConfig
from usflow.sim.psf import resolution_cell_mm2, specular_amplitude
from usflow.sim.sequences import _positive, _require
from usflow.sim.tissue import TissueType
from usflow.sim.video import VideoFrame

__all__ = ["RespiratorySequence", "simulate_respiratory"]

VIEWS = ("lung", "subcostal")
MAX_FRAMES = 1000
RATE_RANGE_BPM = (8.0, 30.0)
MIN_FRAME_RATE_HZ = 1.0
_SUBCOSTAL_PROBABILITY = 0.5
_MARGIN_MM = 3.0  # tissue beyond the image on each side: the largest motion (about 2 mm) plus a safety margin
_ELEVATION_CUTOFF_SIGMAS = 3.0  # diffuse scatterers further from the beam (weight < 1.1 %) are skipped
_BEAM_SAMPLES = 1025  # the elevational beam profile tabulated on [0, cutoff]: interpolation error < 1e-6
_PROFILE_STEP_MM = 0.05  # sampling of the fat / muscle boundary along X
_HAZE_ELEVATION_PER_SLIDE = 1.0  # mm of elevational shift of the subpleural haze per mm of lung sliding
_INVERSION_TOLERANCE_MM = 1e-8
_INVERSION_MAX_ITERATIONS = 60
_FAST_WITH_NAN = {"nsz", "arcp", "contract", "afn", "reassoc"}  # specular scatterers have z = NaN


@dataclass
class RespiratorySequence:
    """A respiratory clip: frames[i].flow is the ground truth from frames[0] to frame i (NaN where undefined).

    seed: the clip's seed; frames: :class:`~usflow.sim.video.VideoFrame` (image (H, W) uint8, flow (H, W, 2)
    float32, time_s = i / frame_rate_hz); rate_bpm: the clip's true mean breathing rate (breaths per minute);
    view: "lung" | "subcostal"; pleura_depth_px: row coordinate of the pleural line (or diaphragm) in the centre
    column of frame 0 (pixel centres at integer rows); pixel_spacing_mm: side of one pixel.
    """

    seed: int
    frames: list[VideoFrame]
    frame_rate_hz: float
    rate_bpm: float
    view: str
    pleura_depth_px: float
    pixel_spacing_mm: float
    kind: str = "respiratory"


def simulate_respiratory(seed: int, config: PhantomConfig = PhantomConfig(), *, n_frames: int = 600,
                         frame_rate_hz: float = 10.0, rate_bpm: float | None = None,
                         view: str | None = None, min_duration_s: float = 60.0) -> RespiratorySequence:
    """Lung ultrasound clip of ``n_frames`` frames at ``frame_rate_hz`` (>= 1 Hz; frame ``i`` at
    ``t = i / frame_rate_hz``) with breathing at ``rate_bpm`` (``None``: drawn per seed in [8, 30]) in ``view``
    ("lung" | "subcostal", ``None``: drawn per seed). ``n_frames`` is at most 1000 and the clip,
    ``n_frames / frame_rate_hz``, lasts at least ``min_duration_s`` (lower it for short test clips). Frame 0 is at
    end-expiration; every frame's flow is its ground truth from frame 0. Same arguments → identical arrays."""
    _require(isinstance(seed, Integral) and not isinstance(seed, bool) and seed >= 0, "seed", "a non-negative int",
             seed)
    _require(isinstance(config, PhantomConfig), "config", "a PhantomConfig", config)
    _require(isinstance(n_frames, Integral) and not isinstance(n_frames, bool) and 2 <= n_frames <= MAX_FRAMES,
             "n_frames", f"an int in [2, {MAX_FRAMES}]", n_frames)
    frame_rate_hz = _positive(frame_rate_hz, "frame_rate_hz")
    _require(frame_rate_hz >= MIN_FRAME_RATE_HZ, "frame_rate_hz", f"at least {MIN_FRAME_RATE_HZ} Hz (twice the "
             f"fastest breathing, {RATE_RANGE_BPM[1]:.0f}/min)", frame_rate_hz)
    _require(isinstance(min_duration_s, Real) and math.isfinite(min_duration_s) and min_duration_s >= 0,
             "min_duration_s", "a finite number >= 0 (s)", min_duration_s)
    duration_s = n_frames / frame_rate_hz
    _require(duration_s >= min_duration_s, "n_frames / frame_rate_hz", f"a clip of at least min_duration_s = "
             f"{min_duration_s} s (lower min_duration_s for short clips)", duration_s)
    _require(rate_bpm is None or (isinstance(rate_bpm, Real) and RATE_RANGE_BPM[0] <= rate_bpm <= RATE_RANGE_BPM[1]),
             "rate_bpm", f"None or a rate in [{RATE_RANGE_BPM[0]}, {RATE_RANGE_BPM[1]}] breaths/min", rate_bpm)
    _require(view is None or view in VIEWS, "view", f"None or one of {VIEWS}", view)
    scene = _RespiratoryScene(int(seed), config, _choose_view(int(seed), view), _choose_rate(int(seed), rate_bpm),
                              duration_s)
    frames = scene.render_all([i / frame_rate_hz for i in range(n_frames)])
    return RespiratorySequence(int(seed), frames, frame_rate_hz, scene.rate_bpm, scene.view,
                               scene.pleura_depth_px(0.0), config.pixel_spacing_mm)


def _rng(seed: int, stream: int) -> np.random.Generator:
    """The generator of one random stream of a seed (view, rate, anatomy, …, each frame's noise)."""
    return np.random.Generator(np.random.SFC64(np.random.SeedSequence([seed, 0x12E5, stream])))


def _choose_view(seed: int, view: str | None) -> str:
    if view is not None:
        return view
    return "subcostal" if _rng(seed, 1).random() < _SUBCOSTAL_PROBABILITY else "lung"


def _choose_rate(seed: int, rate_bpm: float | None) -> float:
    return float(rate_bpm) if rate_bpm is not None else float(_rng(seed, 2).uniform(*RATE_RANGE_BPM))


# ----------------------------------------------------------------------------------------------- anatomy


@dataclass(frozen=True)
class _Anatomy:
    """Body-coordinate anatomy (mm).

    interface: (4,) float64 ``[d, s, 1/R, c]`` of ``Y_p(X)`` (pleura or diaphragm, :func:`_interface_depth`);
    skin_mm: dermis depth; fascia_x0_mm, fascia_mm: the fat / muscle boundary's depth (P,) sampled every
    ``_PROFILE_STEP_MM`` from ``fascia_x0_mm`` (linear in between); muscle_fascia: share of the way from that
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
        grid = self.fascia_x0_mm + _PROFILE_STEP_MM * np.arange(self.fascia_mm.size)
        return np.interp(x, grid, self.fascia_mm)

    def tissue(self, x: np.ndarray, y: np.ndarray, deep: np.ndarray | bool) -> np.ndarray:
        """:class:`TissueType` (N,) uint8 of body points ``(x, y)`` (N,) mm in the chest wall (skin, fat,
        muscle, rib) or, where ``deep``, below the interface (lung: GEL, no echo and no attenuation; liver:
        MUSCLE's attenuation; its vessels: VEIN)."""
        x, y = np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(y, dtype=np.float64)
        deep = np.broadcast_to(np.asarray(deep, dtype=bool), x.shape).copy()
        out = np.empty(x.size, dtype=np.uint8)
        _tissue_kernel(x, y, deep, 0.0, self.view == "lung", self.interface, self.skin_mm, self.fascia_x0_mm,
                       _PROFILE_STEP_MM, self.fascia_mm, self.ribs, self.vessels, out)
        return out


def _draw_anatomy(rng: np.random.Generator, config: PhantomConfig, view: str, half_width_mm: float) -> _Anatomy:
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
    grid = fascia_x0 + _PROFILE_STEP_MM * np.arange(int(2 * (half_width_mm + 5.0) / _PROFILE_STEP_MM) + 2)
    fascia = _fascia_profile(rng, grid, skin, interface)
    muscle_fascia = rng.uniform(0.35, 0.65) if rng.random() < 0.6 else None
    n_ribs = int(rng.integers(1, 3)) if lung else int(rng.random() < 0.5)
    ribs = _draw_ribs(rng, n_ribs, interface, lambda x: np.interp(x, grid, fascia))
    vessels = np.zeros((0, 3)) if lung else _draw_liver_vessels(rng, interface, config.field_of_view_mm)
    return _Anatomy(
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
    pleura = _interface_depth(x, interface)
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
        bottom = _interface_depth(span, interface).min() - rng.uniform(0.5, 1.5)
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
        top, bottom = float(_interface_depth(x, interface)) + r + 2.0, fov_mm - r
        y = rng.uniform(top, max(top, bottom))
        if top < bottom and all(math.hypot(x - vx, y - vy) > r + vr + 1.0 for vx, vy, vr in vessels):
            vessels.append((x, y, r))
    return np.array(vessels, dtype=np.float64).reshape(-1, 3)


# ------------------------------------------------------------------------------------------------ motion


@dataclass(frozen=True)
class _Motion:
    """Motion field of one clip at breathing level 1.

    field: (10,) float64 ``[a_x, a_y, L, W, c_x1, c_x2, c_x3, c_y1, c_y2, c_y3]`` of the chest-wall displacement
    (:func:`_wall_point`, mm); slide_mm: sliding ``S`` of the lung / liver along the interface;
    elevation_breath_mm: ``E``; drift_mm, drift_period_s, drift_phase: the slow elevational drift
    ``drift_mm · sin(2π t / drift_period_s + drift_phase)``.
    """

    field: np.ndarray
    slide_mm: float
    elevation_breath_mm: float
    drift_mm: float
    drift_period_s: float
    drift_phase: float

    def drift(self, time_s: float) -> float:
        """Elevational offset (mm) of the imaging plane at ``time_s``, the same for every scatterer."""
        return self.drift_mm * math.sin(2 * math.pi * time_s / self.drift_period_s + self.drift_phase)


def _draw_motion(rng: np.random.Generator, view: str, depth_mm: float, half_width_mm: float) -> _Motion:
    """Random motion of one clip whose interface lies ``depth_mm`` deep, for ``|X| <= half_width_mm``."""
    a_y = -rng.uniform(0.6, 1.2)
    a_x = rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 0.4) * -a_y
    modulation = []
    for _ in range(2):  # lateral and axial: Chebyshev coefficients with |m(X) − 1| <= β, β in [0.1, 0.25]
        c = rng.normal(size=3)
        modulation.extend(c * rng.uniform(0.1, 0.25) / np.abs(c).sum())
    field = np.array([a_x, a_y, rng.uniform(0.5, 0.8) * depth_mm, half_width_mm + 5.0, *modulation])
    slide = math.copysign(rng.uniform(0.3, 0.8) if view == "lung" else rng.uniform(0.3, 0.6), a_x) * -a_y
    return _Motion(field, slide, rng.uniform(0.1, 0.3), rng.uniform(0.2, 0.5), rng.uniform(20.0, 60.0),
                   rng.uniform(0.0, 2 * np.pi))


@dataclass(frozen=True)
class _Breathing:
    """Breath schedule: breath ``k`` starts at ``starts_s[k]`` (end-expiration, ``starts_s[0] = 0``), lasts
    ``durations_s[k]`` and peaks at ``amplitudes[k]``; inhalation takes ``inhale_fraction`` of it; its level is
    ``amplitude · sin(π w)^(2·sharpness)``, ``w`` the breath's phase warped so that it peaks at
    ``inhale_fraction``. All arrays (K,) float64."""

    starts_s: np.ndarray
    durations_s: np.ndarray
    amplitudes: np.ndarray
    inhale_fraction: float
    sharpness: int

    def cycles(self, time_s: np.ndarray) -> np.ndarray:
        """Breaths completed since t = 0 (breath index plus the phase in [0, 1) of the current one)."""
        k = np.searchsorted(self.starts_s, time_s, side="right") - 1
        return k + (time_s - self.starts_s[k]) / self.durations_s[k]

    def level(self, time_s: float) -> float:
        """Breathing level ``b(t)`` (0 at end-expiration, ``amplitudes[k]`` at peak inhalation)."""
        cycles = float(self.cycles(np.array([time_s]))[0])
        k, phase = int(cycles), cycles - int(cycles)
        r = self.inhale_fraction
        w = phase / (2 * r) if phase < r else 0.5 + (phase - r) / (2 * (1 - r))
        return float(self.amplitudes[k] * math.sin(math.pi * w) ** (2 * self.sharpness))


def _draw_breathing(rng: np.random.Generator, rate_bpm: float, duration_s: float) -> _Breathing:
    """Breaths whose durations vary by ±2-5 % and amplitudes by ±10-30 % around 1, rescaled so that the mean
    rate over ``[0, duration_s]`` is exactly ``rate_bpm``."""
    period = 60.0 / rate_bpm
    count = int(duration_s / (0.7 * period)) + 2
    nominal = period * (1.0 + rng.uniform(0.02, 0.05) * rng.uniform(-1.0, 1.0, count))
    amplitudes = 1.0 + rng.uniform(0.1, 0.3) * rng.uniform(-1.0, 1.0, count)
    inhale, sharpness = rng.uniform(0.33, 0.45), int(rng.integers(1, 3))

    def schedule(scale: float) -> _Breathing:
        durations = nominal * scale
        return _Breathing(np.concatenate([[0.0], np.cumsum(durations)[:-1]]), durations, amplitudes, inhale, sharpness)

    def rate_error(scale: float) -> float:
        return float(schedule(scale).cycles(np.array([duration_s]))[0]) * 60.0 / duration_s - rate_bpm

    return schedule(brentq(rate_error, 0.8, 1.25, xtol=1e-13))


# -------------------------------------------------------------------------------------- numba point maps
# The maps are rational and polynomial (no exp / sin per point): every frame moves ~10⁵ scatterers and inverts
# the map at every pixel.


@njit(cache=True, inline="always")
def _interface_depth(x, interface):
    """``Y_p(x) = d + s·x + ((x − c)² − c²) / 2R`` (mm) for ``interface = [d, s, 1/R, c]``; scalar or array."""
    return interface[0] + interface[1] * x + ((x - interface[3]) ** 2 - interface[3] ** 2) * (0.5 * interface[2])


@njit(cache=True, inline="always")
def _depth_share(y, depth_scale):
    """``h(Y) = q / (1 + q)``, ``q = (Y / L)²``: 0 at the skin (held by the probe), ½ at ``L``, → 1 deeper."""
    q = (y / depth_scale) ** 2
    return q / (1.0 + q)


@njit(cache=True, inline="always")
def _wall_point(x, y, level, field):
    """Probe-frame position (mm) of chest-wall body point ``(x, y)`` at breathing level ``level``:
    ``(x, y) + level · h(y) · (a_x m_x(x), a_y m_y(x))``, ``m(x) = 1 + Σ c_j T_j(x / W)`` (Chebyshev T1-T3)."""
    h = level * _depth_share(y, field[2])
    t1 = x / field[3]
    t2 = 2.0 * t1 * t1 - 1.0
    t3 = t1 * (2.0 * t2 - 1.0)  # 4ξ³ − 3ξ
    mx = 1.0 + field[4] * t1 + field[5] * t2 + field[6] * t3
    my = 1.0 + field[7] * t1 + field[8] * t2 + field[9] * t3
    return x + h * field[0] * mx, y + h * field[1] * my


@njit(cache=True, inline="always")
def _slide_point(x, y, slide, interface):
    """``Σ_slide(x, y)``: a point below the interface slid ``slide`` mm along it."""
    return x + slide, y + _interface_depth(x + slide, interface) - _interface_depth(x, interface)


@njit(cache=True)
def _map_points(x, y, deep, level, slide, field, interface, out_x, out_y):
    """Forward map of body points ``(x, y)`` (N,) float64: ``φ(Σ_slide(p))`` where ``deep`` (N,) bool, else
    ``φ(p)``, at breathing level ``level``; results in ``out_x``, ``out_y`` (N,)."""
    for n in range(x.size):
        px, py = x[n], y[n]
        if deep[n]:
            px, py = _slide_point(px, py, slide, interface)
        out_x[n], out_y[n] = _wall_point(px, py, level, field)


@njit(cache=True, fastmath=True)
def _invert_wall_map(x, y, level, field, tolerance, max_iterations, out_x, out_y):
    """``φ⁻¹`` of probe-frame points ``(x, y)`` (N,) by the fixed-point iteration ``p ← x − b·u(p)`` (a
    contraction: ``b |∇u| < 0.3``), stopped when the step is below ``tolerance`` mm; results in ``out_x``,
    ``out_y`` (N,)."""
    for n in range(x.size):
        px, py = x[n], y[n]
        for _ in range(max_iterations):
            fx, fy = _wall_point(px, py, level, field)
            dx, dy = x[n] - fx, y[n] - fy
            px += dx
            py += dy
            if abs(dx) + abs(dy) < tolerance:
                break
        out_x[n], out_y[n] = px, py


@njit(cache=True, fastmath=_FAST_WITH_NAN)
def _move_scatterers(x, y, z, share, amplitude, deep, level, slide, drift, elevation_breath, beam, cutoff,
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
            px, py = _slide_point(px, py, slide, interface)
        out_x[m], out_y[m] = _wall_point(px, py, level, field)
        out_amplitude[m] = amplitude[n] * weight
        m += 1
    return m


@njit(cache=True, fastmath=_FAST_WITH_NAN)
def _place_reverberations(x, order, offset, z, amplitude, depth, elevation, beam, cutoff,
                          out_x, out_y, out_amplitude, start):
    """Probe-frame positions and beam-weighted amplitudes of :class:`_Reverberations` (``x, order, offset, z,
    amplitude`` (N,)) when the pleura lies ``depth`` (N,) mm deep at their ``x`` and the haze is shifted by
    ``elevation`` mm; written to ``out_*[start:]`` as :func:`_move_scatterers` does. Returns the end index."""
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
def _tissue_kernel(x, y, deep, slide, lung, interface, skin, fascia_x0, fascia_step, fascia, ribs, vessels, out):
    """:class:`TissueType` of points ``(x, y)`` (N,) mm into ``out`` (N,) uint8: chest-wall body points, or where
    ``deep`` (N,) bool points below the interface whose body position is ``Σ_{−slide}(x, y)``."""
    for n in range(x.size):
        px, py = x[n], y[n]
        if deep[n]:
            if lung:
                out[n] = _GEL
                continue
            bx, by = _slide_point(px, py, -slide, interface)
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
def _flow_kernel(wall_x, wall_y, deep, pixel_x, pixel_y, level, slide, field, interface, inv_dx, size,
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
            sx, sy = _slide_point(sx, sy, slide, interface)
        fx, fy = _wall_point(sx, sy, level, field)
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


# -------------------------------------------------------------------------------------------- scatterers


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


def _stratified(rng: np.random.Generator, lo: float, hi: float, spacing: float) -> np.ndarray:
    """Samples of [lo, hi), one placed uniformly in each slot of width about ``spacing`` (jittered grid)."""
    n = max(int((hi - lo) / spacing), 1)
    return lo + (np.arange(n) + rng.random(n)) * ((hi - lo) / n)


def _upper_half_ellipse(rng: np.random.Generator, cx: float, cy: float, a: float, b: float,
                        spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points of the upper half of the ellipse centred ``(cx, cy)`` with semi-axes ``a, b``, about ``spacing`` apart."""
    half_perimeter = 0.5 * math.pi * (3 * (a + b) - math.sqrt((3 * a + b) * (a + 3 * b)))
    theta = _stratified(rng, math.pi, 2 * math.pi, math.pi * spacing / half_perimeter)
    return cx + a * np.cos(theta), cy + b * np.sin(theta)


def _set(parts: list[tuple[np.ndarray, ...]], field: np.ndarray, deep: bool) -> _Scatterers:
    """One :class:`_Scatterers` from ``(x, y, z, amplitude)`` parts."""
    x, y, z, amplitude = (np.concatenate(values) for values in zip(*parts))
    share = _depth_share(y, field[2])
    return _Scatterers(*(np.ascontiguousarray(v, dtype=np.float32) for v in (x, y, z, share, amplitude)), deep)


def _wall_scatterers(rng, config: PhantomConfig, anatomy: _Anatomy, field: np.ndarray, half_width: float,
                     half_slab: float) -> _Scatterers:
    """Chest wall: skin, fat and muscle speckle above the interface; dermis, fascia, intermuscular fascia,
    rib surfaces and the parietal pleura (or the diaphragm's upper surface) as specular lines."""
    depth = float(_interface_depth(np.array([-half_width, half_width]), anatomy.interface).max())

    def tissue(x, y):
        labels = anatomy.tissue(x, y, False)
        labels[y >= _interface_depth(x, anatomy.interface)] = TissueType.GEL
        return labels

    echoes = {TissueType.SKIN: config.skin_echo, TissueType.FAT: config.fat_echo, TissueType.MUSCLE: config.muscle_echo}
    parts = [_diffuse(rng, config, (-half_width, half_width, 0.0, depth), half_slab, tissue, echoes)]
    spacing, rough = config.wavelength_mm / 8.0, config.interface_roughness_mm
    x = _stratified(rng, -half_width, half_width, spacing)
    parts.append(_line(rng, config, x, np.full(x.size, anatomy.skin_mm), config.dermis_line_db, rough))
    fascia, pleura = anatomy.fascia_depth(x), _interface_depth(x, anatomy.interface)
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


def _deep_scatterers(rng, config: PhantomConfig, anatomy: _Anatomy, field: np.ndarray, half_width: float,
                     half_slab: float, bottom: float) -> _Scatterers:
    """Below the interface: the visceral pleura (rough: it shimmers as it slides) over no tissue, or the
    diaphragm over liver speckle and its vessels (with bright walls for some)."""
    spacing = config.wavelength_mm / 8.0
    x = _stratified(rng, -half_width, half_width, spacing)
    surface = _interface_depth(x, anatomy.interface) + 0.05
    if anatomy.view == "lung":
        return _set([_line(rng, config, x, surface, anatomy.visceral_db, anatomy.lung_roughness_mm)], field, deep=True)

    def tissue(x, y):
        labels = anatomy.tissue(x, y, True)
        labels[y < _interface_depth(x, anatomy.interface)] = TissueType.GEL
        return labels

    liver = Echo(config.muscle_echo.scatterers_per_cell, anatomy.liver_db, config.muscle_echo.attenuation_db_cm_mhz)
    top = float(_interface_depth(np.linspace(-half_width, half_width, 201), anatomy.interface).min())
    box = (-half_width, half_width, top, bottom)
    echoes = {TissueType.MUSCLE: liver, TissueType.VEIN: config.blood_echo}
    parts = [_diffuse(rng, config, box, half_slab, tissue, echoes),
             _line(rng, config, x, surface, anatomy.visceral_db, config.interface_roughness_mm)]
    for (cx, cy, r), wall in zip(anatomy.vessels, anatomy.vessel_walls):
        if wall:
            theta = _stratified(rng, 0.0, 2 * math.pi, spacing / r)
            parts.append(_line(rng, config, cx + r * np.cos(theta), cy + r * np.sin(theta), config.vein_wall_db,
                               config.interface_roughness_mm))
    return _set(parts, field, deep=True)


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


def _reverberations(rng: np.random.Generator, config: PhantomConfig, anatomy: _Anatomy, half_width: float,
                    bottom: float, half_slab: float) -> _Reverberations:
    """A-lines down to ``bottom`` mm, each order ``a_line_decay_db`` below the previous one (the first, order 2,
    that much below the visceral pleura), and a faint haze below the pleura (``|z| < half_slab``, 2 scatterers
    per resolution cell, -14 to -6 dB re muscle at the pleura, fading by 0.4-0.8 dB/mm below it); none in the
    subcostal view."""
    if anatomy.view != "lung":
        return _Reverberations(*(np.zeros(0) for _ in range(5)))
    spacing = config.wavelength_mm / 8.0
    x = _stratified(rng, -half_width, half_width, spacing)
    shallowest = float(_interface_depth(x, anatomy.interface).min()) - 2.0  # the wall moves < 2 mm up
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


# ------------------------------------------------------------------------------------------------- scene


@dataclass(frozen=True)
class _BreathState:
    """What a frame needs of the motion at one time: breathing level, sliding (mm), elevational drift (mm)."""

    level: float
    slide: float
    drift: float


class _RespiratoryScene:
    """One clip's anatomy, motion, breathing and scatterers, and the rendering of its frames."""

    def __init__(self, seed: int, config: PhantomConfig, view: str, rate_bpm: float, duration_s: float):
        self.seed, self.config, self.view, self.rate_bpm = seed, config, view, rate_bpm
        self.imager = BModeImager(config)
        n, dx = config.image_size, config.pixel_spacing_mm
        reach = self.imager.psf.pad * dx + _MARGIN_MM
        self._half_width = config.field_of_view_mm / 2 + reach
        self.anatomy = _draw_anatomy(_rng(seed, 3), config, view, self._half_width)
        self.motion = _draw_motion(_rng(seed, 4), view, float(self.anatomy.interface[0]), self._half_width)
        self.breathing = _draw_breathing(_rng(seed, 5), rate_bpm, duration_s)
        sigma = config.elevation_sigma_mm
        self._cutoff = _ELEVATION_CUTOFF_SIGMAS * sigma
        self._beam = np.exp(-0.5 * (np.linspace(0.0, self._cutoff, _BEAM_SAMPLES) / sigma) ** 2)
        largest_level = self.breathing.amplitudes.max()
        half_slab = self.motion.elevation_breath_mm * largest_level + self.motion.drift_mm + self._cutoff
        rng, bottom = _rng(seed, 6), config.field_of_view_mm + reach
        field = self.motion.field
        self.sets = (_wall_scatterers(rng, config, self.anatomy, field, self._half_width, half_slab),
                     _deep_scatterers(rng, config, self.anatomy, field, self._half_width, half_slab, bottom))
        half_haze_slab = _HAZE_ELEVATION_PER_SLIDE * abs(self.motion.slide_mm) * largest_level + self.motion.drift_mm \
            + self._cutoff
        self.reverberations = _reverberations(rng, config, self.anatomy, self._half_width, bottom, half_haze_slab)
        total = sum(s.x.size for s in self.sets) + self.reverberations.x.size
        self._out = (np.empty(total), np.empty(total), np.empty(total, dtype=np.float32))
        centres = (np.arange(n) + 0.5) * dx
        self.pixel_x = np.tile(centres - config.field_of_view_mm / 2, n)  # raster order, mm
        self.pixel_y = np.repeat(centres, n)

    def state(self, time_s: float) -> _BreathState:
        """Breathing level, sliding and elevational drift at ``time_s``."""
        level = self.breathing.level(time_s)
        return _BreathState(level, self.motion.slide_mm * level, self.motion.drift(time_s))

    def render_all(self, times_s: list[float]) -> list[VideoFrame]:
        """Frames at ``times_s``, ground truth from the first of them."""
        reference, reference_shadow = self.state(times_s[0]), None
        frames = []
        for i, t in enumerate(times_s):
            frame, shadow = self.render(i, t, reference, reference_shadow)
            reference_shadow = shadow if reference_shadow is None else reference_shadow
            frames.append(frame)
        return frames

    def render(self, index: int, time_s: float, reference: _BreathState,
               reference_shadow: np.ndarray | None) -> tuple[VideoFrame, np.ndarray]:
        """Frame ``index`` at ``time_s`` and its rib shadow (H·W,) bool; ground truth to the frame of state
        ``reference`` whose shadow is ``reference_shadow`` (None: this frame is the reference)."""
        cfg, anatomy = self.config, self.anatomy
        n = cfg.image_size
        state = self.state(time_s)
        iq = self.imager.beamform(*self.echoes(state))
        wall_x, wall_y = self.inverse(state.level)
        deep = wall_y >= _interface_depth(wall_x, anatomy.interface)
        labels = np.empty(n * n, dtype=np.uint8)
        _tissue_kernel(wall_x, wall_y, deep, state.slide, self.view == "lung", anatomy.interface, anatomy.skin_mm,
                       anatomy.fascia_x0_mm, _PROFILE_STEP_MM, anatomy.fascia_mm, anatomy.ribs, anatomy.vessels, labels)
        labels = labels.reshape(n, n)
        image, _ = self.imager.bmode(iq, labels, self.imager.noise(_rng(self.seed, 1000 + index)))
        shadow = np.logical_or.accumulate(labels == TissueType.BONE, axis=0).ravel()
        flow = np.empty((n * n, 2), dtype=np.float32)
        _flow_kernel(wall_x, wall_y, deep, self.pixel_x, self.pixel_y, reference.level, reference.slide - state.slide,
                     self.motion.field, anatomy.interface, 1.0 / cfg.pixel_spacing_mm, n, shadow,
                     shadow if reference_shadow is None else reference_shadow, self.view == "lung", flow)
        return VideoFrame(image, flow.reshape(n, n, 2), float(time_s)), shadow

    def echoes(self, state: _BreathState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Probe-frame positions (M,) float64 mm and amplitudes (M,) float32 of the echoes of a frame: the moved,
        beam-weighted scatterers and the A-lines."""
        out_x, out_y, out_a = self._out
        end = 0
        for s in self.sets:
            end = _move_scatterers(s.x, s.y, s.z, s.share, s.amplitude, s.deep, state.level, state.slide, state.drift,
                                   self.motion.elevation_breath_mm, self._beam, self._cutoff, self.motion.field,
                                   self.anatomy.interface, out_x, out_y, out_a, end)
        r = self.reverberations
        depth = np.interp(r.x, *self.interface_image(state.level))
        end = _place_reverberations(r.x, r.order, r.offset, r.z, r.amplitude, depth,
                                    state.drift + _HAZE_ELEVATION_PER_SLIDE * state.slide, self._beam, self._cutoff,
                                    out_x, out_y, out_a, end)
        return out_x[:end], out_y[:end], out_a[:end]

    def interface_image(self, level: float) -> tuple[np.ndarray, np.ndarray]:
        """The pleura (or diaphragm) in the probe frame at breathing level ``level``: ``(x, y)`` (P,) mm, ``x``
        increasing (sliding moves points along the line, not the line)."""
        x = np.linspace(-self._half_width, self._half_width, 401)
        out_x, out_y = np.empty_like(x), np.empty_like(x)
        _map_points(x, _interface_depth(x, self.anatomy.interface), np.zeros(x.size, dtype=bool), level, 0.0,
                    self.motion.field, self.anatomy.interface, out_x, out_y)
        return out_x, out_y

    def pleura_depth_px(self, time_s: float) -> float:
        """Row coordinate of the pleura (or diaphragm) in the centre column at ``time_s``."""
        y_mm = float(np.interp(0.0, *self.interface_image(self.state(time_s).level)))
        return y_mm / self.config.pixel_spacing_mm - 0.5

    def inverse(self, level: float) -> tuple[np.ndarray, np.ndarray]:
        """``φ⁻¹`` of the pixel centres at breathing level ``level``: chest-wall body coordinates (H·W,) mm."""
        out_x, out_y = np.empty_like(self.pixel_x), np.empty_like(self.pixel_y)
        _invert_wall_map(self.pixel_x, self.pixel_y, level, self.motion.field, _INVERSION_TOLERANCE_MM,
                         _INVERSION_MAX_ITERATIONS, out_x, out_y)
        return out_x, out_y

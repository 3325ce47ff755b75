"""Needle insertion video: a straight or pre-bent echogenic needle advancing into the phantom under a static
probe, with exact ground truth for the tissue and the needle.

**Tissue.** Location ``seed`` (:class:`~usflow.sim.scene.PhantomScene`: layers, vessels, speckle) held under a
static probe at ``_HOLD_FORCE_N``; its scatterers, moved once by that pose's map, are the tissue at rest in the
*phantom frame* (probe-frame mm of the static pose). Frame ``i`` shows the rest point ``p`` at

    φ_i(p) = D_i(p) + j_i,    D_i(p) = p + a_i · exp(−d_i(p)² / 2σ²) · t_i(p)

* ``D_i``, the drag: ``d_i(p)`` is the distance from ``p`` to the needle's centre line in frame ``i`` (from
  behind the image border to the tip), ``t_i(p)`` the line's unit tangent at the nearest point (ahead of the
  tip: the tip's tangent), ``σ`` the decay length; the amplitude ``a_i`` grows linearly with the length
  inserted since frame 0 (``a_0 = 0``); beyond ``4σ`` the drag is zero. Its gradient stays below
  ``a/σ · e^{-1/2} < 0.09``, so ``D_i`` never folds and the fixed-point inversion converges;
* ``j_i``, the hand-held probe's jitter: a rigid translation, a sum of three slow sinusoids per axis, at most
  ``_JITTER_MM`` (drawn per seed). It moves the needle in the image as well (the needle is held in the phantom).

Ground truth on frame ``i``'s pixels: ``flow_i(x) = φ_0(φ_i⁻¹(x)) − x`` (pixels; the project convention
``image_i(x) ≈ image_0(x + flow_i(x))``). NaN on frame ``i``'s needle band (shaft and reverberation tail: they
do not move with the tissue), where the source ``x + flow_i(x)`` lies outside frame 0, and where it lies on
frame 0's needle band (frame 0 shows the needle there, not the tissue).

**Needle.** Its centre line is a circular arc (a segment when straight) entering from the left or right image
border near the top at the insertion angle; a pre-bent needle bends the way that keeps its heading within
10-80° and slides along its own arc. It renders as

* a dense line of reflectors ``λ/8`` apart along the centre line, each displaced along the normal by the
  needle's rough (echogenic) surface profile, which moves with the needle: echoes add coherently only where
  surface facets face the beam, so the shaft's brightness falls with its angle to the probe face;
* a bright point reflector at the tip (the bevel), where the line of reflectors ends;
* a reverberation tail: ``_REVERB_COPIES`` copies of the line ``m · D`` deeper (``D = diameter / cos(heading)``,
  the tube's chord along the beam), each ``_REVERB_RATIO`` (drawn per seed) times the previous;
* an acoustic shadow: echoes of scatterers below the centre line and within the needle's elevational extent
  (``|z| < radius``) are multiplied by the round-trip transmission through steel; elevation-wide specular
  interfaces by that transmission averaged over the elevational beam.

Images are formed by :class:`~usflow.sim.bmode.BModeImager` (PSF, attenuation through the rest tissue labels
carried by ``φ_i``, electronic noise per frame, TGC, log compression). ``docs/simulator.md`` ("Needle
insertion sequences") gives the parameter ranges and their physical reasons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from numba import njit
from scipy.ndimage import gaussian_filter1d
from scipy.special import erf

from usflow.sim.bmode import BModeImager
from usflow.sim.config import PhantomConfig
from usflow.sim.psf import FWHM, lateral_sigma_mm, point_spread, specular_amplitude
from usflow.sim.scene import PhantomScene
from usflow.sim.sequences import _frame_count, _positive, _require
from usflow.sim.video import VideoFrame

__all__ = ["CURVATURES", "NeedleSequence", "simulate_needle"]

CURVATURES = ("straight", "small", "medium", "large")
_RADIUS_MM = {"straight": math.inf, "small": 200.0, "medium": 100.0, "large": 60.0}

_HOLD_FORCE_N = 2.0  # the probe rests lightly on the phantom
_ANGLE_DEG = (30.0, 60.0)
_FRAMES = (50, 80)
_HEADING_DEG = (10.0, 80.0)  # a pre-bent needle bends the way that keeps its heading inside
_ENTRY_DEPTH_MM = (2.0, 6.0)
_LENGTH_MM = (25.0, 35.0)  # inserted length in view in the last frame, shortened to keep the tip inside:
_TIP_MARGIN_MM = 3.0  # at least this far from the image borders
_START_LENGTH_MM = (2.0, 4.0)  # inserted length in view in frame 0
_SPEED_MODULATION = (0.0, 0.6)  # l(τ) = τ + m sin(2πkτ)/(2πk), k = 1 or 2: a hand's uneven, monotone advance
_DIAMETER_MM = (0.7, 1.3)  # 22 G to 18 G
_DRAG_MM = (0.2, 0.4)  # drag at the shaft in the last frame
_DRAG_SIGMA_MM = (3.0, 5.0)
_DRAG_CUTOFF_SIGMAS = 4.0
_JITTER_MM = (0.03, 0.15)
_JITTER_HZ = (0.1, 1.0)
_REVERB_RATIO = (0.35, 0.55)
_REVERB_COPIES = 4
_BEHIND_MM = 6.0  # the needle is modelled this far behind its entry point, outside the image
_SHAFT_LEVEL_DB = 40.0  # coherent peak of a smooth shaft parallel to the probe face, re muscle speckle RMS
_TIP_LEVEL_DB = 26.0  # peak of the tip's point echo re muscle speckle RMS, at the focus
_SURFACE_RMS_MM = 0.03  # echogenic surface profile: height RMS, Gaussian correlation length
_SURFACE_CORRELATION_MM = 0.05
_STEEL_TRANSMISSION = 0.13  # round-trip amplitude through a steel wall in tissue, 1 − R², R = 0.93
_TABLE_STEP_MM = 0.02  # sampling of the centre line's depth and heading along u
_INVERSION_TOL_MM = 1e-7
_INVERSION_ITERATIONS = 50


@dataclass
class NeedleSequence:
    """A needle insertion video at location ``seed``.

    frames: N :class:`~usflow.sim.video.VideoFrame` (image (H, W) uint8; flow (H, W, 2) float32 from frame 0,
    NaN where undefined; time_s; mask (H, W) uint8, 1 on the rendered shaft band); tips: (N, 2) float x, y
    pixels of the true tip; shafts: N arrays (K_i, 2) float x, y pixels along the centre line from the entry
    point at the image border to the tip (last row equals the tip), ~1 px apart; curvature: one of
    :data:`CURVATURES`; radius_mm: curvature radius of the shaft (``inf``: straight); angle_deg: insertion
    angle to the probe face at the entry point; frame_rate_hz; pixel_spacing_mm.
    """

    seed: int
    frames: list[VideoFrame]
    tips: np.ndarray
    shafts: list[np.ndarray]
    curvature: str
    radius_mm: float
    angle_deg: float
    frame_rate_hz: float
    pixel_spacing_mm: float
    kind: str = "needle"


def simulate_needle(seed: int, config: PhantomConfig = PhantomConfig(), *, n_frames: int | None = None,
                    curvature: str | None = None, angle_deg: float | None = None,
                    frame_rate_hz: float = 10.0) -> NeedleSequence:
    """Needle insertion at location ``seed``: ``n_frames`` frames ``1 / frame_rate_hz`` apart, the needle of
    ``curvature`` class entering at ``angle_deg`` to the probe face (``None``: drawn per seed, n_frames in
    [50, 80], curvature uniformly among :data:`CURVATURES`, angle in [30, 60]°). Same arguments → identical
    arrays."""
    _require(isinstance(seed, Integral) and not isinstance(seed, bool) and seed >= 0, "seed", "a non-negative int",
             seed)
    _require(isinstance(config, PhantomConfig), "config", "a PhantomConfig", config)
    if n_frames is not None:
        n_frames = _frame_count(n_frames)
    _require(curvature is None or (isinstance(curvature, str) and curvature in CURVATURES), "curvature",
             f"None or one of {CURVATURES}", curvature)
    if angle_deg is not None:
        _require(isinstance(angle_deg, Real) and _ANGLE_DEG[0] <= angle_deg <= _ANGLE_DEG[1], "angle_deg",
                 f"None or a number in [{_ANGLE_DEG[0]:g}, {_ANGLE_DEG[1]:g}] degrees", angle_deg)
    frame_rate_hz = _positive(frame_rate_hz, "frame_rate_hz")
    insertion = _draw_insertion(int(seed), config, n_frames, curvature, angle_deg, frame_rate_hz)
    return _Renderer(PhantomScene(int(seed), config), insertion).sequence()


@dataclass(frozen=True)
class _Path:
    """The needle's centre line in the needle frame ``(u, y)`` mm of the phantom frame, ``u = side · x``
    (the needle advances to +u): from ``(u0, y0)`` on the image border at ``angle`` (rad below the probe face)
    with curvature ``kappa`` (1/mm, > 0 bends steeper); ``s`` is the arclength (mm) from ``(u0, y0)``."""

    side: float
    u0: float
    y0: float
    angle: float
    kappa: float

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(u, y, heading)`` at arclengths ``s`` (any shape, mm; heading in rad)."""
        s = np.asarray(s, dtype=np.float64)
        heading = self.angle + self.kappa * s
        if self.kappa == 0.0:
            return self.u0 + s * math.cos(self.angle), self.y0 + s * math.sin(self.angle), heading
        return (self.u0 + (np.sin(heading) - math.sin(self.angle)) / self.kappa,
                self.y0 + (math.cos(self.angle) - np.cos(heading)) / self.kappa, heading)

    def kernel_params(self, s_end: float, drag_mm: float, sigma_mm: float, jitter_mm: np.ndarray) -> np.ndarray:
        """(``_PARAM_COUNT``,) float64 for the kernels: the centre line over arclengths ``[-_BEHIND_MM, s_end]``
        (centre of curvature, radius, end points and their tangents), the drag amplitude (mm) and decay
        ``sigma_mm``, the jitter (x, y) mm; indices ``_SIDE`` … ``_JITTER_Y``."""
        u, y, heading = self.at(np.array([-_BEHIND_MM, s_end]))
        p = np.zeros(_PARAM_COUNT)
        p[_SIDE], p[_KAPPA], p[_SPAN] = self.side, self.kappa, s_end + _BEHIND_MM
        if self.kappa != 0.0:
            rho = 1.0 / self.kappa
            p[_CENTRE_U], p[_CENTRE_Y] = self.u0 - math.sin(self.angle) * rho, self.y0 + math.cos(self.angle) * rho
            p[_RADIUS] = abs(rho)
            start, end = (u[0] - p[_CENTRE_U], y[0] - p[_CENTRE_Y]), (u[1] - p[_CENTRE_U], y[1] - p[_CENTRE_Y])
            p[_ROTATION] = math.copysign(1.0, start[0] * end[1] - start[1] * end[0])
        p[_START_U], p[_START_Y], p[_START_TU], p[_START_TY] = u[0], y[0], math.cos(heading[0]), math.sin(heading[0])
        p[_END_U], p[_END_Y], p[_END_TU], p[_END_TY] = u[1], y[1], math.cos(heading[1]), math.sin(heading[1])
        p[_DRAG], p[_HALF_INV_SIGMA2], p[_CUTOFF2] = drag_mm, 0.5 / sigma_mm**2, (_DRAG_CUTOFF_SIGMAS * sigma_mm) ** 2
        p[_JITTER_X], p[_JITTER_Y] = jitter_mm
        return p


@dataclass(frozen=True)
class _Insertion:
    """Everything drawn per seed. lengths_mm: (N,) inserted length in view per frame; jitter_mm: (N, 2) probe
    jitter (x, y); drag_mm: (N,) drag amplitude per frame; surface_offset_mm, surface_height_mm: (S,) the
    needle's surface profile, distance behind the tip and normal displacement."""

    frame_rate_hz: float
    path: _Path
    curvature: str
    radius_mm: float
    angle_deg: float
    diameter_mm: float
    lengths_mm: np.ndarray
    drag_mm: np.ndarray
    drag_sigma_mm: float
    jitter_mm: np.ndarray
    reverb_ratio: float
    surface_offset_mm: np.ndarray
    surface_height_mm: np.ndarray


def _draw_insertion(seed: int, config: PhantomConfig, n_frames: int | None, curvature: str | None,
                    angle_deg: float | None, frame_rate_hz: float) -> _Insertion:
    """The seed's insertion; every value is drawn in a fixed order, so a given argument changes no other."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x4EED1E]))
    drawn_frames = int(rng.integers(_FRAMES[0], _FRAMES[1] + 1))
    drawn_curvature = CURVATURES[int(rng.integers(len(CURVATURES)))]
    drawn_angle = float(rng.uniform(*_ANGLE_DEG))
    side = 1.0 if rng.random() < 0.5 else -1.0
    bend = 1.0 if rng.random() < 0.5 else -1.0
    entry_depth = rng.uniform(*_ENTRY_DEPTH_MM)
    length, start = rng.uniform(*_LENGTH_MM), rng.uniform(*_START_LENGTH_MM)
    modulation, harmonic = rng.uniform(*_SPEED_MODULATION), int(rng.integers(1, 3))
    diameter = rng.uniform(*_DIAMETER_MM)
    drag, drag_sigma = rng.uniform(*_DRAG_MM), rng.uniform(*_DRAG_SIGMA_MM)
    jitter = _JitterDraw(rng.uniform(*_JITTER_MM), rng.uniform(*_JITTER_HZ, (2, 3)),
                         rng.uniform(0, 2 * np.pi, (2, 3)), rng.uniform(0.5, 1.0, (2, 3)))
    reverb = rng.uniform(*_REVERB_RATIO)
    offsets, heights = _surface_profile(rng, config)

    n_frames = drawn_frames if n_frames is None else n_frames
    curvature = drawn_curvature if curvature is None else curvature
    angle_deg = drawn_angle if angle_deg is None else float(angle_deg)
    radius = _RADIUS_MM[curvature]
    angle = math.radians(angle_deg)
    kappa = 0.0 if math.isinf(radius) else _bend_sign(bend, angle, length / radius) / radius
    path = _Path(side, -config.field_of_view_mm / 2, entry_depth, angle, kappa)
    length = min(length, _length_in_view(path, config))
    start = min(start, length / 4)  # a small field of view
    tau = np.arange(n_frames) / (n_frames - 1)
    progress = tau + modulation * np.sin(2 * np.pi * harmonic * tau) / (2 * np.pi * harmonic)
    lengths = start + (length - start) * progress
    return _Insertion(frame_rate_hz, path, curvature, radius, angle_deg, diameter, lengths,
                      drag * (lengths - start) / (length - start), drag_sigma,
                      jitter.at(np.arange(n_frames) / frame_rate_hz), reverb, offsets, heights)


@dataclass(frozen=True)
class _JitterDraw:
    """Probe jitter ``j(t) = amplitude · Σ_k w_k sin(2π f_k t + φ_k) / Σ_k w_k`` per axis: frequencies_hz,
    phases, weights (2, 3)."""

    amplitude_mm: float
    frequencies_hz: np.ndarray
    phases: np.ndarray
    weights: np.ndarray

    def at(self, t_s: np.ndarray) -> np.ndarray:
        """(T, 2) jitter (x, y) in mm at times ``t_s`` (T,), each component at most ``amplitude_mm``."""
        waves = np.sin(2 * np.pi * self.frequencies_hz[None] * t_s[:, None, None] + self.phases[None])
        return self.amplitude_mm * (waves * self.weights).sum(-1) / self.weights.sum(-1)


def _bend_sign(bend: float, angle: float, turn: float) -> float:
    """``bend`` (±1: steeper / shallower) unless the heading would leave ``_HEADING_DEG`` after turning by
    ``turn`` rad; then the other way (one way always fits: turns are at most 35/60 rad)."""
    lo, hi = np.radians(_HEADING_DEG)
    return bend if lo <= angle + bend * turn <= hi else -bend


def _length_in_view(path: _Path, config: PhantomConfig) -> float:
    """Longest arclength (mm) whose centre line stays ``_TIP_MARGIN_MM`` inside the image."""
    s = np.arange(0.0, _LENGTH_MM[1] + _TABLE_STEP_MM, _TABLE_STEP_MM)
    u, y, _ = path.at(s)
    half, depth = config.field_of_view_mm / 2 - _TIP_MARGIN_MM, config.field_of_view_mm - _TIP_MARGIN_MM
    outside = (u > half) | (y > depth)
    return float(s[np.argmax(outside) - 1] if outside.any() else s[-1])


def _surface_profile(rng: np.random.Generator, config: PhantomConfig) -> tuple[np.ndarray, np.ndarray]:
    """The needle's echogenic surface: reflector offsets behind the tip, ``λ/8`` apart (jittered), and their
    normal displacement, a Gaussian-correlated profile of ``_SURFACE_RMS_MM`` (both (S,) mm)."""
    spacing = config.wavelength_mm / 8
    count = int((_LENGTH_MM[1] + _BEHIND_MM) / spacing) + 1
    offsets = (np.arange(count) + rng.random(count)) * spacing
    heights = gaussian_filter1d(rng.standard_normal(count), _SURFACE_CORRELATION_MM / np.sqrt(2) / spacing)
    return offsets, heights * (_SURFACE_RMS_MM / heights.std())


class _Renderer:
    """Frames of one insertion at one location: the rest tissue, the needle's fixed tables, the imager."""

    def __init__(self, scene: PhantomScene, insertion: _Insertion):
        config = scene.config
        self.scene, self.insertion, self.config = scene, insertion, config
        self.imager = BModeImager(config)
        n, dx = config.image_size, config.pixel_spacing_mm
        centres = (np.arange(n) + 0.5) * dx
        self.pixel_x = np.tile(centres - config.field_of_view_mm / 2, n)  # raster order, mm
        self.pixel_y = np.repeat(centres, n)
        self.tissue = _rest_tissue(scene, self.pixel_x, self.pixel_y, insertion.diameter_mm / 2)
        self.table = _centre_line_table(insertion.path, insertion.lengths_mm[-1])
        radius = insertion.diameter_mm / 2
        fwhm = FWHM * math.sqrt(float(lateral_sigma_mm(np.array([0.0, config.field_of_view_mm]), config).max()) ** 2
                                + dx**2 / 6)  # widest lateral PSF, bilinear splat included
        self.mask_half_width_mm = radius + fwhm / 2
        self.band_half_width_mm = self.mask_half_width_mm + fwhm
        self.line_amplitude = specular_amplitude(_SHAFT_LEVEL_DB, config.wavelength_mm / 8, config)
        self.tip_amplitude = _point_amplitude(_TIP_LEVEL_DB, config)
        count = self.tissue.x_mm.size + (_REVERB_COPIES + 1) * insertion.surface_offset_mm.size + 1
        self.echo_x, self.echo_y = np.empty(count), np.empty(count)
        self.echo_amplitude = np.empty(count, dtype=np.float32)

    def sequence(self) -> NeedleSequence:
        """All frames, tips and shafts."""
        ins, config = self.insertion, self.config
        reference = self.params(0)
        reference_band = self.band(self.distance(reference))
        frames, tips, shafts = [], [], []
        for i in range(ins.lengths_mm.size):
            params = self.params(i)
            frames.append(self.frame(i, params, reference, reference_band, i / ins.frame_rate_hz))
            shafts.append(self.shaft(i))
            tips.append(shafts[-1][-1])
        return NeedleSequence(self.scene.seed, frames, np.array(tips), shafts, ins.curvature, ins.radius_mm,
                              ins.angle_deg, ins.frame_rate_hz, config.pixel_spacing_mm)

    def params(self, i: int) -> np.ndarray:
        """Kernel parameters (:meth:`_Path.kernel_params`) of frame ``i``."""
        ins = self.insertion
        return ins.path.kernel_params(float(ins.lengths_mm[i]), float(ins.drag_mm[i]), ins.drag_sigma_mm,
                                      ins.jitter_mm[i])

    def frame(self, i: int, params: np.ndarray, reference: np.ndarray, reference_band: np.ndarray,
              time_s: float) -> VideoFrame:
        """Frame ``i`` (params of frame ``i`` and of frame 0, frame 0's needle band (H, W) bool): B-mode,
        ground truth to frame 0 and shaft mask."""
        n, dx = self.config.image_size, self.config.pixel_spacing_mm
        rest_x, rest_y = np.empty_like(self.pixel_x), np.empty_like(self.pixel_y)
        _invert_motion(self.pixel_x, self.pixel_y, params, rest_x, rest_y)
        source_x, source_y = np.empty_like(rest_x), np.empty_like(rest_y)
        _move_points(rest_x, rest_y, reference, source_x, source_y)
        flow = np.stack(((source_x - self.pixel_x) / dx, (source_y - self.pixel_y) / dx), axis=-1)
        flow = flow.reshape(n, n, 2).astype(np.float32)
        source, inside = self.nearest_pixels(source_x, source_y)
        distance = self.distance(params)
        undefined = self.band(distance).ravel() | ~inside | reference_band.ravel()[source]
        flow.reshape(-1, 2)[undefined] = np.nan
        rest, _ = self.nearest_pixels(rest_x, rest_y)
        image = self.image(i, params, self.tissue.labels.ravel()[rest].reshape(n, n))
        return VideoFrame(image, flow, time_s, (distance <= self.mask_half_width_mm).astype(np.uint8))

    def nearest_pixels(self, x_mm: np.ndarray, y_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(index, inside)``: raster index (N,) int64 of the pixel nearest to each point (N,) mm, clipped to
        the image, and whether the point lies inside the image's pixel area (N,) bool."""
        index, inside = np.empty(x_mm.size, dtype=np.int64), np.empty(x_mm.size, dtype=np.bool_)
        _nearest_pixels(x_mm, y_mm, self.config.image_size, self.config.field_of_view_mm / 2,
                        1.0 / self.config.pixel_spacing_mm, index, inside)
        return index, inside

    def image(self, i: int, params: np.ndarray, labels: np.ndarray) -> np.ndarray:
        """B-mode (H, W) uint8 of frame ``i``; ``labels``: (H, W) uint8 tissue at each pixel (attenuation)."""
        tissue, table = self.tissue, self.table
        m = tissue.x_mm.size
        _move_tissue(tissue.x_mm, tissue.y_mm, tissue.amplitude, tissue.shadowed, params, table.u0_mm,
                     table.step_mm, table.depth_mm, self.echo_x[:m], self.echo_y[:m], self.echo_amplitude[:m])
        count = m + self.needle_echoes(i, m)
        iq = self.imager.beamform(self.echo_x[:count], self.echo_y[:count], self.echo_amplitude[:count])
        rng = np.random.default_rng(np.random.SeedSequence([self.scene.seed, 0x4EED1E, 1, i]))
        return self.imager.bmode(iq, labels, self.imager.noise(rng))[0]

    def needle_echoes(self, i: int, start: int) -> int:
        """Writes the needle's echoes of frame ``i`` (shaft line, reverberation copies, tip) into the echo
        buffers from ``start``; returns their count."""
        ins = self.insertion
        path = ins.path
        s = ins.lengths_mm[i] - ins.surface_offset_mm
        keep = s >= -_BEHIND_MM
        u, y, heading = path.at(s[keep])
        h = ins.surface_height_mm[keep]
        jx, jy = ins.jitter_mm[i]
        x = path.side * (u - np.sin(heading) * h) + jx
        y = y + np.cos(heading) * h + jy
        chord = ins.diameter_mm / np.cos(heading)
        copies = np.arange(_REVERB_COPIES + 1)
        tip_u, tip_y, _ = path.at(ins.lengths_mm[i])
        xs = np.concatenate([np.tile(x, copies.size), [path.side * tip_u + jx]])
        ys = np.concatenate([(y[None] + copies[:, None] * chord[None]).ravel(), [tip_y + jy]])
        amps = np.concatenate([np.repeat(self.line_amplitude * ins.reverb_ratio**copies, x.size), [self.tip_amplitude]])
        end = start + xs.size
        self.echo_x[start:end], self.echo_y[start:end], self.echo_amplitude[start:end] = xs, ys, amps
        return xs.size

    def distance(self, params: np.ndarray) -> np.ndarray:
        """(H, W) distance (mm) from each pixel centre to the rendered centre line of a frame."""
        out = np.empty_like(self.pixel_x)
        _distance_to_path(self.pixel_x, self.pixel_y, params, out)
        n = self.config.image_size
        return out.reshape(n, n)

    def band(self, distance: np.ndarray) -> np.ndarray:
        """(H, W) bool: the needle band of a frame, whose ground truth is NaN: pixels within
        ``band_half_width_mm`` of the centre line (``distance`` (H, W) mm, :meth:`distance`), swept down each
        column over the reverberation tail's reach ``_REVERB_COPIES · D`` (``D``: the tube's chord along the
        beam at that column)."""
        n, dx = self.config.image_size, self.config.pixel_spacing_mm
        table = self.table
        column_u = self.insertion.path.side * self.pixel_x[:n]
        index = np.clip(np.rint((column_u - table.u0_mm) / table.step_mm).astype(int), 0, table.heading.size - 1)
        reach = np.ceil(_REVERB_COPIES * self.insertion.diameter_mm / np.cos(table.heading[index]) / dx)
        band = np.empty((n, n), dtype=np.bool_)
        _sweep_down(distance <= self.band_half_width_mm, reach.astype(np.int64), band)
        return band

    def shaft(self, i: int) -> np.ndarray:
        """(K, 2) x, y pixels of frame ``i``'s centre line from the image border to the tip, ~1 px apart."""
        ins, dx = self.insertion, self.config.pixel_spacing_mm
        length = ins.lengths_mm[i]
        s = np.linspace(0.0, length, int(math.ceil(length / dx)) + 1)
        u, y, _ = ins.path.at(s)
        x = ins.path.side * u + ins.jitter_mm[i, 0]
        y = y + ins.jitter_mm[i, 1]
        return np.stack(((x + self.config.field_of_view_mm / 2) / dx - 0.5, y / dx - 0.5), axis=-1)


@dataclass(frozen=True)
class _RestTissue:
    """Scatterers of the static pose in the phantom frame: positions (M,) float64 mm, amplitude (M,) float32
    with the elevational beam weight, shadowed (M,) float32: the amplitude factor below the needle; labels:
    (H, W) uint8 tissue at rest on the pixel grid."""

    x_mm: np.ndarray
    y_mm: np.ndarray
    amplitude: np.ndarray
    shadowed: np.ndarray
    labels: np.ndarray


def _rest_tissue(scene: PhantomScene, pixel_x: np.ndarray, pixel_y: np.ndarray, radius_mm: float) -> _RestTissue:
    """The rest tissue of ``scene`` under the static probe; ``pixel_x``, ``pixel_y``: (H·W,) pixel centres (mm);
    a needle of ``radius_mm`` shadows scatterers with ``|z| < radius_mm``."""
    config = scene.config
    phi = scene.deformation(_HOLD_FORCE_N)
    x, y, z, amplitude = scene.scatterers_in_view(_HOLD_FORCE_N)
    x, y = phi.forward(x.astype(np.float64), y.astype(np.float64))
    reach = 2 * scene.imager.psf.pad * config.pixel_spacing_mm + 1.0  # PSF plus the largest drag and jitter
    half = config.field_of_view_mm / 2
    keep = (np.abs(x) < half + reach) & (y > -reach) & (y < config.field_of_view_mm + reach)
    x, y, z, amplitude = x[keep], y[keep], z[keep], amplitude[keep]
    specular = np.isnan(z)
    sigma = config.elevation_sigma_mm
    weight = np.where(specular, 1.0, np.exp(-0.5 * (np.nan_to_num(z) / sigma) ** 2))
    blocked = erf(radius_mm / (math.sqrt(2.0) * sigma))  # specular interfaces: blocked share of the beam
    shadowed = np.where(specular, 1.0 - (1.0 - _STEEL_TRANSMISSION) * blocked,
                        np.where(np.abs(np.nan_to_num(z)) < radius_mm, _STEEL_TRANSMISSION, 1.0))
    n = config.image_size
    labels = scene.anatomy.labels(*phi.inverse(pixel_x, pixel_y)).reshape(n, n)
    return _RestTissue(np.ascontiguousarray(x), np.ascontiguousarray(y), (amplitude * weight).astype(np.float32),
                       shadowed.astype(np.float32), labels)


@dataclass(frozen=True)
class _CentreLineTable:
    """The centre line's depth and heading on a uniform ``u`` grid (needle frame, mm): ``depth_mm``,
    ``heading`` (T,) at ``u0_mm + k · step_mm``, over the arclengths ``[-_BEHIND_MM, length]``."""

    u0_mm: float
    step_mm: float
    depth_mm: np.ndarray
    heading: np.ndarray


def _centre_line_table(path: _Path, length_mm: float) -> _CentreLineTable:
    """The table of ``path`` up to arclength ``length_mm`` (headings stay within 80°: ``u`` grows along it)."""
    u, y, heading = path.at(np.arange(-_BEHIND_MM, length_mm + _TABLE_STEP_MM, _TABLE_STEP_MM))
    grid = np.arange(u[0], u[-1], _TABLE_STEP_MM)
    return _CentreLineTable(float(u[0]), _TABLE_STEP_MM, np.interp(grid, u, y), np.interp(grid, u, heading))


def _point_amplitude(level_db: float, config: PhantomConfig) -> float:
    """Amplitude of a point reflector whose echo peaks ``level_db`` above muscle speckle RMS, at the focus."""
    psf = point_spread(config)
    focus_row = min(int(config.focus_depth_mm / config.pixel_spacing_mm), config.image_size - 1)
    return float(10.0 ** (level_db / 20.0) / (psf.lateral[focus_row].max() * psf.axial.max()))


# kernel parameters of one frame (:meth:`_Path.kernel_params`), indices into a float64 array
_SIDE, _KAPPA, _CENTRE_U, _CENTRE_Y, _RADIUS, _ROTATION, _SPAN = 0, 1, 2, 3, 4, 5, 6
_START_U, _START_Y, _START_TU, _START_TY, _END_U, _END_Y, _END_TU, _END_TY = 7, 8, 9, 10, 11, 12, 13, 14
_DRAG, _HALF_INV_SIGMA2, _CUTOFF2, _JITTER_X, _JITTER_Y = 15, 16, 17, 18, 19
_PARAM_COUNT = 20


@njit(cache=True, inline="always", fastmath=True)
def _nearest_on_path(u, y, p):
    """``(distance², tangent_u, tangent_y)`` of the point of the centre line (params ``p``) nearest to the
    needle-frame point ``(u, y)`` (phantom frame, mm)."""
    if p[_KAPPA] == 0.0:
        s = min(max((u - p[_START_U]) * p[_START_TU] + (y - p[_START_Y]) * p[_START_TY], 0.0), p[_SPAN])
        du, dy = u - p[_START_U] - s * p[_START_TU], y - p[_START_Y] - s * p[_START_TY]
        return du * du + dy * dy, p[_START_TU], p[_START_TY]
    vu, vy = u - p[_CENTRE_U], y - p[_CENTRE_Y]
    su, sy = p[_START_U] - p[_CENTRE_U], p[_START_Y] - p[_CENTRE_Y]
    eu, ey = p[_END_U] - p[_CENTRE_U], p[_END_Y] - p[_CENTRE_Y]
    rot = p[_ROTATION]
    if rot * (su * vy - sy * vu) >= 0.0 and rot * (vu * ey - vy * eu) >= 0.0:  # within the arc's wedge
        r = math.sqrt(vu * vu + vy * vy)
        sign = 1.0 if p[_KAPPA] > 0.0 else -1.0
        return (r - p[_RADIUS]) ** 2, -sign * vy / r, sign * vu / r
    du, dy = u - p[_START_U], y - p[_START_Y]
    fu, fy = u - p[_END_U], y - p[_END_Y]
    d_start, d_end = du * du + dy * dy, fu * fu + fy * fy
    if d_start < d_end:
        return d_start, p[_START_TU], p[_START_TY]
    return d_end, p[_END_TU], p[_END_TY]


@njit(cache=True, inline="always", fastmath=True)
def _drag(x, y, p):
    """Drag ``D(r) − r`` (dx, dy mm) of the rest point ``r = (x, y)`` (phantom frame, mm), params ``p``."""
    if p[_DRAG] == 0.0:
        return 0.0, 0.0
    d2, tu, ty = _nearest_on_path(p[_SIDE] * x, y, p)
    if d2 >= p[_CUTOFF2]:
        return 0.0, 0.0
    g = p[_DRAG] * math.exp(-d2 * p[_HALF_INV_SIGMA2])
    return p[_SIDE] * g * tu, g * ty


@njit(cache=True, fastmath=True)
def _move_points(x, y, p, out_x, out_y):
    """``φ(r) = D(r) + j``: rest points (N,) mm → image points (mm)."""
    for k in range(x.size):
        dx, dy = _drag(x[k], y[k], p)
        out_x[k] = x[k] + dx + p[_JITTER_X]
        out_y[k] = y[k] + dy + p[_JITTER_Y]


@njit(cache=True, fastmath=True)
def _invert_motion(x, y, p, out_x, out_y):
    """``φ⁻¹``: image points (N,) mm → rest points (mm), by the fixed point ``r ← (x − j) − drag(r)`` (a
    contraction: the drag's gradient is below 0.09) until ``|φ(r) − x| < _INVERSION_TOL_MM``. Returns the
    largest residual ``|φ(r) − x|`` (mm)."""
    worst = 0.0
    for k in range(x.size):
        qx, qy = x[k] - p[_JITTER_X], y[k] - p[_JITTER_Y]
        rx, ry = qx, qy
        for _ in range(_INVERSION_ITERATIONS):
            dx, dy = _drag(rx, ry, p)
            residual = math.sqrt((rx + dx - qx) ** 2 + (ry + dy - qy) ** 2)
            if residual < _INVERSION_TOL_MM:
                break
            rx, ry = qx - dx, qy - dy
        worst = max(worst, residual)
        out_x[k], out_y[k] = rx, ry
    return worst


@njit(cache=True, fastmath=True)
def _move_tissue(x, y, amplitude, shadowed, p, table_u0, table_step, table_depth, out_x, out_y, out_amplitude):
    """Moves the rest scatterers (M,) by ``φ`` (params ``p``) and casts the shadow: a scatterer whose dragged
    position lies below the centre line, in a column the needle crosses up to its tip, has its amplitude
    multiplied by ``shadowed``. ``table_depth``: the centre line's depth at ``u = table_u0 + k · table_step``."""
    last = min(table_depth.size - 1.0, (p[_END_U] - table_u0) / table_step)
    for k in range(x.size):
        dx, dy = _drag(x[k], y[k], p)
        mx, my = x[k] + dx, y[k] + dy
        a = amplitude[k]
        t = (p[_SIDE] * mx - table_u0) / table_step
        if 0.0 <= t <= last:
            j = min(int(t), table_depth.size - 2)
            f = t - j
            if my > table_depth[j] * (1.0 - f) + table_depth[j + 1] * f:
                a *= shadowed[k]
        out_x[k], out_y[k], out_amplitude[k] = mx + p[_JITTER_X], my + p[_JITTER_Y], a


@njit(cache=True, fastmath=True)
def _distance_to_path(x, y, p, out):
    """Distance (mm) of image points (N,) to the frame's centre line (params ``p``, jitter included)."""
    for k in range(x.size):
        d2, _, _ = _nearest_on_path(p[_SIDE] * (x[k] - p[_JITTER_X]), y[k] - p[_JITTER_Y], p)
        out[k] = math.sqrt(d2)


@njit(cache=True)
def _nearest_pixels(x, y, n, half_fov, inv_dx, index, inside):
    """Raster index of the pixel nearest to each point (N,) mm, clipped to the ``n × n`` image, and whether
    the point lies in the image's pixel area (``|x| ≤ half_fov``, ``0 ≤ y ≤ 2 half_fov``)."""
    for k in range(x.size):
        c, r = (x[k] + half_fov) * inv_dx, y[k] * inv_dx  # pixel edges at integers
        inside[k] = 0.0 <= c <= n and 0.0 <= r <= n
        col = min(max(int(math.floor(c)), 0), n - 1)
        row = min(max(int(math.floor(r)), 0), n - 1)
        index[k] = row * n + col


@njit(cache=True)
def _sweep_down(near, reach, out):
    """``out[r, c]``: ``near[r', c]`` for some ``r − reach[c] ≤ r' ≤ r`` (near, out (H, W) bool; reach (W,))."""
    h, w = near.shape
    for c in range(w):
        last = -(1 << 30)  # the last row above with near set
        for r in range(h):
            if near[r, c]:
                last = r
            out[r, c] = r - last <= reach[c]

"""The respiratory scene and the public entry point: :func:`simulate_respiratory` checks its arguments, draws the
view and the rate per seed and returns a :class:`RespiratorySequence`; :class:`_RespiratoryScene` holds one clip's
anatomy, motion, breathing, scatterers and reverberations and renders its frames (B-mode by
:class:`~usflow.sim.bmode.BModeImager`, tissue labels, ground-truth flow to the first frame)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from usflow.sim.bmode import BModeImager
from usflow.sim.config import PhantomConfig
from usflow.sim.respiratory.anatomy import PROFILE_STEP_MM, draw_anatomy
from usflow.sim.respiratory.kernels import flow_kernel, move_scatterers, place_reverberations, tissue_kernel
from usflow.sim.respiratory.maps import interface_depth, invert_wall_map, map_points
from usflow.sim.respiratory.motion import draw_breathing, draw_motion
from usflow.sim.respiratory.reverberations import reverberations
from usflow.sim.respiratory.scatterers import deep_scatterers, wall_scatterers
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
_HAZE_ELEVATION_PER_SLIDE = 1.0  # mm of elevational shift of the subpleural haze per mm of lung sliding
_INVERSION_TOLERANCE_MM = 1e-8
_INVERSION_MAX_ITERATIONS = 60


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
        self.anatomy = draw_anatomy(_rng(seed, 3), config, view, self._half_width)
        self.motion = draw_motion(_rng(seed, 4), view, float(self.anatomy.interface[0]), self._half_width)
        self.breathing = draw_breathing(_rng(seed, 5), rate_bpm, duration_s)
        sigma = config.elevation_sigma_mm
        self._cutoff = _ELEVATION_CUTOFF_SIGMAS * sigma
        self._beam = np.exp(-0.5 * (np.linspace(0.0, self._cutoff, _BEAM_SAMPLES) / sigma) ** 2)
        largest_level = self.breathing.amplitudes.max()
        half_slab = self.motion.elevation_breath_mm * largest_level + self.motion.drift_mm + self._cutoff
        rng, bottom = _rng(seed, 6), config.field_of_view_mm + reach
        field = self.motion.field
        self.sets = (wall_scatterers(rng, config, self.anatomy, field, self._half_width, half_slab),
                     deep_scatterers(rng, config, self.anatomy, field, self._half_width, half_slab, bottom))
        half_haze_slab = _HAZE_ELEVATION_PER_SLIDE * abs(self.motion.slide_mm) * largest_level + self.motion.drift_mm \
            + self._cutoff
        self.reverberations = reverberations(rng, config, self.anatomy, self._half_width, bottom, half_haze_slab)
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
        deep = wall_y >= interface_depth(wall_x, anatomy.interface)
        labels = np.empty(n * n, dtype=np.uint8)
        tissue_kernel(wall_x, wall_y, deep, state.slide, self.view == "lung", anatomy.interface, anatomy.skin_mm,
                      anatomy.fascia_x0_mm, PROFILE_STEP_MM, anatomy.fascia_mm, anatomy.ribs, anatomy.vessels, labels)
        labels = labels.reshape(n, n)
        image, _ = self.imager.bmode(iq, labels, self.imager.noise(_rng(self.seed, 1000 + index)))
        shadow = np.logical_or.accumulate(labels == TissueType.BONE, axis=0).ravel()
        flow = np.empty((n * n, 2), dtype=np.float32)
        flow_kernel(wall_x, wall_y, deep, self.pixel_x, self.pixel_y, reference.level, reference.slide - state.slide,
                    self.motion.field, anatomy.interface, 1.0 / cfg.pixel_spacing_mm, n, shadow,
                    shadow if reference_shadow is None else reference_shadow, self.view == "lung", flow)
        return VideoFrame(image, flow.reshape(n, n, 2), float(time_s)), shadow

    def echoes(self, state: _BreathState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Probe-frame positions (M,) float64 mm and amplitudes (M,) float32 of the echoes of a frame: the moved,
        beam-weighted scatterers and the A-lines."""
        out_x, out_y, out_a = self._out
        end = 0
        for s in self.sets:
            end = move_scatterers(s.x, s.y, s.z, s.share, s.amplitude, s.deep, state.level, state.slide, state.drift,
                                  self.motion.elevation_breath_mm, self._beam, self._cutoff, self.motion.field,
                                  self.anatomy.interface, out_x, out_y, out_a, end)
        r = self.reverberations
        depth = np.interp(r.x, *self.interface_image(state.level))
        end = place_reverberations(r.x, r.order, r.offset, r.z, r.amplitude, depth,
                                   state.drift + _HAZE_ELEVATION_PER_SLIDE * state.slide, self._beam, self._cutoff,
                                   out_x, out_y, out_a, end)
        return out_x[:end], out_y[:end], out_a[:end]

    def interface_image(self, level: float) -> tuple[np.ndarray, np.ndarray]:
        """The pleura (or diaphragm) in the probe frame at breathing level ``level``: ``(x, y)`` (P,) mm, ``x``
        increasing (sliding moves points along the line, not the line)."""
        x = np.linspace(-self._half_width, self._half_width, 401)
        out_x, out_y = np.empty_like(x), np.empty_like(x)
        map_points(x, interface_depth(x, self.anatomy.interface), np.zeros(x.size, dtype=bool), level, 0.0,
                   self.motion.field, self.anatomy.interface, out_x, out_y)
        return out_x, out_y

    def pleura_depth_px(self, time_s: float) -> float:
        """Row coordinate of the pleura (or diaphragm) in the centre column at ``time_s``."""
        y_mm = float(np.interp(0.0, *self.interface_image(self.state(time_s).level)))
        return y_mm / self.config.pixel_spacing_mm - 0.5

    def inverse(self, level: float) -> tuple[np.ndarray, np.ndarray]:
        """``φ⁻¹`` of the pixel centres at breathing level ``level``: chest-wall body coordinates (H·W,) mm."""
        out_x, out_y = np.empty_like(self.pixel_x), np.empty_like(self.pixel_y)
        invert_wall_map(self.pixel_x, self.pixel_y, level, self.motion.field, _INVERSION_TOLERANCE_MM,
                        _INVERSION_MAX_ITERATIONS, out_x, out_y)
        return out_x, out_y

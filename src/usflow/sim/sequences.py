"""Sequence kinds of the thesis experiments (Ch. 4-5): palpation at one location, lateral scanning, and a
sweep repeated at several forces at identical probe positions (the paired scans of Section 5.3.2).

Each renders every frame with one :class:`~usflow.sim.scene.PhantomScene`, ground truth relative to
``frames[0]`` (the reference; its flow is zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from usflow.sim.config import PhantomConfig
from usflow.sim.scene import PhantomScene, SimFrame

__all__ = ["SimSequence", "simulate_palpation", "simulate_scanning", "simulate_scanning_paired", "palpation_forces"]


@dataclass
class SimSequence:
    """kind: "palpation" | "scanning" | "scanning_paired" (one probe position of a paired sweep); seed: the
    location; frames[0] is the reference (its flow is zero)."""

    kind: str
    seed: int
    config: PhantomConfig
    frames: list[SimFrame]


def _require(ok: bool, name: str, expected: str, value) -> None:
    if not ok:
        raise ValueError(f"{name} must be {expected}, got {value!r}")


def _positive(value, name: str) -> float:
    _require(isinstance(value, Real) and math.isfinite(value) and value > 0, name, "a finite number > 0", value)
    return float(value)


def _frame_count(n_frames) -> int:
    _require(isinstance(n_frames, Integral) and not isinstance(n_frames, bool) and n_frames >= 2,
             "n_frames", "an int >= 2", n_frames)
    return int(n_frames)


def palpation_forces(n_frames: int, force_min_n: float, force_max_n: float, n_cycles: float) -> np.ndarray:
    """Forces (N) of a palpation: ``fmin + (fmax − fmin)(1 − cos(2π t / period))/2`` sampled at ``n_frames``
    equally spaced times covering ``n_cycles`` periods (first frame at ``fmin``)."""
    phase = 2 * np.pi * n_cycles * np.arange(n_frames) / (n_frames - 1)
    return force_min_n + (force_max_n - force_min_n) * (1 - np.cos(phase)) / 2


def simulate_palpation(seed: int, config: PhantomConfig = PhantomConfig(), *, n_frames: int = 21,
                       force_min_n: float = 2.0, force_max_n: float = 22.0, n_cycles: float = 0.5,
                       frame_rate_hz: float = 10.0, probe_x_mm: float | None = None) -> SimSequence:
    """Sinusoidal palpation at lateral position ``probe_x_mm`` (``None``: the location's palpation position,
    ``PhantomScene(seed).location.palpation_x_mm``): ``n_cycles = 0.5`` is a monotonic
    ``force_min_n → force_max_n`` loading ramp, 1.0 loads and unloads. Frame ``i`` at ``t = i / frame_rate_hz``."""
    n_frames = _frame_count(n_frames)
    n_cycles, frame_rate_hz = _positive(n_cycles, "n_cycles"), _positive(frame_rate_hz, "frame_rate_hz")
    _require(isinstance(force_min_n, Real) and 0 <= force_min_n, "force_min_n", "a force >= 0 N", force_min_n)
    _require(isinstance(force_max_n, Real) and force_min_n < force_max_n <= config.max_force_n, "force_max_n",
             f"in (force_min_n, {config.max_force_n}] N", force_max_n)
    scene = PhantomScene(seed, config)
    forces = palpation_forces(n_frames, float(force_min_n), float(force_max_n), n_cycles)
    probe_x_mm = scene.location.palpation_x_mm if probe_x_mm is None else probe_x_mm
    reference = (float(forces[0]), float(probe_x_mm))
    frames = [scene.render(float(f), probe_x_mm, reference=reference, time_s=i / frame_rate_hz) for i, f in enumerate(forces)]
    return SimSequence("palpation", int(seed), config, frames)


def simulate_scanning(seed: int, config: PhantomConfig = PhantomConfig(), *, n_frames: int = 40,
                      force_n: float = 8.0, speed_mm_s: float = 5.0, frame_rate_hz: float = 10.0,
                      start_x_mm: float | None = None) -> SimSequence:
    """Lateral scan at constant force: the probe moves ``speed_mm_s / frame_rate_hz`` mm per frame (negative
    speed: to the left), starting at ``start_x_mm`` (default: the sweep is centred on the location's palpation
    position). Tissue enters from the side the probe moves to; its ground truth points outside the reference
    image there."""
    n_frames = _frame_count(n_frames)
    frame_rate_hz = _positive(frame_rate_hz, "frame_rate_hz")
    _require(isinstance(speed_mm_s, Real) and math.isfinite(speed_mm_s), "speed_mm_s", "a finite speed", speed_mm_s)
    step = speed_mm_s / frame_rate_hz
    scene = PhantomScene(seed, config)
    centre = scene.location.palpation_x_mm
    start = centre - step * (n_frames - 1) / 2 if start_x_mm is None else float(start_x_mm)
    positions = start + step * np.arange(n_frames)
    extent = config.lateral_extent_mm
    _require(bool(np.all(np.abs(positions) <= extent)), "the scan (start_x_mm, speed_mm_s, n_frames)",
             f"within ±{extent} mm (PhantomConfig.lateral_extent_mm)", (positions[0], positions[-1]))
    reference = (float(force_n), float(positions[0]))
    frames = [scene.render(force_n, float(x), reference=reference, time_s=i / frame_rate_hz) for i, x in enumerate(positions)]
    return SimSequence("scanning", int(seed), config, frames)


def simulate_scanning_paired(seed: int, config: PhantomConfig = PhantomConfig(), *, n_positions: int = 12,
                             step_mm: float = 1.0, forces=(2.0, 10.0), frame_rate_hz: float = 10.0,
                             start_x_mm: float | None = None) -> list[SimSequence]:
    """A lateral sweep of ``n_positions`` probe positions ``step_mm`` apart (default: centred on the location's
    palpation position; else starting at ``start_x_mm``), repeated at each of ``forces`` (N, in order) at
    identical positions: the paired scans of thesis Section 5.3.2 (e.g. 2 N and 10 N; every force 2–22 N for
    testing). Returns one :class:`SimSequence` per position, kind ``"scanning_paired"``, its frames at
    ``forces`` in order, ground truth relative to the first force at that position. The sweep at force ``j``
    follows the one before: position ``p`` of it is acquired at ``t = (j · n_positions + p) / frame_rate_hz``."""
    _require(isinstance(n_positions, Integral) and not isinstance(n_positions, bool) and n_positions >= 1,
             "n_positions", "an int >= 1", n_positions)
    step_mm, frame_rate_hz = _positive(step_mm, "step_mm"), _positive(frame_rate_hz, "frame_rate_hz")
    forces = [float(f) for f in forces] if isinstance(forces, (list, tuple)) else forces
    _require(isinstance(forces, list) and len(forces) >= 1
             and all(math.isfinite(f) and 0 <= f <= config.max_force_n for f in forces),
             "forces", f"a non-empty list of forces in [0, {config.max_force_n}] N", forces)
    scene = PhantomScene(seed, config)
    start = scene.location.palpation_x_mm - step_mm * (n_positions - 1) / 2 if start_x_mm is None else float(start_x_mm)
    positions = start + step_mm * np.arange(n_positions)
    extent = config.lateral_extent_mm
    _require(bool(np.all(np.abs(positions) <= extent)), "the sweep (start_x_mm, step_mm, n_positions)",
             f"within ±{extent} mm (PhantomConfig.lateral_extent_mm)", (positions[0], positions[-1]))
    sequences = []
    for p, x in enumerate(positions.tolist()):
        reference = (forces[0], x)
        frames = [scene.render(f, x, reference=reference, time_s=(j * n_positions + p) / frame_rate_hz)
                  for j, f in enumerate(forces)]
        sequences.append(SimSequence("scanning_paired", int(seed), config, frames))
    return sequences

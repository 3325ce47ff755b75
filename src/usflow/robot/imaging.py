"""B-mode frames seen by the mock's probe, with acoustic coupling loss, and their ZNCC (Eq 3.11).

The anatomy comes from the phantom simulator, through one call: ``scene.render(force_n,
probe_x_mm)`` (``usflow.sim.PhantomScene``), whose ``.image`` is an ``(H, W)`` uint8 B-mode frame.
The probe's arc-length position along the reference path (centred on the path's midpoint) is
``probe_x_mm``; its normal contact force (the static part of :class:`ContactModel`) is ``force_n``.

Coupling model (ours): ultrasound needs the face pressed into the gel/skin. The face is sampled
on a ``W × n_elevation`` grid in probe coordinates (x across ``face_width_m``, z across
``face_elevation_m``, y = 0); at each sample the local penetration ``δ`` into the surface gives a
coupling ``c = clip(δ / full_contact_depth_m, 0, 1)`` (smoothstep), averaged over elevation into
one value per image column. A tilt lifts one edge of the face (dark columns on that side), too
little force lifts all of it, a rocking about the array axis thins the elevation contact.
Each column is ``c · image + (1 − c) · dropout`` where dropout is dark Rayleigh noise (what a
scanner shows through air). Electronic noise is the simulator's own (it differs between poses).

ZNCC compares a frame with the well-coupled frame at the same position (rendered at the desired
force, full coupling).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usflow.eval.metrics import zncc
from usflow.robot.contact import ContactModel, face_points
from usflow.robot.surfaces import Surface
from usflow.robot.trajectories import Trajectory

__all__ = ["CouplingModel", "ScanImager", "ImagingResult"]


@dataclass(frozen=True)
class CouplingModel:
    """Per-column acoustic coupling from the local contact of the probe face (module docstring).

    Args:
        full_contact_depth_m: local penetration at which a face point couples fully, m.
        face_width_m: face length along probe x, spanned by the image columns, m.
        face_elevation_m: face length along probe z, m.
        n_elevation: samples across the elevation.
        dropout_level: mean of the dark noise in uncoupled columns (image in [0, 1]).
    """

    full_contact_depth_m: float = 0.001
    face_width_m: float = 0.04
    face_elevation_m: float = 0.01
    n_elevation: int = 3
    dropout_level: float = 0.04

    def columns(self, surface: Surface, probe_pose: np.ndarray, n_columns: int) -> np.ndarray:
        """Coupling ``(n_columns,)`` in [0, 1] of each image column for the probe at ``probe_pose`` ``(4, 4)``."""
        points = face_points(probe_pose, self.face_width_m, self.face_elevation_m, n_columns, self.n_elevation)
        depth, _ = surface.penetration(points)
        c = np.clip(depth / self.full_contact_depth_m, 0.0, 1.0)
        return (c * c * (3 - 2 * c)).mean(axis=1)

    def degrade(self, image: np.ndarray, coupling: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Frame ``(H, W)`` in [0, 1] from a well-coupled ``image`` ``(H, W)`` in [0, 1] and the
        per-column ``coupling`` ``(W,)``."""
        dropout = rng.rayleigh(self.dropout_level / np.sqrt(np.pi / 2), image.shape)
        return coupling * image + (1 - coupling) * dropout


@dataclass(frozen=True)
class ImagingResult:
    """Frames of a scan: times ``t_s`` ``(F,)``, ``probe_x_mm`` ``(F,)``, rendered ``force_n``
    ``(F,)``, mean face ``coupling`` ``(F,)`` and ``zncc`` ``(F,)``; ``examples`` holds the frames
    with the lowest and highest ZNCC and their references, ``(H, W)`` in [0, 1]."""

    t_s: np.ndarray
    probe_x_mm: np.ndarray
    force_n: np.ndarray
    coupling: np.ndarray
    zncc: np.ndarray
    examples: dict


class ScanImager:
    """Renders the frames of a logged scan at ``rate_hz`` and scores them (module docstring).

    Args:
        scene: a phantom scene with ``render(force_n, probe_x_mm) -> frame`` (``frame.image`` uint8).
        surface: the scanned body.
        contact: the contact model (its static part gives the force the tissue feels).
        coupling: the coupling model.
        desired_force_n: the desired contact force ``(3,)`` N in the probe frame; the reference
            frames are rendered at its magnitude.
        rate_hz: imaging rate in simulated time (5–10 Hz keeps a scan fast).
        seed: seed of the image noise.
    """

    def __init__(self, *, scene, surface: Surface, contact: ContactModel, coupling: CouplingModel,
                 desired_force_n=(0.0, -8.0, 0.0), rate_hz: float = 10.0, seed: int = 0):
        self.desired_force_n = float(np.linalg.norm(np.asarray(desired_force_n, dtype=float)))
        if rate_hz <= 0 or self.desired_force_n <= 0:
            raise ValueError("rate_hz must be positive and desired_force_n a non-zero force (N)")
        self.scene, self.surface, self.contact, self.coupling = scene, surface, contact, coupling
        self.rate_hz, self.seed = float(rate_hz), int(seed)

    def __call__(self, t_s: np.ndarray, positions: np.ndarray, rotations: np.ndarray,
                 trajectory: Trajectory, start_s: float = 0.0) -> ImagingResult:
        """Frames at the logged times ``t_s`` ``(n,)`` ≥ ``start_s`` (one every 1 / rate_hz s) of the
        probe poses ``positions`` ``(n, 3)``, ``rotations`` ``(n, 3, 3)``, located on ``trajectory``."""
        rng = np.random.default_rng(self.seed)
        period = max(1, int(round(1.0 / (self.rate_hz * np.median(np.diff(t_s)))))) if len(t_s) > 1 else 1
        idx = np.flatnonzero(t_s >= start_s)[::period]
        if idx.size == 0:
            raise ValueError(f"no logged time at or after start_s={start_s}")
        x_mm = 1e3 * (trajectory.path_coordinate(positions[idx]) - trajectory.arc_length[-1] / 2)
        force, coupling, scores, examples = np.zeros(len(idx)), np.zeros(len(idx)), np.zeros(len(idx)), {}
        for j, k in enumerate(idx):
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = rotations[k], positions[k]
            force[j] = self.contact.wrench(self.surface, pose).normal_force_n
            reference = self.scene.render(self.desired_force_n, float(x_mm[j])).image / 255.0
            image = self.scene.render(float(force[j]), float(x_mm[j])).image / 255.0
            columns = self.coupling.columns(self.surface, pose, image.shape[1])
            frame = self.coupling.degrade(image, columns, rng)
            coupling[j], scores[j] = columns.mean(), zncc(reference, frame)
            if scores[j] <= scores[: j + 1].min():
                examples["worst"], examples["worst_reference"] = frame, reference
            if scores[j] >= scores[: j + 1].max():
                examples["best"], examples["best_reference"] = frame, reference
        return ImagingResult(t_s[idx], x_mm, force, coupling, scores, examples)

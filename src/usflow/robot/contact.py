"""Probe–tissue contact: a distributed spring–damper bed under the probe face, with friction.

The probe face (``face_width_m`` along probe x, ``face_elevation_m`` along probe z, centred on the
probe origin, y = 0) is sampled on an ``n_width × n_elevation`` grid (:func:`face_points`). Each
sample ``i`` is a share ``1/M`` of an elastic bed of total stiffness ``k`` and damping ``c``: with
``δ_i`` its penetration along the local outward normal ``n_i`` and ``δ̇_i`` the penetration rate,

* normal force ``f_i = max(0, (k δ_i + c δ̇_i) / M)`` where ``δ_i > 0``, else 0 — it never pulls;
* friction ``−μ f_i v_t,i / √(|v_t,i|² + v_ε²)`` (regularised Coulomb, ``v_t,i`` the tangential
  velocity of the sample);
* the moment of these forces about the face centre.

So a face pressed flat ``δ`` deep carries ``k δ``; a tilted face loads one edge and feels a moment
restoring it towards the normal (``k w² θ / 12`` while fully in contact, at most ``N w / 2``); a
flat face on a convex body bears on its centre, on a concave one (a fold) on its edges.

:meth:`ContactModel.wrench` returns the wrench the **probe exerts on the body** (the negative of the
contact wrench on the probe), in probe coordinates at the face centre — the F/T convention of the
package (pressing gives f_y < 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usflow.robot.frames import cross
from usflow.robot.surfaces import Surface

__all__ = ["ContactModel", "ContactState", "face_points"]


def face_points(probe_pose: np.ndarray, width_m: float, elevation_m: float, n_width: int,
                n_elevation: int) -> np.ndarray:
    """Grid ``(n_width, n_elevation, 3)`` of points on the probe face in the base frame: probe x from
    −width/2 to width/2 (first index), probe z from −elevation/2 to elevation/2, y = 0."""
    x = np.linspace(-width_m / 2, width_m / 2, n_width)
    z = np.linspace(-elevation_m / 2, elevation_m / 2, n_elevation) if n_elevation > 1 else np.zeros(1)
    local = np.zeros((n_width, len(z), 3))
    local[..., 0], local[..., 2] = x[:, None], z[None, :]
    return local @ probe_pose[:3, :3].T + probe_pose[:3, 3]


@dataclass(frozen=True)
class ContactState:
    """Contact at one instant: ``wrench`` ``(6,)`` (probe on body, probe frame, N and N·m) and the
    total normal force ``normal_force_n`` ≥ 0 (N)."""

    wrench: np.ndarray
    normal_force_n: float


@dataclass(frozen=True)
class ContactModel:
    """Distributed spring–damper contact with friction (see module docstring).

    Args:
        stiffness_n_per_m: ``k`` of the whole face; 2000 N/m gives 8 N at 4 mm, typical of a gel
            phantom or a thigh under a 40 × 10 mm probe.
        damping_ns_per_m: ``c`` of the whole face.
        friction_coefficient: ``μ`` of a gel-lubricated probe on skin.
        slip_velocity_m_s: ``v_ε``, regularisation of Coulomb friction.
        face_width_m: probe face length along probe x (the array), metres.
        face_elevation_m: probe face length along probe z, metres.
        n_width, n_elevation: samples of the face along x and z.
    """

    stiffness_n_per_m: float = 2000.0
    damping_ns_per_m: float = 30.0
    friction_coefficient: float = 0.05
    slip_velocity_m_s: float = 1e-3
    face_width_m: float = 0.04
    face_elevation_m: float = 0.01
    n_width: int = 9
    n_elevation: int = 3

    def __post_init__(self) -> None:
        values = (self.stiffness_n_per_m, self.slip_velocity_m_s, self.face_width_m, self.face_elevation_m)
        if min(values) <= 0 or self.damping_ns_per_m < 0 or self.friction_coefficient < 0:
            raise ValueError("contact parameters must be positive (damping and friction may be 0)")
        if self.n_width < 2 or self.n_elevation < 1:
            raise ValueError("n_width must be >= 2 and n_elevation >= 1")

    def wrench(self, surface: Surface, probe_pose: np.ndarray, velocity: np.ndarray = np.zeros(3),
               angular_velocity: np.ndarray = np.zeros(3)) -> ContactState:
        """Contact for the probe at ``probe_pose`` ``(4, 4)`` whose face centre moves with ``velocity``
        ``(3,)`` m/s and turns with ``angular_velocity`` ``(3,)`` rad/s (base frame)."""
        points = face_points(probe_pose, self.face_width_m, self.face_elevation_m, self.n_width,
                             self.n_elevation).reshape(-1, 3)
        depth, normal = surface.penetration(points)
        touching = depth > 0
        if not touching.any():
            return ContactState(np.zeros(6), 0.0)
        lever = points[touching] - probe_pose[:3, 3]
        normal = normal[touching]
        v = velocity + cross(angular_velocity, lever)
        v_n = np.sum(v * normal, axis=1)
        m = len(points)
        f = np.maximum(0.0, (self.stiffness_n_per_m * depth[touching] - self.damping_ns_per_m * v_n) / m)
        v_t = v - v_n[:, None] * normal
        slip = np.sqrt(np.sum(v_t * v_t, axis=1) + self.slip_velocity_m_s**2)
        forces = f[:, None] * normal - (self.friction_coefficient * f / slip)[:, None] * v_t
        rot_t = probe_pose[:3, :3].T
        on_probe = np.concatenate((rot_t @ forces.sum(axis=0), rot_t @ cross(lever, forces).sum(axis=0)))
        return ContactState(-on_probe, float(f.sum()))

"""Probe–tissue contact: penetration spring–damper, Coulomb friction, tilt moment.

The probe face (``face_width_m`` along probe x, ``face_elevation_m`` along probe z) presses on a
:class:`~usflow.robot.surfaces.Surface`. With ``δ`` the penetration of the face centre along the
outward normal ``n``:

* normal force on the probe ``N = max(0, k δ + c δ̇)`` for ``δ > 0``, else 0 (it never pulls);
* friction on the probe ``−μ N v_t / √(|v_t|² + v_ε²)`` (regularised Coulomb, ``v_t`` the tangential
  face velocity);
* tilt moment on the probe, restoring its y axis towards ``n``: a flat face of width ``w`` on an
  elastic bed of total stiffness ``k`` tilted by ``θ`` carries ``M = k w² θ / 12`` while fully in
  contact, and at most ``N w / 2`` (all the load on one edge). It acts about probe x (width
  ``face_elevation_m``) and probe z (width ``face_width_m``).

:meth:`ContactModel.wrench` returns the wrench the **probe exerts on the body** (the negative of the
contact wrench on the probe), in probe coordinates at the face centre — the F/T convention of the
package (pressing gives f_y < 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usflow.robot.surfaces import Surface

__all__ = ["ContactModel", "ContactState"]


@dataclass(frozen=True)
class ContactState:
    """Contact at one instant: ``wrench`` ``(6,)`` (probe on body, probe frame, N and N·m),
    ``normal_force_n`` ≥ 0, ``depth_m`` (> 0 in contact), ``normal`` ``(3,)`` outward, base frame."""

    wrench: np.ndarray
    normal_force_n: float
    depth_m: float
    normal: np.ndarray


@dataclass(frozen=True)
class ContactModel:
    """Spring–damper contact with friction and tilt moment (see module docstring).

    Args:
        stiffness_n_per_m: ``k``; 2000 N/m gives 8 N at 4 mm, typical of a gel phantom or thigh.
        damping_ns_per_m: ``c``.
        friction_coefficient: ``μ`` of a gel-lubricated probe on skin.
        slip_velocity_m_s: ``v_ε``, regularisation of Coulomb friction.
        face_width_m: probe face length along probe x (the array), metres.
        face_elevation_m: probe face length along probe z, metres.
    """

    stiffness_n_per_m: float = 2000.0
    damping_ns_per_m: float = 30.0
    friction_coefficient: float = 0.1
    slip_velocity_m_s: float = 1e-3
    face_width_m: float = 0.04
    face_elevation_m: float = 0.01

    def __post_init__(self) -> None:
        values = (self.stiffness_n_per_m, self.slip_velocity_m_s, self.face_width_m, self.face_elevation_m)
        if min(values) <= 0 or self.damping_ns_per_m < 0 or self.friction_coefficient < 0:
            raise ValueError("contact parameters must be positive (damping and friction may be 0)")

    def equilibrium_depth(self, normal_force_n: float) -> float:
        """Static penetration (m) that carries ``normal_force_n`` newtons."""
        return normal_force_n / self.stiffness_n_per_m

    def wrench(self, surface: Surface, probe_pose: np.ndarray, face_velocity: np.ndarray) -> ContactState:
        """Contact state for the probe at ``probe_pose`` ``(4, 4)`` moving with face-centre velocity
        ``face_velocity`` ``(3,)`` m/s in the base frame."""
        rot, centre = probe_pose[:3, :3], probe_pose[:3, 3]
        depth, normal = surface.penetration(centre)
        depth, normal = float(depth), np.asarray(normal)
        if not depth > 0:
            return ContactState(np.zeros(6), 0.0, depth, normal)
        depth_rate = -float(normal @ face_velocity)
        force_n = max(0.0, self.stiffness_n_per_m * depth + self.damping_ns_per_m * depth_rate)
        v_t = face_velocity - (normal @ face_velocity) * normal
        friction = -self.friction_coefficient * force_n * v_t / np.sqrt(v_t @ v_t + self.slip_velocity_m_s**2)
        on_probe_force = rot.T @ (force_n * normal + friction)
        # rotation taking probe y onto n, in probe coordinates: (n_z, 0, -n_x) ~ tilt angles about x, z
        n_p = rot.T @ normal
        tilt = np.arcsin(np.clip(np.array([n_p[2], -n_p[0]]), -1.0, 1.0))
        widths = np.array([self.face_elevation_m, self.face_width_m])
        moment_xz = np.clip(self.stiffness_n_per_m * widths**2 * tilt / 12.0, -force_n * widths / 2, force_n * widths / 2)
        on_probe_moment = np.array([moment_xz[0], 0.0, moment_xz[1]])
        return ContactState(-np.concatenate((on_probe_force, on_probe_moment)), force_n, depth, normal)

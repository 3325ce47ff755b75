"""UR3e kinematics: standard-DH forward kinematics, geometric Jacobian, resolved-rate control.

Conventions used by the whole ``usflow.robot`` package:

* joint angles ``q``: shape ``(6,)``, radians, in Universal Robots' joint order and zero position;
* poses: ``(4, 4)`` homogeneous transforms, metres;
* twists: shape ``(6,)``, ordered ``(v, ω)`` = (linear m/s, angular rad/s), as UR's ``speedL``.
  Thesis Eq 3.10 writes ``(ω, v)``; :func:`usflow.robot.frames.adjoint` documents the mapping.

The DH table is Universal Robots' published UR3e table (standard DH, ``T_i = Rz(θ_i) Tz(d_i)
Tx(a_i) Rx(α_i)``); frame 6 is UR's ``tool0`` (flange) frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from usflow.robot.frames import cross

__all__ = ["DHParameters", "UR3E_DH", "UR3E_JOINT_SPEED_LIMITS", "Kinematics", "check_joints"]


@dataclass(frozen=True)
class DHParameters:
    """Standard Denavit–Hartenberg table of a 6-joint arm: ``d``, ``a`` in metres, ``alpha`` in radians."""

    d: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]


UR3E_DH = DHParameters(
    d=(0.15185, 0.0, 0.0, 0.13105, 0.08535, 0.0921),
    a=(0.0, -0.24355, -0.2132, 0.0, 0.0, 0.0),
    alpha=(np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0),
)
"""Universal Robots' published UR3e DH parameters."""

UR3E_JOINT_SPEED_LIMITS = np.deg2rad([180.0, 180.0, 180.0, 360.0, 360.0, 360.0])
"""UR3e joint-speed limits, rad/s: 180°/s base/shoulder/elbow, 360°/s wrists."""


def check_joints(q: np.ndarray, name: str = "q") -> np.ndarray:
    """Return ``q`` as a float ``(6,)`` array or raise a one-line ValueError naming ``name``."""
    q = np.asarray(q, dtype=float)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise ValueError(f"{name} must be 6 finite joint angles in radians, got shape {q.shape}")
    return q


class Kinematics:
    """Forward kinematics and Jacobians of a 6-joint standard-DH arm (default: UR3e).

    Args:
        dh: the DH table.
        joint_speed_limits: ``(6,)`` rad/s, used by :meth:`joint_velocities`.
    """

    def __init__(self, *, dh: DHParameters = UR3E_DH, joint_speed_limits: np.ndarray = UR3E_JOINT_SPEED_LIMITS):
        self.d = np.asarray(dh.d, dtype=float)
        self.a = np.asarray(dh.a, dtype=float)
        alpha = np.asarray(dh.alpha, dtype=float)
        if not (self.d.shape == self.a.shape == alpha.shape == (6,)):
            raise ValueError("dh must have 6 entries in each of d, a and alpha")
        self._ca, self._sa = np.cos(alpha), np.sin(alpha)
        self.joint_speed_limits = np.asarray(joint_speed_limits, dtype=float)
        if self.joint_speed_limits.shape != (6,) or np.any(self.joint_speed_limits <= 0):
            raise ValueError("joint_speed_limits must be 6 positive speeds in rad/s")
        self.reach = float(np.abs(self.a).sum())
        """Characteristic length |a2| + |a3| (m) that makes the Jacobian determinant dimensionless."""

    def frames(self, q: np.ndarray) -> np.ndarray:
        """Frames 0…6 in the base frame: ``(7, 4, 4)``; ``[0]`` is the base, ``[6]`` the flange."""
        q = check_joints(q)
        ct, st = np.cos(q), np.sin(q)
        links = np.zeros((6, 4, 4))
        links[:, 0, 0], links[:, 0, 1], links[:, 0, 2], links[:, 0, 3] = ct, -st * self._ca, st * self._sa, self.a * ct
        links[:, 1, 0], links[:, 1, 1], links[:, 1, 2], links[:, 1, 3] = st, ct * self._ca, -ct * self._sa, self.a * st
        links[:, 2, 1], links[:, 2, 2], links[:, 2, 3] = self._sa, self._ca, self.d
        links[:, 3, 3] = 1.0
        out = np.empty((7, 4, 4))
        out[0] = np.eye(4)
        for i in range(6):
            out[i + 1] = out[i] @ links[i]
        return out

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Flange (``tool0``) pose in the base frame, ``(4, 4)``."""
        return self.frames(q)[6]

    def jacobian(self, q: np.ndarray, frame: str = "base") -> np.ndarray:
        """Geometric Jacobian ``(6, 6)`` of the flange, rows ``(v, ω)``.

        ``frame="base"``: flange-origin velocity and angular velocity in base coordinates.
        ``frame="tool"``: the same twist expressed in flange coordinates (``diag(Rᵀ, Rᵀ) J_base``).
        """
        return self.jacobian_from_frames(self.frames(q), frame)

    @staticmethod
    def jacobian_from_frames(frames: np.ndarray, frame: str = "base") -> np.ndarray:
        """:meth:`jacobian` from precomputed :meth:`frames` ``(7, 4, 4)``."""
        if frame not in ("base", "tool"):
            raise ValueError(f"frame must be 'base' or 'tool', got {frame!r}")
        z = frames[:6, :3, 2]
        origins = frames[:6, :3, 3]
        tip = frames[6, :3, 3]
        jac = np.empty((6, 6))
        jac[:3] = cross(z, tip - origins).T
        jac[3:] = z.T
        if frame == "tool":
            rt = frames[6, :3, :3].T
            jac = np.vstack((rt @ jac[:3], rt @ jac[3:]))
        return jac

    def manipulability(self, q: np.ndarray) -> float:
        """Normalised Jacobian determinant ``|det J| / reach³`` (dimensionless, 0 at a singularity)."""
        return float(abs(np.linalg.det(self.jacobian(q))) / self.reach**3)

    def joint_velocities(self, q: np.ndarray, twist: np.ndarray, frame: str = "tool") -> np.ndarray:
        """Resolved-rate control: joint velocities ``(6,)`` rad/s realising ``twist`` ``(6,)`` = (v, ω).

        ``q̇ = J⁻¹ twist`` with ``J`` in ``frame`` ("tool" or "base"); if any joint would exceed its
        speed limit the whole ``q̇`` is scaled down uniformly, so the twist keeps its direction.
        Singular configurations are refused upstream by :class:`usflow.robot.safety.SafetyMonitor`.
        """
        return self.resolved_rate(self.jacobian(q, frame), twist)

    def resolved_rate(self, jacobian: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """:meth:`joint_velocities` for a precomputed Jacobian ``(6, 6)`` in the twist's frame."""
        twist = np.asarray(twist, dtype=float)
        if twist.shape != (6,) or not np.all(np.isfinite(twist)):
            raise ValueError(f"twist must be 6 finite numbers (v m/s, ω rad/s), got shape {twist.shape}")
        qdot = np.linalg.solve(jacobian, twist)
        ratio = float(np.max(np.abs(qdot) / self.joint_speed_limits))
        return qdot / ratio if ratio > 1.0 else qdot

    def inverse(self, target: np.ndarray, q_seed: np.ndarray, *, tol: float = 1e-9) -> np.ndarray:
        """Numerical inverse kinematics: joint angles ``(6,)`` whose flange pose is ``target`` ``(4, 4)``.

        Solved with :func:`scipy.optimize.least_squares` on the position error (m) and the
        rotation-vector error (rad), starting from ``q_seed``; the branch found is the one nearest
        the seed. Raises ValueError when the pose is not reached within 0.1 mm / 0.01°.
        """
        target = np.asarray(target, dtype=float)
        if target.shape != (4, 4):
            raise ValueError(f"target must be a (4, 4) homogeneous transform, got shape {target.shape}")
        q_seed = check_joints(q_seed, "q_seed")
        r_target = Rotation.from_matrix(target[:3, :3])

        def residual(q: np.ndarray) -> np.ndarray:
            pose = self.forward(q)
            rot_err = (r_target * Rotation.from_matrix(pose[:3, :3]).inv()).as_rotvec()
            return np.concatenate((target[:3, 3] - pose[:3, 3], rot_err))

        def jac(q: np.ndarray) -> np.ndarray:
            return -self.jacobian(q)

        sol = least_squares(residual, q_seed, jac=jac, xtol=tol, ftol=tol, gtol=tol)
        err = residual(sol.x)
        if np.linalg.norm(err[:3]) > 1e-4 or np.linalg.norm(err[3:]) > np.deg2rad(0.01):
            raise ValueError("target pose is not reachable from q_seed (inverse kinematics did not converge)")
        return sol.x

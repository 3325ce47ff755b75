"""Rigid transforms, the twist adjoint (Eq 3.10) and the tool ↔ probe mount.

Probe frame (thesis Section 3.2.3): origin at the centre of the probe face; **y along the probe**,
pointing from the face back towards the flange (out of the skin when the probe is normal to it);
**x along the transducer array** (the lateral image axis, which is also the scan direction);
z = x × y (elevation). The probe therefore points along −y, i.e. along the inward surface normal,
and the force it exerts on the body when pressing is f_y < 0 (f_y,d = −8 N).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["transform", "invert", "adjoint", "skew", "cross", "ProbeMount", "probe_orientation", "check_transform"]


def check_transform(pose: np.ndarray, name: str) -> np.ndarray:
    """Return ``pose`` as a float ``(4, 4)`` array or raise a ValueError naming ``name``."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (4, 4):
        raise ValueError(f"{name} must be a (4, 4) homogeneous transform, got shape {pose.shape}")
    return pose


def transform(rotation: Rotation, translation: np.ndarray) -> np.ndarray:
    """Homogeneous ``(4, 4)`` transform from a rotation and a translation ``(3,)`` in metres."""
    out = np.eye(4)
    out[:3, :3] = rotation.as_matrix()
    out[:3, 3] = translation
    return out


def invert(pose: np.ndarray) -> np.ndarray:
    """Inverse of a rigid ``(4, 4)`` transform."""
    out = np.eye(4)
    out[:3, :3] = pose[:3, :3].T
    out[:3, 3] = -pose[:3, :3].T @ pose[:3, 3]
    return out


def skew(v: np.ndarray) -> np.ndarray:
    """``(3, 3)`` cross-product matrix of ``v`` ``(3,)``: ``skew(v) @ w == v × w``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of ``(..., 3)`` arrays (broadcasting); much faster than ``np.cross`` on small inputs."""
    a, b = np.asarray(a), np.asarray(b)
    return np.stack((a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]), axis=-1)


def adjoint(pose: np.ndarray) -> np.ndarray:
    """Twist adjoint ``(6, 6)`` of ``pose`` = ``a_T_b``: maps a twist of frame b, in b coordinates,
    to the same rigid motion seen at frame a's origin, in a coordinates.

    Twists are ordered ``(v, ω)``: ``ω_a = R ω_b``, ``v_a = R v_b + p × (R ω_b)``, i.e.
    ``[[R, [p]×R], [0, R]]``. Thesis Eq 3.10 writes the same map for ``(ω, v)`` ordering,
    ``tool_Adj_us = [[R, 0], [[p]×R, R]]``; the two differ only by the order of the blocks.
    """
    pose = check_transform(pose, "pose")
    rot, p = pose[:3, :3], pose[:3, 3]
    out = np.zeros((6, 6))
    out[:3, :3] = rot
    out[:3, 3:] = skew(p) @ rot
    out[3:, 3:] = rot
    return out


def probe_orientation(outward_normal: np.ndarray, scan_direction: np.ndarray) -> Rotation:
    """Probe orientations whose y axis is ``outward_normal`` and whose x axis is ``scan_direction``
    projected on the tangent plane. Inputs ``(N, 3)`` or ``(3,)``; returns N (or one) rotations."""
    n = np.atleast_2d(np.asarray(outward_normal, dtype=float))
    d = np.atleast_2d(np.asarray(scan_direction, dtype=float))
    if n.shape[-1] != 3 or d.shape[-1] != 3:
        raise ValueError(f"outward_normal and scan_direction must be (N, 3), got {n.shape} and {d.shape}")
    y = n / np.linalg.norm(n, axis=1, keepdims=True)
    x = d - np.sum(d * y, axis=1, keepdims=True) * y
    norm = np.linalg.norm(x, axis=1, keepdims=True)
    if np.any(norm < 1e-9):
        raise ValueError("scan_direction must not be parallel to outward_normal")
    x = x / norm
    rot = Rotation.from_matrix(np.stack((x, y, cross(x, y)), axis=-1))
    return rot if np.ndim(outward_normal) > 1 else rot[0]


@dataclass
class ProbeMount:
    """Rigid mount of the probe on the flange: ``tool_T_probe``.

    Args:
        translation_m: probe-face centre in flange coordinates, ``(3,)`` metres.
        euler_xyz_deg: extrinsic x-y-z Euler angles of the probe axes in flange coordinates, degrees.
            The default ``(-90, 0, 0)`` makes the probe point along the flange z axis (−y_probe = z_tool).
    """

    translation_m: tuple[float, float, float] = (0.0, 0.0, 0.12)
    euler_xyz_deg: tuple[float, float, float] = (-90.0, 0.0, 0.0)
    tool_T_probe: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.translation_m, dtype=float)
        e = np.asarray(self.euler_xyz_deg, dtype=float)
        if t.shape != (3,) or e.shape != (3,):
            raise ValueError("translation_m and euler_xyz_deg must each have 3 entries")
        self.tool_T_probe = transform(Rotation.from_euler("xyz", e, degrees=True), t)
        self._adjoint = adjoint(self.tool_T_probe)
        self._probe_T_tool = invert(self.tool_T_probe)

    def probe_pose(self, tool_pose: np.ndarray) -> np.ndarray:
        """Probe pose in the base frame ``(4, 4)`` from the flange pose ``(4, 4)``."""
        return check_transform(tool_pose, "tool_pose") @ self.tool_T_probe

    def tool_pose(self, probe_pose: np.ndarray) -> np.ndarray:
        """Flange pose in the base frame ``(4, 4)`` that puts the probe at ``probe_pose``."""
        return check_transform(probe_pose, "probe_pose") @ self._probe_T_tool

    def twist_to_tool(self, probe_twist: np.ndarray) -> np.ndarray:
        """Eq 3.10: probe twist (v, ω) in probe coordinates → flange twist in flange coordinates."""
        probe_twist = np.asarray(probe_twist, dtype=float)
        if probe_twist.shape != (6,):
            raise ValueError(f"probe_twist must have shape (6,), got {probe_twist.shape}")
        return self._adjoint @ probe_twist

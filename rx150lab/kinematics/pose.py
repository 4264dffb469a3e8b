"""Pose helpers: rotations about the axes, roll-pitch-yaw, 4x4 poses from components and back,
the poses a 5-DOF arm can take, and the error between two poses.

None of these depends on an arm's lengths: a pose is a pose. ``reachable_yaw`` and ``pose_5dof``
hold for every arm of the Interbotix 5-DOF family (the waist turns a vertical plane that holds
every other joint axis's normal, so the gripper always points along the waist), whatever its
link lengths.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments

__all__ = [
    "rotation_x", "rotation_y", "rotation_z",
    "rpy_to_matrix",
    "matrix_to_rpy",
    "pose_from_components",
    "components_from_pose",
    "pose_5dof",
    "reachable_yaw",
    "pose_error",
]


def rotation_x(angle: float) -> np.ndarray:
    """3x3 rotation about x (roll).

    >>> rotation_x(np.pi / 2) @ [0, 1, 0]
    array([0.000000e+00, 6.123234e-17, 1.000000e+00])
    """
    angle = arguments.real_scalar(angle, "angle", "an angle in rad")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotation_y(angle: float) -> np.ndarray:
    """3x3 rotation about y (pitch; positive tips x down towards -z)."""
    angle = arguments.real_scalar(angle, "angle", "an angle in rad")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotation_z(angle: float) -> np.ndarray:
    """3x3 rotation about z (yaw)."""
    angle = arguments.real_scalar(angle, "angle", "an angle in rad")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) · Ry(pitch) · Rx(roll): Interbotix's (static 'sxyz') convention.

    >>> np.allclose(rpy_to_matrix(0, np.pi / 2, 0) @ [1, 0, 0], [0, 0, -1])
    True
    """
    roll = arguments.real_scalar(roll, "roll", "an angle in rad")
    pitch = arguments.real_scalar(pitch, "pitch", "an angle in rad")
    yaw = arguments.real_scalar(yaw, "yaw", "an angle in rad")
    return rotation_z(yaw) @ rotation_y(pitch) @ rotation_x(roll)


def matrix_to_rpy(R: ArrayLike) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll); pitch in [-π/2, π/2].

    At pitch = ±π/2 (gripper straight down or up) roll and yaw turn about the same axis; the
    angle is then reported as yaw with roll = 0.

    >>> np.round(matrix_to_rpy(rpy_to_matrix(0.1, 0.2, 0.3)), 12)
    array([0.1, 0.2, 0.3])
    """
    R = arguments.real_array(R, "R", (3, 3), "a 3x3 rotation matrix")
    arguments.rotation_matrix(R, "R")
    cp = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], cp)
    if cp > 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])


def pose_from_components(x: float = 0.0, y: float = 0.0, z: float = 0.0, roll: float = 0.0,
                         pitch: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """4x4 pose from a position (m) and roll, pitch, yaw (rad), R = Rz(yaw) Ry(pitch) Rx(roll).

    >>> pose_from_components(0.25, 0, 0.15, pitch=0.5)[:3, 3]
    array([0.25, 0.  , 0.15])
    """
    for name, v in (("x", x), ("y", y), ("z", z)):
        arguments.real_scalar(v, name, "a position in metres")
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(roll, pitch, yaw)
    T[:3, 3] = (x, y, z)
    return T


def components_from_pose(T: ArrayLike) -> tuple[float, float, float, float, float, float]:
    """(x, y, z, roll, pitch, yaw) of a 4x4 pose; the inverse of ``pose_from_components``.

    >>> from rx150lab.kinematics import fk
    >>> from rx150lab.model import RX150
    >>> np.round(components_from_pose(fk(RX150.sleep)), 6)
    array([0.123089, 0.      , 0.073408, 0.      , 0.55    , 0.      ])
    """
    T = arguments.pose_matrix(T, "T")
    roll, pitch, yaw = matrix_to_rpy(T[:3, :3])
    return float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), roll, pitch, yaw


def reachable_yaw(x: float, y: float) -> float:
    """The only yaw a 5-DOF arm (the RX150 and its family) can give the gripper at (x, y): it
    points along the waist.

    Interbotix's ``set_ee_pose_components`` overrides any yaw with this for arms with fewer than
    six joints. (The arm can also reach over its top to point backwards: yaw + π with pitch
    mirrored, which is the same orientation written as π − pitch.)

    >>> round(reachable_yaw(0.2, 0.2), 6)
    0.785398
    """
    return math.atan2(arguments.real_scalar(y, "y", "a position in metres"),
                      arguments.real_scalar(x, "x", "a position in metres"))


def pose_5dof(x: float, y: float, z: float, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """A pose the 5-DOF arm can reach: yaw set to ``reachable_yaw(x, y)``.

    >>> np.round(pose_5dof(0.0, 0.25, 0.2)[:3, 0], 6)   # gripper x axis points along +y
    array([0., 1., 0.])
    """
    return pose_from_components(x, y, z, roll, pitch, reachable_yaw(x, y))


def pose_error(T: ArrayLike, T_target: ArrayLike) -> tuple[float, float]:
    """(position error in m, orientation error in rad) between two poses.

    The orientation error is the geodesic angle of R_targetᵀ R, computed stably for small angles.

    >>> np.round(pose_error(np.eye(4), pose_from_components(0.03, 0.04, 0, roll=0.1)), 12)
    array([0.05, 0.1 ])
    """
    T = arguments.pose_matrix(T, "T")
    T_target = arguments.pose_matrix(T_target, "T_target")
    dp = float(np.linalg.norm(T[:3, 3] - T_target[:3, 3]))
    R = T_target[:3, :3].T @ T[:3, :3]
    # atan2(|sin|, cos) stays accurate near 0 and π, unlike acos of the trace.
    s = 0.5 * math.sqrt((R[2, 1] - R[1, 2]) ** 2 + (R[0, 2] - R[2, 0]) ** 2
                        + (R[1, 0] - R[0, 1]) ** 2)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    return dp, math.atan2(s, c)

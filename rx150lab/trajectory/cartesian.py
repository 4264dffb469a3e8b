"""Straight lines of the gripper, solved by inverse kinematics at every waypoint.

Like Interbotix's ``set_ee_cartesian_trajectory``: the line is expressed in the arm's vertical
plane (base_link turned by the waist), the gripper's position moves along the segment and its
pitch and roll change in proportion, one IK solution per waypoint.

>>> from rx150lab import RX150
>>> t, poses = cartesian_waypoints(RX150.home, delta=(0.0, 0.0, -0.05), moving_time=1.0)
>>> len(t), np.round(poses[-1][:3, 3] - poses[0][:3, 3], 12)
(21, array([ 0.  ,  0.  , -0.05]))
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..arguments import show
from ..kinematics import fk, rotation_x, rotation_y, rotation_z
from ..model import RX150, ArmModel, check_model
from .checks import check_trajectory
from .core import Trajectory
from .errors import CartesianPathError, TrajectoryError
from .polynomial import polynomial_trajectory
from .time_scaling import time_scaling

__all__ = ["cartesian_waypoints", "cartesian_line", "MAX_WAYPOINTS"]

#: The most waypoints a Cartesian line has: each one is an IK solve.
MAX_WAYPOINTS = 10_000


def _pitch_roll(R: np.ndarray) -> tuple[float, float]:
    """(pitch, roll) of R = Ry(pitch) Rx(roll), for any pitch (also over the top, |pitch| > π/2)."""
    return math.atan2(-R[2, 0], R[0, 0]), math.atan2(-R[1, 2], R[1, 1])


def _in_plane(T_y: np.ndarray, what: str) -> np.ndarray:
    """(x, z, pitch, roll) of a pose given in the arm-plane frame; raise if it leaves the plane."""
    R = T_y[:3, :3]
    if abs(T_y[1, 3]) > 1e-9 or abs(R[1, 0]) > 1e-9:
        raise TrajectoryError(
            f"{what} is not in the arm's vertical plane (y offset {T_y[1, 3] * 100:.2f} cm, yaw "
            f"{math.degrees(math.atan2(R[1, 0], R[0, 0])):.2f}° from the waist direction). A "
            "5-DOF arm moves in straight lines only within that plane: make y and yaw 0, or turn "
            "the waist first")
    pitch, roll = _pitch_roll(R)
    return np.array([T_y[0, 3], T_y[2, 3], pitch, roll])


def _plane_pose(yaw: float, xzpr: np.ndarray) -> np.ndarray:
    """Base-frame pose of (x, z, pitch, roll) given in the frame of base_link turned by ``yaw``."""
    T_sy = np.eye(4)
    T_sy[:3, :3] = rotation_z(yaw)
    T_y = np.eye(4)
    T_y[:3, :3] = rotation_y(xzpr[2]) @ rotation_x(xzpr[3])
    T_y[:3, 3] = (xzpr[0], 0.0, xzpr[1])
    return T_sy @ T_y


def _joint_angles(value: ArrayLike, name: str, model: ArmModel) -> np.ndarray:
    return arguments.real_array(value, name, (model.n_joints,),
                                f"the {model.name.upper()}'s {model.n_joints} joint angles (rad) "
                                f"of {', '.join(model.joint_names)}", errors=TrajectoryError)


def _pose(value: ArrayLike, name: str) -> np.ndarray:
    """A 4x4 rigid transform: finite, a rotation (orthonormal, det +1), bottom row (0, 0, 0, 1)."""
    return arguments.pose_matrix(value, name, errors=TrajectoryError)


def cartesian_waypoints(q_start: ArrayLike, delta: ArrayLike | None = None,
                        end: ArrayLike | None = None, moving_time: float = 2.0,
                        wp_period: float = 0.05, time_scaling_method: str = "linear",
                        model: ArmModel = RX150) -> tuple[np.ndarray, np.ndarray]:
    """Times (K,) and gripper poses (K, 4, 4) along a straight line from the pose at ``q_start``.

    As in Interbotix's ``set_ee_cartesian_trajectory``, the move is expressed in the frame T_sy of
    base_link turned by the waist angle (the gripper's yaw): ``delta`` is (dx, dy, dz) or
    (dx, dy, dz, droll, dpitch, dyaw) in that frame, and a 5-DOF arm needs dy = dyaw = 0. Or give
    ``end``, a 4x4 base-frame pose in the same vertical plane. Position moves along the segment;
    pitch and roll change in proportion. There are round(moving_time / wp_period) steps
    (Interbotix truncates and may end early; here the line takes exactly ``moving_time``), at
    most 10,000, and the path parameter follows ``time_scaling_method`` ("linear" as Interbotix,
    or "cubic" / "quintic" to start and stop smoothly). ``model`` is the arm whose FK gives the
    start pose (the RX150 by default).

    >>> t, poses = cartesian_waypoints(RX150.home, delta=(0.0, 0.0, -0.05), moving_time=1.0)
    >>> len(t), np.round(poses[-1][:3, 3] - poses[0][:3, 3], 12)
    (21, array([ 0.  ,  0.  , -0.05]))
    """
    model = check_model(model)
    q_start = _joint_angles(q_start, "q_start", model)
    if (delta is None) == (end is None):
        raise TrajectoryError("give exactly one of delta=(dx, dy, dz[, droll, dpitch, dyaw]) and "
                              "end=<4x4 pose>")
    moving_time = arguments.duration(moving_time, "moving_time", errors=TrajectoryError)
    wp_period = arguments.duration(wp_period, "wp_period", errors=TrajectoryError)
    scaling = time_scaling(time_scaling_method)
    steps = moving_time / wp_period
    if not steps <= MAX_WAYPOINTS:
        raise TrajectoryError(
            f"wp_period = {wp_period:g} s makes {show(steps)} waypoints for a {moving_time:g} s "
            f"line, more than the {MAX_WAYPOINTS} allowed (each is an IK solve): use wp_period "
            f">= {moving_time / MAX_WAYPOINTS:.3g} s (Interbotix's default is 0.05 s)")
    yaw = float(q_start[0])  # the waist angle is the gripper's yaw, even at pitch ±90°
    T_sy = np.eye(4)
    T_sy[:3, :3] = rotation_z(yaw)
    T_ys = np.linalg.inv(T_sy)
    start = _in_plane(T_ys @ fk(q_start, model), "the start pose")
    if end is not None:
        step = _in_plane(T_ys @ _pose(end, "end"), "the end pose") - start
    else:
        given = arguments.real_array(delta, "delta", what="(dx, dy, dz[, droll, dpitch, dyaw]) "
                                     "in m and rad", errors=TrajectoryError).ravel()
        if given.size not in (3, 6):
            raise TrajectoryError(f"delta = {show(given)} has {given.size} components: give "
                                  "(dx, dy, dz) or (dx, dy, dz, droll, dpitch, dyaw)")
        d = np.zeros(6)
        d[: given.size] = given
        if abs(d[1]) > 1e-12 or abs(d[5]) > 1e-12:
            raise TrajectoryError(
                f"dy = {d[1]:g} m and dyaw = {d[5]:g} rad must be 0 for the 5-DOF RX150: the "
                "line is expressed in the arm's vertical plane (base_link turned by the waist), "
                "as in Interbotix's set_ee_cartesian_trajectory. Turn the waist first, then move")
        step = np.array([d[0], d[2], d[4], d[3]])  # (x, z, pitch, roll)
    t = np.linspace(0.0, moving_time, max(1, round(steps)) + 1)
    s = scaling(moving_time, t)[0]
    poses = np.stack([_plane_pose(yaw, start + si * step) for si in s])
    if not np.isfinite(poses).all():
        raise TrajectoryError(f"delta or end = {show(step)} overflows: give metres and radians")
    return t, poses


def cartesian_line(start: ArrayLike, delta: ArrayLike | None = None,
                   end: ArrayLike | None = None, moving_time: float = 2.0,
                   wp_period: float = 0.05, time_scaling_method: str = "linear",
                   q0: ArrayLike | None = None, solver: Callable | None = None,
                   check: bool = True, model: ArmModel = RX150) -> Trajectory:
    """Joint trajectory that moves the gripper along a straight line, solved by IK per waypoint.

    ``start`` is the joint angles (5,) the arm starts from, or a 4x4 gripper pose, solved first
    with ``solver(start, q0=q0)``. The waypoints are ``cartesian_waypoints(start angles, delta,
    end, moving_time, wp_period, time_scaling_method)``; each is solved with ``solver(target,
    q0=previous solution)`` (``rx150lab.ik.solve`` for ``model`` by default), warm-started from
    the one before so the arm keeps its branch. Between waypoints the joints follow a cubic
    through the solutions with finite-difference velocities, at rest at both ends. With
    ``check`` the result must pass ``check_trajectory`` with ``model``'s limits and speeds.
    ``model`` is the arm (the RX150 by default). A waypoint without a solution raises
    ``CartesianPathError`` naming it, its time and position, and the solver's reason.

    >>> traj = cartesian_line(RX150.home, delta=(-0.05, 0, -0.05), moving_time=1.0)
    >>> p = fk(traj.q)[:, :3, 3]
    >>> np.round(p[-1] - p[0], 9)
    array([-0.05,  0.  , -0.05])
    """
    model = check_model(model)
    if solver is None:
        from functools import partial

        from ..ik import solve  # imported here: ik loads scipy, which most users skip

        solver = partial(solve, model=model)
    elif not callable(solver):
        raise TrajectoryError(f"solver = {show(solver)}: give a function (target, q0) -> result "
                              "with .q and .success, such as rx150lab.ik.solve, or None")
    if not isinstance(check, (bool, np.bool_)):
        raise TrajectoryError(f"check = {show(check)}: give True or False")
    if q0 is not None:
        q0 = _joint_angles(q0, "q0", model)
    shape = np.shape(start) if not isinstance(start, (str, bytes)) else ()
    if shape == (4, 4):
        start_pose = _pose(start, "start")
        q_start = _solution(solver(start_pose, q0=q0), 0, 0, 0.0, start_pose, model)
    else:
        q_start = _joint_angles(start, "start", model)
    t, poses = cartesian_waypoints(q_start, delta, end, moving_time, wp_period,
                                   time_scaling_method, model)
    qs = [q_start]
    for k in range(1, len(t)):
        qs.append(_solution(solver(poses[k], q0=qs[-1]), k, len(t) - 1, float(t[k]), poses[k],
                            model))
    traj = polynomial_trajectory(np.array(qs), t, velocities="finite-difference", order=3,
                                 n=len(t))
    if not check:
        return traj
    return check_trajectory(traj, model.lower, model.upper, model.velocity_limits)


def _solution(result: object, k: int, last: int, t: float, target: np.ndarray,
              model: ArmModel) -> np.ndarray:
    """The joint angles of a solver's result, or the CartesianPathError naming the waypoint."""
    if not hasattr(result, "success") or not hasattr(result, "q"):
        raise TrajectoryError(f"the solver returned {show(result)}: it must return a result "
                              "with .q (5 joint angles) and .success, like rx150lab.ik.solve")
    if not result.success:
        raise _ik_failure(k, last, t, target, result)
    try:
        q = np.asarray(result.q, dtype=float)
    except (TypeError, ValueError):
        q = np.array([np.nan])
    if q.shape != (model.n_joints,) or not np.isfinite(q).all():
        raise TrajectoryError(f"the solver reported success with q = {show(result.q)}: it must "
                              f"return {model.n_joints} finite joint angles (rad)")
    return q


def _ik_failure(k: int, last: int, t: float, target: np.ndarray,
                result: object) -> CartesianPathError:
    x, y, z = target[:3, 3]
    which = "the start pose" if last == 0 else f"waypoint {k} of {last} (t = {t:.2f} s"
    where = f"gripper at ({x:.3f}, {y:.3f}, {z:.3f}) m"
    where = f", {where})" if last else f" ({where})"
    reason = str(getattr(result, "reason", "the solver found none")).rstrip(". ")
    return CartesianPathError(
        f"{which}{where} has no IK solution: {reason}. Shorten the line or move its start so the "
        "whole line is reachable", k, t, target, result)

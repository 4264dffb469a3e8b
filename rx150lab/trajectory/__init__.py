"""Trajectories: time scaling, waypoint polynomials, servo profiles, Cartesian lines, checks.

Everything here is joint space in radians and seconds, as plain numpy arrays. A ``Trajectory``
is the time samples ``t`` (N,) and the joint positions, velocities and accelerations ``q``,
``qd``, ``qdd`` (N, n) at those times, plus (usually) the exact function of time it was sampled
from, so it can be evaluated anywhere and re-sampled at another rate. The duration of a move is
``moving_time`` and its ramp ``accel_time`` (s), as Interbotix calls them.

- ``core``: ``Trajectory`` and ``sample_times`` (``n`` samples, 61 by default as in the thesis, or
  ``rate_hz``; at most 100,000).
- ``time_scaling``: ``cubic_time_scaling`` / ``quintic_time_scaling`` / ``linear_time_scaling``,
  s(t) from 0 to 1 (Modern Robotics ch. 9), and ``joint_trajectory``, a straight line in joint
  space with one of them.
- ``polynomial``: ``polynomial_trajectory``, piecewise cubic or quintic polynomials through
  waypoints at given times with given velocities (and accelerations), what MATLAB's
  ``cubicpolytraj`` / ``quinticpolytraj`` and Simulink's "Polynomial Trajectory" block compute.
- ``servo``: ``trapezoid_profile``, the exact motion a DYNAMIXEL X servo makes in the time-based
  profile that Interbotix's driver uses (Profile Velocity = total time, Profile Acceleration =
  ramp time, in ms).
- ``cartesian``: ``cartesian_line``, a straight line of the gripper solved by IK at every
  waypoint, like Interbotix's ``set_ee_cartesian_trajectory``.
- ``checks``: ``check_trajectory`` / ``first_violation``: joint limits, speeds and accelerations;
  the error names the first violation, its joint and servo, and its time.
- ``violation``: ``Violation``, one limit broken (what the checks find and the error carries).
- ``errors``: ``TrajectoryError`` (a ValueError; every bad argument raises it, naming the
  argument, its value and the fix), ``TrajectoryLimitError``, ``CartesianPathError``.

A tour, on one joint:

>>> traj = polynomial_trajectory([[0.0], [0.5], [0.2]], times=[0, 2, 6], n=61)
>>> len(traj), float(traj.at(2.0)[0]), float(traj.qd[-1, 0])
(61, 0.5, 0.0)
>>> first_violation(traj, lower=-1.0, upper=1.0, max_velocity=1.0) is None
True
>>> move = joint_trajectory([0.0], [1.0], moving_time=2.0, method="cubic", rate_hz=10.0)
>>> len(move), float(move.qd.max())
(21, 0.75)
>>> servo = trapezoid_profile([0.0], [1.0], 2.0, 0.5)
>>> float(servo.qd.max())
0.6666666666666666
>>> joint_trajectory([0.0], [1.0], moving_time=0.0)
Traceback (most recent call last):
...
rx150lab.trajectory.errors.TrajectoryError: moving_time = 0: a duration in seconds must be a \
finite number greater than 0, e.g. moving_time=2.0
"""

from __future__ import annotations

from .cartesian import MAX_WAYPOINTS, cartesian_line, cartesian_waypoints
from .checks import check_trajectory, first_violation
from .core import MAX_SAMPLES, THESIS_SAMPLES, Trajectory, sample_times
from .errors import CartesianPathError, TrajectoryError, TrajectoryLimitError
from .polynomial import finite_difference_velocities, polynomial_trajectory
from .servo import time_based_profile, trapezoid_profile
from .time_scaling import (
    cubic_time_scaling,
    joint_trajectory,
    linear_time_scaling,
    quintic_time_scaling,
    time_scaling,
)
from .violation import Violation

__all__ = [
    "Trajectory",
    "Violation",
    "TrajectoryError",
    "TrajectoryLimitError",
    "CartesianPathError",
    "cubic_time_scaling",
    "quintic_time_scaling",
    "linear_time_scaling",
    "time_scaling",
    "sample_times",
    "joint_trajectory",
    "polynomial_trajectory",
    "finite_difference_velocities",
    "time_based_profile",
    "trapezoid_profile",
    "cartesian_waypoints",
    "cartesian_line",
    "first_violation",
    "check_trajectory",
    "THESIS_SAMPLES",
    "MAX_SAMPLES",
    "MAX_WAYPOINTS",
]

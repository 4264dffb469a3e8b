"""The servos' own motion: the time-based trapezoidal profile of DYNAMIXEL X servos.

In the time-based profile (Drive Mode bit 2) that Interbotix's driver uses, Profile Velocity is
the total move time and Profile Acceleration the ramp time, both in ms. ``trapezoid_profile``
predicts the exact motion the servos then make: the rule itself is ``rx150lab.servo_profile``'s,
the one the simulated servos run.

>>> traj = trapezoid_profile([0.0], [1.0], 2.0, 0.5, n=5)
>>> float(traj.duration), float(traj.qd.max())
(2.0, 0.6666666666666666)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments, servo_profile
from ..model import RX150
from ..units import seconds_to_profile_ms
from .core import Trajectory, _from_evaluator, _States, _times
from .errors import TrajectoryError

__all__ = ["time_based_profile", "trapezoid_profile"]

#: (Profile Velocity, Profile Acceleration) in ms -> the (moving time, ramp time) in s that a
#: time-based profile really runs: ``servo_profile.time_based_profile``
time_based_profile = servo_profile.time_based_profile


def _trapezoid_evaluator(motions: Sequence[servo_profile.Motion]):
    """t (M,) -> q, qd, qdd (M, n): each joint's planned servo motion, side by side."""
    def evaluator(ts: np.ndarray) -> _States:
        states = [m.states(ts) for m in motions]
        return tuple(np.stack([s[k] for s in states], axis=1) for k in range(3))

    return evaluator


def _speed_limits(speed_limit, n: int) -> np.ndarray:
    """One speed cap (rad/s) per joint: None is no cap, one value or n values, or any number of
    values that are all equal (the RX150's default applies to a single joint too)."""
    if speed_limit is None:
        return np.full(n, np.inf)
    try:
        v = np.asarray(speed_limit, dtype=float).ravel()
    except (TypeError, ValueError):
        raise TrajectoryError(f"speed_limit must be rad/s (one value, or one per joint) or None, "
                              f"got {speed_limit!r}") from None
    if v.size == 0 or np.any(np.isnan(v)) or np.any(v <= 0):
        raise TrajectoryError(f"speed_limit must be positive rad/s (inf or None for no limit), "
                              f"got {v.tolist()}")
    if v.size == n:
        return v
    if np.all(v == v[0]):
        return np.full(n, v[0])
    raise TrajectoryError(f"speed_limit has {v.size} values for {n} joints; give one value, "
                          f"one per joint, or None")


def trapezoid_profile(q0: ArrayLike, q1: ArrayLike, moving_time: float, accel_time: float = 0.0,
                      n: int | None = None, rate_hz: float | None = None,
                      speed_limit: ArrayLike | None = RX150.velocity_limits) -> Trajectory:
    """The motion of X-series servos from ``q0`` to ``q1`` under the time-based profile.

    ``moving_time`` and ``accel_time`` (s) are what Interbotix's ``set_trajectory_time`` takes:
    they become Profile Velocity and Profile Acceleration in whole ms
    (``units.seconds_to_profile_ms``), the ramp is clipped to half the move
    (``time_based_profile``), and every joint accelerates uniformly for the ramp time, cruises,
    and decelerates for the ramp time, arriving together at ``moving_time``. The peak speed is
    Δq / (moving_time - accel_time). ``accel_time`` 0 gives a constant speed Δq / moving_time;
    ``moving_time`` 0 a step (the servo then moves as fast as it can).

    ``speed_limit`` (rad/s: one value, one per joint, or None for none) is the fastest a servo
    turns, min(no-load speed, Velocity Limit); by default the RX150's joint velocity limits
    (π rad/s, what its Velocity Limit of 131 allows). A joint whose move would need more cruises
    at the limit and arrives later, keeping its ramp time, as the servo does
    (``servo_profile.profile_move`` is the rule the simulated servos run).

    >>> traj = trapezoid_profile([0.0], [1.0], 2.0, 0.5, n=5)
    >>> traj.q[:, 0], float(traj.qd.max())
    (array([0.        , 0.16666667, 0.5       , 0.83333333, 1.        ]), 0.6666666666666666)
    >>> round(trapezoid_profile([0.0], [3.0], 1.0, 0.2).duration, 3)   # stretched by pi rad/s
    1.155
    """
    q0 = np.atleast_1d(np.asarray(q0, dtype=float))
    q1 = np.atleast_1d(np.asarray(q1, dtype=float))
    if q0.ndim != 1 or q0.shape != q1.shape or q0.size == 0:
        raise TrajectoryError(f"q0 {q0.shape} and q1 {q1.shape} must be joint vectors of the "
                              f"same shape (n,)")
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(q1))):
        raise TrajectoryError(f"q0 and q1 must be finite, got q0 = {q0.tolist()}, "
                              f"q1 = {q1.tolist()}")
    limit_s = servo_profile.PROFILE_REGISTER_MAX / 1000
    moving_time, accel_time = (
        arguments.real_scalar(value, name, "a time", lo=0.0, hi=limit_s, unit="s",
                              hint="the profile registers hold whole ms up to that",
                              errors=TrajectoryError)
        for name, value in (("moving_time", moving_time), ("accel_time", accel_time)))
    pv = int(seconds_to_profile_ms(moving_time))
    pa = int(seconds_to_profile_ms(accel_time))
    caps = _speed_limits(speed_limit, q0.size)
    # (the servos' rule, without its argument checks: every argument was checked above)
    motions = [servo_profile._profile_move(a, 0.0, b, pv, pa, True, c, 1.0, 0.0)
               for a, b, c in zip(q0.tolist(), q1.tolist(), caps.tolist())]
    duration = max(m.end for m in motions)
    return _from_evaluator(_trapezoid_evaluator(motions), _times(0.0, duration, n, rate_hz),
                           q0.size)

"""Time scaling s(t) from 0 to 1 (cubic, quintic, linear) and point-to-point joint trajectories.

A time scaling says how far along a path the arm is at each instant: s(0) = 0, s(moving_time) =
1 (Modern Robotics ch. 9). ``joint_trajectory`` moves every joint along the straight line from
``q0`` to ``q1`` in joint space with one of them, as Modern Robotics' ``JointTrajectory`` does.

>>> cubic_time_scaling(2.0, 1.0)
(0.5, 0.75, 0.0)
>>> traj = joint_trajectory([0.0], [1.0], moving_time=2.0, n=3)
>>> traj.q[:, 0], traj.qd[:, 0]
(array([0. , 0.5, 1. ]), array([0.   , 0.9375, 0.   ]))
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from .core import Trajectory, _from_evaluator, _States, _times
from .errors import TrajectoryError

__all__ = ["cubic_time_scaling", "quintic_time_scaling", "linear_time_scaling", "time_scaling",
           "joint_trajectory"]

_Scaling = Callable[[float, ArrayLike], tuple]


def cubic_time_scaling(moving_time: float, t: ArrayLike) -> tuple:
    """Cubic time scaling s(t) = 3 τ² - 2 τ³ (τ = t / moving_time) and (s, ds/dt, d²s/dt²).

    s goes from 0 to 1 with zero speed at both ends (Modern Robotics eq. 9.18); the acceleration
    jumps at the ends. Outside [0, moving_time] s holds 0 or 1 at rest. A scalar ``t`` gives
    floats, an array ``t`` arrays.

    >>> cubic_time_scaling(2.0, 1.0)
    (0.5, 0.75, 0.0)
    """
    return _scaling(moving_time, t, (0.0, 0.0, 3.0, -2.0))


def quintic_time_scaling(moving_time: float, t: ArrayLike) -> tuple:
    """Quintic time scaling s(t) = 10 τ³ - 15 τ⁴ + 6 τ⁵ (τ = t / moving_time) with its derivatives.

    Zero speed and zero acceleration at both ends (Modern Robotics eq. 9.20).

    >>> s, ds, dds = quintic_time_scaling(2.0, 1.0)
    >>> s, ds, dds
    (0.5, 0.9375, 0.0)
    """
    return _scaling(moving_time, t, (0.0, 0.0, 0.0, 10.0, -15.0, 6.0))


def linear_time_scaling(moving_time: float, t: ArrayLike) -> tuple:
    """Linear time scaling s(t) = t / moving_time: constant speed, which jumps at both ends.

    >>> linear_time_scaling(4.0, 1.0)
    (0.25, 0.25, 0.0)
    """
    return _scaling(moving_time, t, (0.0, 1.0))


def _scaling(moving_time: float, t: ArrayLike, coeffs: Sequence[float]) -> tuple:
    """s = Σ c_k τ^k with τ = t / moving_time clipped to [0, 1]; derivatives zero outside."""
    # a numpy float: T**2 may overflow to inf (reported), where a Python float would raise
    T = np.float64(arguments.duration(moving_time, "moving_time", errors=TrajectoryError))
    ts = arguments.real_array(t, "t", what="times (s)", ndim=(0, 1), errors=TrajectoryError)
    c = np.zeros(max(3, len(coeffs)))
    c[: len(coeffs)] = coeffs
    k = np.arange(len(c))
    poly = np.polynomial.polynomial.polyval
    with np.errstate(all="ignore"):  # τ = ±inf far outside [0, T] clips to 0 or 1
        tau = ts / T
        inside = (tau >= 0.0) & (tau <= 1.0)
        tc = np.clip(tau, 0.0, 1.0)
        s = poly(tc, c)
        ds = np.where(inside, poly(tc, (c * k)[1:]) / T, 0.0)
        dds = np.where(inside, poly(tc, (c * k * (k - 1))[2:]) / T**2, 0.0)
    if not (np.isfinite(ds).all() and np.isfinite(dds).all()):
        raise TrajectoryError(f"moving_time = {T:g} s is too short: the time scaling's "
                              "acceleration overflows. Give a duration in seconds, e.g. 2.0")
    if ts.ndim == 0:
        return float(s), float(ds), float(dds)
    return s, ds, dds


def time_scaling(method: str | int) -> _Scaling:
    """The time-scaling function for ``"cubic"`` (or 3), ``"quintic"`` (or 5), or ``"linear"``
    (or 1), as Modern Robotics numbers them.

    >>> time_scaling("linear")(4.0, 1.0)
    (0.25, 0.25, 0.0)
    """
    scalings = {"3": cubic_time_scaling, "cubic": cubic_time_scaling,
                "5": quintic_time_scaling, "quintic": quintic_time_scaling,
                "1": linear_time_scaling, "linear": linear_time_scaling}
    if isinstance(method, (bool, np.bool_)) or not isinstance(method, (str, int, np.integer)):
        raise TrajectoryError(f"method = {arguments.show(method)}: use 'cubic', 'quintic' or "
                              "'linear' (or 3, 5, 1)")
    key = str(method).lower()
    if key not in scalings:
        raise TrajectoryError(f"method = {method!r} is not a time scaling: use 'cubic', "
                              "'quintic' or 'linear' (or 3, 5, 1)")
    return scalings[key]


def _joint_vector(value: ArrayLike, name: str) -> np.ndarray:
    """Joint angles as a non-empty (n,) array (a scalar is one joint)."""
    q = np.atleast_1d(arguments.real_array(value, name, what="joint angles (rad)",
                                           ndim=(0, 1), errors=TrajectoryError))
    if q.size == 0:
        raise TrajectoryError(f"{name} is empty: give the joint angles in radians, e.g. "
                              "RX150.home")
    return q


def joint_trajectory(q0: ArrayLike, q1: ArrayLike, moving_time: float, n: int | None = None,
                     method: str | int = "quintic", rate_hz: float | None = None) -> Trajectory:
    """Straight line in joint space from ``q0`` to ``q1`` in ``moving_time`` seconds.

    Like Modern Robotics' ``JointTrajectory`` (method 3 or 5), but it returns velocities and
    accelerations too. Sampled ``n`` times (61 by default, as the thesis did) or at ``rate_hz``,
    at most 100,000 samples.

    >>> from rx150lab import RX150
    >>> traj = joint_trajectory(RX150.home, RX150.sleep, 3.0, method="cubic")
    >>> len(traj), bool(np.allclose(traj.q[-1], RX150.sleep)), float(abs(traj.qd[[0, -1]]).max())
    (61, True, 0.0)
    """
    q0, q1 = _joint_vector(q0, "q0"), _joint_vector(q1, "q1")
    if q0.shape != q1.shape:
        raise TrajectoryError(f"q0 has {q0.size} joint angles and q1 {q1.size}: give both for "
                              "the same joints")
    scale = time_scaling(method)
    T = arguments.duration(moving_time, "moving_time", errors=TrajectoryError)
    d = q1 - q0
    if not np.isfinite(d).all():
        raise TrajectoryError(f"q1 - q0 = {arguments.show(d)} overflows: give joint angles in "
                              "radians")
    ts = _times(0.0, T, n, rate_hz)
    scale(T, ts)  # an overflowing moving_time is refused here, before any Trajectory is built

    def evaluator(ts: np.ndarray) -> _States:
        s, ds, dds = scale(T, ts)
        return q0 + np.outer(s, d), np.outer(ds, d), np.outer(dds, d)

    return _from_evaluator(evaluator, ts, q0.size)


"""Piecewise cubic and quintic polynomials through waypoints at given times.

What MATLAB's ``cubicpolytraj`` / ``quinticpolytraj`` and Simulink's "Polynomial Trajectory"
block compute (the thesis sampled it 61 times): each segment is the one cubic matching the
positions and velocities at its two ends (Hermite), or the one quintic matching accelerations
too.

>>> traj = polynomial_trajectory([[0.0], [0.5], [0.2]], times=[0, 2, 6], n=61)
>>> len(traj), float(traj.at(2.0)[0]), float(traj.qd[-1, 0])
(61, 0.5, 0.0)
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..arguments import show
from .core import Trajectory, _from_evaluator, _increasing, _States, _times
from .errors import TrajectoryError

__all__ = ["polynomial_trajectory", "finite_difference_velocities"]

_VELOCITY_RULES = ("finite-difference", "catmull-rom")


@dataclass(frozen=True)
class _PiecewisePolynomial:
    """Per-segment polynomials in local time τ = t - breaks[i]: coeffs (segments, order+1, n)."""

    breaks: np.ndarray
    coeffs: np.ndarray
    end: _States  # (q, qd, qdd) at breaks[-1], exactly as given

    def __call__(self, ts: np.ndarray) -> _States:
        b, c = self.breaks, self.coeffs
        seg = np.clip(np.searchsorted(b, ts, side="right") - 1, 0, len(c) - 1)
        tau = np.clip(ts, b[0], b[-1]) - b[seg]
        order = c.shape[1] - 1
        k = np.arange(order + 1)
        powers = tau[:, None] ** k  # (M, order+1)
        q = np.einsum("mk,mkj->mj", powers, c[seg])
        dpow = np.zeros_like(powers)
        dpow[:, 1:] = k[1:] * powers[:, :-1]
        qd = np.einsum("mk,mkj->mj", dpow, c[seg])
        ddpow = np.zeros_like(powers)
        ddpow[:, 2:] = (k[2:] * (k[2:] - 1)) * powers[:, :-2]
        qdd = np.einsum("mk,mkj->mj", ddpow, c[seg])
        # The last waypoint exactly as given, and at rest outside the time span.
        at_end = ts == b[-1]
        q[at_end], qd[at_end], qdd[at_end] = self.end
        outside = (ts < b[0]) | (ts > b[-1])
        qd[outside] = 0.0
        qdd[outside] = 0.0
        return q, qd, qdd


def finite_difference_velocities(waypoints: ArrayLike, times: ArrayLike) -> np.ndarray:
    """Waypoint velocities by central differences, (q[i+1] - q[i-1]) / (t[i+1] - t[i-1]); 0 at ends.

    The Catmull-Rom choice for uneven times: the velocity at a waypoint points from its
    predecessor to its successor, so the path does not stop at every waypoint.

    >>> finite_difference_velocities([[0.0], [1.0], [4.0]], [0.0, 1.0, 2.0])[:, 0]
    array([0., 2., 0.])
    """
    q, t = _waypoints(waypoints, times)
    return _central_differences(q, t)


def _central_differences(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    v = np.zeros_like(q)
    with np.errstate(all="ignore"):
        v[1:-1] = (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None]
    if not np.isfinite(v).all():
        i = int(np.argwhere(~np.isfinite(v))[0, 0])
        raise TrajectoryError(f"the finite-difference velocity at waypoint {i} overflows: the "
                              "waypoints are too far apart for their times. Check the units "
                              "(rad, s)")
    return v


def _waypoints(waypoints: ArrayLike, times: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints as (p, n) and times as (p,), validated."""
    q = arguments.real_array(waypoints, "waypoints",
                             what="joint angles (rad), one row per waypoint", ndim=(1, 2),
                             errors=TrajectoryError)
    if q.ndim == 1:
        q = q[:, None]
    t = arguments.real_array(times, "times", what="waypoint times (s)", ndim=(1,),
                             errors=TrajectoryError)
    if len(t) != len(q) or q.shape[1] == 0:
        raise TrajectoryError(
            f"waypoints has shape {q.shape} and times {t.shape}: give waypoints as (p, n), one "
            "row of joint angles per waypoint, and one time per waypoint (p,)")
    if len(t) < 2:
        raise TrajectoryError(f"{len(t)} waypoint: a polynomial trajectory needs at least 2 "
                              "waypoints (a start and an end)")
    _increasing(t, "times", "Sort the waypoints by time and give each its own time.")
    return q, t


def _boundary(values: ArrayLike | str | None, q: np.ndarray, t: np.ndarray,
              what: str) -> np.ndarray:
    """Velocities or accelerations at the waypoints: None -> zeros, or (p, n) / (p,) given."""
    if values is None or (isinstance(values, str) and values == "zero"):
        return np.zeros_like(q)
    if isinstance(values, str):
        if what == "velocities" and values in _VELOCITY_RULES:
            return _central_differences(q, t)
        rule = ", 'finite-difference'" if what == "velocities" else ""
        raise TrajectoryError(f"{what} = {values!r} is not a rule: give an array of the "
                              f"waypoints' shape {q.shape}, None (zero){rule}")
    v = arguments.real_array(values, what, what=f"joint {what} at the waypoints", ndim=(1, 2),
                             errors=TrajectoryError)
    if v.ndim == 1 and q.shape[1] == 1:
        v = v[:, None]
    if v.shape != q.shape:
        raise TrajectoryError(f"{what} has shape {v.shape} but the waypoints {q.shape}: give "
                              f"one value per waypoint and joint, shape {q.shape}, or None "
                              "for zero")
    return v


def _hermite_coefficients(q: np.ndarray, v: np.ndarray, a: np.ndarray, h: np.ndarray,
                          order: int) -> np.ndarray:
    """Per-segment coefficients (segments, order+1, n) matching q, v (and a) at both ends."""
    h = h[:, None]
    dq = q[1:] - q[:-1]
    v0, v1 = v[:-1], v[1:]
    if order == 3:
        c2 = (3 * dq - (2 * v0 + v1) * h) / h**2
        c3 = (-2 * dq + (v0 + v1) * h) / h**3
        return np.stack([q[:-1], v0, c2, c3], axis=1)
    a0, a1 = a[:-1], a[1:]
    c3 = (20 * dq - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h**2) / (2 * h**3)
    c4 = (-30 * dq + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h**2) / (2 * h**4)
    c5 = (12 * dq - 6 * (v1 + v0) * h + (a1 - a0) * h**2) / (2 * h**5)
    return np.stack([q[:-1], v0, a0 / 2, c3, c4, c5], axis=1)


def polynomial_trajectory(waypoints: ArrayLike, times: ArrayLike,
                          velocities: ArrayLike | str | None = None,
                          accelerations: ArrayLike | None = None, order: int = 3,
                          n: int | None = None, rate_hz: float | None = None) -> Trajectory:
    """Piecewise cubic (order 3) or quintic (order 5) polynomial through waypoints at given times.

    ``waypoints`` is (p, n), one row per waypoint (MATLAB takes the transpose), or (p,) for one
    joint; ``times`` (p,) increasing. Each segment is the one cubic that matches the positions and
    velocities at its two ends (Hermite), or the one quintic that also matches accelerations, so
    q and qd (and qdd for quintic) are continuous at the waypoints.

    ``velocities``: (p, n); ``None`` means zero at every waypoint, MATLAB's default (the arm stops
    at each waypoint); ``"finite-difference"`` passes through without stopping (Catmull-Rom, zero
    at the ends). ``accelerations`` (quintic only): (p, n), ``None`` for zero, MATLAB's default.
    Sampled ``n`` times (61 by default, the thesis's) or at ``rate_hz``, at most 100,000 samples.

    >>> traj = polynomial_trajectory([[0.0, 0.0], [0.4, -0.2], [0.1, 0.3]], [0, 1.5, 3],
    ...                              velocities=[[0, 0], [0.1, 0.1], [0, 0]], order=5)
    >>> traj.at(1.5), traj.state(1.5)[1]
    (array([ 0.4, -0.2]), array([0.1, 0.1]))
    """
    if isinstance(order, (bool, np.bool_)) or not isinstance(order, numbers.Integral) \
            or order not in (3, 5):
        raise TrajectoryError(f"order = {show(order)}: use 3 (cubic) or 5 (quintic)")
    order = int(order)
    q, t = _waypoints(waypoints, times)
    v = _boundary(velocities, q, t, "velocities")
    if order == 3 and accelerations is not None:
        raise TrajectoryError("accelerations are matched only by quintic polynomials: give "
                              "order=5, or leave accelerations out")
    a = _boundary(accelerations, q, t, "accelerations")
    with np.errstate(all="ignore"):  # checked just below, with the segment named
        coeffs = _hermite_coefficients(q, v, a, np.diff(t), order)
        # A cubic's acceleration at the last waypoint is whatever its last segment gives.
        end_acc = a[-1] if order == 5 else \
            2 * coeffs[-1, 2] + 6 * coeffs[-1, 3] * (t[-1] - t[-2])
    bad = ~np.isfinite(coeffs).all(axis=(1, 2))
    if bad.any() or not np.isfinite(end_acc).all():
        i = int(np.argmax(bad)) if bad.any() else len(t) - 2
        raise TrajectoryError(
            f"the polynomial from waypoint {i} (t = {t[i]:g} s) to waypoint {i + 1} "
            f"(t = {t[i + 1]:g} s) overflows: {t[i + 1] - t[i]:g} s is too short for what it "
            "must do. Space the waypoint times further apart, or check the units (rad, rad/s, s)")
    pp = _PiecewisePolynomial(t, coeffs, (q[-1], v[-1], end_acc))
    return _from_evaluator(pp, _times(t[0], t[-1], n, rate_hz), q.shape[1])

"""Joint limit, speed and acceleration checks of a trajectory, reported as a ``Violation``.

``first_violation`` finds the earliest limit a trajectory breaks, checking between its samples
too; ``check_trajectory`` raises ``TrajectoryLimitError`` with that violation's message (the
joint, its servo, the time and what to do).

>>> from rx150lab.trajectory import joint_trajectory
>>> v = first_violation(joint_trajectory(RX150.home, RX150.sleep, 0.5))
>>> v.kind, v.joint, round(v.value, 2)
('velocity', 'shoulder', 6.75)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..arguments import show
from ..model import RX150
from .core import MAX_SAMPLES, Trajectory, _States
from .errors import TrajectoryError, TrajectoryLimitError
from .violation import Violation

__all__ = ["Violation", "first_violation", "check_trajectory"]

_KINDS = ("position", "velocity", "acceleration")


def _limit_array(limit: ArrayLike | None, n: int, name: str, *,
                 nonnegative: bool = False) -> np.ndarray | None:
    """A limit as (n,) (a scalar applies to every joint); ±inf allowed, NaN refused."""
    if limit is None:
        return None
    a = arguments.real_array(limit, name, what="limits, one per joint or one for all",
                             ndim=(0, 1), finite="no-nan", errors=TrajectoryError)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise TrajectoryError(f"{name} has {a.size} values for a {n}-joint trajectory: give one "
                              f"per joint, one number for all, or None")
    if nonnegative and (a < 0).any():
        j = int(np.argmax(a < 0))
        raise TrajectoryError(f"{name}[{j}] = {a[j]:g}: a speed or acceleration limit cannot be "
                              "negative (give its magnitude, or None for no limit)")
    return a


def _check_grid(traj: Trajectory) -> np.ndarray:
    """Where to look: the samples, and with an evaluator also every millisecond between them
    (for a move over 100 s, 100,000 evenly spaced times)."""
    if traj.evaluator is None or traj.duration == 0.0:
        return traj.t
    ms = traj.duration * 1000.0
    points = MAX_SAMPLES if not ms < MAX_SAMPLES - 1 else max(2, math.ceil(ms) + 1)
    return np.union1d(traj.t, np.linspace(traj.t[0], traj.t[-1], points))


def _excess(states: _States, kind: str, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """How far each joint is beyond its limit (M, n); > 0 is a violation.

    Position: beyond [lo, hi]; velocity and acceleration: |x| beyond hi.
    """
    x = states[_KINDS.index(kind)]
    with np.errstate(invalid="ignore"):  # inf - inf for an unlimited joint at infinity
        if kind == "position":
            return np.maximum(x - hi, lo - x)
        return np.abs(x) - hi


def _non_finite(traj: Trajectory, grid: np.ndarray, states: _States,
                names: tuple[str, ...]) -> Violation | None:
    bad = ~np.isfinite(np.stack(states))  # (3, M, n)
    if not bad.any():
        return None
    i = int(np.argmax(bad.any(axis=(0, 2))))
    kind_index, j = (int(x) for x in np.argwhere(bad[:, i, :])[0])
    value = float(states[kind_index][i, j])
    return Violation("non-finite", names[j], j, float(grid[i]), value, float(grid[i]), math.nan)


def first_violation(traj: Trajectory, lower: ArrayLike | None = RX150.lower,
                    upper: ArrayLike | None = RX150.upper,
                    max_velocity: ArrayLike | None = RX150.velocity_limits,
                    max_acceleration: ArrayLike | None = None,
                    tol: float = 1e-9) -> Violation | None:
    """The earliest limit the trajectory breaks, or None. Limits: (n,) arrays or scalars, or None.

    With an exact ``evaluator`` the trajectory is checked every millisecond as well as at its
    samples, and the start of the first violation is found to 1e-9 s by bisection, so an
    overshoot between samples is caught. A recorded trajectory is checked at its samples. Ties
    go to position before speed before acceleration, then to the lower joint index. A value that
    is not finite anywhere checked is a violation of kind "non-finite".

    >>> from rx150lab.trajectory import joint_trajectory
    >>> traj = joint_trajectory(RX150.home, [0, 0, 1.8, 0, 0], 2.0)   # elbow to 103°
    >>> v = first_violation(traj)
    >>> v.joint, round(v.t, 3), round(float(np.degrees(v.value)), 1)
    ('elbow', 1.55, 103.1)
    """
    if not isinstance(traj, Trajectory):
        raise TrajectoryError(f"traj = {show(traj)}: give a Trajectory (from joint_trajectory, "
                              "polynomial_trajectory, cartesian_line or Trajectory.from_samples)")
    n = traj.n_joints
    tol = arguments.real_scalar(tol, "tol", "a tolerance (rad, rad/s, rad/s²)",
                                errors=TrajectoryError)
    if tol < 0:
        raise TrajectoryError(f"tol = {tol:g}: the tolerance cannot be negative, e.g. 1e-9")
    inf = np.full(n, np.inf)
    lo_pos = _limit_array(lower, n, "lower")
    hi_pos = _limit_array(upper, n, "upper")
    if lo_pos is not None and hi_pos is not None and (lo_pos > hi_pos).any():
        j = int(np.argmax(lo_pos > hi_pos))
        raise TrajectoryError(f"lower[{j}] = {lo_pos[j]:g} rad is above upper[{j}] = "
                              f"{hi_pos[j]:g} rad: give the lower limits first")
    checks = []
    for kind, lo, hi in (("position", lo_pos, hi_pos),
                         ("velocity", None,
                          _limit_array(max_velocity, n, "max_velocity", nonnegative=True)),
                         ("acceleration", None,
                          _limit_array(max_acceleration, n, "max_acceleration",
                                       nonnegative=True))):
        if lo is None and hi is None:
            continue
        checks.append((kind, -inf if lo is None else lo, inf if hi is None else hi))
    names = traj.joint_names or tuple(f"joint {j + 1}" for j in range(n))
    grid = _check_grid(traj)
    states = traj._state(grid)
    found = []
    bad = _non_finite(traj, grid, states, names)
    if bad is not None:
        found.append((bad.t, -1, bad.joint_index, bad))
    for rank, (kind, lo, hi) in enumerate(checks):
        excess = np.nan_to_num(_excess(states, kind, lo, hi), nan=-np.inf)
        for j in np.flatnonzero((excess > tol).any(axis=0)):
            bad_run = excess[:, j] > tol
            i = int(np.argmax(bad_run))
            t_start = _refine(traj, grid, i, kind, j, lo, hi, tol)
            good_after = np.flatnonzero(~bad_run[i:])
            run_end = i + (int(good_after[0]) if len(good_after) else len(grid) - i)
            peak = i + int(np.argmax(excess[i:run_end, j]))
            value = float(states[_KINDS.index(kind)][peak, j])
            if kind == "position":
                limit = float(hi[j] if value > hi[j] else lo[j])
            else:
                limit, value = float(hi[j]), abs(value)
            violation = Violation(kind, names[j], int(j), t_start, value, float(grid[peak]),
                                  limit)
            found.append((t_start, rank, int(j), violation))
    return min(found, key=lambda f: f[:3])[3] if found else None


def _refine(traj: Trajectory, grid: np.ndarray, i: int, kind: str, j: int, lo: np.ndarray,
            hi: np.ndarray, tol: float) -> float:
    """Bisect between the last good grid point and the first bad one for the crossing time."""
    if i == 0 or traj.evaluator is None:
        return float(grid[i])
    a, b = float(grid[i - 1]), float(grid[i])
    for _ in range(200):  # halving a float interval ends long before this
        m = 0.5 * (a + b)
        if not (b - a > 1e-12 * max(1.0, abs(b)) and a < m < b):
            break
        if _excess(traj._state(np.array([m])), kind, lo, hi)[0, j] > tol:
            b = m
        else:
            a = m
    return b


def check_trajectory(traj: Trajectory, lower: ArrayLike | None = RX150.lower,
                     upper: ArrayLike | None = RX150.upper,
                     max_velocity: ArrayLike | None = RX150.velocity_limits,
                     max_acceleration: ArrayLike | None = None,
                     tol: float = 1e-9) -> Trajectory:
    """Return ``traj`` if it stays within the limits, else raise TrajectoryLimitError (the first).

    Defaults: the RX150's URDF joint limits and velocity limits (π rad/s); no acceleration limit.

    >>> from rx150lab.trajectory import joint_trajectory
    >>> try:
    ...     check_trajectory(joint_trajectory(RX150.home, RX150.sleep, 0.5))
    ... except TrajectoryLimitError as err:
    ...     print(err)
    shoulder (servo 2) speed exceeds π rad/s at t = 0.11 s, reaching 6.75 rad/s at t = 0.25 s. \
Give the move at least 2.15 times as long
    """
    v = first_violation(traj, lower, upper, max_velocity, max_acceleration, tol)
    if v is not None:
        raise TrajectoryLimitError(v)
    return traj

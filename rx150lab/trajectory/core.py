"""The Trajectory (time samples with positions, velocities, accelerations) and its sampling.

A trajectory is the time samples ``t`` (N,) and the joint positions, velocities and
accelerations ``q``, ``qd``, ``qdd`` (N, n) at those times, in rad, rad/s and rad/s², plus
(usually) the exact function of time it was sampled from, so that it can be evaluated anywhere
and re-sampled at another rate. A Trajectory only ever holds finite values, and its arrays are
read-only.

>>> traj = Trajectory.from_samples([0.0, 1.0, 2.0], [0.0, 0.5, 2.0])
>>> traj.q[:, 0], float(traj.at(1.5)[0])
(array([0. , 0.5, 2. ]), 1.25)
>>> sample_times(0.0, 0.25, rate_hz=10.0)
array([0.  , 0.1 , 0.2 , 0.25])
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..arguments import show
from ..model import RX150
from .errors import TrajectoryError

__all__ = ["Trajectory", "sample_times", "THESIS_SAMPLES", "MAX_SAMPLES"]

#: The most samples a trajectory function makes (100 s at 1 kHz): beyond it a typo in a rate or a
#: duration would allocate until the machine stalls.
MAX_SAMPLES = 100_000

#: What the thesis's Simulink "Polynomial Trajectory" block was sampled with.
THESIS_SAMPLES = 61

_States = tuple[np.ndarray, np.ndarray, np.ndarray]


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Joint trajectory samples: ``t`` (N,), ``q``, ``qd``, ``qdd`` (N, n) in rad, rad/s, rad/s².

    ``evaluator`` (t (M,) -> q, qd, qdd each (M, n)) is the exact function the samples came from;
    without one (a recorded trajectory) ``at`` interpolates the samples linearly. Before the first
    and after the last time the trajectory holds its end positions at rest, as Simulink's
    Polynomial Trajectory block does. The arrays are copied, checked (finite, matching shapes,
    increasing times) and made read-only.

    >>> from rx150lab.trajectory import joint_trajectory
    >>> traj = joint_trajectory([0.0, 0.0], [1.0, -1.0], 2.0, n=5)
    >>> traj.t
    array([0. , 0.5, 1. , 1.5, 2. ])
    >>> traj.at(1.0)
    array([ 0.5, -0.5])
    >>> len(traj.resample(100.0))
    201
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    evaluator: Callable[[np.ndarray], _States] | None = field(default=None, repr=False)
    joint_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        t = arguments.real_array(self.t, "t", what="sample times (s)", ndim=(0, 1),
                                 errors=TrajectoryError).reshape(-1)
        if len(t) == 0:
            raise TrajectoryError("t is empty: a trajectory needs at least one sample time")
        arrays = {name: _as_2d(arguments.real_array(getattr(self, name), name, what="joint values",
                                                    ndim=(1, 2), finite=False,
                                                    errors=TrajectoryError),
                               len(t), name)
                  for name in ("q", "qd", "qdd")}
        shapes = {name: a.shape for name, a in arrays.items()}
        if len(set(shapes.values())) != 1 or shapes["q"][0] != len(t) or shapes["q"][1] == 0:
            raise TrajectoryError(
                f"t must be (N,) and q, qd, qdd (N, n) with the same N and n >= 1; got t "
                f"{t.shape}, q {shapes['q']}, qd {shapes['qd']}, qdd {shapes['qdd']}")
        _increasing(t, "t", "Give the samples in time order, without repeats.")
        names = _joint_names(self.joint_names, shapes["q"][1])
        for name, a in arrays.items():
            _check_samples(name, a, t, names)
        if self.evaluator is not None and not callable(self.evaluator):
            raise TrajectoryError(f"evaluator = {show(self.evaluator)}: give a function "
                                  "t (M,) -> (q, qd, qdd) each (M, n), or None")
        object.__setattr__(self, "t", _frozen(t))
        for name, a in arrays.items():
            object.__setattr__(self, name, _frozen(a))
        object.__setattr__(self, "joint_names", names)

    @classmethod
    def from_samples(cls, t: ArrayLike, q: ArrayLike,
                     joint_names: tuple[str, ...] | None = None) -> Trajectory:
        """A recorded trajectory (e.g. the arm moved by hand): velocities and accelerations by
        second-order finite differences (``np.gradient``), evaluated by linear interpolation.

        >>> rec = Trajectory.from_samples([0.0, 0.1, 0.2, 0.3], [[0.0], [0.1], [0.2], [0.3]])
        >>> rec.qd[:, 0], rec.at(0.15)
        (array([1., 1., 1., 1.]), array([0.15]))
        """
        t = arguments.real_array(t, "t", what="sample times (s)", ndim=(0, 1),
                                 errors=TrajectoryError).reshape(-1)
        q = _as_2d(arguments.real_array(q, "q", what="joint angles (rad)", ndim=(1, 2),
                                        errors=TrajectoryError), len(t), "q")
        if q.shape[0] != len(t) or len(t) == 0 or q.shape[1] == 0:
            raise TrajectoryError(f"t must be (N,) and q (N,) or (N, n) with the same N >= 1; "
                                  f"got t {t.shape} and q {q.shape}")
        names = joint_names or (RX150.joint_names if q.shape[1] == RX150.n_joints else None)
        if len(t) < 2:
            return cls(t, q, np.zeros_like(q), np.zeros_like(q), None, names)
        _increasing(t, "t", "Give the samples in time order, without repeats.")
        with np.errstate(all="ignore"):  # an overflow is reported by the constructor
            qd = np.gradient(q, t, axis=0, edge_order=1 if len(t) < 3 else 2)
            qdd = np.gradient(qd, t, axis=0, edge_order=1 if len(t) < 3 else 2)
        return cls(t, q, qd, qdd, None, names)

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        # the dataclass repr printed every sample (tens of kB for a notebook cell's last line)
        names = self.joint_names or ()
        joints = (", ".join(names) if len(names) <= 2 else f"{names[0]} ... {names[-1]}")
        joints = f" ({joints})" if names else ""
        kind = "" if self.evaluator is not None else " (recorded)"
        return (f"<Trajectory{kind}: {len(self.t)} samples over {self.duration:.2f} s, "
                f"{self.n_joints} joint{'s' if self.n_joints != 1 else ''}{joints}, from "
                f"{arguments.short_values(self.q[0])} to {arguments.short_values(self.q[-1])} "
                f"rad>")

    @property
    def n_joints(self) -> int:
        """Number of joints (columns of ``q``)."""
        return self.q.shape[1]

    @property
    def duration(self) -> float:
        """Last sample time minus the first, in seconds."""
        return float(self.t[-1] - self.t[0])

    def state(self, t: ArrayLike) -> _States:
        """(q, qd, qdd) at time(s) ``t``: a scalar gives (n,) arrays, an array (M,) gives (M, n)."""
        ts = arguments.real_array(t, "t", what="times (s)", ndim=(0, 1), errors=TrajectoryError)
        q, qd, qdd = self._state(ts.reshape(-1))
        for name, a in (("q", q), ("qd", qd), ("qdd", qdd)):
            _check_samples(name, a, ts.reshape(-1), self.joint_names, "the evaluator gave ")
        if ts.ndim == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def _state(self, ts: np.ndarray) -> _States:
        """(q, qd, qdd) at the times ``ts`` (M,), unchecked (the limit checks look at NaN too)."""
        if self.evaluator is not None:
            with np.errstate(all="ignore"):
                states = self.evaluator(ts)
            try:
                q, qd, qdd = (np.asarray(a, dtype=float) for a in states)
            except (TypeError, ValueError):
                q = qd = qdd = None
            expected = (len(ts), self.n_joints)
            if q is None or not q.shape == qd.shape == qdd.shape == expected:
                raise TrajectoryError(
                    f"the evaluator returned {show(states)} for {len(ts)} times: it must "
                    f"return (q, qd, qdd), each of shape {expected}")
            return q, qd, qdd
        q, qd, qdd = (_interp_columns(ts, self.t, a) for a in (self.q, self.qd, self.qdd))
        outside = (ts < self.t[0]) | (ts > self.t[-1])
        qd[outside] = 0.0
        qdd[outside] = 0.0
        return q, qd, qdd

    def at(self, t: ArrayLike) -> np.ndarray:
        """Joint positions at time(s) ``t``: scalar -> (n,), (M,) -> (M, n)."""
        return self.state(t)[0]

    def sample(self, t: ArrayLike) -> Trajectory:
        """The same motion sampled at the times ``t`` (increasing, s)."""
        ts = arguments.real_array(t, "t", what="sample times (s)", ndim=(0, 1),
                                  errors=TrajectoryError).reshape(-1)
        _increasing(ts, "t", "Give the sample times in increasing order.")
        q, qd, qdd = self.state(ts)
        return Trajectory(ts, q, qd, qdd, self.evaluator, self.joint_names)

    def resample(self, rate_hz: float) -> Trajectory:
        """The same motion sampled at ``rate_hz`` from its first to its last time (sample_times)."""
        return self.sample(sample_times(self.t[0], self.t[-1], rate_hz=rate_hz))


def _joint_names(names: object, n: int) -> tuple[str, ...] | None:
    if names is None:
        return None
    if isinstance(names, str) or not all(isinstance(x, str) for x in names):
        raise TrajectoryError(f"joint_names = {show(names)}: give a tuple of {n} names, or None")
    names = tuple(names)
    if len(names) != n:
        raise TrajectoryError(f"joint_names = {show(names)} has {len(names)} names for {n} "
                              f"joints: give one name per column of q, or None")
    return names


def _check_samples(name: str, a: np.ndarray, t: np.ndarray, joint_names: tuple[str, ...] | None,
                   prefix: str = "") -> None:
    """Refuse non-finite samples, naming the first one's joint and time."""
    bad = ~np.isfinite(a)
    if bad.any():
        i, j = (int(x) for x in np.argwhere(bad)[0])
        joint = joint_names[j] if joint_names else f"joint {j + 1}"
        raise TrajectoryError(
            f"{prefix}{name}[{i}, {j}] = {show(float(a[i, j]))} ({joint} at t = "
            f"{show(float(t[i]))} s): a trajectory holds finite values only. When every input "
            "was finite this is an overflow: check the units (rad, s) and that waypoint times "
            "are not too close together for the distance moved")


def _increasing(t: np.ndarray, name: str, fix: str) -> None:
    """Raise if the 1-D array ``t`` does not strictly increase, naming the first offending pair."""
    steps = np.diff(t)
    if steps.size and not (steps > 0).all():
        i = int(np.argmax(~(steps > 0)))
        raise TrajectoryError(f"{name} must increase: {name}[{i}] = {show(float(t[i]))} s is "
                              f"followed by {name}[{i + 1}] = {show(float(t[i + 1]))} s. {fix}")


def _as_2d(a: np.ndarray, n_samples: int, name: str) -> np.ndarray:
    """(N,) -> (N, 1); (N, n) unchanged."""
    if a.ndim == 1:
        if len(a) != n_samples:
            raise TrajectoryError(f"{name} has shape {a.shape} for {n_samples} sample times: "
                                  f"give {name} as (N, n), one row per sample time")
        return a[:, None]
    return a


def _interp_columns(ts: np.ndarray, t: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Linear interpolation of every column of ``a`` (N, n) at ``ts``, held outside the range."""
    return np.stack([np.interp(ts, t, a[:, j]) for j in range(a.shape[1])], axis=-1)


def sample_times(t_start: float, t_end: float, n: int | None = None,
                 rate_hz: float | None = None) -> np.ndarray:
    """Sample times from ``t_start`` to ``t_end`` (s): ``n`` evenly spaced, or every 1/``rate_hz``.

    At a rate the samples are t_start + k / rate_hz; when the duration is not a whole number of
    periods the end time is added as a last, shorter step, so a trajectory always reaches its
    final waypoint. The thesis's case: 6 s at 10 Hz, or ``n=61``. At most ``MAX_SAMPLES``
    (100,000) samples.

    >>> len(sample_times(0.0, 6.0, rate_hz=10.0)), float(sample_times(0.0, 6.0, n=61)[1])
    (61, 0.1)
    >>> sample_times(0.0, 2.0, rate_hz=1e9)
    Traceback (most recent call last):
    ...
    rx150lab.trajectory.errors.TrajectoryError: rate_hz = 1e+09 would sample this 2 s trajectory \
2000000001 times, more than the 100000 allowed: use rate_hz <= 49999 or give n (e.g. n=61)
    """
    t_start = arguments.real_scalar(t_start, "t_start", "a time in seconds", errors=TrajectoryError)
    t_end = arguments.real_scalar(t_end, "t_end", "a time in seconds", errors=TrajectoryError)
    if t_end < t_start:
        raise TrajectoryError(f"t_end = {t_end:g} s is before t_start = {t_start:g} s: give the "
                              "start time first")
    if (n is None) == (rate_hz is None):
        raise TrajectoryError(f"n = {show(n)}, rate_hz = {show(rate_hz)}: give exactly one of n "
                              "(number of samples) and rate_hz (samples per second)")
    duration = t_end - t_start
    if n is not None:
        n = arguments.integer(n, "n", lo=2, hi=MAX_SAMPLES, errors=TrajectoryError)
        t = np.linspace(t_start, t_end, n) if duration > 0 else np.array([t_start])
    else:
        rate_hz = arguments.real_scalar(rate_hz, "rate_hz", "a rate in Hz", errors=TrajectoryError)
        if not rate_hz > 0:
            raise TrajectoryError(f"rate_hz = {rate_hz:g}: the sampling rate must be positive, "
                                  "e.g. rate_hz=100.0")
        if duration == 0.0:
            return np.array([t_start])
        periods = duration * rate_hz
        if not periods <= MAX_SAMPLES - 2:  # k + 1 samples and maybe the end; inf too
            wanted = f"{math.floor(periods) + 1}" if math.isfinite(periods) else "too many"
            raise TrajectoryError(
                f"rate_hz = {rate_hz:g} would sample this {duration:g} s trajectory {wanted} "
                f"times, more than the {MAX_SAMPLES} allowed: use rate_hz <= "
                f"{(MAX_SAMPLES - 2) / duration:.6g} or give n (e.g. n={THESIS_SAMPLES})")
        # The small slack keeps 6.0 s * 10 Hz = 59.999999... from dropping the 61st sample.
        k = math.floor(periods + 1e-9)
        t = t_start + np.arange(k + 1) / rate_hz
        t[-1] = min(t[-1], t_end)
        if k > 0 and t_end - t[-1] <= 1e-9 * max(1.0, abs(t_end)):
            t[-1] = t_end  # the last period ends at t_end (up to round-off)
        else:
            t = np.append(t, t_end)
    if len(t) > 1 and not (np.diff(t) > 0).all():
        raise TrajectoryError(
            f"{len(t)} sample times from {t_start!r} s to {t_end!r} s are not distinct in "
            f"floating point (steps of {duration / (len(t) - 1):g} s at times of "
            f"{max(abs(t_start), abs(t_end)):g} s): use fewer samples (a smaller n or rate_hz), "
            "or times that start near 0")
    return t


def _times(t_start: float, t_end: float, n: int | None, rate_hz: float | None) -> np.ndarray:
    """sample_times with n defaulting to the thesis's 61 when neither is given."""
    if n is None and rate_hz is None:
        n = THESIS_SAMPLES
    return sample_times(t_start, t_end, n=n, rate_hz=rate_hz)


def _from_evaluator(evaluator: Callable[[np.ndarray], _States], ts: np.ndarray,
                    n_joints: int) -> Trajectory:
    """The Trajectory of ``evaluator`` sampled at ``ts`` (RX150 joint names for 5 joints)."""
    with np.errstate(all="ignore"):  # an overflow is reported by the constructor
        q, qd, qdd = evaluator(ts)
    names = RX150.joint_names if n_joints == RX150.n_joints else None
    return Trajectory(ts, q, qd, qdd, evaluator, names)

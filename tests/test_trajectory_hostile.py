"""Hostile input to every public trajectory function: NaN, infinities, huge and tiny numbers, wrong
shapes, wrong types. Each call either returns a verified answer (the trajectory really passes
through what it was given, finite, at most MAX_SAMPLES samples) or raises TrajectoryError with a
message that names the bad argument; nothing else escapes and nothing hangs (a watchdog fails
any call that takes more than 30 s, a margin a loaded 2-core machine keeps by far)."""

import contextlib
import math
import re
import signal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from rx150lab.kinematics import fk
from rx150lab.model import RX150
from rx150lab.trajectory import (
    MAX_SAMPLES,
    Trajectory,
    TrajectoryError,
    TrajectoryLimitError,
    Violation,
    cartesian_line,
    cartesian_waypoints,
    check_trajectory,
    cubic_time_scaling,
    finite_difference_velocities,
    first_violation,
    joint_trajectory,
    linear_time_scaling,
    polynomial_trajectory,
    quintic_time_scaling,
    sample_times,
    time_scaling,
)

# Replayable: a failure found once is found again on every run and machine.
hostile = settings(derandomize=True, database=None, max_examples=200)


@contextlib.contextmanager
def watchdog(seconds: float = 30.0):
    """Fail (instead of hanging the suite) if the body runs longer than ``seconds``."""
    def expired(signum, frame):
        raise AssertionError(f"the call did not return within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def attempt(call, *names):
    """``call()``'s result, or None when it raised TrajectoryError naming one of ``names``."""
    with watchdog():
        try:
            return call()
        except TrajectoryError as exc:
            message = str(exc)
            assert len(message) > 20 and "\n" not in message, message
            assert any(re.search(rf"(?<![\w.]){re.escape(n)}(?!\w)", message) for n in names), \
                f"the message does not name {' or '.join(names)}: {message}"
            return None


# -- hostile values --------------------------------------------------------------------------

special = st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 1e-308,
                           5e-324, 1e-200, 1e200, 1e15, -1.0, 1e9])
numbers = st.one_of(special, st.floats(-10.0, 10.0), st.integers(-10**20, 10**20))
not_numbers = st.one_of(st.none(), st.text(max_size=3), st.booleans(), st.complex_numbers(),
                        st.just(object()), st.just([1.0, "a"]), st.just({}))
scalars = st.one_of(numbers, not_numbers, st.just([2.0]), st.just(np.array([1.0, 2.0])))


def arrays(max_dims=3, max_side=4):
    """Arrays of any small shape whose elements may be NaN, inf, huge or tiny; or garbage."""
    shaped = st.lists(st.integers(0, max_side), min_size=0, max_size=max_dims).flatmap(
        lambda shape: st.lists(st.one_of(special, st.floats(-3.0, 3.0)),
                               min_size=math.prod(shape), max_size=math.prod(shape))
        .map(lambda v, shape=shape: np.array(v, dtype=float).reshape(shape)))
    ragged = st.just([[0.0, 1.0], [2.0]])
    return st.one_of(shaped, ragged, not_numbers, st.lists(st.text(max_size=2), max_size=3))


def maybe(strategy, good, odds=4):
    """``good`` three times in ``odds``, else a hostile value: most examples then have one or two
    hostile arguments, and some none (so the answers are verified too)."""
    return either(strategy, st.just(good), odds)


def either(bad, good, odds=2):
    """``bad`` once in ``odds`` draws, else ``good`` (one_of would weigh every branch of a nested
    one_of alike, and the hostile strategies have many)."""
    return st.integers(0, odds - 1).flatmap(lambda k: bad if k == 0 else good)


def is_real(x):
    return isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool) \
        and math.isfinite(float(x))


def verify_trajectory(traj):
    assert isinstance(traj, Trajectory)
    assert 1 <= len(traj) <= MAX_SAMPLES
    for a in (traj.t, traj.q, traj.qd, traj.qdd):
        assert np.isfinite(a).all() and not a.flags.writeable
    assert (np.diff(traj.t) > 0).all()


# -- time scaling and sampling ---------------------------------------------------------------


@hostile
@given(moving_time=maybe(scalars, 2.0), t=maybe(st.one_of(scalars, arrays(1)), 0.5),
       scaling=st.sampled_from([cubic_time_scaling, quintic_time_scaling, linear_time_scaling]))
def test_time_scalings_return_s_in_0_1_or_refuse(moving_time, t, scaling):
    out = attempt(lambda: scaling(moving_time, t), "moving_time", "t")
    if out is not None:
        s, ds, dds = (np.asarray(x) for x in out)
        assert np.isfinite(s).all() and np.isfinite(ds).all() and np.isfinite(dds).all()
        assert ((s >= 0) & (s <= 1 + 1e-12)).all()


@hostile
@given(method=either(scalars, st.sampled_from(["cubic", "QUINTIC", 3, 5, 1, "linear"])))
def test_time_scaling_by_name_or_refuse(method):
    fn = attempt(lambda: time_scaling(method), "method")
    if fn is not None:
        assert fn(2.0, 2.0)[0] == pytest.approx(1.0)


@hostile
@given(t_start=maybe(scalars, 0.0), t_end=maybe(scalars, 3.0),
       n=either(st.one_of(st.integers(-5, 10**7), scalars), st.none()),
       rate_hz=either(st.one_of(st.floats(0.01, 10**6), scalars), st.none()))
def test_sample_times_are_bounded_and_increasing_or_refused(t_start, t_end, n, rate_hz):
    t = attempt(lambda: sample_times(t_start, t_end, n=n, rate_hz=rate_hz),
                "t_start", "t_end", "n", "rate_hz")
    if t is not None:
        assert 1 <= len(t) <= MAX_SAMPLES and np.isfinite(t).all()
        assert t[0] == float(t_start) and t[-1] == float(t_end)
        assert (np.diff(t) > 0).all()


def test_a_huge_rate_is_refused_at_once_with_the_way_out():
    with watchdog(10):
        with pytest.raises(TrajectoryError) as info:
            joint_trajectory(RX150.home, RX150.sleep, 2.0, rate_hz=1e9)
    message = str(info.value)
    assert message.startswith("rate_hz = 1e+09 would sample this 2 s trajectory 2000000001 "
                              "times, more than the 100000 allowed")
    assert "use rate_hz <= 49999" in message and "give n" in message
    assert len(joint_trajectory(RX150.home, RX150.sleep, 2.0, rate_hz=49999.0)) == 99999


# -- joint trajectories ----------------------------------------------------------------------


@hostile
@given(q0=maybe(arrays(2, 6), RX150.home), q1=maybe(arrays(2, 6), RX150.sleep),
       moving_time=maybe(scalars, 2.0),
       n=either(st.one_of(st.integers(-3, 10**6), scalars), st.none(), 3),
       method=maybe(scalars, "quintic"))
def test_joint_trajectory_ends_where_asked_or_refuses(q0, q1, moving_time, n, method):
    traj = attempt(lambda: joint_trajectory(q0, q1, moving_time, n=n, method=method),
                   "q0", "q1", "moving_time", "n", "method")
    if traj is not None:
        verify_trajectory(traj)
        start, end = np.atleast_1d(q0).astype(float), np.atleast_1d(q1).astype(float)
        assert_allclose(traj.q[0], start, rtol=0, atol=0)
        scale = np.maximum(np.abs(start), np.abs(end))
        assert (np.abs(traj.q[-1] - end) <= 1e-12 * scale + 1e-300).all()
        if time_scaling(method) is not linear_time_scaling:  # cubic and quintic start at rest
            assert_allclose(traj.qd[[0, -1]], 0.0, atol=1e-9 * scale.max() / float(moving_time))
        assert traj.duration == pytest.approx(float(moving_time))


# -- polynomials -----------------------------------------------------------------------------


@st.composite
def polynomial_cases(draw):
    """Mostly well-formed waypoint sets with one or two hostile parts (values, times, shapes)."""
    p, n = draw(st.integers(0, 5)), draw(st.integers(0, 3))
    element = either(special, st.floats(-3.0, 3.0), 8)
    grid = st.lists(element, min_size=p * n, max_size=p * n).map(
        lambda v: np.array(v, dtype=float).reshape(p, n))
    waypoints = draw(either(arrays(), grid, 4))
    steps = draw(st.lists(either(special, st.floats(0.01, 5.0), 8), min_size=max(p - 1, 0),
                          max_size=max(p - 1, 0)))
    with np.errstate(all="ignore"):  # inf + -inf: hostile times are the point
        times = np.concatenate([[0.0], np.cumsum(steps)]) if p else np.array([])
    times = draw(either(arrays(2), st.just(times), 4))
    velocities = draw(either(st.one_of(arrays(), st.text(max_size=4)),
                             st.sampled_from([None, "grid", "finite-difference"]), 4))
    if isinstance(velocities, str) and velocities == "grid":
        velocities = draw(grid)
    order = draw(either(scalars, st.sampled_from([3, 5]), 4))
    accelerations = draw(either(arrays(), st.one_of(st.none(), grid), 4)) \
        if type(order) is int and order == 5 else None
    return waypoints, times, velocities, accelerations, order


@hostile
@given(case=polynomial_cases(), n=st.one_of(st.none(), st.integers(-2, 200)))
def test_polynomial_passes_through_its_waypoints_or_refuses(case, n):
    waypoints, times, velocities, accelerations, order = case
    traj = attempt(lambda: polynomial_trajectory(waypoints, times, velocities, accelerations,
                                                 order, n=n),
                   "waypoints", "times", "velocities", "accelerations", "order", "n",
                   "the polynomial from waypoint")
    if traj is None:
        return
    verify_trajectory(traj)
    q = np.asarray(waypoints, dtype=float)
    q = q[:, None] if q.ndim == 1 else q
    t = np.asarray(times, dtype=float)
    qs, qds, qdds = traj.state(t)
    assert_allclose(qs, q, rtol=0, atol=0)  # exact at the waypoints: τ = 0 or the end value
    if isinstance(velocities, str):
        v = finite_difference_velocities(q, t)
    else:
        v = np.zeros_like(q) if velocities is None else np.asarray(velocities, dtype=float)
    assert_allclose(qds, v.reshape(q.shape), rtol=0, atol=0)
    if type(order) is int and order == 5:
        a = np.zeros_like(q) if accelerations is None else np.asarray(accelerations, float)
        assert_allclose(qdds, a.reshape(q.shape), rtol=1e-9, atol=1e-9 * np.abs(a).max())
    assert traj.t[0] == t[0] and traj.t[-1] == t[-1]


def test_waypoint_errors_say_what_to_do():
    cases = [
        (dict(waypoints=[0.0, math.nan], times=[0, 1]),
         "waypoints[1] = nan: waypoints must be joint angles (rad), one row per waypoint, all "
         "finite"),
        (dict(waypoints=[0.0, 1.0, 2.0], times=[0, 2, 2]),
         "times must increase: times[1] = 2 s is followed by times[2] = 2 s. Sort the "
         "waypoints by time"),
        (dict(waypoints=[[0.0, 1.0], [1.0, 2.0]], times=[0, 1], velocities=[0, 0, 0]),
         "velocities has shape (3,) but the waypoints (2, 2): give one value per waypoint and "
         "joint"),
        (dict(waypoints=[0.0, 1.0], times=[0, 1e-120]),
         "the polynomial from waypoint 0 (t = 0 s) to waypoint 1 (t = 1e-120 s) overflows"),
        (dict(waypoints=[0.0, 1.0], times=[0, 1], order=4), "order = 4: use 3 (cubic) or 5"),
    ]
    for kwargs, expected in cases:
        with pytest.raises(TrajectoryError) as info:
            polynomial_trajectory(**kwargs)
        assert str(info.value).startswith(expected), str(info.value)


# -- the Trajectory itself and the checks -----------------------------------------------------


@hostile
@given(t=maybe(arrays(2, 5), np.linspace(0, 1, 5)), q=maybe(arrays(2, 5), np.zeros((5, 2))),
       names=st.one_of(st.none(), st.just(("a", "b")), st.just("ab"), st.just((1, 2)),
                       st.just(("a",))))
def test_a_trajectory_holds_finite_values_only(t, q, names):
    traj = attempt(lambda: Trajectory(t, q, q, q, joint_names=names), "t", "q", "joint_names")
    if traj is not None:
        verify_trajectory(traj)
    rec = attempt(lambda: Trajectory.from_samples(t, q, joint_names=names), "t", "q",
                  "joint_names")
    if rec is not None:
        verify_trajectory(rec)
        assert_allclose(rec.q, np.asarray(q, dtype=float).reshape(rec.q.shape), rtol=0, atol=0)


def test_a_trajectory_full_of_nan_is_refused_naming_the_sample():
    t = np.linspace(0, 1, 11)
    q = np.full((11, 5), np.nan)
    with pytest.raises(TrajectoryError, match=r"^q\[0, 0\] = nan \(joint 1 at t = 0 s\): a "
                                              "trajectory holds finite values only"):
        Trajectory(t, q, q, q)
    q = np.zeros((11, 5))
    q[4, 2] = np.inf
    with pytest.raises(TrajectoryError, match=r"^q\[4, 2\] = inf: q must be joint angles \(rad\), "
                                              "all finite"):
        Trajectory.from_samples(t, q)
    with pytest.raises(TrajectoryError, match=r"^qd\[4, 2\] = inf \(elbow at t = 0.4 s\)"):
        Trajectory(t, np.zeros((11, 5)), q, q, joint_names=RX150.joint_names)
    traj = Trajectory(t, np.zeros((11, 5)), np.zeros((11, 5)), np.zeros((11, 5)))
    with pytest.raises(ValueError, match="read-only"):
        traj.q[3, 1] = np.nan


def test_check_trajectory_reports_nan_between_the_samples():
    # An evaluator that is finite at every sample but not between them.
    def evaluator(ts):
        q = np.where((ts > 0.5025) & (ts < 0.52), np.nan, ts)[:, None]
        return q, np.ones_like(q), np.zeros_like(q)

    ts = np.linspace(0, 1, 11)
    traj = Trajectory(ts, ts, np.ones(11), np.zeros(11), evaluator=evaluator)
    with pytest.raises(TrajectoryLimitError) as info:
        check_trajectory(traj, lower=-2, upper=2, max_velocity=5)
    v = info.value.violation
    assert (v.kind, v.joint, v.t) == ("non-finite", "joint 1", pytest.approx(0.503))
    assert str(info.value).startswith("joint 1 is nan at t = 0.503 s")  # the first ms inside
    with pytest.raises(TrajectoryError, match=r"^the evaluator gave q\[0, 0\] = nan"):
        traj.at(0.51)


@hostile
@given(lower=maybe(st.one_of(scalars, arrays(1, 6)), RX150.lower),
       upper=maybe(st.one_of(scalars, arrays(1, 6)), RX150.upper),
       max_velocity=maybe(st.one_of(scalars, arrays(1, 6)), RX150.velocity_limits),
       max_acceleration=either(st.one_of(scalars, arrays(1, 6)), st.none()),
       tol=maybe(scalars, 1e-9),
       traj=st.sampled_from(["poly", "recorded", [1, 2], None]))
def test_the_checks_find_a_violation_or_none_or_refuse(lower, upper, max_velocity,
                                                        max_acceleration, tol, traj):
    if traj == "poly":
        traj = joint_trajectory(RX150.home, RX150.sleep, 1.0)
    elif traj == "recorded":
        traj = Trajectory.from_samples(np.linspace(0, 1, 11), np.linspace(0, 1, 11))
    v = attempt(lambda: first_violation(traj, lower, upper, max_velocity, max_acceleration,
                                        tol), "traj", "lower", "upper", "max_velocity",
                "max_acceleration", "tol")
    if v is None:
        return
    assert isinstance(v, Violation) and v.kind in ("position", "velocity", "acceleration")
    assert traj.t[0] <= v.t <= v.t_peak <= traj.t[-1] and v.message
    with pytest.raises(TrajectoryLimitError):
        check_trajectory(traj, lower, upper, max_velocity, max_acceleration, tol)


def test_checking_a_very_long_trajectory_is_bounded():
    traj = joint_trajectory(RX150.home, RX150.sleep, 1e9)  # a unit mix-up: 32 years
    with watchdog(30):
        assert first_violation(traj) is None


# -- Cartesian lines -------------------------------------------------------------------------


def ik_unused(target, q0=None):
    raise AssertionError("a refused line must not reach the solver")


@hostile
@given(q_start=maybe(arrays(2, 6), RX150.home),
       delta=maybe(st.one_of(arrays(1, 7), scalars), (0.0, 0.0, -0.02)),
       moving_time=maybe(scalars, 1.0), wp_period=maybe(scalars, 0.1),
       method=maybe(scalars, "linear"))
def test_cartesian_waypoints_lie_on_the_line_or_refuse(q_start, delta, moving_time, wp_period,
                                                       method):
    out = attempt(lambda: cartesian_waypoints(q_start, delta, None, moving_time, wp_period,
                                              method),
                  "q_start", "delta", "moving_time", "wp_period", "method", "dy", "the start "
                  "pose")
    if out is None:
        return
    t, poses = out
    assert np.isfinite(poses).all() and len(t) <= 10_001
    assert_allclose(poses[0], fk(np.asarray(q_start, dtype=float)), atol=1e-9)
    d = np.zeros(6)
    d[: np.size(delta)] = np.ravel(delta)
    chord = poses[-1][:3, 3] - poses[0][:3, 3]
    assert np.linalg.norm(chord) == pytest.approx(math.hypot(d[0], d[2]), rel=1e-9, abs=1e-12)


def test_cartesian_line_refuses_bad_arguments_before_solving():
    bad = [
        (dict(start=RX150.home, delta=(0, 0, 0.01), moving_time=math.nan), "moving_time = nan"),
        (dict(start=RX150.home, delta=(0, 0, 0.01), wp_period=0.0), "wp_period = 0"),
        (dict(start=RX150.home, delta=(0, 0, 0.01), moving_time=10.0, wp_period=1e-6),
         "wp_period = 1e-06 s makes 1e+07 waypoints for a 10 s line, more than the 10000"),
        (dict(start=[0.0] * 4, delta=(0, 0, 0.01)), "start has shape (4,): start must have "
                                                     "shape (5,) (the RX150's 5 joint"),
        (dict(start=np.vstack([np.ones((3, 4)), [0, 0, 0, 1]]), delta=(0, 0, 0.01)),
         "start's rotation (upper-left 3x3) is not a rotation"),
        (dict(start=RX150.home, end=np.diag([1.0, 1.0, 1.0, 2.0])), "end's last row"),
        (dict(start=RX150.home, delta=(0, 0, math.inf)), "delta[2] = inf"),
        (dict(start=RX150.home, delta=(0, 0, 0.01), q0=[math.nan] * 5), "q0[0] = nan"),
        (dict(start=RX150.home, delta=(0, 0, 0.01), check="yes"), "check = 'yes'"),
    ]
    for kwargs, expected in bad:
        with pytest.raises(TrajectoryError) as info:
            cartesian_line(solver=ik_unused, **kwargs)
        assert str(info.value).startswith(expected), str(info.value)
    with pytest.raises(TrajectoryError, match="solver = 3: give a function"):
        cartesian_line(RX150.home, delta=(0, 0, 0.01), solver=3)


@pytest.mark.parametrize("result,expected", [
    (None, "the solver returned None: it must return a result with .q"),
    (type("R", (), {"success": True, "q": [np.nan] * 5})(), "the solver reported success with "
                                                             "q = [nan, nan"),
    (type("R", (), {"success": True, "q": [0.0] * 3})(), "the solver reported success with q"),
])
def test_a_broken_solver_is_named(result, expected):
    with pytest.raises(TrajectoryError) as info:
        cartesian_line(RX150.home, delta=(0, 0, 0.01), solver=lambda target, q0=None: result)
    assert str(info.value).startswith(expected)


def test_limit_errors_say_what_to_do():
    traj = joint_trajectory([0.0, 0.0], [1.0, 1.0], 2.0)
    cases = [
        (dict(lower=[2.0, 0.0], upper=[1.0, 1.0]),
         "lower[0] = 2 rad is above upper[0] = 1 rad: give the lower limits first"),
        (dict(lower=-1, upper=1, max_velocity=[-1.0, 1.0]),
         "max_velocity[0] = -1: a speed or acceleration limit cannot be negative"),
        (dict(lower=[math.nan, 0.0], upper=1),
         "lower[0] = nan: lower must be limits, one per joint or one for all, numbers (inf for "
         "no limit), not NaN"),
        (dict(lower=RX150.lower, upper=1), "lower has 5 values for a 2-joint trajectory"),
        (dict(lower=-1, upper=1, tol=-1.0), "tol = -1: the tolerance cannot be negative"),
    ]
    for kwargs, expected in cases:
        with pytest.raises(TrajectoryError) as info:
            check_trajectory(traj, **kwargs)
        assert str(info.value).startswith(expected), str(info.value)
    with pytest.raises(TrajectoryError, match=r"^traj = \[1, 2\]: give a Trajectory"):
        check_trajectory([1, 2])
    # no limit at all is fine: infinity is a limit, NaN is not
    assert check_trajectory(traj, lower=-math.inf, upper=math.inf, max_velocity=math.inf) is traj

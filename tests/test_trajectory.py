"""Trajectories against independent references: Modern Robotics' time scalings and
JointTrajectory, scipy's CubicHermiteSpline, per-segment linear solves of the quintic boundary
conditions, numeric integration of the servo's acceleration profile, FK of every Cartesian
waypoint, and limit crossings placed at known times."""

import math
from types import SimpleNamespace

import modern_robotics as mr
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import least_squares

from rx150lab.kinematics import fk, rotation_z
from rx150lab.model import RX150
from rx150lab.trajectory import (
    CartesianPathError,
    Trajectory,
    TrajectoryError,
    TrajectoryLimitError,
    cartesian_line,
    cartesian_waypoints,
    check_trajectory,
    cubic_time_scaling,
    finite_difference_velocities,
    first_violation,
    joint_trajectory,
    polynomial_trajectory,
    quintic_time_scaling,
    sample_times,
    time_based_profile,
    trapezoid_profile,
)

finite = st.floats(-3.0, 3.0, allow_nan=False)


@st.composite
def waypoint_sets(draw, min_points=2, max_points=6):
    """(waypoints (p, n), increasing times (p,), velocities (p, n), accelerations (p, n))."""
    p = draw(st.integers(min_points, max_points))
    n = draw(st.integers(1, 5))
    t0 = draw(st.floats(-2.0, 2.0))
    steps = draw(st.lists(st.floats(0.1, 3.0), min_size=p - 1, max_size=p - 1))
    times = t0 + np.concatenate([[0.0], np.cumsum(steps)])
    arrays = [np.array(draw(st.lists(finite, min_size=p * n, max_size=p * n))).reshape(p, n)
              for _ in range(3)]
    return (times, *arrays)


# ----------------------------------------------------------------------------------------------
# Time scalings


@given(T=st.floats(0.05, 20.0), frac=st.floats(0.0, 1.0))
def test_time_scalings_match_modern_robotics(T, frac):
    t = frac * T
    assert cubic_time_scaling(T, t)[0] == pytest.approx(mr.CubicTimeScaling(T, t), abs=1e-12)
    assert quintic_time_scaling(T, t)[0] == pytest.approx(mr.QuinticTimeScaling(T, t), abs=1e-12)


@pytest.mark.parametrize("scaling", [cubic_time_scaling, quintic_time_scaling])
@given(T=st.floats(0.1, 10.0), frac=st.floats(0.01, 0.99))
def test_time_scaling_derivatives_match_finite_differences(scaling, T, frac):
    t, h = frac * T, 1e-6 * T
    s_lo, ds_lo, _ = scaling(T, t - h)
    s_hi, ds_hi, _ = scaling(T, t + h)
    _, ds, dds = scaling(T, t)
    assert ds == pytest.approx((s_hi - s_lo) / (2 * h), rel=1e-6, abs=1e-8)
    assert dds == pytest.approx((ds_hi - ds_lo) / (2 * h), rel=1e-5, abs=1e-6 / T**2)


@pytest.mark.parametrize("T", [0.3, 1.0, 7.5])
def test_time_scaling_boundary_conditions(T):
    for scaling in (cubic_time_scaling, quintic_time_scaling):
        assert scaling(T, 0.0)[:2] == (0.0, 0.0)
        assert scaling(T, T)[0] == pytest.approx(1.0, abs=1e-15)
        assert scaling(T, T)[1] == pytest.approx(0.0, abs=1e-12)
        assert scaling(T, T / 2)[0] == pytest.approx(0.5, abs=1e-15)
        # held at rest outside [0, T]
        assert scaling(T, -1.0) == (0.0, 0.0, 0.0)
        assert scaling(T, T + 1.0) == (1.0, 0.0, 0.0)
    # the quintic also starts and ends with zero acceleration; the cubic does not
    assert quintic_time_scaling(T, 0.0)[2] == 0.0
    assert quintic_time_scaling(T, T)[2] == pytest.approx(0.0, abs=1e-9)
    assert cubic_time_scaling(T, 0.0)[2] == pytest.approx(6 / T**2)
    # peak speeds: 3/(2T) and 15/(8T) (Modern Robotics §9.2.2)
    assert cubic_time_scaling(T, T / 2)[1] == pytest.approx(1.5 / T)
    assert quintic_time_scaling(T, T / 2)[1] == pytest.approx(15 / (8 * T))


def test_time_scaling_rejects_a_non_positive_duration():
    with pytest.raises(TrajectoryError, match="moving_time = 0: a duration in seconds"):
        cubic_time_scaling(0.0, 0.0)


@pytest.mark.parametrize("method,mr_method", [("cubic", 3), ("quintic", 5), (3, 3), (5, 5)])
def test_joint_trajectory_matches_modern_robotics(method, mr_method):
    q0, q1 = RX150.sleep, np.array([0.4, -0.3, 0.5, 0.2, -1.0])
    traj = joint_trajectory(q0, q1, 2.5, n=37, method=method)
    assert_allclose(traj.q, np.array(mr.JointTrajectory(q0, q1, 2.5, 37, mr_method)), atol=1e-12)
    assert_allclose(traj.t, np.linspace(0, 2.5, 37))
    # velocity is the derivative of position along the whole move
    fine = traj.resample(2000.0)
    assert_allclose(np.gradient(fine.q, fine.t, axis=0)[1:-1], fine.qd[1:-1], atol=1e-5)


def test_joint_trajectory_defaults_to_the_thesis_61_samples():
    traj = joint_trajectory(RX150.home, RX150.sleep, 6.0)
    assert len(traj) == 61
    assert_allclose(np.diff(traj.t), 0.1)
    assert traj.joint_names == RX150.joint_names


# ----------------------------------------------------------------------------------------------
# Sampling


@given(duration=st.floats(0.01, 30.0), rate=st.floats(1.0, 500.0), t0=st.floats(-5, 5))
def test_sampling_at_a_rate_gives_count_and_spacing(duration, rate, t0):
    t = sample_times(t0, t0 + duration, rate_hz=rate)
    whole = math.floor(duration * rate + 1e-9)
    assert len(t) in (whole + 1, whole + 2)
    assert t[0] == t0 and t[-1] == t0 + duration
    steps = np.diff(t)
    assert_allclose(steps[:-1], 1 / rate, rtol=1e-9, atol=1e-12)
    assert 0 < steps[-1] <= 1 / rate * (1 + 1e-9)


@pytest.mark.parametrize("duration,rate,count", [(6.0, 10.0, 61), (3.0, 20.0, 61),
                                                 (2.0, 100.0, 201), (0.25, 10.0, 4),
                                                 (1.0, 3.0, 4)])
def test_sample_counts(duration, rate, count):
    assert len(sample_times(0.0, duration, rate_hz=rate)) == count


def test_sampling_errors_and_edge_cases():
    assert_allclose(sample_times(1.0, 1.0, n=5), [1.0])
    with pytest.raises(TrajectoryError, match="exactly one"):
        sample_times(0, 1)
    with pytest.raises(TrajectoryError, match="before"):
        sample_times(1, 0, n=3)
    with pytest.raises(TrajectoryError, match="n must be from 2 to 100000"):
        sample_times(0, 1, n=1)


# ----------------------------------------------------------------------------------------------
# Polynomials through waypoints


@given(data=waypoint_sets())
def test_cubic_hits_waypoints_velocities_and_times_exactly(data):
    times, q, v, _ = data
    traj = polynomial_trajectory(q, times, velocities=v, order=3)
    qs, qds, _ = traj.state(times)
    assert_allclose(qs, q, rtol=0, atol=1e-12)
    assert_allclose(qds, v, rtol=0, atol=1e-12)
    assert traj.t[0] == times[0] and traj.t[-1] == times[-1] and len(traj) == 61


@given(data=waypoint_sets())
def test_cubic_matches_scipy_cubic_hermite_spline(data):
    times, q, v, _ = data
    traj = polynomial_trajectory(q, times, velocities=v, order=3)
    ref = CubicHermiteSpline(times, q, v, axis=0)
    ts = np.linspace(times[0], times[-1], 97)
    q_ours, qd_ours, qdd_ours = traj.state(ts)
    assert_allclose(q_ours, ref(ts), atol=1e-9)
    assert_allclose(qd_ours, ref(ts, 1), atol=1e-8)
    assert_allclose(qdd_ours[:-1], ref(ts[:-1], 2), atol=1e-6)


@given(data=waypoint_sets())
def test_quintic_hits_waypoints_velocities_accelerations_exactly(data):
    times, q, v, a = data
    traj = polynomial_trajectory(q, times, velocities=v, accelerations=a, order=5)
    qs, qds, qdds = traj.state(times)
    assert_allclose(qs, q, rtol=0, atol=1e-12)
    assert_allclose(qds, v, rtol=0, atol=1e-12)
    assert_allclose(qdds, a, rtol=0, atol=1e-12)


@given(data=waypoint_sets())
def test_quintic_segments_match_an_independent_linear_solve(data):
    times, q, v, a = data
    traj = polynomial_trajectory(q, times, velocities=v, accelerations=a, order=5)
    for i in range(len(times) - 1):
        h = times[i + 1] - times[i]
        # rows: position, velocity, acceleration of sum c_k tau^k at tau = 0 and tau = h
        A = np.array([[h**k if d == 0 else
                       (k * h ** (k - 1) if k >= 1 else 0) if d == 1 else
                       (k * (k - 1) * h ** (k - 2) if k >= 2 else 0) for k in range(6)]
                      for d in range(3)])
        M = np.vstack([np.eye(6)[0], np.eye(6)[1], 2 * np.eye(6)[2], A])
        tau = np.array([0.3, 0.7]) * h
        for j in range(q.shape[1]):
            c = np.linalg.solve(M, [q[i, j], v[i, j], a[i, j], q[i + 1, j], v[i + 1, j],
                                    a[i + 1, j]])
            expected = np.polynomial.polynomial.polyval(tau, c)
            assert_allclose(traj.at(times[i] + tau)[:, j], expected, atol=1e-8)


@pytest.mark.parametrize("order", [3, 5])
@given(data=waypoint_sets(min_points=3))
def test_continuity_at_interior_waypoints(order, data):
    times, q, v, a = data
    traj = polynomial_trajectory(q, times, velocities=v,
                                 accelerations=a if order == 5 else None, order=order)
    interior = times[1:-1]
    left = np.nextafter(interior, -np.inf)
    for k in range(2 if order == 3 else 3):
        # the derivative just before each waypoint equals the one at it (from the next segment)
        assert_allclose(traj.state(left)[k], traj.state(interior)[k], atol=1e-9 * (1 + 100 ** k))


def test_default_velocities_are_zero_at_every_waypoint_as_in_matlab():
    q = [[0.0, 1.0], [0.5, -0.3], [0.2, 0.8], [0.9, 0.0]]
    for order in (3, 5):
        traj = polynomial_trajectory(q, [0, 1, 3, 4], order=order)
        assert_allclose(traj.state(np.array([0.0, 1.0, 3.0, 4.0]))[1], 0.0, atol=1e-12)
    traj = polynomial_trajectory(q, [0, 1, 3, 4], order=5)
    assert_allclose(traj.state(np.array([0.0, 1.0, 3.0, 4.0]))[2], 0.0, atol=1e-12)


def test_finite_difference_velocities_pass_through_without_stopping():
    q = np.array([[0.0], [1.0], [1.5], [3.0]])
    t = np.array([0.0, 1.0, 3.0, 4.0])
    v = finite_difference_velocities(q, t)
    assert_allclose(v[:, 0], [0.0, 1.5 / 3, 2.0 / 3, 0.0])
    traj = polynomial_trajectory(q, t, velocities="finite-difference")
    assert_allclose(traj.state(t)[1], v, atol=1e-12)


def test_thesis_sized_polynomial_trajectory():
    """Four waypoints over 6 s with velocities, sampled 61 times: the Simulink block's setup."""
    waypoints = np.array([RX150.home, [0.3, -0.4, 0.5, 0.2, 0.0], [0.6, 0.1, 0.2, 0.4, 0.3],
                          RX150.sleep])
    times = [0.0, 2.0, 4.0, 6.0]
    vel = np.array([np.zeros(5), [0.1, 0.1, -0.1, 0.0, 0.1], [0.1, -0.2, 0.1, 0.1, 0.0],
                    np.zeros(5)])
    by_count = polynomial_trajectory(waypoints, times, velocities=vel)
    by_rate = polynomial_trajectory(waypoints, times, velocities=vel, rate_hz=10.0)
    assert len(by_count) == len(by_rate) == 61
    assert_allclose(by_count.t, by_rate.t, atol=1e-12)
    assert_allclose(np.diff(by_count.t), 0.1, atol=1e-12)
    assert_allclose(by_count.q[::20], waypoints, atol=1e-12)
    assert_allclose(by_count.qd[::20], vel, atol=1e-12)
    check_trajectory(by_count)


def test_polynomial_trajectory_input_errors():
    with pytest.raises(TrajectoryError, match="increase"):
        polynomial_trajectory([0, 1, 2], [0, 2, 1])
    with pytest.raises(TrajectoryError, match="order"):
        polynomial_trajectory([0, 1], [0, 1], order=4)
    with pytest.raises(TrajectoryError, match="shape"):
        polynomial_trajectory([[0, 1], [1, 2]], [0, 1], velocities=[0, 0, 0])
    with pytest.raises(TrajectoryError, match="quintic"):
        polynomial_trajectory([0, 1], [0, 1], accelerations=[0, 0])
    with pytest.raises(TrajectoryError, match="at least 2"):
        polynomial_trajectory([[0.0]], [0.0])


def test_trajectory_holds_its_ends_at_rest_outside_its_times():
    traj = polynomial_trajectory([[0.0], [1.0]], [1.0, 2.0], velocities=[[0.5], [0.5]])
    q, qd, qdd = traj.state(np.array([0.0, 3.0]))
    assert_allclose(q[:, 0], [0.0, 1.0])
    assert_allclose(qd, 0.0)
    assert_allclose(qdd, 0.0)


def test_recorded_trajectory_interpolates_and_resamples():
    t = np.array([0.0, 0.5, 1.0])
    q = np.array([[0.0, 1.0], [0.5, 0.0], [1.0, -1.0]])
    rec = Trajectory(t, q, np.zeros_like(q), np.zeros_like(q))
    assert_allclose(rec.at(0.25), [0.25, 0.5])
    assert_allclose(rec.at(5.0), [1.0, -1.0])
    assert len(rec.resample(10.0)) == 11
    with pytest.raises(TrajectoryError, match="increase"):
        Trajectory([0.0, 0.0], q[:2], q[:2], q[:2])
    with pytest.raises(TrajectoryError, match="same N"):
        Trajectory(t, q[:2], q[:2], q[:2])


def test_from_samples_differentiates_a_recording():
    exact = joint_trajectory(RX150.sleep, RX150.home, 2.0, rate_hz=200.0)
    rec = Trajectory.from_samples(exact.t, exact.q)
    assert rec.evaluator is None and rec.joint_names == RX150.joint_names
    assert_allclose(rec.qd, exact.qd, atol=2e-3)
    assert_allclose(rec.qdd[2:-2], exact.qdd[2:-2], atol=2e-2)
    assert_allclose(rec.at(1.0025), exact.at(1.0025), atol=1e-4)
    assert len(Trajectory.from_samples([0.0], [[1.0, 2.0]])) == 1


def test_resampling_keeps_the_exact_motion():
    traj = polynomial_trajectory([[0.0], [1.0], [0.0]], [0, 1, 2], order=5, n=3)
    fine = traj.resample(50.0)
    assert len(fine) == 101
    assert_allclose(fine.q, quintic_profile_reference(fine.t), atol=1e-12)


def quintic_profile_reference(t):
    """Up then down with zero end velocities/accelerations: two quintic time scalings."""
    return np.where(t <= 1, [mr.QuinticTimeScaling(1, x) for x in np.minimum(t, 1)],
                    [1 - mr.QuinticTimeScaling(1, x - 1) for x in np.maximum(t, 1)])[:, None]


# ----------------------------------------------------------------------------------------------
# Trapezoid: the servos' time-based profile


def integrate_profile(d, total, ramp, ts):
    """Position and speed by numerically integrating the acceleration of the e-manual's figure:
    +a for the ramp time, 0 while cruising, -a for the last ramp time, with a = d / (ta (T - ta)).
    Each phase is integrated on its own so the solver never steps across a jump."""
    acc = d / (ramp * (total - ramp))
    phases = [(0.0, ramp, acc), (ramp, total - ramp, 0.0), (total - ramp, total, -acc)]
    y, q, qd = [0.0, 0.0], np.zeros(len(ts)), np.zeros(len(ts))
    for t0, t1, a in phases:
        if t1 <= t0:
            continue
        sol = solve_ivp(lambda t, y, a=a: [y[1], a], (t0, t1), y, dense_output=True,
                        rtol=1e-12, atol=1e-14)
        inside = (ts >= t0) & (ts <= t1)
        q[inside], qd[inside] = sol.sol(ts[inside])
        y = sol.y[:, -1]
    return q, qd


@given(d=st.floats(-3.0, 3.0).filter(lambda x: abs(x) > 1e-3),
       total_ms=st.integers(200, 5000), ramp_frac=st.floats(0.02, 0.5))
def test_trapezoid_matches_numeric_integration(d, total_ms, ramp_frac):
    ramp_ms = max(1, int(ramp_frac * total_ms))
    total, ramp = total_ms / 1000, ramp_ms / 1000
    traj = trapezoid_profile([0.1], [0.1 + d], total, ramp, n=41, speed_limit=None)
    q_ref, qd_ref = integrate_profile(d, total, ramp, traj.t)
    assert_allclose(traj.q[:, 0] - 0.1, q_ref, atol=1e-7 * max(1, abs(d)))
    assert_allclose(traj.qd[:, 0], qd_ref, atol=1e-6 * max(1, abs(d)))
    # area under the velocity curve = displacement, and the peak is d / (T - ta)
    fine = traj.resample(10000.0)  # the ramps start and end on whole 0.1 ms: exact areas
    area = np.sum(0.5 * (fine.qd[1:, 0] + fine.qd[:-1, 0]) * np.diff(fine.t))
    assert area == pytest.approx(d, rel=1e-6)
    assert np.max(np.abs(fine.qd)) == pytest.approx(abs(d) / (total - ramp), rel=1e-9)
    assert traj.duration == pytest.approx(total)


def test_trapezoid_every_joint_arrives_together():
    traj = trapezoid_profile(RX150.sleep, RX150.home, 2.0, 0.3, rate_hz=100)
    assert len(traj) == 201
    assert_allclose(traj.q[-1], RX150.home, atol=1e-15)
    assert_allclose(traj.qd[-1], 0.0, atol=1e-12)
    # each joint's peak speed is its own displacement over (T - ta)
    assert_allclose(np.abs(traj.qd).max(axis=0), np.abs(RX150.sleep) / 1.7, rtol=1e-2)
    assert_allclose(np.abs(traj.state(np.array([1.0]))[1][0]), np.abs(RX150.sleep) / 1.7)


def test_trapezoid_acceleration_is_clipped_to_half_the_move():
    clipped = trapezoid_profile([0.0], [1.0], 1.0, 0.8)
    triangle = trapezoid_profile([0.0], [1.0], 1.0, 0.5)
    assert_allclose(clipped.q, triangle.q, atol=1e-15)
    assert np.max(clipped.qd) == pytest.approx(2.0)  # triangle: peak 2 d / T at the middle
    assert time_based_profile(1000, 800) == (1.0, 0.5)
    assert time_based_profile(2000, 300) == (2.0, 0.3)


def test_trapezoid_rectangular_and_step():
    rect = trapezoid_profile([0.0, 1.0], [2.0, 0.0], 2.0, 0.0, n=5)
    assert_allclose(rect.q, [[0, 1], [0.5, 0.75], [1, 0.5], [1.5, 0.25], [2, 0]], atol=1e-15)
    assert_allclose(rect.qd[:-1], np.tile([1.0, -0.5], (4, 1)))
    assert_allclose(rect.qd[-1], 0.0)  # arrived: at rest from the end instant on
    assert_allclose(rect.qdd, 0.0)
    step = trapezoid_profile([0.0], [1.0], 0.0, 0.3, speed_limit=None)  # no speed cap: a jump
    assert len(step) == 1 and step.duration == 0.0
    assert_allclose(step.at(0.0), [1.0])
    assert_allclose(step.at(-0.1), [0.0])
    capped = trapezoid_profile([0.0], [1.0], 0.0, 0.3)  # as fast as the servo turns: pi rad/s
    assert capped.duration == pytest.approx(1 / np.pi)
    assert np.max(capped.qd) == pytest.approx(np.pi)


def test_trapezoid_times_are_whole_milliseconds_like_the_registers():
    # 1.0004 s is written as Profile Velocity 1000 ms; the servo moves for 1.000 s
    assert trapezoid_profile([0.0], [1.0], 1.0004, 0.2).duration == pytest.approx(1.0)
    with pytest.raises(TrajectoryError, match=r"^moving_time = -1 s: moving_time must be between "
                                              r"0 and 32\.767 s"):
        trapezoid_profile([0.0], [1.0], -1.0, 0.2)


# ----------------------------------------------------------------------------------------------
# Cartesian straight lines


def reference_solver(target, q0=None):
    """An independent IK for the tests: least squares on FK, warm-started, to machine precision."""
    target = np.asarray(target, dtype=float)

    def residual(q):
        T = fk(q)
        rot = 0.1 * (T[:3, :3] - target[:3, :3]).ravel()
        return np.concatenate([T[:3, 3] - target[:3, 3], rot])

    sol = least_squares(residual, np.asarray(q0, dtype=float), xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, bounds=(RX150.lower, RX150.upper))
    err = float(np.linalg.norm(fk(sol.x)[:3, 3] - target[:3, 3]))
    ok = err < 1e-10 and np.abs(residual(sol.x)).max() < 1e-10
    return SimpleNamespace(q=sol.x, success=ok, position_error=err,
                           reason="" if ok else f"out of reach by {err * 100:.1f} cm")


START = np.array([0.3, 0.2, 0.3, 0.4, 0.1])


def distance_to_segment(p, a, b):
    u = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
    return np.linalg.norm(p - (a + u[:, None] * (b - a)), axis=-1), u


SOLVERS = {"rx150lab.ik.solve": None, "least-squares reference": reference_solver}


@pytest.mark.parametrize("solver", SOLVERS.values(), ids=SOLVERS.keys())
@pytest.mark.parametrize("scaling", ["linear", "quintic"])
def test_cartesian_line_stays_on_the_line_and_hits_its_end(scaling, solver):
    delta = (0.05, 0.0, -0.04, 0.1, -0.2, 0.0)  # dx, dy, dz, droll, dpitch, dyaw
    traj = cartesian_line(START, delta=delta, moving_time=1.0, wp_period=0.05,
                          time_scaling_method=scaling, solver=solver)
    assert len(traj) == 21
    assert_allclose(traj.t, np.linspace(0, 1, 21), atol=1e-12)
    T = fk(traj.q)
    a = T[0, :3, 3]
    # the move is in the frame of base_link turned by the waist (yaw 0.3 rad)
    b = a + rotation_z(START[0]) @ np.array([0.05, 0.0, -0.04])
    dist, u = distance_to_segment(T[:, :3, 3], a, b)
    assert dist.max() < 1e-9
    assert_allclose(T[-1, :3, 3], b, atol=1e-9)
    s = np.linspace(0, 1, 21) if scaling == "linear" else quintic_time_scaling(1.0, traj.t)[0]
    assert_allclose(u, s, atol=1e-8)
    # pitch and roll change in proportion; wrist_rotate is the roll, q2+q3+q4 the pitch
    assert_allclose(traj.q[:, 1:4].sum(axis=1), START[1:4].sum() - 0.2 * s, atol=1e-8)
    assert_allclose(traj.q[:, 4], START[4] + 0.1 * s, atol=1e-8)
    assert_allclose(traj.qd[[0, -1]], 0.0)


@given(start=st.tuples(st.floats(-2.5, 2.5), st.floats(-0.6, 0.4), st.floats(-0.3, 0.9),
                       st.floats(-0.5, 0.9), st.floats(-1.5, 1.5)).map(np.array),
       delta=st.tuples(st.floats(-0.03, 0.03), st.just(0.0), st.floats(-0.03, 0.03),
                       st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.just(0.0)))
def test_any_reachable_line_is_followed(start, delta):
    try:
        traj = cartesian_line(start, delta=delta, moving_time=1.0, wp_period=0.1)
    except (CartesianPathError, TrajectoryLimitError):
        assume(False)  # leaves the workspace or the limits: not this property's concern
    T = fk(traj.q)
    a = T[0, :3, 3]
    b = a + rotation_z(start[0]) @ np.array([delta[0], 0.0, delta[2]])
    assert_allclose(T[0], fk(start), atol=1e-12)
    assert_allclose(T[-1, :3, 3], b, atol=1e-9)
    # every waypoint on the segment, a tenth further along each time (linear time scaling)
    expected = a + np.linspace(0, 1, 11)[:, None] * (b - a)
    assert_allclose(T[:, :3, 3], expected, rtol=0, atol=1e-9)


def test_the_two_ik_solvers_give_the_same_joint_path():
    kwargs = dict(delta=(-0.06, 0.0, 0.05, 0.0, 0.3, 0.0), moving_time=0.8, wp_period=0.04)
    ours = cartesian_line(RX150.sleep + [0.2, 0.3, 0, 0, 0], **kwargs)
    ref = cartesian_line(RX150.sleep + [0.2, 0.3, 0, 0, 0], solver=reference_solver, **kwargs)
    assert_allclose(ours.q, ref.q, atol=1e-7)


def test_cartesian_line_from_a_pose_solves_the_start_first():
    start_pose = fk(START)
    traj = cartesian_line(start_pose, delta=(0.0, 0.0, 0.03), moving_time=0.5, q0=START)
    assert_allclose(fk(traj.q[0]), start_pose, atol=1e-9)
    assert_allclose(fk(traj.q[-1])[:3, 3], start_pose[:3, 3] + [0, 0, 0.03], atol=1e-9)
    with pytest.raises(CartesianPathError, match="the start pose"):
        far = start_pose.copy()
        far[:3, 3] *= 3
        cartesian_line(far, delta=(0.0, 0.0, 0.03))


def test_cartesian_line_to_an_end_pose():
    end = fk(np.array([0.3, 0.0, 0.0, 0.5, 0.1]))
    t, poses = cartesian_waypoints(START, end=end, moving_time=0.5, wp_period=0.1)
    assert len(t) == 6
    assert_allclose(poses[0], fk(START), atol=1e-12)
    assert_allclose(poses[-1], end, atol=1e-12)


def test_cartesian_line_refuses_moves_a_5dof_arm_cannot_make():
    with pytest.raises(TrajectoryError, match="dy = 0.02 m"):
        cartesian_waypoints(START, delta=(0.0, 0.02, 0.0))
    with pytest.raises(TrajectoryError, match="dyaw"):
        cartesian_waypoints(START, delta=(0.0, 0.0, 0.0, 0.0, 0.0, 0.1))
    off_plane = fk(np.array([0.5, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(TrajectoryError, match="vertical plane"):
        cartesian_waypoints(START, end=off_plane)
    with pytest.raises(TrajectoryError, match="exactly one"):
        cartesian_waypoints(START)


@pytest.mark.parametrize("solver", SOLVERS.values(), ids=SOLVERS.keys())
def test_cartesian_line_names_the_waypoint_that_fails(solver):
    # From home, 1 cm further out per waypoint with the gripper level: the wrist axis must stay
    # within upper arm + forearm of the shoulder axis, which sits 15 cm below it.
    upper_arm = math.hypot(0.05, 0.15)
    reach = 0.158575 + math.sqrt((upper_arm + 0.15) ** 2 - 0.15**2)
    first_bad = math.ceil((reach - 0.358575) / 0.01)
    with pytest.raises(CartesianPathError) as info:
        cartesian_line(RX150.home, delta=(0.10, 0.0, 0.0), moving_time=1.0, wp_period=0.1,
                       solver=solver)
    err = info.value
    assert err.index == first_bad == 7 and err.t == pytest.approx(0.7)
    assert "waypoint 7 of 10 (t = 0.70 s, gripper at (0.429, 0.000, 0.255) m)" in str(err)
    assert "out of reach" in str(err) and err.result.success is False


# ----------------------------------------------------------------------------------------------
# Limit, speed and acceleration checks


joint_index = st.integers(0, 4)


@given(j=joint_index, frac=st.floats(0.1, 0.9), T=st.floats(0.5, 5.0), up=st.booleans())
def test_position_violation_found_at_its_known_time(j, frac, T, up):
    q1 = RX150.home.copy()
    q1[j] = 1.0 if up else -1.0
    traj = joint_trajectory(RX150.home, q1, T, method="quintic")
    tc = frac * T
    crossing = q1[j] * mr.QuinticTimeScaling(T, tc)  # the joint passes this value at tc
    lower, upper = RX150.lower.copy(), RX150.upper.copy()
    (upper if up else lower)[j] = crossing
    v = first_violation(traj, lower=lower, upper=upper, max_velocity=None)
    assert v is not None and v.kind == "position" and v.joint == RX150.joint_names[j]
    assert v.t == pytest.approx(tc, abs=1e-6)
    assert v.value == pytest.approx(q1[j], abs=1e-12) and v.t_peak == pytest.approx(T)
    sid = RX150.servo_ids[RX150.joint_names[j]]
    with pytest.raises(TrajectoryLimitError) as info:
        check_trajectory(traj, lower=lower, upper=upper, max_velocity=None)
    assert str(info.value).startswith(
        f"{RX150.joint_names[j]} (servo {sid}) exceeds its {math.degrees(crossing):+.1f}° "
        f"limit at t = {v.t:.2f} s")


@given(j=joint_index, frac=st.floats(0.05, 0.45), T=st.floats(0.5, 5.0))
def test_speed_violation_found_at_its_known_time(j, frac, T):
    q1 = RX150.home.copy()
    q1[j] = 1.2
    traj = joint_trajectory(RX150.home, q1, T, method="cubic")
    tc = frac * T
    limit = 1.2 * 6 * (tc / T - (tc / T) ** 2) / T  # cubic speed rises until T/2
    vmax = np.full(5, 100.0)
    vmax[j] = limit
    v = first_violation(traj, max_velocity=vmax)
    assert v.kind == "velocity" and v.joint_index == j
    assert v.t == pytest.approx(tc, abs=1e-6)
    assert v.value == pytest.approx(1.8 / T, rel=1e-6) and v.t_peak == pytest.approx(T / 2)


@given(j=joint_index, k=st.integers(1, 59))
def test_recorded_trajectory_reports_the_first_bad_sample(j, k):
    t = np.linspace(0, 3, 61)
    q = np.zeros((61, 5))
    q[k:, j] = RX150.upper[j] + 0.01
    rec = Trajectory(t, q, np.zeros_like(q), np.zeros_like(q))
    v = first_violation(rec)
    assert (v.joint_index, v.t) == (j, t[k])


def test_first_violation_is_the_earliest_across_joints_and_kinds():
    # the elbow passes +95° at 1.16 s; the waist's speed (peak 3.75 rad/s) passes π earlier
    traj = joint_trajectory(RX150.home, [3.0, 0.0, 1.8, 0.0, 0.0], 1.5)
    v = first_violation(traj)
    assert (v.kind, v.joint) == ("velocity", "waist")
    assert v.t < first_violation(traj, max_velocity=None).t
    assert first_violation(traj, max_velocity=None).joint == "elbow"
    with pytest.raises(TrajectoryLimitError, match=r"waist \(servo 1\) speed exceeds π rad/s"):
        check_trajectory(traj)


def test_acceleration_limit():
    traj = joint_trajectory(RX150.home, [0.0, 0.0, 0.5, 0.0, 0.0], 1.0, method="cubic")
    # a cubic's acceleration is largest at the start: 6 d / T^2 = 3 rad/s^2
    assert first_violation(traj, max_acceleration=3.1) is None
    v = first_violation(traj, max_acceleration=2.9)
    assert (v.kind, v.joint, v.t) == ("acceleration", "elbow", 0.0)
    assert v.value == pytest.approx(3.0)
    assert "rad/s²" in v.message and "1.02 times as long" in v.message


def test_overshoot_between_samples_is_caught():
    # A Hermite cubic overshoots the waypoints' range between samples; 3 samples would miss it.
    traj = polynomial_trajectory([[0.0], [1.6], [0.0]], [0, 1, 2], velocities=[[0], [3], [0]],
                                 n=3)
    assert np.all(traj.q <= 1.6)
    v = first_violation(traj, lower=[-2.0], upper=[1.65], max_velocity=None)
    assert v is not None and 1.0 < v.t < v.t_peak < 2.0
    assert v.joint == "joint 1" and v.value > 1.65


def test_a_safe_trajectory_passes():
    traj = joint_trajectory(RX150.home, RX150.sleep, 3.0)
    assert check_trajectory(traj) is traj
    assert first_violation(traj) is None


def test_limits_must_match_the_joints():
    traj = polynomial_trajectory([0.0, 1.0], [0.0, 1.0])
    with pytest.raises(TrajectoryError, match="1-joint"):
        check_trajectory(traj)
    assert check_trajectory(traj, lower=-2, upper=2, max_velocity=5) is traj


def test_lower_limit_message_names_the_negative_limit():
    traj = joint_trajectory(RX150.home, [0.0, -2.0, 0.0, 0.0, 0.0], 4.0)
    v = first_violation(traj)
    assert v.joint == "shoulder" and v.limit == RX150.lower[1]
    assert "exceeds its -106.0° limit" in v.message and "reaching -114.6°" in v.message


# ----------------------------------------------------------------------------------------------
# The trapezoid against the simulated servos (an independent implementation of the same profile)


def sim_arm_with_profile(profile_velocity_ms, profile_acceleration_ms):
    """A simulated RX150 on a ManualClock, driven through the stock SDK as the Arm would."""
    import dynamixel_sdk as sdk

    from rx150lab.dynamixel import open_port
    from rx150lab.sim import ManualClock

    clock = ManualClock()
    port = open_port("sim", clock=clock)
    ph = sdk.PacketHandler(2.0)
    for sid in range(1, 6):
        for address, size, value in ((112, 4, profile_velocity_ms),
                                     (108, 4, profile_acceleration_ms), (64, 1, 1)):
            write = ph.write4ByteTxRx if size == 4 else ph.write1ByteTxRx
            assert write(port, sid, address, value) == (sdk.COMM_SUCCESS, 0)
    return clock, port, ph


def read_joints(port, ph, address, signed=False):
    from rx150lab.units import to_signed

    values = []
    for sid in range(1, 6):
        value, comm, err = ph.read4ByteTxRx(port, sid, address)
        assert (comm, err) == (0, 0)
        values.append(to_signed(value, 4) if signed else value)
    return np.array(values)


@pytest.mark.parametrize("pv_ms,pa_ms,target", [
    (2000, 300, RX150.home),                                    # Interbotix's default timing
    (1000, 800, RX150.sleep + [0.5, 0.4, -0.4, 0.3, -0.6]),    # PA clipped to 500 ms
    (1500, 0, RX150.sleep + [-0.8, 0.9, -0.7, 0.6, 1.0]),      # rectangular
])
def test_trapezoid_matches_the_simulated_servos(pv_ms, pa_ms, target):
    import dynamixel_sdk as sdk

    from rx150lab.units import RAD_PER_TICK, VELOCITY_UNIT_RPM, rad_to_ticks, ticks_to_rad

    clock, port, ph = sim_arm_with_profile(pv_ms, pa_ms)
    q0 = ticks_to_rad(read_joints(port, ph, 132))
    goal_ticks = rad_to_ticks(np.asarray(target))
    sync = sdk.GroupSyncWrite(port, ph, 116, 4)
    for sid, g in zip(range(1, 6), goal_ticks):
        sync.addParam(sid, list(int(g).to_bytes(4, "little")))
    assert sync.txPacket() == sdk.COMM_SUCCESS
    ours = trapezoid_profile(q0, ticks_to_rad(goal_ticks), pv_ms / 1000, pa_ms / 1000)
    assert first_violation(ours) is None  # below π rad/s, so the sim's speed cap stays out of it
    velocity_unit = VELOCITY_UNIT_RPM * 2 * math.pi / 60
    for t in (0.05, 0.2, 0.45, 0.7, 1.0, 1.3, 1.6, 1.9, 2.0, 2.4):
        clock.set(t)
        q_sim = ticks_to_rad(read_joints(port, ph, 132))
        qd_sim = read_joints(port, ph, 128, signed=True) * velocity_unit
        q, qd, _ = ours.state(t)
        # the registers are whole ticks and whole 0.229 rev/min units
        assert_allclose(q_sim, q, atol=RAD_PER_TICK, err_msg=f"position at t = {t} s")
        assert_allclose(qd_sim, qd, atol=velocity_unit, err_msg=f"velocity at t = {t} s")

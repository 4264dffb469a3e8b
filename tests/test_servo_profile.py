"""The servo profile rule (``servo_profile``) against the e-manual's definitions, integrated
numerically, and the constant-acceleration planner's invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from rx150lab import servo_profile as sp
from rx150lab import units
from rx150lab.units import (
    acceleration_units_to_rad_s2,
    velocity_profile_accel_time,
    velocity_units_to_rad_s,
)


def integrate(phases, t_end: float, ts: np.ndarray) -> np.ndarray:
    """Position at ``ts`` of a body starting at rest at 0 with piecewise constant acceleration
    ``phases`` [(t0, t1, a), ...] (each phase integrated on its own, never across a jump)."""
    y, out = [0.0, 0.0], np.full(len(ts), np.nan)
    for t0, t1, a in phases:
        if t1 <= t0:
            continue
        sol = solve_ivp(lambda t, y, a=a: [y[1], a], (t0, t1), y, dense_output=True,
                        rtol=1e-12, atol=1e-14)
        inside = (ts >= t0) & (ts <= t1)
        if inside.any():
            out[inside] = sol.sol(ts[inside])[0]
        y = list(sol.y[:, -1])
    out[ts > t_end] = y[0]
    return out


# --- time-based: PV the whole move, PA the ramp, clipped, capped, stretched -------------------


@given(pv=st.integers(1, 32767), pa=st.integers(0, 32767), d=st.floats(1e-3, 6.0),
       cap=st.one_of(st.just(math.inf), st.floats(0.3, 20.0)))
def test_time_based_moves_are_the_e_manual_profile(pv, pa, d, cap):
    m = sp.profile_move(0.0, 0.0, d, pv, pa, time_based=True, speed_cap=cap)
    t3 = min(pv, sp.TIME_BASED_PROFILE_MAX_MS) / 1000  # the 32737 ms cap
    t1 = min(pa, 1000 * t3 / 2) / 1000  # PA clipped to PV / 2
    v_peak = d / (t3 - t1)
    if v_peak > cap:  # stretched: the ramp time is kept, the cruise runs at the cap
        v_peak, t3 = cap, t1 + d / cap
    assert m.end == pytest.approx(t3, rel=1e-9)
    assert m.peak_velocity == pytest.approx(v_peak, rel=1e-9)
    ts = np.linspace(0, t3 * 1.1, 57)
    if t1 == 0:
        expected = np.minimum(ts * v_peak, d)
        assert m.shape == sp.RECTANGULAR
    else:
        a = v_peak / t1
        expected = integrate([(0, t1, a), (t1, t3 - t1, 0.0), (t3 - t1, t3, -a)], t3, ts)
        assert m.shape == (sp.TRIANGULAR if t3 - 2 * t1 < 1e-9 else sp.TRAPEZOIDAL)
    p, v, _ = m.states(ts)
    np.testing.assert_allclose(p, expected, atol=1e-7 * max(1.0, d))
    assert m.sample(t3 * 1.1) == (d, 0.0)


def test_time_based_profile_times():
    assert sp.time_based_profile(2000, 300) == (2.0, 0.3)
    assert sp.time_based_profile(1000, 800) == (1.0, 0.5)
    assert sp.time_based_profile(32767, 32767) == (32.737, 16.3685)
    assert sp.time_based_profile(0, 300) == (0.0, 0.0)


def test_a_step_moves_at_the_speed_cap_and_a_jump_without_one():
    step = sp.profile_move(0.0, 0.0, 2.0, 0, 300, time_based=True, speed_cap=4.0)
    assert step.shape == sp.STEP and step.end == 0.5 and step.sample(0.25) == (1.0, 4.0)
    jump = sp.profile_move(0.0, 0.0, 2.0, 0, 300, time_based=True)
    assert jump.end == 0.0 and jump.sample(-1e-9) == (0.0, 0.0) and jump.sample(0.0) == (2.0, 0.0)


# --- velocity-based: PV the speed, PA the acceleration in the e-manual's units ----------------


@given(pv=st.integers(1, 1023), pa=st.integers(1, 32767), d=st.floats(1e-3, 6.0))
def test_velocity_based_moves_are_the_e_manual_profile(pv, pa, d):
    m = sp.profile_move(0.0, 0.0, d, pv, pa, time_based=False)
    v = float(velocity_units_to_rad_s(pv))
    t1 = float(velocity_profile_accel_time(pv, pa))  # e-manual: t1 = 64 ms · PV / PA
    a = v / t1
    if v * t1 >= d:  # never reaches PV: a triangle
        t1 = math.sqrt(d / a)
        v, t3 = a * t1, 2 * t1
    else:
        t3 = d / v + t1
    assert m.end == pytest.approx(t3, rel=1e-9)
    assert m.peak_velocity == pytest.approx(v, rel=1e-9)
    ts = np.linspace(0, t3 * 1.1, 57)
    expected = integrate([(0, t1, a), (t1, t3 - t1, 0.0), (t3 - t1, t3, -a)], t3, ts)
    np.testing.assert_allclose(m.states(ts)[0], expected, atol=1e-7 * max(1.0, d))


def test_velocity_based_units_agree_with_the_acceleration_unit():
    # 64 ms · PV / PA is the e-manual's rounding of 0.229 rev/min ÷ 214.577 rev/min²
    for pa in (1, 10, 100, 32767):
        assert sp.velocity_based_acceleration(pa) == pytest.approx(
            acceleration_units_to_rad_s2(pa), rel=1e-3)
    assert sp.velocity_based_acceleration(0) == math.inf


def test_velocity_based_speed_is_capped():
    m = sp.profile_move(0.0, 0.0, 10.0, 1000, 0, time_based=False, speed_cap=2.0)
    assert m.shape == sp.RECTANGULAR and m.peak_velocity == 2.0 and m.end == 5.0


def test_the_speed_cap_is_no_load_speed_or_velocity_limit():
    xm = sp.servo_speed_cap(46.0, 0)  # Velocity Limit 0: no limit but the motor's
    assert xm == pytest.approx(46.0 * 2 * math.pi / 60)
    assert sp.servo_speed_cap(46.0, 131) == pytest.approx(velocity_units_to_rad_s(131))
    assert sp.servo_speed_cap(46.0, 1023) == xm


def test_positions_in_ticks_scale_the_velocity_units():
    tick = math.pi / 2048
    in_rad = sp.profile_move(0.0, 0.0, 1.0, 100, 20, time_based=False)
    in_ticks = sp.profile_move(0.0, 0.0, 1.0 / tick, 100, 20, time_based=False,
                               rad_per_unit=tick)
    assert in_ticks.end == pytest.approx(in_rad.end)
    assert in_ticks.peak_velocity * tick == pytest.approx(in_rad.peak_velocity)


# --- the planner ------------------------------------------------------------------------------


@given(p0=st.floats(-3000, 3000), v0=st.floats(-500, 500), p1=st.floats(-3000, 3000),
       v_max=st.floats(10, 1000), a=st.floats(10, 5000))
def test_planned_moves_respect_the_limits_and_end_on_the_goal(p0, v0, p1, v_max, a):
    m = sp.plan_move(p0, v0, p1, v_max, a)
    assert m.sample(m.end + 1) == (p1, 0.0)
    ts = np.linspace(0, m.end, 200)
    ps, vs = zip(*(m.sample(t) for t in ts), strict=True)
    assert abs(ps[0] - p0) < 1e-6 and abs(vs[0] - v0) < 1e-6
    assert max(abs(v) for v in vs[1:]) <= max(v_max, abs(v0)) + 1e-6
    assert abs(ps[-1] - p1) < 1e-6
    # velocity is the derivative of position (no jumps)
    dv = np.diff(vs) / np.maximum(np.diff(ts), 1e-12)
    assert np.all(np.abs(dv) <= a * (1 + 1e-6) + 1e-6)
    # the vectorised states are the scalar samples
    p, v, _ = m.states(ts)
    np.testing.assert_allclose(p, ps, atol=1e-9)
    np.testing.assert_allclose(v, vs, atol=1e-9)


def test_velocity_mode_ramps_then_cruises():
    m = sp.plan_velocity(0.0, 0.0, 10.0, a_max=20.0)
    assert m.sample(0.25) == (0.625, 5.0) and m.sample(2.0) == (17.5, 10.0)


# --- hostile input ----------------------------------------------------------------------------


@pytest.mark.parametrize("call, match", [
    (lambda: sp.plan_move(math.nan, 0, 1, 1, 1), "p0 must be a finite number"),
    (lambda: sp.plan_move(0, 0, math.inf, 1, 1), "p1 must be a finite number"),
    (lambda: sp.plan_move(0, 0, 1, 0, 1), "v_max must be positive"),
    (lambda: sp.plan_move(0, 0, 1, 1, -math.inf), "a_max must be a finite number or inf"),
    (lambda: sp.plan_move(0, 0, 1, 1, math.nan), "a_max must be"),
    (lambda: sp.plan_velocity(0, 0, math.nan, 1), "v1 must be a finite number"),
    (lambda: sp.profile_move(0, 0, 1, -1, 0, time_based=True), "profile_velocity = -1"),
    (lambda: sp.profile_move(0, 0, 1, 40000, 0, time_based=True),
     "profile_velocity = 40000: profile_velocity must be from 0 to 32767"),
    (lambda: sp.profile_move(0, 0, 1, 100, 0, time_based=True, speed_cap=0), "speed_cap"),
    (lambda: sp.profile_move(0, 0, 1, 100, 0, time_based=True, rad_per_unit=math.nan),
     "rad_per_unit"),
    (lambda: sp.time_based_profile(100, -5), "profile_acceleration_ms = -5"),
    (lambda: sp.servo_speed_cap(math.nan, 131), "no_load_speed_rpm"),
    (lambda: sp.servo_speed_cap(46.0, -1), "velocity_limit"),
])
def test_bad_numbers_are_refused_by_name(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("call, match", [
    (lambda: sp.plan_move("0", 0, 1, 1, 1), "p0 must be a number"),
    (lambda: sp.profile_move(0, 0, 1, 1.5, 0, time_based=True), "profile_velocity must be"),
    (lambda: sp.profile_move(0, 0, 1, 100, 0, time_based="yes"), "time_based must be"),
    (lambda: sp.time_based_profile(True, 0), "profile_velocity_ms must be"),
])
def test_wrong_types_are_refused_by_name(call, match):
    with pytest.raises(TypeError, match=match):
        call()


# --- trajectory.trapezoid_profile, the rule's wrapper: its own arguments ----------------------


@pytest.mark.parametrize("kwargs, match", [
    ({"moving_time": math.nan}, "^moving_time = nan: moving_time must be a time, a finite"),
    ({"moving_time": math.inf}, "^moving_time = inf: moving_time must be a time, a finite"),
    ({"moving_time": 40.0}, "^moving_time = 40 s: moving_time must be between 0 and 32.767 s"),
    ({"accel_time": -0.1}, "^accel_time = -0.1 s: accel_time must be between 0 and"),
    ({"moving_time": "2"}, "^moving_time = '2': moving_time must be a time .*, not str"),
    ({"q1": [math.nan]}, "must be finite"),
    ({"q1": [1.0, 2.0]}, "same shape"),
    ({"speed_limit": 0.0}, "speed_limit must be positive"),
    ({"speed_limit": [math.nan]}, "speed_limit must be positive"),
    ({"speed_limit": [1.0, 2.0]}, "2 values for 1 joints"),
    ({"speed_limit": "fast"}, "speed_limit must be rad/s"),
])
def test_trapezoid_profile_refuses_bad_arguments(kwargs, match):
    from rx150lab.trajectory import TrajectoryError, trapezoid_profile

    args = {"q0": [0.0], "q1": [1.0], "moving_time": 1.0, "accel_time": 0.2, **kwargs}
    with pytest.raises(TrajectoryError, match=match):
        trapezoid_profile(**args)


def test_trapezoid_profile_speed_limits_per_joint_or_shared():
    from rx150lab.trajectory import trapezoid_profile

    one = trapezoid_profile([0.0, 0.0], [3.0, 0.1], 1.0, 0.2, speed_limit=2.0)
    each = trapezoid_profile([0.0, 0.0], [3.0, 0.1], 1.0, 0.2, speed_limit=[2.0, 2.0])
    assert one.duration == each.duration == pytest.approx(0.2 + 3.0 / 2.0)
    fast = trapezoid_profile([0.0, 0.0], [3.0, 0.1], 1.0, 0.2, speed_limit=[10.0, 2.0])
    assert fast.duration == pytest.approx(1.0)  # only the joint that needs it is stretched


def test_the_time_based_limit_is_the_control_tables_one_constant():
    """The teaching model and the bus read the e-manual's 32737 ms from one place."""
    from rx150lab.dynamixel import configuration, control_table

    assert sp.TIME_BASED_PROFILE_MAX_MS is control_table.TIME_BASED_PROFILE_MAX_MS == 32737
    assert configuration.MAX_PROFILE_TIME == 32.737
    assert sp.PROFILE_REGISTER_MAX is units.PROFILE_MAX

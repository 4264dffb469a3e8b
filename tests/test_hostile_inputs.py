"""Bad input to units, model, dh, kinematics and ik: each call either returns an answer that is
verified here (IK answers by forward kinematics, inside the limits) or raises TypeError/ValueError
with a message that names the argument; nothing reports success on NaN, nothing hangs."""

from __future__ import annotations

import contextlib
import math
import signal

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from rx150lab import dh, ik, kinematics, units
from rx150lab.kinematics import fk, pose_5dof, pose_from_components
from rx150lab.model import RX150

OUR_ERRORS = (TypeError, ValueError)


@contextlib.contextmanager
def bounded(seconds: float = 60.0):
    """Turn a hang into a failure (a generous bound: nothing here takes more than a second)."""
    def on_alarm(*_):
        raise AssertionError(f"the call took more than {seconds} s")
    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def call(f, *args, **kwargs):
    """f(...) or None when it raised one of our errors with a message; anything else fails."""
    with bounded():
        try:
            return f(*args, **kwargs), True
        except OUR_ERRORS as exc:
            assert str(exc).strip(), f"{f.__name__} raised {type(exc).__name__} with no message"
            return exc, False


floats_any = st.floats(allow_nan=True, allow_infinity=True)
scalars = st.one_of(floats_any, st.integers(-10**30, 10**30), st.none(), st.booleans(),
                    st.text(max_size=3), st.complex_numbers(allow_nan=True), st.just([]),
                    st.just({}), st.just(np.float64("nan")), st.just(1e308))


def arrays(shapes):
    return hnp.arrays(np.float64, st.sampled_from(shapes),
                      elements=st.one_of(st.floats(-1e3, 1e3), floats_any, st.just(1e300)))


def hostile(shapes):
    """Arrays of the shapes asked for (some with NaN, inf, huge entries) and everything else."""
    return st.one_of(arrays(shapes), scalars, st.lists(floats_any, max_size=7),
                     st.lists(st.text(max_size=2), min_size=1, max_size=5),
                     st.lists(st.lists(floats_any, max_size=5), max_size=5))


SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def check_pose(T):
    T = np.asarray(T)
    assert T.shape[-2:] == (4, 4) and np.all(np.isfinite(T))
    R = T[..., :3, :3]
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-9)


# ---------------------------------------------------------------- units


UNIT_FUNCS = [units.ticks_to_rad, units.rad_to_ticks, units.ticks_to_deg, units.deg_to_ticks,
              units.velocity_units_to_rad_s, units.rad_s_to_velocity_units,
              units.acceleration_units_to_rad_s2, units.rad_s2_to_acceleration_units,
              units.seconds_to_profile_ms, units.profile_ms_to_seconds,
              units.current_units_to_amps, units.amps_to_current_units]


@SETTINGS
@given(x=hostile([(), (3,), (2, 2)]), i=st.integers(0, len(UNIT_FUNCS) - 1))
def test_units_conversions_refuse_what_they_cannot_convert(x, i):
    f = UNIT_FUNCS[i]
    out, ok = call(f, x)
    if ok:
        a = np.asarray(out)
        assert np.all(np.isfinite(a)) and a.shape == np.shape(x)
        if a.dtype.kind == "i":
            assert np.all(np.abs(a) < 2**31)
    else:
        assert isinstance(out, OUR_ERRORS)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300])
def test_rad_to_ticks_names_the_value_and_the_range(bad):
    with pytest.raises(ValueError, match="rad") as exc:
        units.rad_to_ticks(bad)
    if math.isfinite(bad):
        assert "Position register" in str(exc.value) and "4095" in str(exc.value)
    with pytest.raises(ValueError, match=r"rad\[1\]"):
        units.rad_to_ticks([0.0, bad])


def test_profile_units_say_the_register_range():
    with pytest.raises(ValueError, match="0 to 32.767 s"):
        units.seconds_to_profile_ms(40.0)
    with pytest.raises(ValueError, match="0..32767"):
        units.seconds_to_profile_ms(-0.5)
    with pytest.raises(ValueError, match="0..32767"):
        units.velocity_profile_accel_time(100, -1)
    with pytest.raises(ValueError, match="size must be a register size"):
        units.to_signed(5, 3)
    with pytest.raises(ValueError, match="whole register values"):
        units.to_signed(1.5, 2)
    with pytest.raises(TypeError, match="ticks must be real numbers, not str"):
        units.ticks_to_rad("2048")


@SETTINGS
@given(v=hostile([(), (3,)]), size=st.sampled_from([1, 2, 4, 3, 0, -1, 2.0, "2", None]))
def test_signed_unsigned_refuse_bad_values_and_sizes(v, size):
    for f in (units.to_signed, units.to_unsigned):
        out, ok = call(f, v, size)
        if ok:
            assert size in (1, 2, 4) and not isinstance(size, float)
            a = np.asarray(out)
            assert a.dtype.kind == "i" and np.all(np.abs(a) < 2 ** (8 * size))


# ---------------------------------------------------------------- kinematics and model


@SETTINGS
@given(q=hostile([(5,), (4,), (6,), (3, 5), (5, 5), (0, 5)]))
def test_fk_and_jacobian_answer_or_name_q(q):
    for f in (fk, kinematics.jacobian, kinematics.link_frames):
        out, ok = call(f, q)
        if ok:
            assert np.all(np.isfinite(out))
            if f is fk:
                check_pose(out)
        else:
            assert "q" in str(out)


@SETTINGS
@given(q=hostile([(5,), (4,), (3,)]),
       model=st.one_of(st.just(RX150), st.none(), hostile([(5,), (4,)])))
def test_planar_points_answer_or_name_the_argument(q, model):
    out, ok = call(kinematics.planar_points, q, model)
    if ok:
        assert all(np.all(np.isfinite(v)) for v in out.values())
    else:
        assert "q" in str(out) or "model must be an rx150lab.model.ArmModel" in str(out)


@pytest.mark.parametrize("q, bad", [([0.0, 1.7e308, 1.7e308, 0.0, 0.0], 1),   # sums to inf
                                    ([0.0, 0.0, 0.0, -1e20, 0.0], 3),          # meaningless
                                    (np.array([0.0, 0.0, 2e6, 0.0]), 2)])
def test_planar_points_refuses_angles_no_joint_turns_as_fk_does(q, bad):
    for f in (kinematics.planar_points, fk):
        if f is fk and len(q) != 5:
            continue
        with pytest.raises(ValueError, match=rf"^q\[{bad}\] = \S+ rad: q must be joint angles "
                                             r"within ±1e\+06 rad; q holds the 5 joint angles"):
            f(q)


@SETTINGS
@given(a=scalars, b=scalars, c=scalars)
def test_rotations_and_pose_components(a, b, c):
    for f, args in ((kinematics.rotation_x, (a,)), (kinematics.rotation_y, (b,)),
                    (kinematics.rotation_z, (c,)), (kinematics.rpy_to_matrix, (a, b, c)),
                    (kinematics.pose_from_components, (a, b, c)), (pose_5dof, (a, b, c)),
                    (kinematics.reachable_yaw, (a, b))):
        out, ok = call(f, *args)
        if ok:
            assert np.all(np.isfinite(out))


@SETTINGS
@given(T=hostile([(4, 4), (3, 3), (5, 5)]))
def test_pose_readers_refuse_what_is_not_a_pose(T):
    R = T[:3, :3] if isinstance(T, np.ndarray) and T.ndim == 2 else T
    for f, args in ((kinematics.components_from_pose, (T,)), (kinematics.pose_error, (T, T)),
                    (kinematics.matrix_to_rpy, (R,))):
        out, ok = call(f, *args)
        if ok:
            assert np.all(np.isfinite(out))


@SETTINGS
@given(q=hostile([(5,), (2, 5), (4,)]), tol=scalars, name=scalars, sid=scalars)
def test_model_methods(q, tol, name, sid):
    out, ok = call(RX150.within_limits, q, 1e-9)
    if ok:
        assert np.asarray(out).dtype == bool
    out, ok = call(RX150.within_limits, np.zeros(5), tol)
    assert not ok or out is True
    with contextlib.suppress(KeyError):   # joint_index's own error lists the joint names
        call(RX150.joint_index, name)
    call(RX150.servo_name, sid)
    out, ok = call(RX150.gripper.finger_position, tol)
    assert not ok or (0.0 < out < 0.05)


@SETTINGS
@given(table=st.one_of(hostile([(2, 4), (1, 3), (3, 4)]),
                       st.lists(st.tuples(scalars, scalars, scalars, scalars), max_size=3)))
def test_dh_chain_and_symbolic_tables(table):
    out, ok = call(kinematics.DHChain, table)
    if ok:
        T = out.fk(np.zeros(out.n))
        check_pose(T)
    out, ok = call(dh.fk_symbolic, table, None, False, False)
    if ok:
        assert not out.has(sympy.nan, sympy.zoo, sympy.oo)


def test_dh_refuses_strings_and_nan_with_the_fix():
    with pytest.raises(TypeError, match=r"sympy.Symbol\('l1'\)"):
        dh.dh_matrix(0, 0, "l1", 0)
    with pytest.raises(ValueError, match="row 2 a is nan"):
        dh.fk_symbolic([(0, 0, 1, 0), (0, 0, math.nan, 0)])
    with pytest.raises(ValueError, match="no rows"):
        dh.lambdify_fk([])
    with pytest.raises(ValueError, match="at most 12"):
        dh.fk_symbolic([(0, 0, 1, 0)] * 13)
    f = dh.lambdify_fk([(0, 0, 1, 0)])
    with pytest.raises(ValueError, match=r"q\[0\] = nan"):
        f([math.nan])
    with pytest.raises(ValueError, match="rotation"):
        kinematics.DHChain([(0, 0, 1, 0)], tool=np.ones((4, 4)))


# ---------------------------------------------------------------- ik


def check_ik(res, target, tol_p=1e-6, tol_o=1e-6):
    """An IK answer: finite, inside the limits, errors as FK measures them; success means
    within the tolerances."""
    assert isinstance(res, ik.IKResult)
    assert res.q.shape == (5,) and np.all(np.isfinite(res.q))
    assert RX150.within_limits(res.q, tol=1e-9)
    T = fk(res.q)
    target = np.asarray(target, dtype=float)
    p = target if target.shape == (3,) else target[:3, 3]
    ep = float(np.linalg.norm(T[:3, 3] - p))
    assert res.position_error == pytest.approx(ep, abs=1e-9, rel=1e-9)
    assert math.isfinite(res.orientation_error)
    if res.success:
        assert ep <= tol_p + 1e-15
        if target.shape == (4, 4):
            assert kinematics.pose_error(T, target)[1] <= tol_o + 1e-9


def ik_targets():
    poses = st.builds(lambda x, y, z, p, r: pose_5dof(x, y, z, p, r),
                      *[st.floats(-0.6, 0.6)] * 3, st.floats(-3, 3), st.floats(-3, 3))
    return st.one_of(hostile([(3,), (4, 4), (4,), (5, 5), (2, 3)]), poses,
                     st.tuples(*[st.floats(-0.6, 0.6)] * 3).map(np.array))


@SETTINGS
@given(target=ik_targets(), q0=st.one_of(st.none(), hostile([(5,), (4,), (6,)])))
def test_solve_answers_verified_or_refuses(target, q0):
    for method in ("auto", "numeric"):
        kwargs = {"restarts": 3} if method == "numeric" else {}
        res, ok = call(ik.solve, target, q0, method, **kwargs)
        if ok:
            check_ik(res, target, *((1e-6, 1e-6) if method == "auto" else (1e-10, 1e-10)))
        else:
            msg = str(res)
            assert any(w in msg for w in ("target", "q0", "position", "method")), msg


@SETTINGS
@given(position=st.one_of(hostile([(3,), (2,)]), st.tuples(*[st.floats(-0.5, 0.5)] * 3)),
       pitch=scalars, roll=scalars)
def test_analytic_solutions_are_verified_by_fk(position, pitch, roll):
    sols, ok = call(ik.analytic, position, pitch, roll)
    if not ok:
        return
    p = np.asarray(position, dtype=float)
    R = kinematics.rpy_to_matrix(roll, pitch, kinematics.reachable_yaw(p[0], p[1]))
    for q in sols:
        assert RX150.within_limits(q, tol=0.0)
        T = fk(q)
        assert np.linalg.norm(T[:3, 3] - p) < 1e-9 and np.allclose(T[:3, :3], R, atol=1e-9)


@SETTINGS
@given(P=hostile([(4, 3), (0, 3), (3,), (2, 2)]), pitch=st.one_of(scalars, hostile([(4,)])))
def test_analytic_batch_verified_or_refuses(P, pitch):
    out, ok = call(ik.analytic_batch, P, pitch)
    if ok:
        q, good = out
        Pa = np.asarray(P, dtype=float)
        if good.any():
            assert np.allclose(fk(q[good])[:, :3, 3], Pa[good], atol=1e-9)


@SETTINGS
@given(position=st.one_of(hostile([(3,)]), st.tuples(*[st.floats(-0.5, 0.5)] * 3)),
       q0=hostile([(5,), (3,)]), Q=st.one_of(st.none(), hostile([(3, 3)])),
       reg=scalars)
def test_thesis_slsqp_verified_or_refuses(position, q0, Q, reg):
    res, ok = call(ik.thesis_slsqp, position, q0, Q, 0.0 if reg is None else reg, maxiter=30)
    if ok:
        check_ik(res, position, tol_p=1e-4)


# ---------------------------------------------------------------- the cases reported


def test_nan_in_q0_is_refused_not_reported_as_success():
    with pytest.raises(ValueError, match=r"q0\[4\] = nan"):
        ik.solve([0.25, 0, 0.15], q0=[0, 0, 0, 0, math.nan])
    with pytest.raises(ValueError, match=r"q0 must have shape \(5,\)"):
        ik.solve([0.25, 0, 0.15], q0=[0, 0, 0])


@pytest.mark.parametrize("R, words", [
    (np.diag([1.0, 1.0, 2.0]), "not orthonormal"),
    (np.diag([1.0, 1.0, -1.0]), "reflection"),
    (np.array([[1.0, 0.2, 0], [0, 1, 0], [0, 0, 1]]), "not orthonormal"),
])
def test_a_pose_whose_rotation_is_not_a_rotation_is_refused(R, words):
    T = pose_from_components(0.25, 0, 0.15)
    T[:3, :3] = R
    with pytest.raises(ValueError, match=words):
        ik.solve(T)
    with pytest.raises(ValueError, match=words):
        ik.numeric(T)


def test_pose_with_nan_or_a_wrong_last_row_is_refused():
    T = pose_from_components(0.25, 0, 0.15)
    T[3] = [0, 0, 1, 1]
    with pytest.raises(ValueError, match=r"last row must be \[0, 0, 0, 1\]"):
        ik.solve(T)
    T = pose_from_components(0.25, 0, 0.15)
    T[1, 1] = math.nan
    with pytest.raises(ValueError, match=r"target\[1, 1\] = nan"):
        ik.solve(T)


@pytest.mark.parametrize("target, err, words", [
    (np.zeros(4), ValueError, r"target must have shape \(3,\) or \(4, 4\)"),
    (np.eye(5), ValueError, r"target has shape \(5, 5\)"),
    (["a", "b", "c"], TypeError, "target must be real numbers"),
    (None, TypeError, "target = None"),
    ([1e5, 0, 0], ValueError, "did you give millimetres"),
])
def test_wrong_targets_are_named(target, err, words):
    with pytest.raises(err, match=words):
        ik.solve(target)


def test_solve_refuses_unknown_options_and_lists_the_valid_ones():
    with pytest.raises(TypeError, match="unknown option.*'restart'.*method='numeric' takes "
                                        "table, tool"):
        ik.solve([0.25, 0, 0.15], restart=3)
    with pytest.raises(TypeError, match="'regularisation'.*regularization"):
        ik.solve([0.25, 0, 0.15], method="slsqp", regularisation=0.1)
    with pytest.raises(ValueError, match=r"targets\[1\]: target\[2\] = nan"):
        ik.solve_path([[0.25, 0, 0.15], [0.25, 0, math.nan]])
    with pytest.raises(ValueError, match="tol_position = -1: tol_position must be at least 1e-12"):
        ik.solve([0.25, 0, 0.15], tol_position=-1)


def test_numeric_bounds_its_work_and_checks_user_functions():
    res = ik.numeric(np.array([0.7, 0, 0.1]), time_limit=1e-9)
    assert not res.success and "time limit" in res.reason
    with pytest.raises(ValueError, match=r"fk\(q\) must have shape \(4, 4\)"):
        ik.numeric(np.array([0.2, 0, 0.1]), fk=lambda q: np.zeros(3), lower=-np.ones(2),
                   upper=np.ones(2))
    with pytest.raises(ValueError, match="your fk raised ZeroDivisionError"):
        ik.numeric(np.array([0.2, 0, 0.1]), fk=lambda q: 1 / 0, lower=-np.ones(2),
                   upper=np.ones(2))
    with pytest.raises(ValueError, match="restarts = -1"):
        ik.numeric(np.array([0.2, 0, 0.1]), restarts=-1)

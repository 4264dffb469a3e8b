"""Targets the arm cannot reach: the best attempt is the nearest point the arm can reach, its
``position_error`` is the distance the reason quotes, and no reachable point is closer (checked
against dense samples of forward kinematics, independent of the solver's geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from rx150lab import ik
from rx150lab.ik._rx150 import _fmt_len
from rx150lab.kinematics import fk, pose_5dof, pose_error, pose_from_components
from rx150lab.model import RX150

LO, HI = RX150.lower, RX150.upper


@pytest.fixture(scope="module")
def workspace():
    """600,000 random in-limit configurations (seed 0) plus the limit faces, as (|r|, z) of the
    gripper centre: the waist can face any direction, so only the distance from the z axis and
    the height matter."""
    rng = np.random.default_rng(0)
    Q = rng.uniform(LO, HI, (600_000, 5))
    for j in (1, 2, 3):          # a tenth of them with one joint on a limit: the workspace's edge
        k = slice(60_000 * (j - 1), 60_000 * j)
        Q[k, j] = np.where(rng.random(60_000) < 0.5, LO[j], HI[j])
    Q[:, 0] = 0.0
    P = fk(Q)[:, :3, 3]
    return cKDTree(np.c_[np.abs(P[:, 0]), P[:, 2]])


def assert_consistent(res, p, R=None):
    assert not res.success
    assert np.all(np.isfinite(res.q)) and RX150.within_limits(res.q, tol=0.0), res.q
    T = fk(res.q)
    ep = float(np.linalg.norm(T[:3, 3] - p))
    assert res.position_error == pytest.approx(ep, abs=1e-12)
    if R is not None:
        target = np.eye(4)
        target[:3, :3], target[:3, 3] = R, p
        assert res.orientation_error == pytest.approx(pose_error(T, target)[1], abs=1e-9)


positions = st.tuples(st.floats(-0.8, 0.8), st.floats(-0.8, 0.8), st.floats(-0.7, 0.9))


@settings(max_examples=300, deadline=None)
@given(p=positions.map(np.array))
def test_unreachable_position_best_attempt_is_the_nearest_reachable_point(p, workspace):
    res = ik.solve(p)
    assume(not res.success)
    assert_consistent(res, p)
    assert f"out of reach by {_fmt_len(res.position_error)}" in res.reason, res.reason
    nearest_sampled, _ = workspace.query([math.hypot(p[0], p[1]), p[2]])
    # no reachable point is closer (1e-5 m: the waist stops 1e-5 rad short of ±π)
    assert res.position_error <= nearest_sampled + 1e-5, (res.position_error, nearest_sampled)


@settings(max_examples=100, deadline=None)
@given(p=st.tuples(st.floats(-900, 900), st.floats(-900, 900), st.floats(-900, 900))
       .map(np.array).filter(lambda p: np.linalg.norm(p) > 1.0))
def test_far_targets_say_metres_and_stay_finite(p, workspace):
    res = ik.solve(p)
    assert_consistent(res, p)
    assert f"out of reach by {_fmt_len(res.position_error)}" in res.reason
    nearest_sampled, _ = workspace.query([math.hypot(p[0], p[1]), p[2]])
    assert res.position_error <= nearest_sampled + 1e-5
    if np.linalg.norm(p) > 2.5:
        assert "did you give millimetres?" in res.reason


def test_the_reported_example():
    # the best attempt used to be 34 cm away while the reason said 7 cm: both now say 7.0 cm
    res = ik.solve([0.5, 0.0, 0.3])
    assert_consistent(res, np.array([0.5, 0.0, 0.3]))
    assert res.position_error == pytest.approx(0.0701, abs=1e-4)
    assert "out of reach by 7.0 cm" in res.reason


def _at_orientation_min_distance(p, pitch, roll, n=300):
    """Dense grid over (shoulder, elbow) with wrist_angle closing the pitch, both waists: the
    nearest in-limit gripper position with this orientation."""
    yaw = math.atan2(p[1], p[0])
    best = math.inf
    q2, q3 = np.meshgrid(np.linspace(LO[1], HI[1], n), np.linspace(LO[2], HI[2], n))
    q2, q3 = q2.ravel(), q3.ravel()
    for q1, s, q5 in ((yaw, pitch, roll), (yaw - math.copysign(math.pi, yaw), math.pi - pitch,
                                            roll + math.pi)):
        q4 = s - q2 - q3
        q4 = q4 - 2 * math.pi * np.round(q4 / (2 * math.pi))
        q5 = (q5 + math.pi) % (2 * math.pi) - math.pi
        Q = np.c_[np.full_like(q2, q1), q2, q3, q4, np.full_like(q2, q5)]
        Q = Q[RX150.within_limits(Q, tol=0.0)]   # (a roll of ±π is just outside wrist_rotate's)
        if len(Q):
            best = min(best, float(np.linalg.norm(fk(Q)[:, :3, 3] - p, axis=1).min()))
    return best


@settings(max_examples=60, deadline=None)
@given(p=positions.map(np.array), pitch=st.floats(-math.pi, math.pi),
       roll=st.floats(-3.1, 3.1))
def test_unreachable_pose_keeps_the_orientation_and_gets_as_near_as_it_can(p, pitch, roll):
    assume(abs(math.atan2(p[1], p[0])) < math.pi - 1e-3)   # away from the waist's ±π stop
    T = pose_5dof(*p, pitch=pitch, roll=roll)
    res = ik.solve(T)
    assume(not res.success)
    assert_consistent(res, p, T[:3, :3])
    assert res.orientation_error < 1e-9, res.reason      # an orientation the arm can take
    assert f"by {_fmt_len(res.position_error)} at this orientation" in res.reason, res.reason
    assert res.position_error <= _at_orientation_min_distance(p, pitch, roll) + 1e-9


@settings(max_examples=60, deadline=None)
@given(p=positions.map(np.array), rpy=st.tuples(*[st.floats(-3.1, 3.1)] * 3))
def test_sideways_poses_get_a_best_attempt_measured_by_fk(p, rpy):
    T = pose_from_components(*p, *rpy)
    res = ik.solve(T)
    if res.success:
        ep, eo = pose_error(fk(res.q), T)
        assert ep < 1e-6 and eo < 1e-6
        return
    assert_consistent(res, p, T[:3, :3])


@settings(max_examples=60, derandomize=True, deadline=None)
@given(p=st.tuples(*[st.floats(-0.7, 0.7)] * 3), pitch=st.floats(-3.2, 3.2))
def test_a_failures_pitch_is_shown_between_minus_and_plus_180_degrees(p, pitch):
    """The pitch the reason quotes is the gripper's, q2 + q3 + q4 brought into (-180°, 180°]."""
    import re

    res = ik.solve(pose_5dof(*p, pitch=pitch))
    for shown in re.findall(r"pitch (-?[\d.]+)°", res.reason or ""):
        assert -180.0 <= float(shown) <= 180.0, res.reason


def test_the_pitch_of_an_attempt_past_180_degrees_is_wrapped():
    res = ik.solve(pose_5dof(0.43857833, 0.57785781, 0.14929009, pitch=1.46877799029759))
    assert "(pitch 95.8°)" in res.reason    # q2 + q3 + q4 is -264.2°: the same pitch


def test_a_start_configuration_far_beyond_any_joint_angle_is_refused_by_name():
    with pytest.raises(ValueError, match=r"^q0\[4\] = 1\.34078e\+154 rad: q0 must be joint "
                                         r"angles within ±1e\+06 rad; q0 is the start"):
        ik.solve([0.2, 0.0, 0.2], q0=[0.0, 0.0, 0.0, 0.0, 2.0 ** 512])
    with pytest.raises(ValueError, match=r"^q0\[0\] = -1e\+07 rad"):
        ik.solve([0.2, 0.0, 0.2], q0=np.array([-1e7, 0, 0, 0, 0.0]))


def test_a_target_on_the_workspaces_edge_within_tolerance_is_a_success():
    """The closed form's branches miss this target by a hair, and the nearest reachable point is
    0.94 µm from it: within tol_position, so the answer is a success (it used to be a failure
    whose reason said it was within tolerance)."""
    p = np.array([-0.09375, 0.0, 0.21875])
    res = ik.solve(p)
    assert res.success, res.reason
    assert RX150.within_limits(res.q, tol=0.0)
    ep = float(np.linalg.norm(fk(res.q)[:3, 3] - p))
    assert ep == pytest.approx(res.position_error, abs=1e-12) and ep <= 1e-6

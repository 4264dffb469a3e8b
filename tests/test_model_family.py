"""An arm of the RX150's family gets its own kinematics everywhere: FK, Jacobian and planar
points, every IK solver, the arm's body (safety checks and simulator contacts), the simulator's
gravity and the Arm.

The second arm is the ReactorX 200 (``_rx200``: its URDF joints through ``derived_kinematics``,
as any model of the family is built). Every answer is checked against something the code under
test does not compute: Interbotix's published PoE model of the RX200 (``rx200_pose``) and the
general URDF chain walk (``link_frames``, which knows nothing of the closed form).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from _rx200 import RX200, rx200_pose
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from rx150lab import Arm, ik
from rx150lab.arm import CollisionError, IKFailed
from rx150lab.arm.safety import body_points, check_clearance
from rx150lab.body import arm_body
from rx150lab.kinematics import (
    chain_lengths,
    fk,
    jacobian,
    link_frames,
    planar_chain,
    planar_points,
)
from rx150lab.model import RX150, derived_kinematics
from rx150lab.sim import ManualClock, SimArm, SimServo, configure_eeprom
from rx150lab.trajectory import cartesian_line


def configurations(model):
    return st.tuples(*[st.floats(float(lo), float(hi)) for lo, hi in
                       zip(model.lower, model.upper, strict=True)]).map(np.array)


def frame(q, model, link):
    """Position of ``link`` at ``q`` by the URDF chain walk."""
    return link_frames(q, model)[model.link_names.index(link)][:3, 3]


def in_plane(q, p):
    """(radial distance, height) of base-frame point p in the arm's plane at waist q[0]."""
    return math.cos(q[0]) * p[0] + math.sin(q[0]) * p[1], p[2]


# ---------------------------------------------------------------- kinematics


@settings(max_examples=150, deadline=None)
@given(q=configurations(RX200))
def test_fk_and_jacobian_of_the_model_given(q):
    T = rx200_pose(q)
    assert_allclose(fk(q, model=RX200), T, atol=1e-12)
    assert_allclose(fk(q.tolist(), RX200), T, atol=1e-12)              # the scalar path
    assert_allclose(fk(q[None], model=RX200)[0], T, atol=1e-12)         # the batched path
    J = jacobian(q, model=RX200)
    assert_allclose(jacobian(q[None], model=RX200)[0], J, atol=1e-15)
    h = 1e-6
    for i in range(5):
        dq = np.zeros(5)
        dq[i] = h
        dp = (rx200_pose(q + dq)[:3, 3] - rx200_pose(q - dq)[:3, 3]) / (2 * h)
        assert_allclose(J[:3, i], dp, atol=1e-8)
    pts = planar_points(q, RX200)
    for name, link in (("elbow", "forearm_link"), ("wrist", "wrist_link"),
                       ("ee", "ee_gripper_link")):
        assert_allclose(pts[name], in_plane(q, frame(q, RX200, link)), atol=1e-12)


def test_a_model_is_read_once_and_the_rx150_default_is_unchanged():
    assert planar_chain(RX200) is planar_chain(RX200)
    assert planar_chain(RX200).lengths == chain_lengths(RX200) == (0.10457, 0.05, 0.2, 0.2,
                                                                   0.158575)
    q = [0.3, 0.2, -0.4, 0.5, 0.1]
    assert np.array_equal(fk(q), fk(q, model=RX150))
    assert_allclose(fk(q, RX150), link_frames(q, RX150)[-1], atol=1e-12)


def test_an_arm_of_another_layout_is_refused_with_the_way_out():
    # a wrist 2 cm to the side of the arm's plane is not the family's layout: the closed form
    # would ignore the offset, so the derivation refuses it and names the way out
    joints = tuple(dataclasses.replace(j, xyz=(0.15, 0.02, 0.0)) if j.name == "wrist_angle"
                   else j for j in RX200.urdf_joints)
    with pytest.raises(ValueError, match=r"'wrist_angle' has origin .*y offset.*DHChain"):
        derived_kinematics(joints)
    with pytest.raises(TypeError, match="ArmModel"):
        fk(np.zeros(5), model="rx200")
    with pytest.raises(TypeError, match="ArmModel"):
        ik.solve([0.3, 0.0, 0.2], model=None)


# ---------------------------------------------------------------- IK, solved for the RX200


@settings(max_examples=60, deadline=None)
@given(q=configurations(RX200))
def test_closed_form_ik_round_trips_by_the_models_own_fk(q):
    target = rx200_pose(q)
    res = ik.solve(target, model=RX200)
    assert res.success, res.reason
    assert RX200.within_limits(res.q)
    reached = rx200_pose(res.q)
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-9
    assert np.linalg.norm(reached[:3, :3] - target[:3, :3]) < 1e-8
    # the position alone: the closed form picks the pitch, the PoE confirms the position
    res = ik.solve(target[:3, 3], model=RX200)
    assert res.success, res.reason
    assert np.linalg.norm(rx200_pose(res.q)[:3, 3] - target[:3, 3]) < 1e-9


@settings(max_examples=40, deadline=None)
@given(q=configurations(RX200))
def test_every_analytic_solution_and_the_batch_reach_the_rx200_target(q):
    p = rx200_pose(q)[:3, 3]
    pitch = 0.4
    for sol in ik.analytic(p, pitch=pitch, model=RX200):
        assert RX200.within_limits(sol)
        assert np.linalg.norm(rx200_pose(sol)[:3, 3] - p) < 1e-9
    Q, ok = ik.analytic_batch(p[None], pitch=pitch, model=RX200)
    if ok[0]:
        assert np.linalg.norm(rx200_pose(Q[0])[:3, 3] - p) < 1e-9


def test_reach_and_failure_reasons_are_the_models():
    far = [0.50, 0.0, 0.12]     # beyond the RX150's 46.7 cm reach, within the RX200's 56.5 cm
    assert not ik.solve(far).success
    res = ik.solve(far, model=RX200)
    assert res.success, res.reason
    assert np.linalg.norm(rx200_pose(res.q)[:3, 3] - far) < 1e-9
    out = ik.solve([0.8, 0.0, 0.1], model=RX200)
    assert not out.success
    assert "reaches 56.5 cm" in out.reason        # hypot(0.05, 0.2) + 0.2 + 0.158575
    # the best attempt is the RX200's nearest point: straight at the target, fully stretched
    d = np.linalg.norm(np.array([0.8, 0.0, 0.1 - 0.10457]))
    assert out.position_error == pytest.approx(d - 0.564730, abs=1e-5)
    assert np.linalg.norm(rx200_pose(out.q)[:3, 3] - [0.8, 0, 0.1]) == pytest.approx(
        out.position_error, abs=1e-12)


def test_numeric_and_slsqp_default_to_the_model_given():
    q = np.array([0.4, 0.3, 0.2, -0.3, 0.2])
    target = rx200_pose(q)
    res = ik.solve(target, method="numeric", model=RX200)
    assert res.success, res.reason
    assert np.linalg.norm(rx200_pose(res.q)[:3, 3] - target[:3, 3]) < 1e-9
    res = ik.solve(target[:3, 3], method="slsqp", q0=q + 0.05, model=RX200)
    assert res.success, res.reason
    assert np.linalg.norm(rx200_pose(res.q)[:3, 3] - target[:3, 3]) < 1e-4
    paths = ik.solve_path([target[:3, 3] + [0, 0, 0.01 * k] for k in range(3)], model=RX200)
    assert all(r.success for r in paths)
    assert all(np.linalg.norm(rx200_pose(r.q)[:3, 3] - (target[:3, 3] + [0, 0, 0.01 * k]))
               < 1e-9 for k, r in enumerate(paths))


def test_a_cartesian_line_is_solved_for_the_model():
    traj = cartesian_line(RX200.home, delta=(-0.05, 0, -0.05), moving_time=1.0, model=RX200)
    p = np.array([rx200_pose(q)[:3, 3] for q in traj.q])
    assert_allclose(p[-1] - p[0], [-0.05, 0, -0.05], atol=1e-9)


# ---------------------------------------------------------------- the body: safety and simulator


@settings(max_examples=80, deadline=None)
@given(q=configurations(RX200))
def test_the_body_is_the_models_urdf_chain(q):
    pts = body_points(q, model=RX200)       # the elbow, wrist, gripper (fingers_link), pads
    for i, link in enumerate(("forearm_link", "wrist_link", "fingers_link")):
        assert_allclose(pts[i], frame(q, RX200, link), atol=1e-12)
    assert arm_body(RX200).model is RX200 and arm_body(RX200) is arm_body(RX200)
    assert arm_body(RX200).lengths == chain_lengths(RX200)


def _rx200_only_in_table():
    """A configuration whose RX200 wrist is under the table (by the URDF walk) while every
    point of the RX150 (elbow, wrist, gripper, pad corners) stays above it: the gripper bent up
    over a forearm that leans down."""
    for q2 in np.linspace(0.6, 1.2, 13):
        for q3 in np.linspace(0.3, 1.0, 15):
            q = np.array([0.0, q2, q3, -1.7, 0.0])
            if not (RX150.within_limits(q) and RX200.within_limits(q)):
                continue
            if frame(q, RX200, "wrist_link")[2] < -0.005 and body_points(q)[:, 2].min() > 0.005:
                return q
    raise AssertionError("no such configuration in the grid")


def test_the_safety_check_uses_the_models_body():
    q = _rx200_only_in_table()
    t = np.linspace(0.0, 2.0, 101)
    Q = RX150.home + np.outer(t / 2.0, q - RX150.home)     # from the home pose to q
    check_clearance(t, Q)                             # fine for the RX150
    with pytest.raises(CollisionError, match="the wrist"):
        check_clearance(t, Q, model=RX200)


def _sim_arm(model) -> SimArm:
    clock = ManualClock()
    rest = dict(zip(model.joint_names, model.sleep.tolist(), strict=True))
    servos = []
    for name in model.all_servo_names:
        s = SimServo(model.servo_models[name], model.servo_ids[name], clock,
                     reverse_mount=model.reverse[name], position_rad=rest.get(name, 0.0),
                     name=name)
        configure_eeprom(s, name, model)
        servos.append(s)
    return SimArm(servos, model, clock=clock)


def test_the_simulator_has_the_models_body_and_gravity():
    rx150, rx200 = _sim_arm(RX150), _sim_arm(RX200)
    assert rx200.body is arm_body(RX200)
    q = _rx200_only_in_table()
    assert rx150.contact(q) is None
    assert rx200.contact(q) == ("table", "wrist")
    # a payload at the gripper centre loads each pitch joint by m·g times its lever arm, the
    # horizontal distance from the joint's axis to the gripper centre by the URDF walk
    q = np.array([0.3, 0.4, -0.2, 0.3, 0.0])
    tau0 = rx200.gravity_torques(q)
    rx200.payload_kg = 0.05
    dtau = rx200.gravity_torques(q) - tau0
    ee = in_plane(q, frame(q, RX200, "ee_gripper_link"))[0]
    for j, link in ((1, "upper_arm_link"), (2, "forearm_link"), (3, "wrist_link")):
        lever = ee - in_plane(q, frame(q, RX200, link))[0]
        assert dtau[j] == pytest.approx(0.05 * 9.81 * lever, abs=1e-12)
    assert not np.allclose(tau0, rx150.gravity_torques(q))


# ---------------------------------------------------------------- the Arm, end to end


def test_an_arm_of_the_model_reports_and_reaches_its_poses():
    arm = Arm(clock=ManualClock(), model=RX200, strict=True)
    try:
        assert_allclose(arm.get_ee_pose(), rx200_pose(arm.get_joint_positions()), atol=1e-12)
        # out of the RX150's reach, in the RX200's
        q, ok = arm.set_ee_pose_components(x=0.47, z=0.2, pitch=0.3, moving_time=4.0)
        assert ok
        assert_allclose(arm.get_ee_pose_command(), rx200_pose(q), atol=1e-12)
        assert np.linalg.norm(rx200_pose(q)[:3, 3] - [0.47, 0, 0.2]) < 1e-9
        measured = arm.get_joint_positions()
        assert_allclose(arm.get_ee_pose(), rx200_pose(measured), atol=1e-12)
        assert np.linalg.norm(arm.get_ee_pose()[:3, 3] - [0.47, 0, 0.2]) < 1.5e-3
        # a move that is clear for the RX150 but drives the RX200's wrist into the table
        with pytest.raises(CollisionError, match="table top"):
            arm.set_joint_positions(_rx200_only_in_table(), moving_time=4.0)
    finally:
        arm.close()
    rx150 = Arm(clock=ManualClock(), strict=True)
    try:
        with pytest.raises(IKFailed):
            rx150.set_ee_pose_components(x=0.47, z=0.2, pitch=0.3)
    finally:
        rx150.close()

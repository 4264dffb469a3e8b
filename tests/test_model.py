"""The RX150 model against the facts it was copied from, and the thesis's DH table against it."""

import math

import numpy as np
from numpy.testing import assert_allclose

from rx150lab import dh, units
from rx150lab.kinematics import LINK_NAMES, fk, link_frames
from rx150lab.model import PHI, RX150, SERVO_MODEL_NUMBERS, THESIS_DH_TABLE


def test_public_names_of_the_spec():
    assert RX150.joint_names == ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate")
    assert RX150.servo_ids == {"waist": 1, "shoulder": 2, "elbow": 3, "wrist_angle": 4,
                               "wrist_rotate": 5, "gripper": 6}
    assert RX150.lower.shape == RX150.upper.shape == (5,)
    assert_allclose(RX150.home, np.zeros(5))
    assert_allclose(RX150.sleep, [0, -1.80, 1.55, 0.8, 0])
    assert len(RX150.dh_table) == len(RX150.mdh_table) == 5 and RX150.tool.shape == (4, 4)


def test_servo_models_and_reverse_bits():
    assert [RX150.servo_models[n] for n in RX150.all_servo_names] == ["XM430-W350"] * 3 + [
        "XL430-W250"] * 3
    assert SERVO_MODEL_NUMBERS == {"XM430-W350": 1020, "XL430-W250": 1060}
    assert [n for n, r in RX150.reverse.items() if r] == ["shoulder", "elbow", "wrist_angle"]


def test_urdf_limits_in_degrees():
    assert_allclose(np.degrees(RX150.lower[1:4]), [-106, -102, -100])
    assert_allclose(np.degrees(RX150.upper[1:4]), [100, 95, 123])
    assert_allclose(RX150.upper[[0, 4]], math.pi - 1e-5)
    assert_allclose(RX150.velocity_limits, math.pi)


def test_tick_limits_agree_with_urdf_limits_within_a_tick():
    for i, name in enumerate(RX150.joint_names[1:4], start=1):
        lo, hi = RX150.position_limit_ticks[name]
        assert abs(units.rad_to_ticks(RX150.lower[i]) - lo) <= 1
        assert abs(units.rad_to_ticks(RX150.upper[i]) - hi) <= 1
    # the sleep pose is inside the servo limits
    for name, q in zip(RX150.joint_names, RX150.sleep):
        lo, hi = RX150.position_limit_ticks[name]
        assert lo <= units.rad_to_ticks(q) <= hi


def test_velocity_limit_register_is_pi_rad_per_s():
    for name, reg in RX150.velocity_limit_register.items():
        assert abs(units.velocity_units_to_rad_s(reg) - math.pi) < 1e-3, name


def test_slist_axes_pass_through_the_urdf_joint_positions():
    F = link_frames(np.zeros(5))
    for i, child in enumerate(["shoulder_link", "upper_arm_link", "forearm_link", "wrist_link",
                               "gripper_link"]):
        w, v = RX150.Slist[:3, i], RX150.Slist[3:, i]
        p = F[LINK_NAMES.index(child), :3, 3]
        assert_allclose(v, -np.cross(w, p), atol=1e-12)


def test_dh_offsets():
    assert math.isclose(PHI, math.atan2(0.15, 0.05))
    assert math.isclose(RX150.dh_table[1].a, math.hypot(0.05, 0.15))
    assert RX150.dh_table[1].theta_offset == -PHI and RX150.dh_table[2].theta_offset == PHI


def test_within_limits_and_names():
    assert RX150.within_limits(RX150.sleep)
    assert not RX150.within_limits([0, 0, 1.7, 0, 0])
    assert RX150.joint_index("elbow") == 2 and RX150.servo_name(4) == "wrist_angle"
    import pytest

    with pytest.raises(KeyError, match="wrist_angle"):
        RX150.joint_index("wrist")


def test_model_arrays_are_read_only():
    import pytest

    with pytest.raises(ValueError):
        RX150.lower[0] = 0.0


def test_gripper_geometry():
    assert math.isclose(RX150.gripper.finger_position(0.0), 0.019494, abs_tol=1e-6)
    assert (RX150.gripper.finger_min, RX150.gripper.finger_max) == (0.015, 0.037)


# ---------------------------------------------------------------- the thesis's DH table


def thesis_fk_in_interbotix_signs(Q):
    """The thesis's 4-joint table evaluated at Interbotix angles (its alpha1 = +90° makes a
    positive q2, q3, q4 lift the arm, the opposite of Interbotix)."""
    f = dh.lambdify_fk(THESIS_DH_TABLE)
    return f(Q[..., :4] * np.array([1, -1, -1, -1]))


def test_thesis_table_puts_the_shoulder_pivot_at_25_cm():
    pivot = dh.lambdify_fk(THESIS_DH_TABLE[:1])(np.zeros(1))[:3, 3]
    real = link_frames(np.zeros(5))[LINK_NAMES.index("upper_arm_link"), :3, 3]
    assert_allclose(pivot, [0, 0, 0.25])
    assert_allclose(real, [0, 0, 0.10457])
    assert math.isclose(pivot[2] - real[2], 0.14543, abs_tol=1e-9)


def test_thesis_table_looks_right_at_home_and_is_wrong_elsewhere():
    # At q = 0 it is within a centimetre of the real gripper centre, which is why it looked fine...
    home_err = np.linalg.norm(thesis_fk_in_interbotix_signs(np.zeros((1, 5)))[0, :3, 3]
                              - fk(RX150.home)[:3, 3])
    assert home_err < 0.01
    # ...but over the workspace it is off by a median of about 13 cm (up to ~24 cm).
    Q = np.random.default_rng(0).uniform(RX150.lower, RX150.upper, size=(5000, 5))
    err = np.linalg.norm(thesis_fk_in_interbotix_signs(Q)[:, :3, 3] - fk(Q)[:, :3, 3], axis=1)
    assert 0.10 < np.median(err) < 0.16
    assert err.max() > 0.2
    # lifting the shoulder 90° shows it plainly: the real arm pivots 14.5 cm lower
    q = np.array([0, -math.pi / 2, 0, 0, 0])
    assert np.linalg.norm(thesis_fk_in_interbotix_signs(q[None])[0, :3, 3] - fk(q)[:3, 3]) > 0.1


def test_a_dh_table_travels_as_plain_data():
    """A lab function may return RX150.dh_table itself: its rows are tuples of floats, which the
    grader's plain-data channel carries (a dataclass row could not cross it)."""
    from rx150lab.check.plain import dumps, loads

    assert loads(dumps(RX150.dh_table)) == [list(row) for row in RX150.dh_table]
    assert RX150.dh_table[1] == (-PHI, 0.0, RX150.dh_table[1].a, 0.0)
    assert_allclose(np.array(RX150.dh_table), np.array([tuple(r) for r in RX150.dh_table]))

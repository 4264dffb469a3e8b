"""Hostile input to the simulator's public API: NaN, inf, huge, wrong type, wrong shape. Each call
either does what it says or raises TypeError / ValueError / KeyError naming the argument, and a
refused call changes nothing. The packet path takes any bytes without raising."""

from __future__ import annotations

import math

import dynamixel_sdk as sdk
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rx150lab.dynamixel import protocol as P
from rx150lab.dynamixel.control_table import BAUD_RATES, XM430_W350
from rx150lab.sim import (
    ManualClock,
    SimArm,
    SimBus,
    SimPortHandler,
    SimServo,
    overlap_on_wire,
    plan_move,
    serve_pty,
    simulated_rx150,
    table_collision,
)
from rx150lab.sim.registers import RegisterFile

HOSTILE = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300]))
NOT_A_NUMBER = st.sampled_from(["1.0", None, [1.0], b"\x01", object(), 1j])


def servo():
    return SimServo("XM430-W350", 1, ManualClock())


def arm():
    return simulated_rx150(clock=ManualClock()).arms[0]


# --- numbers: accepted when they make sense, refused by name otherwise ------------------------


@given(x=HOSTILE)
def test_payload_is_a_finite_mass(x):
    a = arm()
    if math.isfinite(x) and 0 <= x <= 100:
        a.payload_kg = x
        assert a.payload_kg == x
    else:
        with pytest.raises(ValueError, match="payload_kg must be (between 0 and 100|a finite)"):
            a.payload_kg = x
        assert a.payload_kg == 0.0


@given(x=HOSTILE)
def test_a_servo_is_moved_by_hand_to_finite_angles_only(x):
    s = servo()
    before = s.joint_position_rad
    if math.isfinite(x) and abs(x) <= 256 * 2 * math.pi:
        s.move_by_hand(x)
        assert s.joint_position_rad == pytest.approx(x)
    else:
        with pytest.raises(ValueError, match="rad must be"):
            s.move_by_hand(x)
        assert s.joint_position_rad == before


@given(x=HOSTILE)
def test_external_torque_is_finite(x):
    s = servo()
    if math.isfinite(x):
        s.external_torque_nm = x
        assert s.external_torque_nm == x
    else:
        with pytest.raises(ValueError, match="external_torque_nm must be a finite number"):
            s.external_torque_nm = x
        assert s.external_torque_nm == 0.0


@given(x=HOSTILE)
def test_clocks_take_finite_times(x):
    clock = ManualClock()
    if math.isfinite(x) and x >= 0:
        clock.advance(x)
        assert clock.now() == x
    else:
        with pytest.raises(ValueError, match="dt"):
            clock.advance(x)
        assert clock.now() == 0.0


@given(q=st.lists(HOSTILE, min_size=5, max_size=5))
def test_arm_joint_vectors_are_finite(q):
    a = arm()
    before = a.joint_positions()
    if all(math.isfinite(v) for v in q):
        a.gravity_torques(q)  # a finite answer, whatever the angles
        assert np.all(np.isfinite(a.gravity_torques(q)))
        assert a.collides(q) in (True, False)
    else:
        for call in (a.gravity_torques, a.collides, a.move_by_hand, table_collision):
            with pytest.raises(ValueError, match=r"^q\[\d\] = (nan|inf|-inf): q must be 5 joint "
                                                 r"angles in rad, all finite"):
                call(q)
        np.testing.assert_array_equal(a.joint_positions(), before)


@pytest.mark.parametrize("make, match", [
    (lambda: SimServo("XM430-W350", 1, ManualClock(), position_rad=math.nan), "position_rad"),
    (lambda: SimServo("XM430-W350", 1, ManualClock(), position_rad=1e9), "position_rad"),
    (lambda: SimServo("XM430-W350", 253, ManualClock()),
     "servo_id = 253: servo_id must be from 0 to 252"),
    (lambda: SimServo("XM430-W350", -1, ManualClock()),
     "servo_id = -1: servo_id must be from 0 to 252"),
    (lambda: ManualClock(math.inf), "t must be a finite number"),
    (lambda: ManualClock(5.0).set(1.0), "cannot go back"),
    (lambda: simulated_rx150(ids={"waist": 300}),
     r"ids\['waist'\] = 300: ids\['waist'\] must be from 0 to 252"),
    (lambda: simulated_rx150(base_pose=np.diag([1.0, 1.0, -1.0, 1.0])), "rotation"),
    (lambda: simulated_rx150(base_pose=np.full((4, 4), math.nan)),
     r"base_pose\[0, 0\] = nan: base_pose must be .*all finite"),
    (lambda: simulated_rx150(base_pose=[1, 2, 3]), "4x4"),
    (lambda: setattr(arm(), "base_pose", np.diag([2.0, 2.0, 2.0, 1.0])), "rotation"),
    (lambda: SimArm([servo()] * 6), "six different"),
    (lambda: arm().move_by_hand([0.0] * 4), r"shape \(5,\)"),
    (lambda: setattr(servo(), "hard_stops", (1.0, -1.0)), "low < high"),
    (lambda: setattr(servo(), "hard_stops", (0.0, math.inf)), r"hard_stops\[1\]"),
    (lambda: SimBus(ManualClock()).process(b"", 0), "baud_rate must be a positive"),
    (lambda: SimBus(ManualClock()).process([1, 300], 1_000_000), "ints 0-255"),
    (lambda: SimBus(ManualClock()).find(-1), "servo_id = -1: servo_id must be from 0 to 254"),
    (lambda: overlap_on_wire([]), "at least one packet"),
    (lambda: SimPortHandler(simulated_rx150()).inject(drop_replies=-1), "drop_replies"),
    (lambda: servo().step(math.nan), "now must be a finite time"),
    (lambda: arm().update(math.inf), "now must be a finite time"),
    (lambda: servo().error_byte(200), "code = 200: code must be from 0 to 127"),
    (lambda: plan_move(0, 0, 1, 1, 1).states([0.0, math.nan]), "t must be finite"),
])
def test_bad_values_are_refused_by_name(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("make, match", [
    (lambda: SimServo(3.5, 1, ManualClock()), "model must be"),
    (lambda: SimServo("XM430-W350", 1.0, ManualClock()), "servo_id must be a servo ID"),
    (lambda: SimServo("XM430-W350", 1, "now"), "clock must be a clock"),
    (lambda: SimServo("XM430-W350", 1, ManualClock(), reverse_mount="yes"), "reverse_mount"),
    (lambda: servo().register(132), "register name must be a str"),
    (lambda: servo().poke("led", 1.5), "value must be an integer"),
    (lambda: servo().write("116", b"\x00"), "address must be an integer"),
    (lambda: servo().write(116, "abcd"), "data must be bytes"),
    (lambda: servo().read(132, 4.0), "length must be an integer"),
    (lambda: setattr(servo(), "on_eeprom_change", 42), "on_eeprom_change must be a function"),
    (lambda: setattr(arm(), "table", "no"), "table must be True or False"),
    (lambda: setattr(arm(), "collision", "wall"), "collision must be a function"),
    (lambda: SimArm([1, 2, 3, 4, 5, 6]), r"servos\[0\] must be a SimServo"),
    (lambda: SimBus(ManualClock()).add("servo"), "servo must be a SimServo"),
    (lambda: SimBus(ManualClock()).process("ping", 1_000_000), "data must be bytes"),
    (lambda: SimBus(ManualClock()).process(b"", 1e6), "baud_rate must be a baud rate"),
    (lambda: simulated_rx150(ids=[11, 12]), "ids must be a dict"),
    (lambda: simulated_rx150(ids={"waist": "11"}), r"ids\['waist'\] must be a servo ID"),
    (lambda: simulated_rx150(bus="sim"), "bus must be a SimBus"),
    (lambda: SimPortHandler(None), "bus must be a simulated bus"),
    (lambda: SimPortHandler(simulated_rx150(), pace_wire=1), "pace_wire must be True or False"),
    (lambda: serve_pty(None), "bus must be a simulated bus"),
    (lambda: overlap_on_wire(b"\xff\xff"), "packets must be a list of bytes"),
    (lambda: servo().step("later"), "now must be a time in seconds"),
    (lambda: RegisterFile("XM430-W350"), "table must be a ControlTable"),
])
def test_wrong_types_are_refused_by_name(make, match):
    with pytest.raises(TypeError, match=match):
        make()


@pytest.mark.parametrize("make, match", [
    (lambda: servo().register("present_postion"), "present_position"),  # suggests the name
    (lambda: arm().servo("elbw"), "the servos are waist"),
    (lambda: simulated_rx150(ids={"elbw": 13}), "not RX150 servos"),
    (lambda: RegisterFile(XM430_W350).get("goal_postion"), "goal_position"),
])
def test_unknown_names_are_refused_with_the_known_ones(make, match):
    with pytest.raises(KeyError, match=match):
        make()


@given(value=NOT_A_NUMBER)
def test_numbers_must_be_numbers(value):
    with pytest.raises(TypeError):
        arm().payload_kg = value
    with pytest.raises(TypeError):
        ManualClock().advance(value)
    with pytest.raises(TypeError):
        servo().move_by_hand(value)


# --- the packet path takes anything -----------------------------------------------------------


@given(data=st.binary(max_size=300), baud=st.sampled_from(sorted(BAUD_RATES.values())),
       paced=st.booleans())
def test_the_port_never_raises_on_arbitrary_bytes(data, baud, paced):
    clock = ManualClock()
    bus = simulated_rx150(clock=clock)
    port = SimPortHandler(bus, pace_wire=paced)
    port.openPort()
    port.setBaudRate(baud if port.getCFlagBaud(baud) > 0 else 1_000_000)
    assert port.writePort(list(data)) == len(data)
    assert port.writePort(P.HEADER + data) == len(data) + 4
    clock.advance(0.2)
    port.readPort(10_000)
    # and the servos still answer a good packet afterwards
    port.setBaudRate(1_000_000)
    assert sdk.PacketHandler(2.0).ping(port, 1)[1] in (sdk.COMM_SUCCESS, sdk.COMM_RX_TIMEOUT)

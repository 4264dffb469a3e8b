"""Bad input to ServoBus is refused before anything is sent, with a message that names the
argument, the value and the fix; the bus works normally afterwards."""

import math
import re

import numpy as np
import pytest

from rx150lab import units
from rx150lab.dynamixel.bus import ServoBus
from rx150lab.dynamixel.errors import (
    ArgumentError,
    ArgumentTypeError,
    DynamixelError,
    ServoRangeError,
    UnknownRegister,
)
from rx150lab.dynamixel.port import open_port
from rx150lab.model import RX150
from rx150lab.sim import ManualClock, simulated_rx150

NAN, INF = math.nan, math.inf
INT64_MIN = "-9223372036854775808"


class Rig:
    def __init__(self):
        self.sim = simulated_rx150(clock=ManualClock())
        self.port = open_port("sim", bus=self.sim)
        self.bus = ServoBus(self.port)

    def goals(self):
        return [self.sim.find(i)[0].register("goal_position") for i in range(1, 7)]


# (call, exception, what the message must say). Every one is refused by a bus that has not
# talked to any servo yet, and must not have sent a byte.
REFUSED = [
    (lambda b: b.read_positions([1, 1]), ArgumentError,
     r"^ids: \[1, 1\] names servo 1 \(waist\) twice; give each servo once"),
    (lambda b: b.write_positions([1, 1], [0.0, 0.1]), ArgumentError, r"names servo 1 .*twice"),
    (lambda b: b.torque_on([2, "shoulder"]), ArgumentError, r"servo 2 \(shoulder\) twice"),
    (lambda b: b.read_positions([]), ArgumentError, r"^ids: no servos given; give at least one"),
    (lambda b: b.sync_read(range(6, 1), "present_position"), ArgumentError,
     r"range\(6, 1\) counts up from 6 .*reversed\? range\(1, 7\)"),
    (lambda b: b.scan(range(6, 1)), ArgumentError, r"reversed\? range\(1, 7\)"),
    (lambda b: b.read_positions([300]), ArgumentError,
     r"^ids: 300 is not a servo ID; servo IDs are 0-252 \(the rx150 uses 1-6\)"),
    (lambda b: b.read(-1, "id"), ArgumentError, r"^servo_id: -1 is not a servo ID; .*0-252"),
    (lambda b: b.read(254, "id"), ArgumentError, r"^servo_id: 254 is the broadcast ID.*Name the"),
    (lambda b: b.ping(253), ArgumentError, r"253 \(0xFD\) cannot be a servo ID"),
    (lambda b: b.read_positions([1.5]), ArgumentTypeError,
     r"^ids: 1.5 is not a servo ID: IDs are integers; give an ID 0-252 or a joint name"),
    (lambda b: b.read_positions([2.0]), ArgumentTypeError, r"give 2, not 2.0"),
    (lambda b: b.read_positions([True]), ArgumentTypeError, r"True is not a servo ID"),
    (lambda b: b.read_positions("elbw"), ArgumentError,
     r"^ids: 'elbw' is not an rx150 servo. Did you mean 'elbow'\?"),
    (lambda b: b.read_positions({1, 2}), ArgumentTypeError, r"a set has no order"),
    (lambda b: b.read_positions(np.ones((2, 2), int)), ArgumentError, r"shape \(2, 2\)"),
    (lambda b: b.scan("1-6"), ArgumentTypeError,
     r"^ids: '1-6' is a string, not servo IDs; for IDs 1 to 6 pass range\(1, 7\)"),
    (lambda b: b.write_positions(None, [NAN] * 5), ArgumentError,
     r"^servo 1 \(waist\): goal_position = nan: goal_position must be a value in rad, a finite "
     r"number"),
    (lambda b: b.write_positions(None, [0, 0, INF, 0, 0]), ArgumentError,
     r"^servo 3 \(elbow\): goal_position = inf: goal_position must be .*finite"),
    (lambda b: b.write_positions(None, [0.0] * 4), ArgumentError,
     r"^positions: 5 servos \(\[1, 2, 3, 4, 5\]\) but positions has shape \(4,\); give one value "
     r"per servo"),
    (lambda b: b.write_positions("all", np.zeros(5)), ArgumentError,
     r"6 servos \(\[1, 2, 3, 4, 5, 6\]\) but positions has shape \(5,\)"),
    (lambda b: b.write_positions(None, [[0.0] * 5]), ArgumentError, r"shape \(1, 5\)"),
    (lambda b: b.write_positions(None, [0, 0, [1, 2], 0, 0]), ArgumentError,
     r"^positions: .* is not a flat list of numbers"),
    (lambda b: b.write_positions(None, "home"), ArgumentTypeError, r"^positions: 'home' is not"),
    (lambda b: b.sync_write([1, 2], "goal_position", [2048, "x"]), ArgumentTypeError,
     r"are not numbers"),
    (lambda b: b.write(1, "goal_position", NAN), ArgumentError,
     r"^servo 1 \(waist\): goal_position: nan is not an integer register value.*si=True"),
    (lambda b: b.write(1, "goal_position", NAN, si=True), ArgumentError,
     r"goal_position = nan: .*finite"),
    (lambda b: b.write(1, "led", "on"), ArgumentTypeError, r"led: 'on' is not a number"),
    (lambda b: b.write(1, "led", True), ArgumentTypeError, r"is a bool; .*1 for on"),
    (lambda b: b.write(1, "baud_rate", 12345, si=True), ArgumentError,
     r"12345 bps is not an X-series baud rate; choose one of 9600, 57600"),
    (lambda b: b.set_profile(None, NAN), ArgumentError,
     r"^moving_time = nan: moving_time must be a finite number between 0 and 32.737 s"),
    (lambda b: b.set_profile(None, 1.0, INF), ArgumentError,
     r"^accel_time = inf: accel_time must be a finite number between 0 and 0.5 s; at most "
     r"half of moving_time=1 s$"),
    (lambda b: b.set_profile(None, -1.0), ArgumentError,
     r"^moving_time = -1 s: moving_time must be between 0 and 32.737 s$"),
    (lambda b: b.set_profile(None, 1e9), ArgumentError,
     r"^moving_time = 1e\+09 s: moving_time must be between"),
    (lambda b: b.set_profile(None, "2"), ArgumentTypeError,
     r"^moving_time = '2': moving_time must be a number .*, not str$"),
    (lambda b: b.set_velocity_profile(None, NAN), ArgumentError,
     r"^velocity = nan: velocity must be a finite number between 0 and 10000 rad/s$"),
    (lambda b: b.sync_read(None, "present_postion"), UnknownRegister,
     r"no servo register is called 'present_postion'. Did you mean present_position"),
    (lambda b: b.read(1, "goal_postion"), UnknownRegister, r"Did you mean goal_position"),
    (lambda b: b.write(1, "torque", 1), UnknownRegister, r"Did you mean torque_enable"),
    (lambda b: b.read(1, 132), ArgumentTypeError, r"^register: 132 is not a register name"),
    (lambda b: b.sync_read_registers(None, "present_position"), ArgumentTypeError,
     r"give a list of register names"),
    (lambda b: b.scan(timeout_ms=1e9), ArgumentError,
     r"^timeout_ms = 1e\+09 ms: timeout_ms must be between 0.1 and 1000 ms$"),
    (lambda b: b.scan(timeout_ms=NAN), ArgumentError,
     r"^timeout_ms = nan: timeout_ms must be a finite number"),
    (lambda b: b.scan(timeout_ms=-5), ArgumentError,
     r"^timeout_ms = -5 ms: timeout_ms must be between"),
    (lambda b: b.scan(retries=100), ArgumentError, r"^retries = 100: retries must be from 0 to 5$"),
    (lambda b: b.scan(baud_rates=[57600, "1M"]), ArgumentError,
     r"baud_rates: '1M' is not an X-series baud rate"),
    (lambda b: b.scan(baud_rates="fast"), ArgumentTypeError, r"give 'all' or a list"),
    (lambda b: b.scan(progress=5), ArgumentTypeError, r"progress: 5 is not callable"),
    (lambda b: b.reboot(1, timeout=1e9), ArgumentError,
     r"^timeout = 1e\+09 s: timeout must be between"),
    (lambda b: b.read_block(1, 700, 4), ArgumentError,
     r"^address = 700: address must be from 0 to 661$"),
    (lambda b: b.read_block(1, 0, 10_000), ArgumentError,
     r"^length = 10000: length must be from 1 to"),
    (lambda b: b.bulk_read([(1, "id"), (1, "led")]), ArgumentError,
     r"servo 1 \(waist\) appears twice"),
    (lambda b: b.bulk_read([(1, "id", 2)]), ArgumentTypeError, r"is not a \(servo ID, register"),
    (lambda b: b.set_id(1, 300), ArgumentError, r"^new_id: 300 is not a servo ID"),
    (lambda b: b.set_id(1, "7"), ArgumentError, r"new_id: '7'; give the new ID as a number"),
    (lambda b: b.set_baud(1, 12345), ArgumentError, r"12345 bps is not an X-series baud rate"),
    (lambda b: b.factory_reset(1, keep="all"), ArgumentError, r"keep: 'all'; give one of"),
    (lambda b: b.set_operating_mode(1, "positon"), ArgumentError,
     r"mode: 'positon' is not an operating mode"),
    (lambda b: b.set_profile_type(1, "timed"), ArgumentError, r"profile_type: 'timed'; give"),
    (lambda b: b.reconnect(42), ArgumentTypeError, r"port: 42 is neither a device name"),
]


@pytest.mark.parametrize("call,error,message", REFUSED)
def test_bad_input_is_refused_before_anything_is_sent(call, error, message):
    rig = Rig()
    with pytest.raises(error, match=message) as err:
        call(rig.bus)
    assert isinstance(err.value, DynamixelError)
    assert INT64_MIN not in str(err.value)
    assert rig.port.tx_bytes == 0, "a refused call must not send anything"
    assert not rig.port.is_using
    assert np.allclose(rig.bus.read_positions(), RX150.sleep, atol=units.RAD_PER_TICK)


@pytest.mark.parametrize("value", [1e300, -1e300, 1e20, 40.0])
def test_huge_positions_are_range_errors_in_the_units_given(value):
    rig = Rig()
    goals = rig.goals()
    with pytest.raises(ServoRangeError, match=rf"servo 1 \(waist\): {re.escape(repr(value))} rad "
                                              r"is outside goal_position's allowed range "
                                              r"-3.142..3.14 rad \(0..4095 tick, narrowed by"):
        rig.bus.write_positions(None, [value, 0, 0, 0, 0])
    assert rig.goals() == goals


def test_constructor_arguments_are_checked():
    with pytest.raises(ArgumentError, match=r"^retries = -1: retries must be from 0 to 10$"):
        ServoBus("sim", retries=-1)
    with pytest.raises(ArgumentTypeError,
                       match=r"^retries = 2.5: retries must be an integer from 0 to 10, not "
                             r"float$"):
        ServoBus("sim", retries=2.5)
    with pytest.raises(ArgumentError, match=r"baud_rate: .* 12345 bps; choose one of"):
        ServoBus("sim", baud_rate=12345)
    with pytest.raises(ArgumentTypeError, match=r"port: 3 is neither a port name"):
        ServoBus(3)
    with pytest.raises(ArgumentTypeError, match=r"name: 3 is not a port name"):
        open_port(3)


def test_argument_errors_are_also_value_and_type_errors():
    rig = Rig()
    with pytest.raises(ValueError):
        rig.bus.read_positions([1, 1])
    with pytest.raises(TypeError):
        rig.bus.scan("1-6")

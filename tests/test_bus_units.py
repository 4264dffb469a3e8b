"""Register units <-> SI: the one table follows the control tables' unit strings, every register's
conversion round-trips, the values agree with independent arithmetic, and the named readings
are SI by default."""

import math

import numpy as np
import pytest

from rx150lab import units
from rx150lab.dynamixel.bus import ServoBus
from rx150lab.dynamixel.control_table import XL430_W250, XM430_W350
from rx150lab.dynamixel.errors import ArgumentError, ArgumentTypeError
from rx150lab.dynamixel.port import open_port
from rx150lab.dynamixel.register_units import (
    NO_SI_UNIT,
    REGISTER_UNITS,
    conversion,
    register_to_si,
    si_to_register,
    si_unit,
)
from rx150lab.kinematics import fk
from rx150lab.model import RX150
from rx150lab.sim import ManualClock, simulated_rx150

TABLES = [XM430_W350, XL430_W250]


def test_every_unit_string_of_the_control_tables_has_a_conversion_and_every_entry_is_used():
    used = set()
    for table in TABLES:
        for reg in table:
            for part in reg.unit.split(" or "):
                assert part in REGISTER_UNITS or part in NO_SI_UNIT, (reg.name, part)
                used.add(part)
    assert set(REGISTER_UNITS) <= used, set(REGISTER_UNITS) - used


# Independent arithmetic from the e-manual's units (not through rx150lab.units).
EXPECTED = [
    ("present_position", 3072, False, math.pi / 2, "rad"),
    ("goal_position", 0, False, -math.pi, "rad"),
    ("homing_offset", 1024, False, math.pi / 2, "rad"),          # an offset: no 2048
    ("velocity_limit", 131, False, 131 * 0.229 * 2 * math.pi / 60, "rad/s"),
    ("profile_velocity", 131, False, 131 * 0.229 * 2 * math.pi / 60, "rad/s"),
    ("profile_velocity", 2000, True, 2.0, "s"),
    ("profile_acceleration", 15, False, 15 * 214.577 * 2 * math.pi / 3600, "rad/s²"),
    ("profile_acceleration", 300, True, 0.3, "s"),
    ("present_current", -100, False, -0.269, "A"),
    ("goal_pwm", 885, False, 1.0, "fraction"),
    ("present_load", -1000, False, -1.0, "fraction"),
    ("present_input_voltage", 120, False, 12.0, "V"),
    ("present_temperature", 45, False, 45.0, "°C"),
    ("return_delay_time", 250, False, 500e-6, "s"),
    ("bus_watchdog", 2, False, 0.04, "s"),
    ("realtime_tick", 1500, False, 1.5, "s"),
    ("baud_rate", 3, False, 1_000_000, "bps"),
    ("operating_mode", 3, False, 3, ""),
]


@pytest.mark.parametrize("name,raw,time_based,si,unit", EXPECTED)
def test_si_values_match_the_emanual_units(name, raw, time_based, si, unit):
    assert register_to_si(name, raw, time_based=time_based) == pytest.approx(si, rel=1e-12)
    assert si_unit(name, time_based=time_based) == unit
    assert si_to_register(name, si, time_based=time_based) == raw


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.model_name)
@pytest.mark.parametrize("time_based", [False, True])
def test_si_conversion_round_trips_every_register_and_value(table, time_based):
    rng = np.random.default_rng(1)
    for reg in table:
        # read-only registers have no write range: a span their size and sign allow
        lo = reg.min if reg.min is not None else (-100 if reg.signed else 0)
        hi = reg.max if reg.max is not None else 100
        values = range(8) if reg.name == "baud_rate" else [lo, hi, *rng.integers(lo, hi + 1, 20)]
        c = conversion(reg, time_based=time_based)
        for v in values:
            si = register_to_si(reg, int(v), time_based=time_based)
            assert si_to_register(reg, si, time_based=time_based) == v, (reg.name, v)
        if c is not None and c.si_unit != "bps":   # arrays convert element by element
            arr = np.array(values[:5])
            assert np.array_equal(c.from_si(c.to_si(arr)), arr)


def test_si_to_register_refuses_what_no_register_holds():
    with pytest.raises(ArgumentError, match=r"^goal_position = nan: goal_position must be a "
                                            r"value in rad, a finite number$"):
        si_to_register("goal_position", math.nan)
    with pytest.raises(ArgumentError, match=r"^profile_velocity = inf: .*finite"):
        si_to_register("profile_velocity", math.inf, time_based=True)
    with pytest.raises(ArgumentError, match=r"1e\+30 rad is far outside any value"):
        si_to_register("goal_position", 1e30)
    with pytest.raises(ArgumentTypeError, match=r"^goal_position = '0.5': goal_position must be "
                                                r"a value in rad, not str$"):
        si_to_register("goal_position", "0.5")
    with pytest.raises(ArgumentError, match=r"12345 bps is not an X-series baud rate"):
        si_to_register("baud_rate", 12345)
    with pytest.raises(ArgumentError, match=r"no servo register is called 'goal_postion'. Did "
                                            r"you mean goal_position"):
        register_to_si("goal_postion", 1)


@pytest.fixture
def bus():
    clock = ManualClock()
    sim = simulated_rx150(clock=clock)
    b = ServoBus(open_port("sim", bus=sim))
    b.sim, b.clock = sim, clock
    return b


def test_the_default_ids_are_the_arm_joints_so_fk_takes_the_reading(bus):
    q = bus.read_positions()
    assert q.shape == (5,)
    assert np.allclose(fk(q), fk(RX150.sleep), atol=1e-3)
    assert bus.read_positions("all").shape == (6,)
    assert bus.read_positions("gripper").shape == (1,)
    bus.torque_on()
    assert [s.torque_enabled for s in bus.sim.servos] == [True] * 5 + [False]
    assert bus.torque_enabled().tolist() == [True] * 5
    bus.write_positions(None, RX150.home)
    assert [bus.sim.find(i)[0].register("goal_position") for i in range(1, 6)] == [2048] * 5
    bus.torque_off("all")
    assert not any(s.torque_enabled for s in bus.sim.servos)


def test_the_named_readings_are_si_unless_asked(bus):
    s1, s4 = bus.sim.find(1)[0], bus.sim.find(4)[0]
    assert bus.read_positions(si=False).tolist() == units.rad_to_ticks(
        bus.read_positions()).tolist()
    assert bus.read_voltage(1) == pytest.approx(s1.register("present_input_voltage") * 0.1)
    assert bus.read_voltage(1, si=False) == s1.register("present_input_voltage")
    assert bus.read_temperature(1) == s1.register("present_temperature")
    assert bus.read_current(1) == pytest.approx(s1.register("present_current") * 2.69e-3)
    assert bus.read_load(4) == pytest.approx(s4.register("present_load") / 1000)
    # a moving joint: rad/s, the velocity register's 0.229 rev/min converted
    bus.set_profile_type(1, "velocity")
    bus.torque_on(1)
    bus.write(1, "goal_velocity", 0)
    bus.write(1, "goal_position", 1.0, si=True)
    bus.clock.advance(0.3)
    raw = bus.read_velocities([1], si=False)[0]
    assert raw != 0
    assert bus.read_velocities([1])[0] == pytest.approx(raw * 0.229 * 2 * math.pi / 60)
    # read / sync_read by register name stay raw unless si=True
    assert bus.read(1, "present_input_voltage") == s1.register("present_input_voltage")
    assert bus.sync_read([1], "present_position", si=True)[0] == pytest.approx(
        bus.read_positions([1])[0])


def test_si_writes_are_checked_in_the_units_given(bus):
    bus.write(2, "goal_position", -1.8, si=True)
    assert bus.sim.find(2)[0].register("goal_position") == units.rad_to_ticks(-1.8)
    with pytest.raises(Exception, match=r"servo 2 \(shoulder\): -3.0 rad is outside "
                                        r"goal_position's allowed range -1.852..1.744 rad "
                                        r"\(841..3185 tick"):
        bus.write(2, "goal_position", -3.0, si=True)

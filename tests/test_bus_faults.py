"""Faults a student meets on a real bus reach them as the right exception, naming the servo, the
register and the fix: lost, corrupted and truncated replies (injected at the simulated port),
absent IDs, the wrong baud rate, two arms with the same IDs, overload, the bus watchdog, a port
another user is in the middle of."""

import numpy as np
import pytest

from rx150lab.dynamixel.bus import ServoBus
from rx150lab.dynamixel.errors import (
    PortBusy,
    ServoCommunicationError,
    ServoHardwareError,
    ServoNotResponding,
    ServoRangeError,
)
from rx150lab.dynamixel.port import open_port
from rx150lab.sim import ManualClock, simulated_rx150

ARM = [1, 2, 3, 4, 5]


def make(retries=2, **sim_kwargs):
    clock = ManualClock()
    sim = simulated_rx150(clock=clock, **sim_kwargs)
    port = open_port("sim", bus=sim)
    return ServoBus(port, retries=retries), sim, clock


def test_a_lost_or_corrupted_reply_is_retried():
    bus, sim, _ = make()
    bus.ping(3)
    bus.port.inject(drop_replies=1)
    assert bus.read(3, "model_number") == 1020
    bus.port.inject(corrupt_replies=2)
    assert bus.read(3, "present_position") == sim.find(3)[0].register("present_position")
    bus.port.inject(truncate_replies=1)
    assert bus.sync_read(ARM, "model_number").tolist() == [1020] * 3 + [1060] * 2
    assert bus.port.pending_faults == {"drop": 0, "corrupt": 0, "truncate": 0}


def test_replies_lost_on_every_retry_name_servo_register_and_fix():
    bus, _, _ = make(retries=2)
    bus.ping(3)
    bus.port.inject(drop_replies=3)
    with pytest.raises(ServoNotResponding) as err:
        bus.read(3, "present_position")
    msg = str(err.value)
    assert err.value.servo_id == 3 and err.value.register == "present_position"
    assert "servo 3 (elbow) did not answer to a request for present_position on sim" in msg
    assert "12 V power" in msg and "rx150lab scan" in msg


@pytest.mark.parametrize("fault", ["corrupt_replies", "truncate_replies"])
def test_replies_corrupted_on_every_retry_suggest_duplicate_ids(fault):
    bus, _, _ = make(retries=1)
    bus.ping(2)
    bus.port.inject(**{fault: 2})
    with pytest.raises(ServoCommunicationError, match=r"servo 2 \(shoulder\) to goal_position.*"
                                                      r"two servos share ID 2"):
        bus.read(2, "goal_position")


def test_an_absent_id_is_not_responding():
    bus, _, _ = make(retries=0)
    with pytest.raises(ServoNotResponding, match=r"^servo 9 did not answer on sim at 1 Mbps"):
        bus.read(9, "present_position")


def test_the_wrong_baud_rate_gets_no_answer_and_says_so():
    sim = simulated_rx150(clock=ManualClock())
    bus = ServoBus(open_port("sim", 57_600, bus=sim), baud_rate=57_600, retries=0)
    with pytest.raises(ServoNotResponding, match=r"servo 1 \(waist\).*at 57600 bps") as err:
        bus.ping(1)
    assert err.value.baud_rate == 57_600
    assert [(h.servo_id, h.baud_rate) for h in bus.scan(range(4), [1_000_000])] == \
        [(1, 1_000_000), (2, 1_000_000), (3, 1_000_000)]


def test_a_servo_that_drops_off_mid_sync_read_is_named():
    bus, sim, _ = make(retries=1)
    bus.sync_read(ARM, "present_position")                  # models are known now
    sim.find(3)[0].poke("baud_rate", 1)                     # the elbow now hears garbage
    with pytest.raises(ServoNotResponding, match=r"servo 3 \(elbow\).*present_position"):
        bus.sync_read(ARM, "present_position")
    # A fast reply cannot say who is missing; ServoBus asks with a plain Sync Read to find out.
    with pytest.raises(ServoNotResponding, match=r"servo 3 \(elbow\)"):
        bus.sync_read(ARM, "present_position", fast=True)


def _two_arms():
    """Two RX150s on one bus with the factory IDs; the second one's joints moved by hand, so
    their replies differ from the first arm's."""
    bus, sim, clock = make(retries=1)
    simulated_rx150(bus=sim)
    sim.arms[1].move_by_hand([0.5, -1.0, 1.0, 0.3, 0.7])
    return bus, sim


def test_two_arms_with_the_same_ids_garble_and_the_user_is_told_to_re_id():
    bus, sim = _two_arms()
    with pytest.raises(ServoCommunicationError, match=r"two servos share ID 1.*rx150lab set-id"):
        bus.ping(1)
        bus.read(1, "present_position")
    hits = {h.servo_id: h for h in bus.scan(range(8))}
    assert set(hits) == {1, 2, 3, 4, 5, 6}
    garbled = [i for i, h in hits.items() if h.garbled]
    assert garbled, "identical servos' replies garble only where they differ, but some must"
    assert "two servos probably share ID" in hits[garbled[0]].describe()


def test_set_id_refuses_to_re_id_a_shared_id():
    bus, sim = _two_arms()
    with pytest.raises(ServoCommunicationError, match="two servos share ID 1"):
        bus.set_id(1, 11)
    assert sorted(s.servo_id for s in sim.servos) == [1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6]


def _trip_the_waist(bus, sim, clock):
    """Drive the waist into an obstacle until the servo reports Overload."""
    sim.arms[0].collision = lambda q: q[0] > 0.2
    bus.set_profile(1, moving_time=0.5, accel_time=0.1)
    bus.torque_on(1)
    bus.write(1, "goal_position", 1.0, si=True)
    for _ in range(40):
        clock.advance(0.1)
        if sim.find(1)[0].hardware_error_status:
            return
    raise AssertionError("the simulated waist never overloaded")


def test_overload_is_a_hardware_error_naming_the_fix_until_reboot():
    bus, sim, clock = make()
    _trip_the_waist(bus, sim, clock)
    with pytest.raises(ServoHardwareError) as err:
        bus.read(1, "present_position")
    assert err.value.servo_id == 1 and err.value.bits == 0x20
    msg = str(err.value)
    assert msg.startswith("servo 1 (waist) reports Overload (Hardware Error Status bit 5)")
    assert "Clear the obstruction" in msg
    assert "Then reboot it: `bus.reboot(1)` or `rx150lab reboot 1`" in msg
    assert "arm.reboot" not in msg                 # what works today, not what may come
    with pytest.raises(ServoHardwareError, match="Overload"):
        bus.sync_read(ARM, "present_position")
    with pytest.raises(ServoHardwareError, match="Overload"):
        bus.torque_on(1)
    # Inspecting and recovering still work on a tripped servo.
    assert bus.hardware_errors(1) == ["Overload"]
    assert any(h.alert for h in bus.scan([1]))
    bus.torque_off(1)
    sim.arms[0].collision = None
    bus.reboot(1)
    assert bus.hardware_errors(1) == []
    bus.torque_on(1)
    assert bus.read(1, "torque_enable") == 1


def test_the_named_readings_read_a_tripped_servo_with_check_alert_false():
    bus, sim, clock = make()
    _trip_the_waist(bus, sim, clock)
    readers = [lambda **k: bus.read_positions([1], **k), lambda **k: bus.read_velocities([1], **k),
               lambda **k: bus.read_voltage(1, **k), lambda **k: bus.read_current(1, **k),
               lambda **k: bus.read_temperature(1, **k)]
    for read in readers:
        with pytest.raises(ServoHardwareError, match="Overload"):
            read()
        assert np.all(np.isfinite(read(check_alert=False)))   # what a tripped servo reports
    servo = sim.find(1)[0]
    assert bus.read_temperature(1, check_alert=False) == servo.register("present_temperature")
    assert bus.read_positions([1], check_alert=False, si=False)[0] == \
        servo.register("present_position")


def test_a_goal_beyond_a_limit_is_a_value_error_naming_the_servo():
    bus, _, _ = make()
    with pytest.raises(ValueError, match=r"servo 2 \(shoulder\): .* outside goal_position") as err:
        bus.write(2, "goal_position", -3.0, si=True)
    assert isinstance(err.value, ServoRangeError) and err.value.servo_id == 2


def test_a_tripped_bus_watchdog_blocks_goal_writes_and_says_how_to_clear_it():
    bus, sim, clock = make()
    bus.torque_on(1)
    bus.write(1, "bus_watchdog", 2)                      # 40 ms
    clock.advance(0.2)
    assert bus.read(1, "bus_watchdog") == -1
    with pytest.raises(ServoRangeError, match=r"servo 1 \(waist\) refused goal_position = 2100 "
                                              r"\(Data Range Error 0x04\) because its Bus "
                                              r"Watchdog has tripped.*not because of the value.*"
                                              r"bus.write\(1, \"bus_watchdog\", 0\)"):
        bus.write(1, "goal_position", 2100)
    bus.write(1, "bus_watchdog", 0)
    bus.write(1, "goal_position", 2100)


def test_a_port_another_user_is_mid_transaction_on_is_busy():
    bus, _, _ = make()
    bus.ping(1)
    bus.port.is_using = True                            # e.g. another thread between tx and rx
    with pytest.raises(PortBusy, match="another transaction.*one ServoBus per port"):
        bus.read(1, "present_position")
    bus.port.is_using = False
    assert bus.read(1, "id") == 1


def test_sync_write_after_faults_still_lands_everywhere():
    bus, sim, _ = make()
    bus.port.inject(drop_replies=1, corrupt_replies=1)
    q = np.array([0.1, -0.2, 0.3, 0.1, 0.0])
    bus.write_positions(ARM, q)                          # pings (retried), then one Sync Write
    assert np.allclose(bus.sync_read(ARM, "goal_position", si=True), q, atol=1e-3)


def test_a_scan_pings_a_silent_id_again_so_a_dropped_reply_does_not_hide_a_servo():
    bus, _, _ = make(retries=0)
    arm = [1, 2, 3, 4, 5, 6]
    bus.port.inject(drop_replies=1)                      # servo 1's first reply is lost
    assert [h.servo_id for h in bus.scan(arm)] == arm   # the default: one more ping
    bus.port.inject(drop_replies=1)
    assert [h.servo_id for h in bus.scan(arm, retries=0)] == arm[1:]   # what it used to miss
    bus.port.inject(drop_replies=2)
    assert [h.servo_id for h in bus.scan(arm, retries=2, timeout_ms=2)] == arm
    bus.port.inject(drop_replies=3)                      # bounded: three lost replies in a row
    assert [h.servo_id for h in bus.scan(arm, retries=2, timeout_ms=2)] == arm[1:]
    assert bus.port.pending_faults["drop"] == 0


def test_a_silent_id_costs_exactly_one_plus_retries_pings():
    bus, _, _ = make()
    sent = []
    write = bus.port.writePort
    bus.port.writePort = lambda packet: (sent.append(bytes(packet)), write(packet))[1]
    assert bus.scan([7, 8], retries=2, timeout_ms=1) == []
    assert [p[4] for p in sent] == [7, 7, 7, 8, 8, 8]


def test_a_scan_reports_an_id_whose_replies_stay_garbled():
    bus, _, _ = make()
    bus.port.inject(corrupt_replies=2)
    hits = bus.scan([1, 2], retries=1)
    assert [(h.servo_id, h.garbled) for h in hits] == [(1, True), (2, False)]
    assert "two servos probably share ID 1" in hits[0].describe()


def test_an_operating_mode_the_model_lacks_is_named_when_the_servo_refuses_it():
    bus, _, _ = make()
    with pytest.raises(ServoRangeError, match=r"^servo 4 \(wrist_angle\) refused operating_mode "
                                              r"= 0 \(Data Range Error 0x04\): the XL430-W250 "
                                              r"has no operating mode 0; its modes are velocity "
                                              r"\(1\), position \(3\)"):
        bus.write(4, "operating_mode", 0)          # raw: the servo's own check answers

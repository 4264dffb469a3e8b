"""The bus survives its port: any exception releases it, a port that vanishes mid-transaction (the
pty simulator killed, a U2D2 unplugged) is PortDisappeared with what to do, and the bus works
again once the port is back, by itself on the next call or with reconnect().

The pty tests use real time (a relay thread and a serial device): their waits are generous
deadlines, not timings."""

from __future__ import annotations

import errno
import os
import select
import signal
import subprocess
import sys
import termios
import threading
import time

import numpy as np
import pytest

from rx150lab import units
from rx150lab.dynamixel.bus import ServoBus
from rx150lab.dynamixel.errors import (
    PortDisappeared,
    PortError,
    PortNotFound,
    ServoCommunicationError,
    ServoNotResponding,
)
from rx150lab.dynamixel.port import open_port
from rx150lab.model import RX150
from rx150lab.sim import ManualClock, serve_pty, simulated_rx150

TICK = units.RAD_PER_TICK
DEADLINE_S = 30.0   # for things that take milliseconds: only a hang fails


def _moved_arm(q):
    sim = simulated_rx150(clock=ManualClock())
    sim.arms[0].move_by_hand(q)
    return sim


def settle(bus) -> np.ndarray:
    """The arm's joints, once the relay answers: on a loaded machine a relay thread or process
    can be starved past the SDK's timeout now and then, which is not what these tests are about."""
    deadline = time.monotonic() + DEADLINE_S
    while True:
        try:
            return bus.read_positions()
        except (ServoNotResponding, ServoCommunicationError):
            if time.monotonic() > deadline:
                raise


class Reader(threading.Thread):
    """Sync-reads the arm's joints in a loop until the bus raises something other than a late
    reply (see ``settle``); keeps the exception."""

    def __init__(self, bus):
        super().__init__(daemon=True)
        self.bus, self.count, self.error = bus, 0, None

    def run(self):
        try:
            while True:
                try:
                    self.bus.read_positions()
                    self.count += 1
                except (ServoNotResponding, ServoCommunicationError):
                    continue
        except BaseException as exc:  # noqa: BLE001 - the test inspects it
            self.error = exc

    def wait_for_reads(self, n: int) -> None:
        deadline = time.monotonic() + DEADLINE_S
        while self.count < n and self.is_alive() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert self.count >= n, f"only {self.count} reads ({self.error!r})"


def _kill_mid_loop(bus, server) -> BaseException:
    reader = Reader(bus)
    reader.start()
    reader.wait_for_reads(20)
    server.close()                          # the simulator goes away between two bytes
    reader.join(DEADLINE_S)
    assert not reader.is_alive(), "the bus hung after its port disappeared"
    return reader.error


def test_killing_the_pty_simulator_mid_sync_read_then_reconnecting_to_its_new_path():
    q1 = [0.3, -1.2, 1.0, 0.4, -0.5]
    server = serve_pty(_moved_arm(q1))
    bus = ServoBus(server.path)
    try:
        err = _kill_mid_loop(bus, server)
        assert isinstance(err, PortDisappeared), repr(err)
        msg = str(err)
        assert msg.startswith(f"the port {server.path} disappeared: was the U2D2 unplugged?")
        assert "pseudo-terminal" in msg and "simulator" in msg and "`rx150lab sim`" in msg
        assert "bus.reconnect(" in msg
        assert not bus.port.is_using
        q2 = [-0.4, -0.9, 0.8, 0.1, 0.6]
        with serve_pty(_moved_arm(q2)) as again:
            bus.reconnect(again.path)
            assert bus.port_name == again.path
            assert np.allclose(settle(bus), q2, atol=TICK)   # the new arm, nothing cached
            bus.write_positions(None, q2)
    finally:
        bus.close()
        server.close()


def test_a_port_that_comes_back_under_its_name_is_reopened_by_the_next_call(tmp_path):
    # A fixed device name, as Interbotix's udev rule gives the U2D2 (/dev/ttyDXL): here a
    # symlink that we point at whichever pty serves the arm.
    link = tmp_path / "ttyDXL"
    server = serve_pty(_moved_arm(RX150.home))
    link.symlink_to(server.path)
    bus = ServoBus(str(link))
    try:
        err = _kill_mid_loop(bus, server)
        assert isinstance(err, PortDisappeared)
        assert str(err).startswith(f"the port {link} disappeared: was the U2D2 unplugged?")
        assert "reopens" in str(err)
        link.unlink()
        with pytest.raises(PortNotFound, match=rf"the port {link} disappeared .* could not be "
                                               r"opened again yet: there is no serial port"):
            bus.read_positions()
        assert not bus.port.is_using
        q = [0.2, -0.6, 0.5, 0.0, 0.1]
        with serve_pty(_moved_arm(q)) as again:
            link.symlink_to(again.path)
            assert np.allclose(settle(bus), q, atol=TICK)   # no reconnect() needed
    finally:
        bus.close()
        server.close()


@pytest.mark.slow
def test_killing_the_rx150lab_sim_process_mid_session(tmp_path):
    """The command a student runs: `rx150lab sim` in another terminal, killed with SIGKILL."""
    def start():
        proc = subprocess.Popen([sys.executable, "-m", "rx150lab.cli", "sim"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ready, _, _ = select.select([proc.stdout], [], [], 60)
        assert ready, "rx150lab sim printed no path"
        return proc, proc.stdout.readline().strip()

    proc, path = start()
    bus = ServoBus(path)
    try:
        assert np.allclose(settle(bus), RX150.sleep, atol=TICK)
        reader = Reader(bus)
        reader.start()
        reader.wait_for_reads(10)
        proc.send_signal(signal.SIGKILL)
        proc.wait(DEADLINE_S)
        reader.join(DEADLINE_S)
        assert isinstance(reader.error, PortDisappeared), repr(reader.error)
        assert "the simulator serving it (`rx150lab sim`) stopped" in str(reader.error)
        proc2, path2 = start()
        try:
            bus.reconnect(path2)
            assert np.allclose(settle(bus), RX150.sleep, atol=TICK)
        finally:
            proc2.kill()
            proc2.wait(DEADLINE_S)
    finally:
        bus.close()
        proc.kill()
        proc.wait(DEADLINE_S)


# -- any exception releases the port (the simulated port, no real time) --


def _sim_bus(retries=2):
    sim = simulated_rx150(clock=ManualClock())
    return ServoBus(open_port("sim", bus=sim), retries=retries), sim


@pytest.mark.parametrize("exc", [RuntimeError("a bug"), TypeError("bad operand"),
                                 KeyboardInterrupt()], ids=lambda e: type(e).__name__)
def test_any_exception_inside_a_transaction_releases_the_port(exc):
    bus, _ = _sim_bus()
    bus.read_positions()
    real = bus.port.readPort

    def failing(length):
        bus.port.readPort = real
        raise exc

    bus.port.readPort = failing                    # fails after the request went out
    with pytest.raises(type(exc)):
        bus.read_positions()
    assert not bus.port.is_using
    assert np.allclose(bus.read_positions(), RX150.sleep, atol=TICK)
    assert bus.read(1, "id") == 1


@pytest.mark.parametrize("exc", [OSError(errno.EIO, "Input/output error"),
                                 termios.error(errno.EIO, "Input/output error")],
                         ids=lambda e: type(e).__name__)
def test_an_os_error_mid_transaction_is_port_disappeared_and_the_next_call_reopens(exc):
    bus, sim = _sim_bus()
    bus.read_positions()
    real = bus.port.clearPort

    def vanish():
        bus.port.clearPort = real
        raise exc

    bus.port.clearPort = vanish
    with pytest.raises(PortDisappeared, match=r"^the port sim disappeared: was the U2D2 "
                                              r"unplugged\? Plug it back in: the bus reopens sim "
                                              r"on its next call") as err:
        bus.write_positions(None, RX150.home)
    assert type(exc).__name__ in str(err.value)
    assert not bus.port.is_using and not bus.port.is_open   # our end is closed: the name is free
    bus.write_positions(None, RX150.home)                   # reopened by itself
    assert [sim.find(i)[0].register("goal_position") for i in range(1, 6)] == [2048] * 5


def test_a_closed_bus_says_so_and_reconnect_reopens_it():
    bus, _ = _sim_bus()
    bus.close()
    bus.close()                                             # twice is fine
    with pytest.raises(PortError, match=r"this ServoBus closed its port sim: call "
                                        r"`bus.reconnect\(\)`"):
        bus.ping(1)
    bus.reconnect()
    assert bus.ping(1).model_name == "XM430-W350"


def test_a_port_handler_nobody_opened_is_refused_saying_how_to_open_it():
    import dynamixel_sdk as sdk

    never_opened = sdk.PortHandler("/dev/ttyUSB9")
    with pytest.raises(PortError, match=r"^port: the PortHandler for /dev/ttyUSB9 is not open; "
                                        r"call port\.openPort\(\) first, or give the device "
                                        r"name, ServoBus\('/dev/ttyUSB9'\), and the bus opens it$"):
        ServoBus(never_opened)
    closed = open_port("sim", bus=simulated_rx150(clock=ManualClock()))
    closed.closePort()
    with pytest.raises(PortError, match=r"^port: the PortHandler for sim is not open; call "
                                        r"port\.openPort\(\) first$"):
        ServoBus(closed)
    bus, _ = _sim_bus()
    with pytest.raises(PortError, match="not open"):
        bus.reconnect(never_opened)
    assert bus.ping(1).model_name == "XM430-W350"           # the bus kept its own port
    closed.openPort()
    assert ServoBus(closed).ping(1).model_name == "XM430-W350"


def test_reconnect_to_another_port_object_keeps_the_baud_rate_and_forgets_the_servos():
    bus, _ = _sim_bus()
    bus.read(2, "max_position_limit")
    other = simulated_rx150(clock=ManualClock())
    other.find(2)[0].poke("max_position_limit", 2100)
    port = open_port("sim", 57_600, bus=other)
    bus.reconnect(port)
    assert port.getBaudRate() == 1_000_000
    with pytest.raises(Exception, match=r"841\.\.2100"):     # the new servo's limit, not cached
        bus.write(2, "goal_position", 3000)


def test_a_lost_port_during_a_scan_at_another_baud_rate_reopens_at_the_bus_rate():
    bus, _ = _sim_bus(retries=0)
    real = bus.port.writePort
    calls = {"n": 0}

    def write(packet):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(errno.ENODEV, "No such device")
        return real(packet)

    bus.port.writePort = write
    with pytest.raises(PortDisappeared):
        bus.scan([1, 2, 3], [57_600], timeout_ms=1)
    bus.port.writePort = real
    assert bus.ping(1).model_name == "XM430-W350"           # 1 Mbps again: the servos answer
    assert bus.baud_rate == 1_000_000


def _fds_on(path: str) -> int:
    n = 0
    for fd in os.listdir("/proc/self/fd"):
        try:
            n += os.readlink(f"/proc/self/fd/{fd}").removesuffix(" (deleted)") == path
        except OSError:
            pass
    return n


def test_the_bus_lets_go_of_a_vanished_device():
    # Holding the dead device open would keep its name taken: a re-plugged U2D2 would come back
    # as /dev/ttyUSB1 instead of /dev/ttyUSB0.
    server = serve_pty(simulated_rx150(clock=ManualClock()))
    bus = ServoBus(server.path)
    assert _fds_on(server.path) >= 2                       # the server's slave end and ours
    err = _kill_mid_loop(bus, server)
    assert isinstance(err, PortDisappeared)
    assert _fds_on(server.path) == 0
    bus.close()

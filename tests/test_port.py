"""The real-port path of ``open_port``: the stock PortHandler on a serial device, and the errors a
student can act on (not found, permission denied, busy). The simulated port: test_sim_port.py."""

from __future__ import annotations

import errno
import fcntl
import os
import termios

import dynamixel_sdk as sdk
import pytest
import serial
import serial.tools.list_ports  # noqa: F401  (imported before any fork below)

from rx150lab.dynamixel import port as port_module
from rx150lab.dynamixel.errors import PortBusy, PortError, PortNotFound, PortPermissionDenied
from rx150lab.dynamixel.port import open_port

# ---------------------------------------------------------------- the real port path


def test_nonexistent_port_is_not_found():
    with pytest.raises(PortNotFound) as err:
        open_port("/dev/ttyUSB-rx150lab-missing")
    text = str(err.value)
    assert "/dev/ttyUSB-rx150lab-missing" in text and "open_port('sim')" in text
    assert "Serial ports on this computer" in text or "No serial ports were found" in text


def test_not_found_lists_the_ports_that_exist(monkeypatch):
    monkeypatch.setattr(port_module, "available_serial_ports", lambda: ["/dev/ttyUSB0", "COM5"])
    with pytest.raises(PortNotFound, match="/dev/ttyUSB0, COM5"):
        open_port("/dev/ttyUSB9")


def test_a_real_device_opens_as_the_stock_port_handler():
    master, slave = os.openpty()
    try:
        port = open_port(os.ttyname(slave))
        assert type(port) is sdk.PortHandler and port.is_open and port.getBaudRate() == 1_000_000
        port.closePort()
    finally:
        os.close(master)
        os.close(slave)


def _open_as_nobody(path: str) -> str:
    """Try open_port(path) as an unprivileged user; return the exception's class name."""
    if os.geteuid() != 0:
        try:
            open_port(path)
            return "opened"
        except PortError as exc:
            return type(exc).__name__
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child: drop root, try, report, leave without running pytest's teardown
        os.close(r)
        try:
            try:
                os.setgid(65534)
                os.setuid(65534)
            except OSError as exc:
                os.write(w, f"cannot drop root: {exc}".encode())
                os._exit(0)
            try:
                open_port(path)
                name = "opened"
            except PortError as exc:
                name = type(exc).__name__ + ": " + str(exc)
        except BaseException as exc:  # noqa: BLE001 - anything at all goes back to the parent
            name = f"child failed: {exc!r}"
        os.write(w, name.encode()[:4000])
        os._exit(0)
    os.close(w)
    out = b""
    while chunk := os.read(r, 4096):
        out += chunk
    os.close(r)
    os.waitpid(pid, 0)
    result = out.decode()
    if result.startswith("cannot drop root"):
        pytest.skip(f"needs an unprivileged user to be refused, and {result}")
    return result


def test_permission_denied_says_dialout():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    try:
        os.chmod(path, 0o000)
        result = _open_as_nobody(path)
        assert result.startswith("PortPermissionDenied"), result
        if ":" in result:
            assert "dialout" in result and "udev" in result
    finally:
        os.close(master)
        os.close(slave)


def test_port_held_exclusively_is_busy():
    # TIOCEXCL is what a program holding a serial port exclusively uses; root ignores it, so the
    # open is tried as an unprivileged user.
    master, slave = os.openpty()
    path = os.ttyname(slave)
    try:
        os.chmod(path, 0o666)
        fcntl.ioctl(slave, termios.TIOCEXCL)
        result = _open_as_nobody(path)
        assert result.startswith("PortBusy"), result
        if ":" in result:
            assert "DYNAMIXEL Wizard" in result
    finally:
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize("exc,expected", [
    (serial.SerialException(errno.ENOENT, "could not open port"), PortNotFound),
    (serial.SerialException(errno.EACCES, "could not open port"), PortPermissionDenied),
    (serial.SerialException(errno.EBUSY, "could not open port"), PortBusy),
    (serial.SerialException("could not open port 'COM5': FileNotFoundError(2, 'The system "
                            "cannot find the file specified.')"), PortNotFound),
    (serial.SerialException(errno.EIO, "could not open port"), PortError),
])
def test_open_errors_are_classified(exc, expected):
    err = port_module._open_error("/dev/x", 1_000_000, exc)
    assert type(err) is expected


def test_windows_access_denied_means_busy(monkeypatch):
    monkeypatch.setattr("rx150lab.platform_support.system", lambda: "windows")
    exc = serial.SerialException("could not open port 'COM5': PermissionError(13, 'Access is "
                                 "denied.', None, 5)")
    assert type(port_module._open_error("COM5", 1_000_000, exc)) is PortBusy

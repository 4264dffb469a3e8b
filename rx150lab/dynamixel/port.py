"""Ports the stock ``dynamixel_sdk`` can drive: the simulated bus, or a real U2D2 opened with errors
a student can act on.

``open_port("sim")`` is a ``dynamixel_sdk.PortHandler`` whose wire is the simulated RX150, so
``PacketHandler``, ``GroupSyncRead`` and friends run unchanged, exactly the code path that drives
the real arm. This layer does not know the simulator: ``"sim"`` is a name with a registered
opener (``openers.py``; the package registers ``rx150lab.sim.open_sim_port``). Any other name
opens the real serial device (``COM5``, ``/dev/cu.usbserial-*``, ``/dev/ttyUSB0``), and a pyserial
URL (``socket://127.0.0.1:8150``, a simulator served by ``rx150lab sim --tcp 8150``) a
``UrlPortHandler``.

>>> import dynamixel_sdk as sdk
>>> port = open_port("sim")
>>> sdk.PacketHandler(2.0).ping(port, 4)[:2]      # (model number, COMM_SUCCESS)
(1060, 0)
"""

from __future__ import annotations

import errno
import numbers

import dynamixel_sdk as sdk
import serial

from .. import platform_support
from .errors import (
    ArgumentError,
    ArgumentTypeError,
    PortBusy,
    PortError,
    PortNotFound,
    PortPermissionDenied,
)
from .openers import port_opener
from .port_names import check_port_name
from .url_port import UrlPortHandler, is_url

__all__ = ["open_port", "reopen_port", "available_serial_ports", "SDK_BAUD_RATES"]

#: Baud rates ``dynamixel_sdk.PortHandler.setBaudRate`` accepts (4.5 Mbps is not among them).
SDK_BAUD_RATES = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
                  1_000_000, 1_152_000, 2_000_000, 2_500_000, 3_000_000, 3_500_000, 4_000_000)

# -- the real port ------------------------------------------------------------------------------


def available_serial_ports() -> list[str]:
    """Device names of the serial ports this computer has, e.g. ['/dev/ttyUSB0']."""
    from serial.tools import list_ports

    return sorted(p.device for p in list_ports.comports())


def _ports_hint() -> str:
    found = available_serial_ports()
    if found:
        return f"Serial ports on this computer: {', '.join(found)}."
    driver = " and that the FTDI driver is installed" if platform_support.is_windows() else ""
    return (f"No serial ports were found at all: check that the U2D2 is plugged in (its LED is "
            f"on){driver}.")


def _classify(exc: Exception) -> int | None:
    """The errno behind a pyserial open failure (Windows puts it only in the message)."""
    code = getattr(exc, "errno", None)
    if isinstance(code, int):
        return code
    text = str(exc)
    if "FileNotFoundError" in text or "cannot find the file" in text:
        return errno.ENOENT
    if "PermissionError" in text or "Access is denied" in text:
        # On Windows a COM port another program holds reports "Access is denied".
        return errno.EBUSY if platform_support.is_windows() else errno.EACCES
    return None


def _open_error(name: str, baud_rate: int, exc: Exception) -> PortError:
    code = _classify(exc)
    if code in (errno.ENOENT, errno.ENODEV, errno.ENXIO):
        return PortNotFound(
            f"there is no serial port {name!r} ({exc}). {_ports_hint()} "
            f"{platform_support.serial_port_help()} Or use open_port('sim') for the simulated "
            f"arm.")
    if code in (errno.EACCES, errno.EPERM):
        return PortPermissionDenied(
            f"permission denied opening {name!r} ({exc}). On Linux, add yourself to the dialout "
            f"group (`sudo usermod -aG dialout $USER`, then log out and back in) or install "
            f"Interbotix's udev rule (99-interbotix-udev.rules), which also makes the port "
            f"readable by everyone.")
    if code in (errno.EBUSY, errno.EAGAIN):
        return PortBusy(
            f"{name!r} is in use by another program ({exc}). Close DYNAMIXEL Wizard, stop the "
            f"Interbotix ROS driver (xs_sdk), and shut down any other notebook kernel or script "
            f"holding the port, then try again.")
    return PortError(f"could not open {name!r} at {baud_rate} bps: {exc}")


def _open_real(name: str, baud_rate: int) -> sdk.PortHandler:
    port = UrlPortHandler(name) if is_url(name) else sdk.PortHandler(check_port_name(name))
    port.baudrate = baud_rate
    try:
        ok = port.openPort()
    except (serial.SerialException, OSError, ValueError) as exc:
        if is_url(name):
            raise PortNotFound(
                f"could not open {name!r} ({exc}). For a simulator served over TCP, start it "
                f"first (`rx150lab sim --tcp PORT` in another terminal) and give the port it "
                f"printed; pyserial URLs are socket://HOST:PORT, rfc2217://HOST:PORT, "
                f"loop://") from exc
        raise _open_error(name, baud_rate, exc) from exc
    if not ok:
        raise PortError(f"could not open {name!r}: the DYNAMIXEL SDK does not support "
                        f"{baud_rate} bps")
    return port


def reopen_port(port: sdk.PortHandler) -> None:
    """Open ``port`` again at its baud rate (after it was closed, or its device vanished and came
    back), with the same errors as ``open_port``.

    >>> port = open_port("sim"); port.closePort(); reopen_port(port); port.is_open
    True
    """
    name, baud_rate = port.getPortName(), port.getBaudRate()
    try:
        ok = port.openPort()
    except (serial.SerialException, OSError) as exc:
        raise _open_error(name, baud_rate, exc) from exc
    if not ok:
        raise PortError(f"could not open {name!r}: the DYNAMIXEL SDK does not support "
                        f"{baud_rate} bps")


def open_port(name: str = "sim", baud_rate: int = 1_000_000, *, bus=None,
              pace_wire: bool = False, clock=None, speed: float | None = None,
              faults=()) -> sdk.PortHandler:
    """An opened port: ``"sim"`` for a simulated RX150, else a serial device ("/dev/ttyUSB0").

    ``bus`` puts the port on an existing ``SimBus`` (several ports, or arms, on one simulated
    bus; ``World().bus`` is the one of a simulated world); ``clock`` is the simulator's clock for
    a fresh one (a ``ManualClock`` for tests); ``speed`` runs a fresh simulator that many times
    faster than real time (``open_port("sim", speed=10)``: a 2 s move takes 0.2 s); ``pace_wire``
    delivers replies at the wire speed; ``faults`` set a fresh simulator up with faults to
    practise on (``open_port("sim", faults=["missing:4"])``, see ``rx150lab.sim.faults``). A
    real port that cannot be opened raises
    ``PortNotFound``, ``PortPermissionDenied`` or ``PortBusy``, saying what to do.

    >>> open_port("/dev/does-not-exist")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rx150lab.dynamixel.errors.PortNotFound: ...'/dev/does-not-exist'...
    """
    if not isinstance(name, str):
        raise ArgumentTypeError(f"name: {name!r} is not a port name; give 'sim' or a device such "
                                f"as '/dev/ttyUSB0' or 'COM5'")
    if isinstance(baud_rate, bool) or not isinstance(baud_rate, numbers.Integral) or \
            int(baud_rate) not in SDK_BAUD_RATES:
        raise ArgumentError(f"baud_rate: the DYNAMIXEL SDK cannot open a port at {baud_rate!r} "
                            f"bps; choose one of {', '.join(map(str, SDK_BAUD_RATES))} (the RX150 "
                            f"ships at 1000000)")
    opener = port_opener(name)
    if speed is not None and opener is None:
        raise ArgumentError(f"speed: {name!r} is a real port, and real servos move in real time; "
                            f"speed is for open_port('sim', speed=...)")
    if faults and opener is None:
        raise ArgumentError(f"faults: {name!r} is a real port; faults are for open_port('sim', "
                            f"faults=[...])")
    if opener is not None:  # "sim": the simulated RX150, wired in by the package above this layer
        extra = {"faults": faults} if faults else {}
        return opener(int(baud_rate), bus=bus, pace_wire=pace_wire, clock=clock, speed=speed,
                      **extra)
    return _open_real(name, baud_rate)

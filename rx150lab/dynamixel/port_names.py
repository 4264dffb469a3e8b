"""Serial port names on Windows, macOS and Linux: which are well formed here, and what to say
when one is not.

A U2D2 is ``COM5`` on Windows (``\\\\.\\COM10`` is the same port in Win32's device namespace),
``/dev/cu.usbserial-<serial>`` (or its ``/dev/tty.usbserial-*`` twin) on macOS, ``/dev/ttyUSB0``
on Linux (``/dev/ttyDXL`` with Interbotix's udev rule; CDC adapters are ``/dev/ttyACM0``).
``check_port_name`` refuses what can only be a typo or another OS's name, saying what this OS
calls the port; any other name (``/dev/serial/by-id/...``, a pty, ``socket://...``) is left for
the open to judge.

>>> check_port_name("COM5", os_name="windows"), check_port_name("\\\\\\\\.\\\\COM10", "windows")
('COM5', '\\\\\\\\.\\\\COM10')
>>> check_port_name("ttyUSB0", os_name="linux")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
rx150lab.dynamixel.errors.ArgumentError: port 'ttyUSB0': a device name starts with /dev/...
"""

from __future__ import annotations

import re

from .. import platform_support
from .errors import ArgumentError, PortNotFound

__all__ = ["check_port_name", "is_windows_port", "KNOWN_DEVICE_PATTERNS"]

_COM = re.compile(r"^(?:\\\\\.\\)?COM(\d+)$", re.IGNORECASE)
#: device names a U2D2 gets, for the typo check (a name like these without /dev/)
KNOWN_DEVICE_PATTERNS = (r"ttyUSB\d+", r"ttyACM\d+", r"ttyDXL", r"cu\.usbserial-\w+",
                         r"tty\.usbserial-\w+", r"cu\.usbmodem\w+", r"tty\.usbmodem\w+")
_BARE = re.compile("^(?:" + "|".join(KNOWN_DEVICE_PATTERNS) + ")$")
_NUMBERLESS = re.compile(r"^/dev/(ttyUSB|ttyACM)$")


def is_windows_port(name: str) -> bool:
    """``COMn`` or ``\\\\.\\COMn``, n >= 1 (any case)."""
    match = _COM.match(name)
    return bool(match) and int(match.group(1)) >= 1


def check_port_name(name: str, os_name: str | None = None) -> str:
    """``name`` unchanged if it can be a serial port on this OS (``os_name``: "windows", "macos",
    "linux"; default this one); ``ArgumentError`` for a malformed name, ``PortNotFound`` for
    another OS's name, each saying what this OS calls a U2D2."""
    os_name = os_name or platform_support.system()
    where = platform_support.serial_port_help(os_name)
    if name != name.strip() or not name:
        raise ArgumentError(f"port {name!r}: the name has spaces around it (or is empty); "
                            f"give it exactly, e.g. {name.strip() or 'COM5'!r}. {where}")
    com = _COM.match(name)
    if com:
        if int(com.group(1)) < 1:
            raise ArgumentError(f"port {name!r}: Windows numbers COM ports from COM1. {where}")
        if os_name != "windows":
            raise PortNotFound(f"port {name!r} is a Windows name, and this computer is not "
                               f"running Windows. {where}")
        return name
    if name.lower().startswith("com") and os_name == "windows":
        raise ArgumentError(f"port {name!r}: a COM port is COM and its number, e.g. 'COM5'. "
                            f"{where}")
    if _BARE.match(name):
        raise ArgumentError(f"port {name!r}: a device name starts with /dev/; did you mean "
                            f"'/dev/{name}'? {where}")
    if _NUMBERLESS.match(name):
        raise ArgumentError(f"port {name!r}: the device needs its number, e.g. {name}0. {where}")
    if name.startswith("/dev/") and os_name == "windows":
        raise PortNotFound(f"port {name!r}: Windows has no /dev devices. {where}")
    return name


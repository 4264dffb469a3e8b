"""A ``dynamixel_sdk.PortHandler`` on a pyserial URL: ``socket://HOST:PORT`` and friends.

The stock ``PortHandler`` opens its device with ``serial.Serial(port=name)``, which takes a
device path only, so ``PortHandler("socket://127.0.0.1:8150")`` cannot reach a bus served over
TCP (``rx150lab sim --tcp 8150``, the simulator on Windows; or a serial-to-network bridge).
``UrlPortHandler`` is the stock class with that one step changed: it opens the name with
``serial.serial_for_url``, so ``socket://``, ``rfc2217://`` and ``loop://`` work, and
everything else (``PacketHandler``, ``GroupSyncRead``, timeouts) is the SDK's own.

A TCP socket has no baud rate: the SDK's timing still uses the port's rate, and the server
decides the bus's.
"""

from __future__ import annotations

import socket

import dynamixel_sdk as sdk
import serial

__all__ = ["UrlPortHandler", "URL_SCHEMES", "is_url"]

#: pyserial URL handlers that make sense for a servo bus
URL_SCHEMES = ("socket://", "rfc2217://", "loop://")


def is_url(name: str) -> bool:
    """Whether ``name`` is a pyserial URL rather than a device (``socket://127.0.0.1:8150``)."""
    return isinstance(name, str) and "://" in name


class UrlPortHandler(sdk.PortHandler):
    """``dynamixel_sdk.PortHandler`` whose serial port is ``serial.serial_for_url(name)``."""

    def setupPort(self, cflag_baud):  # noqa: N802 - the SDK's name
        if self.is_open:
            self.closePort()
        self.ser = serial.serial_for_url(self.port_name, baudrate=self.baudrate,
                                         bytesize=serial.EIGHTBITS, timeout=0)
        # Packets are a few bytes each: Nagle's algorithm would hold a write back until the
        # previous one is acknowledged (40-200 ms), far past the SDK's packet timeout.
        sock = getattr(self.ser, "_socket", None)
        if isinstance(sock, socket.socket):
            try:
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            except OSError:
                pass
        self.is_open = True
        self.ser.reset_input_buffer()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        return True

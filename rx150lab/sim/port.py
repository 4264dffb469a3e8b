"""The simulated bus behind a ``dynamixel_sdk.PortHandler``: the stock SDK drives it unchanged.

``SimPortHandler`` is a ``PortHandler`` whose wire is a ``SimBus``: every packet the SDK writes
goes to ``bus.process`` at the port's baud rate, and the servos' status packets come back through
``readPort``. So ``PacketHandler``, ``GroupSyncRead`` and friends run unchanged, exactly the code
path that drives the real arm (``rx150lab.dynamixel.open_port("sim")`` makes one).

>>> import dynamixel_sdk as sdk
>>> from rx150lab.sim import simulated_rx150
>>> port = SimPortHandler(simulated_rx150())
>>> port.openPort(), sdk.PacketHandler(2.0).ping(port, 4)[:2]      # (model number, COMM_SUCCESS)
(True, (1060, 0))
"""

from __future__ import annotations

import threading
import time
from collections import deque

import dynamixel_sdk as sdk

from .. import arguments
from ..dynamixel.errors import ArgumentError, ArgumentTypeError
from .clock import WallClock, speed_of
from .registers import as_bytes
from .rx150 import simulated_rx150
from .wire import BITS_PER_BYTE

__all__ = ["SimPortHandler", "open_sim_port"]


class _Pending:
    """Bytes on their way to the host: byte i is readable from ``start + (i + 1) * byte_s``."""

    __slots__ = ("data", "start", "byte_s", "taken")

    def __init__(self, data: bytes, start: float, byte_s: float):
        self.data, self.start, self.byte_s, self.taken = data, start, byte_s, 0

    def arrived(self, now: float) -> int:
        if self.byte_s <= 0:  # unpaced: all at once, once the USB latency (if any) is over
            return len(self.data) if now >= self.start else 0
        n = int((now - self.start) / self.byte_s + 1e-6)  # tolerate float rounding
        return max(0, min(len(self.data), n))


class SimPortHandler(sdk.PortHandler):
    """A ``dynamixel_sdk.PortHandler`` wired to a simulated bus instead of a serial device.

    With ``pace_wire`` a reply becomes readable byte by byte as a real bus would deliver it: after
    the request's own wire time (bytes x 10 / baud), each servo's Return Delay Time and then
    its reply's wire time, one servo after another. Without it, replies are readable at once.
    On a bus whose clock runs faster than real time (``WallClock(speed=10)``) the wire is as
    many times faster, so that a paced loop measures the same rate in simulated time.

    Packet timeouts keep the SDK's semantics (``setPacketTimeout`` allows for the wire time plus
    a USB latency timer, ``setPacketTimeoutMillis`` sets it directly), but this port has no
    latency timer and knows when the last reply byte arrives: ``isPacketTimeout`` is also true as
    soon as nothing more can arrive, so a ping of an absent ID (a scan) costs no waiting.

    ``inject`` corrupts the next replies on purpose, so tests can check what a user sees when
    the cable is bad.
    """

    def __init__(self, bus, port_name: str = "sim", pace_wire: bool = False):
        if not callable(getattr(bus, "process", None)):
            raise TypeError(f"bus must be a simulated bus (a SimBus, e.g. simulated_rx150()), got "
                            f"{type(bus).__name__} {bus!r}")
        if not isinstance(port_name, str):
            raise TypeError(f"port_name must be a str, got {port_name!r}")
        super().__init__(port_name)
        self.bus = bus
        self.pace_wire = arguments.flag(pace_wire, "pace_wire")
        self._speed = speed_of(getattr(bus, "clock", None))
        self._rx: deque[_Pending] = deque()
        self._lock = threading.Lock()
        self._line_free_at = 0.0  # when the last queued reply has finished on the wire
        self._faults = {"drop": 0, "corrupt": 0, "truncate": 0}
        #: bytes written by the host and replies delivered (for tests and the curious)
        self.tx_bytes = 0
        self.rx_bytes = 0

    # -- the SDK's PortHandler interface --

    def openPort(self) -> bool:  # noqa: N802 (the SDK's names)
        return self.setBaudRate(self.baudrate)

    def closePort(self) -> None:  # noqa: N802
        with self._lock:
            self._rx.clear()
        self.is_open = False

    def clearPort(self) -> None:  # noqa: N802
        # As reset_input_buffer: discard what has arrived; bytes still on the wire arrive later.
        now = time.monotonic()
        with self._lock:
            while self._rx:
                seg = self._rx[0]
                n = seg.arrived(now)
                if n < len(seg.data):
                    seg.taken = max(seg.taken, n)
                    break
                self._rx.popleft()

    def setBaudRate(self, baudrate: int) -> bool:  # noqa: N802
        if self.getCFlagBaud(baudrate) <= 0:
            return False
        self.baudrate = baudrate
        return self.setupPort(baudrate)

    def setupPort(self, cflag_baud: int) -> bool:  # noqa: N802
        # What PortHandler.setupPort does, minus the serial device: (re)open, empty the buffer.
        with self._lock:
            self._rx.clear()
        self.is_open = True
        self.tx_time_per_byte = (1000.0 / self.baudrate) * BITS_PER_BYTE
        return True

    def getBytesAvailable(self) -> int:  # noqa: N802
        now = time.monotonic()
        with self._lock:
            return sum(seg.arrived(now) - seg.taken for seg in self._rx)

    def readPort(self, length: int) -> bytes:  # noqa: N802
        if type(length) is not int:
            length = arguments.integer(length, "length")
        if not self.is_open:
            return b""
        now = time.monotonic()
        out = b""  # bytes: usually one slice of one reply, returned without a copy
        with self._lock:
            rx = self._rx
            while rx and len(out) < length:
                seg = rx[0]
                n = min(seg.arrived(now), seg.taken + length - len(out))
                out += seg.data[seg.taken:n]
                seg.taken = n
                if n < len(seg.data):
                    break
                rx.popleft()
        self.rx_bytes += len(out)
        return out

    def writePort(self, packet) -> int:  # noqa: N802
        data = as_bytes(packet, "packet")
        if not self.is_open:
            return 0
        self.tx_bytes += len(data)
        # The simulator computes while the request is still on the wire (it stands in for the
        # servo firmware), so the schedule starts from the moment of writing.
        now = time.monotonic()
        replies = self.bus.process(data, self.baudrate)
        byte_s = BITS_PER_BYTE / self.baudrate / self._speed if self.pace_wire else 0.0
        with self._lock:
            # The line is half duplex: a reply starts after the request and after earlier replies.
            t = max(now, self._line_free_at) + len(data) * byte_s
            # the USB adapter holds what it receives (the wire itself is not slower)
            latency = getattr(self.bus, "usb_latency_s", 0.0)
            spoil = any(self._faults.values())
            for reply in replies:
                payload = self._apply_faults(bytes(reply.data)) if spoil else bytes(reply.data)
                delay = reply.return_delay_s / self._speed if self.pace_wire else 0.0
                start = t + delay
                t = start + len(reply.data) * byte_s
                if payload:
                    self._rx.append(_Pending(payload, start + latency, byte_s))
            self._line_free_at = t
        return len(data)

    # -- packet timeouts: the SDK's, ended early once the wire is quiet --

    def getCurrentTime(self) -> float:  # noqa: N802
        # ms, on the clock the wire schedule uses (the SDK's time.time() can jump)
        return time.monotonic() * 1000.0

    def isPacketTimeout(self) -> bool:  # noqa: N802
        if not self._rx:
            # Nothing is on its way and nothing is left unread: no byte can come any more, so
            # waiting out a latency allowance this port does not have would only waste time.
            self.packet_timeout = 0
            return True
        return super().isPacketTimeout()

    # -- fault injection --

    def inject(self, drop_replies: int = 0, corrupt_replies: int = 0,
               truncate_replies: int = 0) -> None:
        """Spoil the next replies: drop every byte of the next ``drop_replies`` (the SDK times out:
        COMM_RX_TIMEOUT), flip a bit of the CRC of the next ``corrupt_replies`` (COMM_RX_CORRUPT),
        cut the next ``truncate_replies`` to half their length (COMM_RX_CORRUPT after the
        timeout). Counts add up; drops are used first, then corruptions, then truncations.

        >>> import dynamixel_sdk as sdk
        >>> from rx150lab.dynamixel import open_port
        >>> port = open_port("sim"); port.inject(corrupt_replies=1)
        >>> sdk.PacketHandler(2.0).ping(port, 1)[1] == sdk.COMM_RX_CORRUPT
        True
        """
        counts = {"drop": arguments.integer(drop_replies, "drop_replies", lo=0),
                  "corrupt": arguments.integer(corrupt_replies, "corrupt_replies", lo=0),
                  "truncate": arguments.integer(truncate_replies, "truncate_replies", lo=0)}
        with self._lock:
            for kind, n in counts.items():
                self._faults[kind] += n

    @property
    def pending_faults(self) -> dict[str, int]:
        """Faults still waiting for a reply to spoil."""
        return dict(self._faults)

    def _apply_faults(self, data: bytes) -> bytes:
        f = self._faults
        if f["drop"]:
            f["drop"] -= 1
            return b""
        if f["corrupt"]:
            f["corrupt"] -= 1
            return data[:-1] + bytes((data[-1] ^ 0x01,))
        if f["truncate"]:
            f["truncate"] -= 1
            return data[:len(data) // 2]
        return data

    def __repr__(self) -> str:
        state = "open" if self.is_open else "closed"
        paced = ", paced" if self.pace_wire else ""
        return f"<SimPortHandler {self.port_name} {state} at {self.baudrate} bps{paced}>"


def open_sim_port(baud_rate: int = 1_000_000, *, bus=None, pace_wire: bool = False, clock=None,
                  speed: float | None = None, faults=()) -> SimPortHandler:
    """An opened ``SimPortHandler``: what ``rx150lab.dynamixel.open_port("sim", ...)`` returns.

    On ``bus`` (a ``SimBus``), or on a fresh simulated RX150 running on ``clock`` or, with
    ``speed``, on a wall clock that many times faster than real time. ``faults`` (specs such
    as ``"missing:4"``, see ``rx150lab.sim.faults``) are applied to the bus first.

    >>> open_sim_port(speed=10).bus.clock.speed
    10.0
    """
    if speed is not None:
        if bus is not None or clock is not None:
            raise ArgumentError("open_port('sim', speed=...) makes a fresh simulator on a "
                                "faster wall clock; with bus=... or clock=... that clock "
                                "sets the speed (World(speed=...), WallClock(speed=...)): "
                                "leave speed out")
        try:
            clock = WallClock(speed=speed)
        except (TypeError, ValueError) as exc:
            error = ArgumentTypeError if isinstance(exc, TypeError) else ArgumentError
            raise error(f"{exc}; e.g. open_port('sim', speed=10)") from None
    if bus is None:
        bus = simulated_rx150(clock=clock)
    elif clock is not None and clock is not bus.clock:
        raise ArgumentError("open_port('sim', bus=..., clock=...): the port runs on the bus's "
                            "clock; leave clock out")
    if faults:
        from .faults import apply_faults

        apply_faults(bus, faults)
    port = SimPortHandler(bus, pace_wire=pace_wire)
    port.baudrate = baud_rate
    port.openPort()
    return port

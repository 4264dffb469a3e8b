"""One transaction on the port: the lock, the retry loop, and what happens when the port fails.

Part of ``ServoBus`` (its base class). Every call into ``dynamixel_sdk`` goes through
``_locked``: one thread at a time, and whatever goes wrong inside (a bug, Ctrl-C, the device
vanishing) the SDK's "port in use" flag is released, so the next call is not refused as busy.

A port that fails mid-transaction with an OS error (``termios.error``, ``OSError``, pyserial's
``SerialException``: a U2D2 unplugged, a simulator's pseudo-terminal closed) becomes
``PortDisappeared``. The bus then closes its end (so a re-plugged U2D2 gets its old device name
back) and **reopens the port on its next call**; ``bus.reconnect()`` does it at once, and
``bus.reconnect("/dev/pts/9")`` moves the bus to another device. What the bus had learned about
the servos (models, limits) is forgotten: they may have been power-cycled.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable

import dynamixel_sdk as sdk
from dynamixel_sdk.robotis_def import (
    COMM_PORT_BUSY,
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    COMM_TX_FAIL,
)

from .control_table import Register
from .errors import (
    ArgumentTypeError,
    DynamixelError,
    PortBusy,
    PortDisappeared,
    PortError,
    ServoCommunicationError,
    ServoNotResponding,
    servo_label,
)
from .protocol import ERROR_MASK, STATUS_OVERHEAD, ErrorCode

try:
    import termios
    _PORT_FAILURES: tuple[type[BaseException], ...] = (OSError, termios.error)
except ImportError:   # Windows: pyserial raises SerialException (an OSError)
    _PORT_FAILURES = (OSError,)

__all__ = ["Transactions", "fmt_baud"]

#: The SDK results after which a transaction is tried again: no reply, or a corrupted one.
_RETRIED = (COMM_RX_TIMEOUT, COMM_RX_CORRUPT)


def fmt_baud(baud_rate: int) -> str:
    """'1 Mbps', '57600 bps'."""
    return f"{baud_rate / 1e6:g} Mbps" if baud_rate >= 1_000_000 else f"{baud_rate} bps"


def _is_pty(name: str) -> bool:
    real = os.path.realpath(name) if name.startswith("/") else name
    return real.startswith(("/dev/pts/", "/dev/ttys", "/dev/pty"))


def require_open(port: sdk.PortHandler) -> None:
    """Refuse a PortHandler nobody opened: the SDK would fail on its first packet with an
    AttributeError (or, for a closed one, a write that looks like an unplugged U2D2)."""
    if getattr(port, "is_open", True) is False:
        name = port.getPortName()
        other = "" if name == "sim" else f", or give the device name, ServoBus({name!r}), and " \
            f"the bus opens it"
        raise PortError(f"port: the PortHandler for {name} is not open; call port.openPort() "
                        f"first{other}")


class Transactions:
    """The port half of ServoBus: lock, retries, failures, reconnecting."""

    port: sdk.PortHandler
    ph: sdk.PacketHandler
    retries: int

    def _init_transactions(self, port: sdk.PortHandler) -> None:
        self.port = port
        self.ph = sdk.PacketHandler(2.0)
        self._lock = threading.RLock()
        self._lost: BaseException | None = None   # why the port disappeared, until reopened
        self._closed = False
        #: transactions begun on this bus so far: a reading is still the bus's latest while
        #: this has not changed (the Arm's path check may start from it)
        self.transactions = 0

    # -- the port's life --

    @property
    def port_name(self) -> str:
        """The port's name, as messages show it."""
        return self.port.getPortName()

    @property
    def baud_rate(self) -> int:
        """The port's baud rate (bps)."""
        return self.port.getBaudRate()

    def close(self) -> None:
        """Close the port (also fine on a port that has disappeared)."""
        with self._lock:
            self._closed = True
            self._close_quietly()

    def _close_quietly(self) -> None:
        try:
            self.port.closePort()
        except Exception:  # noqa: BLE001 - a vanished device may fail to close; it is gone anyway
            self.port.is_open = False
        self.port.is_using = False

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def reconnect(self, port: str | sdk.PortHandler | None = None) -> None:
        """Open the port again, after it disappeared or was closed: the same device by default,
        or ``port`` (a device name such as "/dev/pts/9", or an opened PortHandler) instead, at
        the bus's baud rate. What the bus knew about the servos is forgotten (they are pinged
        again when next used). Raises PortNotFound & co. if the device is not there (yet).

        >>> from rx150lab.dynamixel import ServoBus
        >>> bus = ServoBus("sim"); bus.close(); bus.reconnect(); bus.ping(1).model_name
        'XM430-W350'
        """
        from .port import open_port, reopen_port

        with self._lock:
            if port is not None and not isinstance(port, (str, sdk.PortHandler)):
                raise ArgumentTypeError(f"port: {port!r} is neither a device name nor a "
                                        f"dynamixel_sdk PortHandler")
            if port is not None and not isinstance(port, str):
                require_open(port)
            baud = self.baud_rate
            self._close_quietly()
            if port is None:
                reopen_port(self.port)
            elif isinstance(port, str):
                self.port = open_port(port, baud)
            else:
                self.port = port
            self._lost = None
            self._closed = False
            self._forget_all()
            if self.port.getBaudRate() != baud:
                self._set_port_baud(baud)

    def _reopen_after_loss(self) -> None:
        from .port import reopen_port

        try:
            reopen_port(self.port)
        except PortError as exc:
            raise type(exc)(f"the port {self.port_name} disappeared ({self._lost}) and could not "
                            f"be opened again yet: {exc}") from exc
        self._lost = None
        self._forget_all()

    def _port_gone(self, exc: BaseException) -> PortDisappeared:
        """After an OS error mid-transaction: close our end, remember, and say what to do."""
        name = self.port_name
        self._lost = exc
        self._close_quietly()
        self._forget_all()
        if _is_pty(name):
            fix = (f"{name} is a pseudo-terminal, so most likely the simulator serving it "
                   f"(`rx150lab sim`) stopped: start it again. The bus reopens {name} on its next "
                   f"call; `bus.reconnect(\"/dev/pts/N\")` moves it to the path the new simulator "
                   f"prints.")
        else:
            fix = (f"Plug it back in: the bus reopens {name} on its next call (or call "
                   f"`bus.reconnect()` now, or `bus.reconnect(\"/dev/ttyUSB1\")` if it came back "
                   f"under another name).")
        return PortDisappeared(
            f"the port {name} disappeared: was the U2D2 unplugged? {fix} The transaction in "
            f"flight is lost: read the arm's state again before moving it. "
            f"({type(exc).__name__}: {exc})")

    # -- one transaction --

    def _locked(self, call: Callable):
        """``call()`` while holding the bus: nothing else talks on the port meanwhile, and
        whatever happens inside, the port is not left marked busy."""
        with self._lock:
            if self._lost is not None or self._closed:
                if self._closed:
                    raise PortError(f"this ServoBus closed its port {self.port_name}: call "
                                    f"`bus.reconnect()` or make a new ServoBus")
                self._reopen_after_loss()
            self.transactions += 1
            try:
                return call()
            except _PORT_FAILURES as exc:
                self.port.is_using = False
                raise self._port_gone(exc) from exc
            except BaseException:
                self.port.is_using = False   # our transaction died: free the SDK's port flag
                raise

    def _retry(self, call: Callable, retries: int | None = None) -> tuple[object, int | None, int]:
        """The retry loop: run ``call() -> (payload, result, culprit)`` until it succeeds, trying
        lost or corrupted replies ``retries`` (default ``self.retries``) more times. Returns
        (payload, None, garbled) on success, or (None, culprit, garbled) when every attempt
        failed (the last culprit; ``garbled`` counts the corrupted attempts); a successful
        payload is never None. Any other failure (port busy, transmit failed) raises at once."""
        garbled, culprit = 0, None
        for _ in range((self.retries if retries is None else retries) + 1):
            payload, result, culprit = self._locked(call)
            if result == COMM_SUCCESS:
                return payload, None, garbled
            if result not in _RETRIED:
                raise self._comm_failure(result)
            garbled += result == COMM_RX_CORRUPT
        return None, culprit, garbled

    def _transact(self, servo_id: int, call: Callable, *, register: Register | None = None,
                  what: str | None = None, value=None, check_alert: bool = True,
                  n_reply: int = STATUS_OVERHEAD):
        """One instruction to one servo: ``call() -> (payload, result, error)`` through the retry
        loop (a status packet saying the servo got our packet corrupted, CRC Error, is resent),
        then the status checked. Returns (payload, error)."""
        def once():
            payload, result, error = call()
            if result == COMM_SUCCESS and error & ERROR_MASK == ErrorCode.CRC:
                return None, COMM_RX_CORRUPT, servo_id
            return (payload, error), result, servo_id

        answer, _, garbled = self._retry(once)
        what = what or (register.name if register else None)
        if answer is None:
            raise self._unanswered(servo_id, what, garbled, n_reply)
        payload, error = answer
        if error:
            self._check_status(servo_id, error, register, value, check_alert)
        return payload, error

    def _txrx(self, servo_id: int, instruction: str, *args) -> Callable:
        """A ``_transact`` call for the SDK's ``instruction`` ("readTxRx", "writeTxRx", "reboot",
        "factoryReset"): always (payload, result, error)."""
        fn = getattr(self.ph, instruction)
        if instruction == "readTxRx":
            return lambda: fn(self.port, servo_id, *args)
        return lambda: (None, *fn(self.port, servo_id, *args))

    # -- what failed --

    def _unanswered(self, servo_id: int, what: str | None, garbled: int,
                    n_reply: int) -> DynamixelError:
        if garbled:
            return self._garbled(servo_id, what, self.retries + 1)
        return ServoNotResponding(servo_id, port=self.port_name, baud_rate=self.baud_rate,
                                  timeout_ms=self._reply_timeout_ms(n_reply), register=what)

    def _reply_timeout_ms(self, n_bytes: int) -> float | None:
        """How long the port waits for a reply of ``n_bytes`` (its own setPacketTimeout, as the
        SDK sets it), for messages; None if the port does not say."""
        with self._lock:
            try:
                self.port.setPacketTimeout(n_bytes)
                ms = self.port.packet_timeout
            except Exception:  # noqa: BLE001 - only a message depends on it
                return None
        return ms if isinstance(ms, (int, float)) and ms > 0 else None

    def _comm_failure(self, result: int) -> DynamixelError:
        if result == COMM_PORT_BUSY:
            return PortBusy(
                f"{self.port_name} is in the middle of another transaction: another thread, or "
                f"another ServoBus or SDK user sharing this port object, is talking on it. Use "
                f"one ServoBus per port from one thread (or guard the port with a lock); if "
                f"another program (DYNAMIXEL Wizard, the ROS driver) has the device open, "
                f"close it.")
        if result == COMM_TX_FAIL:
            return PortError(f"could not write the whole instruction packet to {self.port_name}. "
                             f"Is the U2D2 still plugged in? Re-plug it; the bus reopens the "
                             f"port on its next call.")
        return DynamixelError(f"the SDK refused the transaction ({self.ph.getTxRxResult(result)}, "
                              f"code {result}); this is a bug in the calling code or in rx150lab")

    def _garbled(self, servo_id: int, what: str | None, attempts: int) -> ServoCommunicationError:
        about = f" to {what}" if what else ""
        return ServoCommunicationError(
            servo_id,
            f"the replies of {servo_label(servo_id)}{about} on {self.port_name} at "
            f"{fmt_baud(self.baud_rate)} were corrupted (CRC error or cut short) {attempts} "
            f"times in a row. Most likely two servos share ID {servo_id} (a second arm on the "
            f"same bus: connect one arm at a time and re-ID it with `rx150lab set-id`); "
            f"otherwise a loose or too long cable, or electrical noise: reseat the cables.")

    def _restore_baud(self, baud_rate: int) -> None:
        """Back to ``baud_rate`` after a scan or a check at another rate; a lost or closed port
        just remembers it, to reopen at it."""
        if self.baud_rate == baud_rate:
            return
        if self._lost is not None or self._closed:
            self.port.baudrate = baud_rate
        else:
            self._set_port_baud(baud_rate)

    def _set_port_baud(self, baud_rate: int) -> None:
        if not self._locked(lambda: self.port.setBaudRate(baud_rate)):
            raise PortError(f"the port {self.port_name} cannot run at {fmt_baud(baud_rate)} "
                            f"(dynamixel_sdk's PortHandler supports 9600 bps to 4 Mbps, not "
                            f"4.5 Mbps).")

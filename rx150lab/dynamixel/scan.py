"""Ping and scan: which servos answer, at which IDs and baud rates, and what they are.

Part of ``ServoBus`` (a base class). A scan pings every ID as the DYNAMIXEL Wizard does; an ID
that stays silent is pinged again (``retries`` times, 1 by default), so a reply lost to noise or
to a short ``timeout_ms`` does not hide a servo.

>>> from rx150lab.dynamixel import ServoBus
>>> [h.servo_id for h in ServoBus("sim").scan(range(10))]
[1, 2, 3, 4, 5, 6]
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from dynamixel_sdk.protocol2_packet_handler import (
    PKT_ERROR,
    PKT_ID,
    PKT_INSTRUCTION,
    PKT_LENGTH_H,
    PKT_LENGTH_L,
    PKT_PARAMETER0,
)
from dynamixel_sdk.robotis_def import COMM_SUCCESS, INST_PING

from .. import arguments
from . import servo_ids
from .control_table import BAUD_RATES, table_for
from .errors import ARGUMENT_ERRORS, ArgumentError, ArgumentTypeError, ServoError, servo_label
from .protocol import ALERT, MAX_ID, STATUS_OVERHEAD
from .servo_ids import Ids, ServoRef
from .transactions import fmt_baud

__all__ = ["ServoInfo", "ScanHit", "Scanning", "SCAN_TIMEOUT_MS", "SCAN_RETRIES"]

#: The range ``scan(timeout_ms=...)`` accepts: a ping's reply takes under 50 ms even at 9600
#: bps with the FTDI latency timer at its 16 ms default.
SCAN_TIMEOUT_MS = (0.1, 1000.0)
#: The range of ``scan(retries=...)``.
SCAN_RETRIES = (0, 5)
#: A ping's status packet: the status overhead, then model number (2 bytes) and firmware.
_PING_REPLY_BYTES = STATUS_OVERHEAD + 3


@dataclass(frozen=True)
class ServoInfo:
    """What a ping tells: the servo's model and firmware."""

    servo_id: int
    model_number: int
    model_name: str
    firmware_version: int


@dataclass(frozen=True)
class ScanHit:
    """One ID that answered during a scan, at one baud rate.

    ``garbled`` means replies arrived but were corrupted: usually two servos sharing the ID.
    ``alert`` means the servo's status carried the Alert bit (a hardware error; reboot it).
    """

    servo_id: int
    baud_rate: int
    model_number: int | None
    model_name: str
    firmware_version: int | None
    garbled: bool = False
    alert: bool = False

    def describe(self) -> str:
        """One readable line, as ``rx150lab scan`` prints it."""
        where = f"{servo_label(self.servo_id)} at {fmt_baud(self.baud_rate)}"
        if self.garbled:
            return (f"{where}: replies garbled - two servos probably share ID {self.servo_id}; "
                    f"connect one arm at a time and re-ID with `rx150lab set-id`")
        alert = " [hardware error: `rx150lab info` shows it, `rx150lab reboot` clears it]" \
            if self.alert else ""
        return f"{where}: {self.model_name} (model {self.model_number}), firmware " \
               f"v{self.firmware_version}{alert}"


class Scanning:
    """Ping and scan (part of ServoBus)."""

    def _ping_once(self, servo_id: int, timeout_ms: float | None):
        """One ping through the SDK: (result, error, model_number, firmware). ``timeout_ms``
        None waits as long as the port's own packet timeout for a ping's reply."""
        def call():
            # The SDK's own ping packet (its ping() waits a fixed time and cannot skip strays).
            packet = [0] * (PKT_INSTRUCTION + 3)
            packet[PKT_ID], packet[PKT_LENGTH_L], packet[PKT_LENGTH_H] = servo_id, 3, 0
            packet[PKT_INSTRUCTION] = INST_PING
            result = self.ph.txPacket(self.port, packet)
            if result != COMM_SUCCESS:
                return None, result, 0
            if timeout_ms is None:
                self.port.setPacketTimeout(_PING_REPLY_BYTES)
            else:
                self.port.setPacketTimeoutMillis(timeout_ms)
            while True:   # skip stray replies from other IDs, as the SDK's txRxPacket does
                rx, result = self.ph.rxPacket(self.port, False)
                if result != COMM_SUCCESS or rx[PKT_ID] == servo_id:
                    break
            return rx, result, rx[PKT_ERROR] if result == COMM_SUCCESS else 0

        rx, result, error = self._locked(call)
        if result != COMM_SUCCESS:
            return result, 0, None, None
        p = PKT_PARAMETER0 + 1   # after the error byte: model number (2 bytes), firmware
        return result, error, rx[p] | rx[p + 1] << 8, rx[p + 2]

    def ping(self, servo_id: ServoRef) -> ServoInfo:
        """Ping a servo: its model (cached for register lookups) and firmware version.

        >>> from rx150lab.dynamixel import ServoBus
        >>> ServoBus("sim").ping(5)
        ServoInfo(servo_id=5, model_number=1060, model_name='XL430-W250', firmware_version=46)
        """
        servo_id = self._sid(servo_id)

        def once():
            result, _error, model_number, firmware = self._ping_once(servo_id, None)
            return (model_number, firmware), result, servo_id

        found, _, garbled = self._retry(once)
        if found is None:
            raise self._unanswered(servo_id, None, garbled, _PING_REPLY_BYTES)
        model_number, firmware = found
        try:
            table = table_for(model_number)
        except KeyError as exc:
            raise ServoError(servo_id, f"{servo_label(servo_id)} answered with Model Number "
                                       f"{model_number}: {exc.args[0]}") from None
        if self._tables.get(servo_id) is not table:
            self._tables[servo_id] = table
            self._groups.clear()
        return ServoInfo(servo_id, model_number, table.model_name, firmware)

    def scan(self, ids: Ids = None,
             baud_rates: Iterable[int] | str | None = None, *,
             progress: Callable[[int, int, int, int], None] | None = None,
             timeout_ms: float | None = None, retries: int = 1) -> list[ScanHit]:
        """Ping every ID at every baud rate, as the DYNAMIXEL Wizard does; the servos that answer.

        ``ids`` defaults to 0-252, ``baud_rates`` to the port's current one (``"all"`` for every
        X-series rate the port supports). ``progress(done, total, baud_rate, found)`` is called
        after each ID. An ID that stays silent (or garbled) is pinged ``retries`` more times
        (0-5) before it counts as absent. The port returns to its baud rate at the end.

        Each silent ID costs (1 + ``retries``) x the wait: the port's packet timeout (the SDK's
        is 34 ms on a real port, which allows for the USB latency timer), so a full scan at one
        baud rate takes about 17 s on a U2D2. ``timeout_ms`` (0.1-1000) shortens the wait once
        the latency timer is at 1 ms.

        >>> from rx150lab.dynamixel import ServoBus
        >>> ServoBus("sim").scan("1-6")
        Traceback (most recent call last):
        ...
        rx150lab.dynamixel.errors.ArgumentTypeError: ids: '1-6' is a string, not servo IDs; ...
        """
        id_list = list(range(MAX_ID + 1)) if ids is None else list(
            servo_ids.servo_ids(ids, self.model))
        bauds = self._scan_bauds(baud_rates)
        if timeout_ms is not None:
            lo, hi = SCAN_TIMEOUT_MS
            timeout_ms = arguments.real_scalar(timeout_ms, "timeout_ms", lo=lo, hi=hi, unit="ms",
                                               errors=ARGUMENT_ERRORS)
        retries = arguments.integer(retries, "retries", lo=SCAN_RETRIES[0], hi=SCAN_RETRIES[1],
                                    errors=ARGUMENT_ERRORS)
        if progress is not None and not callable(progress):
            raise ArgumentTypeError(f"progress: {progress!r} is not callable; give a function "
                                    f"progress(done, total, baud_rate, found) or None")
        original = self.baud_rate
        total, done, hits = len(id_list) * len(bauds), 0, []
        try:
            for baud in bauds:
                if baud != self.baud_rate:
                    self._set_port_baud(baud)
                for servo_id in id_list:
                    hit = self._scan_one(servo_id, baud, timeout_ms, retries)
                    if hit is not None:
                        hits.append(hit)
                    done += 1
                    if progress is not None:
                        progress(done, total, baud, len(hits))
        finally:
            self._restore_baud(original)
        return hits

    def _scan_bauds(self, baud_rates) -> list[int]:
        supported = [b for b in BAUD_RATES.values() if self.port.getCFlagBaud(b) > 0]
        if baud_rates is None:
            return [self.baud_rate]
        if isinstance(baud_rates, str):
            if baud_rates == "all":
                return supported
            raise ArgumentTypeError(f"baud_rates: {baud_rates!r}; give 'all' or a list of rates "
                                    f"in bps, e.g. [57600, 1000000]")
        if isinstance(baud_rates, numbers.Integral):
            baud_rates = [baud_rates]
        try:
            bauds = list(baud_rates)
        except TypeError:
            raise ArgumentTypeError(f"baud_rates: {baud_rates!r} is not a list of baud rates; "
                                    f"give e.g. [57600, 1000000] or 'all'") from None
        text = ", ".join(map(str, supported))
        if not bauds:
            raise ArgumentError(f"baud_rates: no baud rate given; give some of {text} or 'all'")
        for b in bauds:
            if isinstance(b, bool) or not isinstance(b, numbers.Integral) or b not in supported:
                raise ArgumentError(f"baud_rates: {b!r} is not an X-series baud rate this port "
                                    f"can use; choose from {text} (bps)")
        if len(set(bauds)) != len(bauds):
            raise ArgumentError(f"baud_rates: {bauds} lists a rate twice; give each once")
        return [int(b) for b in bauds]

    def _scan_one(self, servo_id: int, baud: int, wait: float | None,
                  retries: int) -> ScanHit | None:
        def once():
            result, error, model_number, firmware = self._ping_once(servo_id, wait)
            return (error, model_number, firmware), result, servo_id

        found, _, garbled = self._retry(once, retries)
        if found is None:
            return ScanHit(servo_id, baud, None, "?", None, garbled=True) if garbled else None
        error, model_number, firmware = found
        try:
            name = table_for(model_number).model_name
        except KeyError:
            name = f"unknown model {model_number}"
        return ScanHit(servo_id, baud, model_number, name, firmware, alert=bool(error & ALERT))


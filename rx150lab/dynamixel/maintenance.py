"""Servo maintenance: reboot, factory reset, a new ID, a new baud rate; each verified by ping.

Part of ``ServoBus`` (a base class). These are what ``rx150lab reboot``, ``set-id`` and
``set-baud`` run.

>>> from rx150lab.dynamixel import ServoBus
>>> bus = ServoBus("sim")
>>> bus.set_id(6, 16); bus.ping(16).model_name
'XL430-W250'
"""

from __future__ import annotations

import time

from dynamixel_sdk.robotis_def import COMM_SUCCESS

from .. import arguments
from . import servo_ids
from .control_table import BAUD_RATES, FACTORY_BAUD_RATE, FACTORY_ID, TABLES, XM430_W350
from .errors import (
    ARGUMENT_ERRORS,
    ArgumentError,
    ServoCommunicationError,
    ServoIdTaken,
    ServoNotResponding,
    ServoRangeError,
    servo_label,
)
from .protocol import FACTORY_RESET_KEEP
from .register_units import si_to_register
from .servo_ids import ServoRef
from .transactions import fmt_baud

__all__ = ["Maintenance", "FACTORY_RESET_OPTIONS", "REBOOT_TIMEOUT"]

#: Factory Reset: what the reset keeps -> the instruction's parameter.
FACTORY_RESET_OPTIONS = FACTORY_RESET_KEEP
#: The range of ``reboot(timeout=...)``, s (a servo answers about 0.5 s after a reboot).
REBOOT_TIMEOUT = (0.05, 30.0)
#: Realtime Tick .. Present Position: bytes that differ between two servos answering to one ID,
#: so a Read of them garbles when two do.
_LIVE_SPAN = (XM430_W350["realtime_tick"].address,
              XM430_W350["present_position"].end - XM430_W350["realtime_tick"].address)


class Maintenance:
    """Reboot, factory reset, set_id, set_baud (part of ServoBus)."""

    def _wait_for(self, servo_id: int, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while True:
            result, *_ = self._ping_once(servo_id, None)
            if result == COMM_SUCCESS:
                return True
            if time.monotonic() > deadline:
                return False

    def reboot(self, servo_id: ServoRef, *, timeout: float = 2.0) -> None:
        """Reboot a servo (clears a hardware error such as Overload; RAM, so torque and profiles,
        back to power-on values; EEPROM kept) and wait up to ``timeout`` seconds until it answers
        again.

        >>> from rx150lab.dynamixel import ServoBus
        >>> ServoBus("sim").reboot(2)
        """
        servo_id = self._sid(servo_id)
        lo, hi = REBOOT_TIMEOUT
        timeout = arguments.real_scalar(timeout, "timeout", lo=lo, hi=hi, unit="s",
                                        errors=ARGUMENT_ERRORS)
        self._transact(servo_id, self._txrx(servo_id, "reboot"), what="reboot",
                       check_alert=False)
        self._forget(servo_id)
        if not self._wait_for(servo_id, timeout):
            raise ServoNotResponding(servo_id, port=self.port_name, baud_rate=self.baud_rate,
                                     timeout_ms=timeout * 1000, register="a ping after reboot")

    def factory_reset(self, servo_id: ServoRef, keep: str = "id_and_baud") -> tuple[int, int]:
        """Factory Reset: every register back to the factory default, except the ID and baud
        rate with ``keep="id_and_baud"`` (the default), the ID with ``keep="id"``, nothing with
        ``keep="nothing"`` (the servo then answers at ID 1, 57600 bps). Interbotix's settings
        (reverse bits, position limits, Return Delay Time 0) are lost too. Returns where the
        servo answers now: (id, baud_rate)."""
        servo_id = self._sid(servo_id)
        if not isinstance(keep, str) or keep not in FACTORY_RESET_OPTIONS:
            raise ArgumentError(f"keep: {keep!r}; give one of "
                                f"{', '.join(map(repr, FACTORY_RESET_OPTIONS))}")
        self.torque_off(servo_id)
        self._transact(servo_id, self._txrx(servo_id, "factoryReset", FACTORY_RESET_OPTIONS[keep]),
                       what="factory reset", check_alert=False)
        self._forget(servo_id)
        new_id = servo_id if keep != "nothing" else FACTORY_ID
        new_baud = self.baud_rate if keep == "id_and_baud" else FACTORY_BAUD_RATE
        self._verify_at(new_id, new_baud, "after the factory reset")
        return new_id, new_baud

    def _verify_at(self, servo_id: int, baud_rate: int, when: str) -> None:
        """Ping ``servo_id`` at ``baud_rate`` (the port comes back to its own rate)."""
        original = self.baud_rate
        try:
            if baud_rate != original:
                self._set_port_baud(baud_rate)
            ok = self._wait_for(servo_id, 1.0)
        finally:
            self._restore_baud(original)
        if not ok:
            raise ServoNotResponding(servo_id, port=self.port_name, baud_rate=baud_rate,
                                     register=f"a ping {when}")

    def set_id(self, old_id: ServoRef, new_id: int) -> None:
        """Change a servo's ID (EEPROM: torque off first, then verified by pinging the new ID).
        Refuses an ID another servo already answers to, and a bus where two servos answer to
        ``old_id`` (both would change).

        >>> from rx150lab.dynamixel import ServoBus
        >>> bus = ServoBus("sim")
        >>> bus.set_id(6, 5)
        Traceback (most recent call last):
        ...
        rx150lab.dynamixel.errors.ServoIdTaken: ID 5 is taken: servo 5 (wrist_rotate), ...
        """
        old_id = self._sid(old_id, "old_id")
        if isinstance(new_id, str):
            raise ArgumentError(f"new_id: {new_id!r}; give the new ID as a number 0-252")
        new_id = servo_ids.servo_id(new_id, self.model, "new_id")
        if new_id == old_id:
            self.ping(old_id)   # nothing to change, but the servo must be there
            return
        taken = self._scan_one(new_id, self.baud_rate, None, self.retries)
        if taken is not None:
            model = f", an {taken.model_name}," if taken.model_number in TABLES else ""
            raise ServoIdTaken(old_id, f"ID {new_id} is taken: {servo_label(new_id)}{model} "
                                       f"already answers to it on {self.port_name}. Choose a "
                                       f"free ID (`rx150lab scan` lists the IDs in use); nothing "
                                       f"was changed.")
        self.ping(old_id)
        # Two servos sharing old_id would both take the new ID: their reads garble, so refuse.
        self.read_block(old_id, *_LIVE_SPAN)
        self.torque_off(old_id)
        reg = self.register(old_id, "id")
        try:
            self.write(old_id, reg, new_id)
        except ServoNotResponding:
            pass   # the reply may come from the new ID, which the SDK skips: verify below
        self._forget(old_id)
        self._verify_at(new_id, self.baud_rate, f"after changing ID {old_id} to {new_id}")

    def set_baud(self, servo_id: ServoRef, baud_rate: int) -> None:
        """Change a servo's baud rate (bps; EEPROM, torque off first) and verify by pinging it at
        the new rate. The port stays at its rate: change every servo, then reopen at the new one.
        """
        servo_id = self._sid(servo_id)
        code = si_to_register("baud_rate", baud_rate)
        baud_rate = BAUD_RATES[code]
        if self.port.getCFlagBaud(baud_rate) <= 0:
            raise ServoRangeError(servo_id, f"{fmt_baud(baud_rate)} is an X-series rate but "
                                            f"dynamixel_sdk's PortHandler cannot open a port at "
                                            f"it, so {servo_label(servo_id)} would be unreachable;"
                                            f" nothing was sent.")
        self.torque_off(servo_id)
        try:
            self.write(servo_id, "baud_rate", code)
        except (ServoNotResponding, ServoCommunicationError):
            pass   # the servo may reply at its new rate already: verify below
        self._verify_at(servo_id, baud_rate, f"after changing its baud rate to "
                                             f"{fmt_baud(baud_rate)}")

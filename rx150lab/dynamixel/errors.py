"""Exceptions of the servo layer. Each message says what happened, to which servo, and what to do.

>>> str(ServoNotResponding(3, port="/dev/ttyUSB0", baud_rate=1_000_000, timeout_ms=34))[:46]
'servo 3 (elbow) did not answer on /dev/ttyUSB0'
"""

from __future__ import annotations

from ..arguments import Errors
from ..model import RX150

__all__ = [
    "DynamixelError",
    "ArgumentError",
    "ArgumentTypeError",
    "PortError",
    "PortDisappeared",
    "PortNotFound",
    "PortPermissionDenied",
    "PortBusy",
    "ServoError",
    "ServoNotResponding",
    "ServoCommunicationError",
    "ServoAccessError",
    "ServoRangeError",
    "ServoHardwareError",
    "ServoIdTaken",
    "UnknownRegister",
    "ARGUMENT_ERRORS",
    "servo_label",
    "hardware_error_names",
    "hardware_error_message",
]


def servo_label(servo_id: int) -> str:
    """'servo 3 (elbow)', or 'servo 9' for an ID the RX150 does not use."""
    name = RX150.servo_name(servo_id)
    return f"servo {servo_id}" if name == "unknown" else f"servo {servo_id} ({name})"


def _baud(baud_rate: int | None) -> str:
    if baud_rate is None:
        return ""
    return f" at {baud_rate / 1e6:g} Mbps" if baud_rate >= 1_000_000 else f" at {baud_rate} bps"


class DynamixelError(Exception):
    """Base class of every servo-layer error."""


class ArgumentError(DynamixelError, ValueError):
    """A bad argument (a servo ID out of range, a duplicate, NaN, a wrong length...), refused
    before anything was sent. Also a ValueError."""


class ArgumentTypeError(DynamixelError, TypeError):
    """An argument of the wrong type (a string where servo IDs go, a float ID...), refused
    before anything was sent. Also a TypeError."""


#: What the argument checks raise in the bus layer (``rx150lab.arguments``' ``errors=``)
ARGUMENT_ERRORS = Errors(ArgumentTypeError, ArgumentError)


class PortError(DynamixelError):
    """The serial port could not be used."""


class PortDisappeared(PortError):
    """The port failed in the middle of a transaction: the device went away (a U2D2 unplugged,
    a simulator's pseudo-terminal closed). The bus reopens it on its next call."""


class PortNotFound(PortError):
    """No device at that path."""


class PortPermissionDenied(PortError):
    """The device exists but this user may not open it."""


class PortBusy(PortError):
    """Another program (or another object in this one) holds the port."""


class ServoError(DynamixelError):
    """An error about one servo; ``servo_id`` says which."""

    def __init__(self, servo_id: int, message: str):
        self.servo_id = servo_id
        super().__init__(message)


class ServoNotResponding(ServoError):
    """No status packet came back."""

    def __init__(self, servo_id: int, port: str = "", baud_rate: int | None = None,
                 timeout_ms: float | None = None, register: str | None = None):
        self.port, self.baud_rate, self.register = port, baud_rate, register
        within = f" (no status packet within {timeout_ms:.0f} ms)" if timeout_ms else \
            " (no status packet)"
        what = f" to a request for {register}" if register else ""
        super().__init__(
            servo_id,
            f"{servo_label(servo_id)} did not answer{what} on {port or 'the bus'}{_baud(baud_rate)}"
            f"{within}. Check that the arm has 12 V power and the cable is seated, that no other "
            f"program (DYNAMIXEL Wizard, the ROS driver) holds the port, and run `rx150lab scan` "
            f"to see which IDs and baud rates answer.",
        )


class ServoCommunicationError(ServoError):
    """Replies arrived but were corrupted (CRC errors) even after retries."""


class ServoAccessError(ServoError):
    """Access Error (0x07): a read-only register, or an EEPROM register while torque is on."""


class ServoRangeError(ServoError, ValueError):
    """A value outside a register's range or limits (checked before sending, or Data Range/Limit
    Error from the servo). Also a ValueError, as every wrong value is: ``except ValueError``
    catches a goal beyond a joint limit as it catches a NaN goal."""


class ServoHardwareError(ServoError):
    """The servo reports Hardware Error Status bits (the Alert bit was set)."""

    def __init__(self, servo_id: int, message: str, bits: int = 0):
        self.bits = bits
        super().__init__(servo_id, message)

    @classmethod
    def from_bits(cls, servo_id: int, bits: int) -> ServoHardwareError:
        """The error for a Hardware Error Status value, with the fix for each bit set."""
        return cls(servo_id, hardware_error_message(servo_id, bits), bits)


class ServoIdTaken(ServoError):
    """``set_id`` refused: another servo already answers to the new ID."""


class UnknownRegister(ServoError):
    """A register name this servo's model does not have (e.g. ``present_current`` on an XL430)."""


#: What to do about each Hardware Error Status bit (names in control_table.HARDWARE_ERROR_BITS).
HARDWARE_ERROR_FIXES = {
    0: "The supply voltage is outside the servo's Min/Max Voltage Limit: check that the 12 V "
       "supply is on, rated for the arm (a weak supply sags under load) and plugged into the "
       "U2D2 power hub.",
    2: "The servo is too hot: let it cool for a few minutes and lighten the load (shorter reach, "
       "lighter payload, fewer seconds holding a pose against gravity).",
    3: "The motor encoder misbehaves: if a reboot does not clear it, the servo needs service.",
    4: "The servo saw an electrical shock (a wiring or power fault): check the cables and the "
       "supply; if a reboot does not clear it, replace the servo.",
    5: "The arm was pushing against something it could not move (the table, an obstacle, or the "
       "gripper squeezing an object in position mode). Clear the obstruction.",
}


def hardware_error_names(bits: int) -> list[str]:
    """Names of the Hardware Error Status bits that are set.

    >>> hardware_error_names(0b100100)
    ['Overheating', 'Overload']
    """
    from .control_table import HARDWARE_ERROR_BITS

    return [name for bit, name in HARDWARE_ERROR_BITS.items() if bits >> bit & 1]


def hardware_error_message(servo_id: int, bits: int) -> str:
    """The ServoHardwareError message for a Hardware Error Status value.

    >>> hardware_error_message(2, 32)[:60]
    'servo 2 (shoulder) reports Overload (Hardware Error Status b'
    >>> "Then reboot it: `bus.reboot(2)` or `rx150lab reboot 2`" in hardware_error_message(2, 32)
    True
    """
    from .control_table import FACTORY_SHUTDOWN, HARDWARE_ERROR_BITS

    set_bits = [b for b in HARDWARE_ERROR_BITS if bits >> b & 1]
    what = " and ".join(f"{HARDWARE_ERROR_BITS[b]} (Hardware Error Status bit {b})"
                        for b in set_bits) or f"Hardware Error Status {bits:#04x}"
    fixes = " ".join(HARDWARE_ERROR_FIXES[b] for b in set_bits)
    # The factory Shutdown value: these errors turn the torque off.
    off = " and has turned its torque off" if bits & FACTORY_SHUTDOWN else ""
    return (f"{servo_label(servo_id)} reports {what}{off}. {fixes} "
            f"Then reboot it: `bus.reboot({servo_id})` or `rx150lab reboot {servo_id}` (a "
            f"reboot is the only way to clear the error and turn torque back on).").replace(
                "  ", " ")

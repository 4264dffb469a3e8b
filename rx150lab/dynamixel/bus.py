"""ServoBus: the RX150's servos by ID and register name, over the stock ``dynamixel_sdk``.

Everything goes through ``dynamixel_sdk.PacketHandler(2.0)`` and its ``GroupSyncRead`` /
``GroupSyncWrite`` / ``GroupBulkRead``, on a real ``PortHandler`` (a U2D2) or the simulated arm's
port: the same code drives both, and nothing here knows which one it is. What ServoBus adds is
what the SDK leaves to you: register names instead of addresses, signed values, SI units, range
checks before anything is sent, bounded retries of lost or corrupted replies, the Alert bit
turned into the servo's decoded Hardware Error Status, a port that recovers after it vanished,
and an exception naming the servo, the register and the fix for every failure.

ServoBus is assembled from one module per concern: ``transactions`` (the port, the lock, the
retry loop, a vanished port), ``scan`` (ping and scan), ``group`` (Sync/Bulk reads and writes),
``configuration`` (torque, modes, profiles), ``maintenance`` (reboot, factory reset, ID, baud);
``register_units`` holds the SI conversions and ``arguments`` the checks of what it is given.
This module has the registers and the single-servo reads and writes.

IDs: ``ids`` arguments take one ID, a joint name ("shoulder"), or a sequence of either;
``ids=None`` is the arm's joints (1-5, what ``fk`` takes), ``ids="all"`` every servo with the
gripper. Units: the named readers (``read_positions``, ...) give SI; ``read``, ``write``,
``sync_read`` and ``sync_write`` by register name are raw register units unless ``si=True``.

>>> bus = ServoBus("sim")                                   # a fresh simulated RX150
>>> bus.ping(2).model_name
'XM430-W350'
>>> bus.read_positions().round(2).tolist()                 # the arm's five joints, rad
[0.0, -1.8, 1.55, 0.8, 0.0]
>>> bus.close()
"""

from __future__ import annotations

import dynamixel_sdk as sdk
import numpy as np
from dynamixel_sdk.robotis_def import COMM_SUCCESS
from numpy.typing import ArrayLike

from .. import arguments
from ..model import RX150, ArmModel
from . import servo_ids
from .configuration import Configuration
from .control_table import (
    EEPROM_LAST_ADDRESS,
    REGISTER_NAMES,
    TABLE_SIZE,
    XM430_W350,
    ControlTable,
    DriveMode,
    OperatingMode,
    Register,
    StatusReturnLevel,
    register_named,
    suggest_registers,
)
from .errors import (
    ARGUMENT_ERRORS,
    ArgumentError,
    ArgumentTypeError,
    DynamixelError,
    ServoAccessError,
    ServoError,
    ServoHardwareError,
    ServoRangeError,
    UnknownRegister,
    hardware_error_names,
    servo_label,
)
from .group import GroupTransfers
from .maintenance import FACTORY_RESET_OPTIONS, Maintenance
from .protocol import ALERT, ERROR_MASK, ERROR_NAMES, MAX_ID, STATUS_OVERHEAD, ErrorCode
from .register_units import (
    NO_SI_UNIT,
    Conversion,
    as_register_int,
    check_form,
    conversion,
    decode,
    register_to_si,
    si_to_register,
    si_unit,
)
from .scan import ScanHit, Scanning, ServoInfo
from .servo_ids import Ids, ServoRef
from .transactions import Transactions, require_open

__all__ = [
    "ServoBus",
    "ServoInfo",
    "ScanHit",
    "register_to_si",
    "si_to_register",
    "si_unit",
    "FACTORY_RESET_OPTIONS",
    "RETRIES",
]

#: The range of ``ServoBus(retries=...)``.
RETRIES = (0, 10)
_HARDWARE_ERROR_STATUS = XM430_W350["hardware_error_status"]   # same address on both models
_KNOWN = frozenset(REGISTER_NAMES)


def _limit_names(reg: Register) -> str:
    return " and ".join(n.lstrip("-") for n in reg.limit_by)


class ServoBus(Configuration, Maintenance, GroupTransfers, Scanning, Transactions):
    """The servos on one port, by ID and register name.

    ``port`` is "sim" (a fresh simulated RX150), a device name ("/dev/ttyUSB0", "COM5") or an
    opened ``dynamixel_sdk.PortHandler`` (such as ``open_port("sim", pace_wire=True)``).
    ``retries`` (0-10) is how many times a lost or corrupted reply is retried before an
    exception. If the port disappears (a U2D2 unplugged), the call raises ``PortDisappeared``
    and the next call reopens it; ``reconnect()`` does so at once, or moves to another device.

    >>> with ServoBus("sim") as bus:
    ...     bus.torque_off()
    ...     bus.write(1, "goal_position", 0.5, si=True)   # RAM registers are fine with torque off
    ...     round(bus.read(1, "goal_position", si=True), 3)
    0.5
    """

    def __init__(self, port: str | sdk.PortHandler = "sim", baud_rate: int = 1_000_000,
                 model: ArmModel = RX150, retries: int = 2):
        if not isinstance(model, ArmModel):
            raise ArgumentTypeError(f"model: {model!r} is not an ArmModel (such as RX150)")
        self.model = model
        self.retries = arguments.integer(retries, "retries", lo=RETRIES[0], hi=RETRIES[1],
                                         errors=ARGUMENT_ERRORS)
        if isinstance(port, str):
            from .port import open_port

            port = open_port(port, baud_rate)
        elif not all(hasattr(port, m) for m in ("writePort", "readPort", "setBaudRate")):
            raise ArgumentTypeError(f"port: {port!r} is neither a port name ('sim', "
                                    f"'/dev/ttyUSB0') nor a dynamixel_sdk PortHandler")
        else:
            require_open(port)
        self._init_transactions(port)
        self._tables: dict[int, ControlTable] = {}
        self._eeprom: dict[int, dict[str, int]] = {}   # cached EEPROM values, per servo
        # Derived from _tables and _eeprom, rebuilt on demand; cleared whenever either changes.
        self._ranges: dict[tuple, tuple] = {}
        self._groups: dict[tuple, list[Register]] = {}
        self._no_reply_writes: set[int] = set()        # servos with Status Return Level < 2
        self._sync_readers: dict[tuple, object] = {}
        self._sync_writers: dict[tuple, object] = {}
        self._valid_ids: dict[tuple, tuple[int, ...]] = {}
        self._arm_ids = servo_ids.servo_ids(None, model)
        if port.getBaudRate() != baud_rate:
            from .port import SDK_BAUD_RATES

            if baud_rate not in SDK_BAUD_RATES:
                raise ArgumentError(f"baud_rate: {baud_rate!r}; choose one of "
                                    f"{', '.join(map(str, SDK_BAUD_RATES))}")
            self._set_port_baud(baud_rate)

    def __repr__(self) -> str:
        return f"<ServoBus {self.port_name} at {self.baud_rate} bps>"

    # -- IDs and what is cached about the servos --

    def _ids(self, ids) -> tuple[int, ...]:
        if ids is None:
            return self._arm_ids
        plain = type(ids) in (tuple, list) and all(type(i) is int for i in ids)
        if plain:   # the control-loop case: checked once, then looked up
            key = tuple(ids)
            hit = self._valid_ids.get(key)
            if hit is not None:
                return hit
        out = servo_ids.servo_ids(ids, self.model)
        if plain and len(self._valid_ids) < 256:
            self._valid_ids[key] = out
        return out

    def _sid(self, servo_id, what: str = "servo_id") -> int:
        """One servo ID, from an ID or a joint name ("shoulder" -> 2)."""
        if type(servo_id) is int and 0 <= servo_id <= MAX_ID:
            return servo_id
        return servo_ids.servo_id(servo_id, self.model, what)

    def _forget(self, servo_id: int) -> None:
        """Drop what is cached about a servo (after a reboot, reset or ID change)."""
        self._tables.pop(servo_id, None)
        self._eeprom.pop(servo_id, None)
        self._ranges.clear()
        self._groups.clear()
        self._no_reply_writes.discard(servo_id)

    def _forget_all(self) -> None:
        """Drop everything learned about the servos and the port's group objects (after the
        port was lost or replaced). Status Return Level settings are kept: they survive a
        reconnect unless the servos were power-cycled."""
        for cache in (self._tables, self._eeprom, self._ranges, self._groups,
                      self._sync_readers, self._sync_writers):
            cache.clear()

    # -- status packets --

    def _check_status(self, servo_id: int, error: int, register: Register | None, value,
                      check_alert: bool) -> None:
        # The Alert bit explains the other errors (a tripped servo refuses torque), so first.
        if error & ALERT and check_alert:
            bits = self.hardware_error_status(servo_id)
            if bits:
                raise ServoHardwareError.from_bits(servo_id, bits)
        code = error & ERROR_MASK
        if code:
            raise self._status_error(servo_id, code, register, value)

    def _status_error(self, servo_id: int, code: int, reg: Register | None, value) -> ServoError:
        who = servo_label(servo_id)
        tag = f"({ERROR_NAMES.get(code, 'error')} {code:#04x})"
        what = f"{reg.name} = {value}" if reg is not None and value is not None else \
            (reg.name if reg is not None else "the instruction")
        if code == ErrorCode.ACCESS:
            if reg is not None and reg.area == "EEPROM":
                return ServoAccessError(
                    servo_id,
                    f"{who} refused the write of {reg.name} {tag}: {reg.name} is in EEPROM "
                    f"(addresses 0-{EEPROM_LAST_ADDRESS}), which a servo accepts only with torque "
                    f"off. Turn torque off first (`bus.torque_off({servo_id})`; support the arm, "
                    f"it goes limp), write, then turn torque back on.")
            if reg is not None and not reg.writable:
                return ServoAccessError(servo_id, f"{who}: {reg.name} is read-only {tag}.")
            return ServoAccessError(servo_id, f"{who} refused access to {what} {tag}.")
        if code == ErrorCode.DATA_RANGE:
            return self._data_range_error(servo_id, reg, value, f"{who} refused {what} {tag}")
        if code == ErrorCode.DATA_LIMIT:
            return self._data_limit_error(servo_id, reg, value, f"{who} refused {what} {tag}")
        if code == ErrorCode.RESULT_FAIL:
            return ServoError(servo_id, f"{who} failed to process {what} {tag}. Retry; if it "
                                        f"persists, reboot the servo (`bus.reboot({servo_id})` "
                                        f"or `rx150lab reboot {servo_id}`).")
        return ServoError(servo_id, f"{who} rejected {what} {tag}; this is a bug in the calling "
                                    f"code or in rx150lab (a malformed instruction).")

    def _data_range_error(self, servo_id: int, reg: Register | None, value,
                          head: str) -> ServoRangeError:
        if reg is None or reg.min is None or value is None:
            return ServoRangeError(servo_id, f"{head}: a value or address outside what the "
                                             f"servo accepts. Nothing changed on the servo.")
        if not reg.min <= value <= reg.max:
            span = self._range_text(servo_id, reg, reg.min, reg.max)
            return ServoRangeError(servo_id, f"{head}: outside the register's range {span}.")
        try:
            lo, hi = self._limit_range(servo_id, reg)
        except DynamixelError:
            lo, hi = reg.min, reg.max
        inside = f", which is inside its allowed range {self._range_text(servo_id, reg, lo, hi)}"
        if reg.name == "operating_mode":
            table = self.table(servo_id)
            modes = ", ".join(f"{n} ({c})" for c, n in table.operating_modes.items())
            return ServoRangeError(servo_id, f"{head}: the {table.model_name} has no operating "
                                             f"mode {value}; its modes are {modes}.")
        if reg.name.startswith("goal_") and self._watchdog_tripped(servo_id):
            return ServoRangeError(
                servo_id,
                f"{head} because its Bus Watchdog has tripped (bus_watchdog reads -1: no "
                f"instruction arrived within the watchdog time while torque was on), not because "
                f"of the value{inside}. Goal registers refuse writes until the watchdog is "
                f"cleared: `bus.write({servo_id}, \"bus_watchdog\", 0)`, then send the goal again.")
        return ServoRangeError(
            servo_id,
            f"{head}{inside}: the servo's firmware accepts less here than the control table says "
            f"(see the register in the ROBOTIS e-manual for its model). Nothing changed on the "
            f"servo.")

    def _watchdog_tripped(self, servo_id: int) -> bool:
        try:
            return self.read(servo_id, "bus_watchdog", check_alert=False) == -1
        except DynamixelError:
            return False

    def _data_limit_error(self, servo_id: int, reg: Register | None, value,
                          head: str) -> ServoRangeError:
        if reg is None or reg.limit_by is None:
            return ServoRangeError(servo_id, f"{head}: beyond a limit the servo enforces. Command "
                                             f"a value inside it.")
        self._eeprom.pop(servo_id, None)   # the cache allowed it: the servo knows better
        self._ranges.clear()
        try:
            lo, hi = self._limit_range(servo_id, reg)
        except DynamixelError:
            return ServoRangeError(servo_id, f"{head}: beyond the limit set by "
                                             f"{_limit_names(reg)}. Command a value inside it.")
        now = f"{lo}..{hi} {reg.unit}, set by {_limit_names(reg)} as the servo reports them now"
        if value is not None and lo <= value <= hi:
            return ServoRangeError(servo_id, f"{head}, although {value} is inside its limit {now} "
                                             f"(the limits changed during the write?). Send it "
                                             f"again.")
        return ServoRangeError(servo_id, f"{head}: beyond its limit {now}. Command a value inside "
                                         f"the limit (or, knowing why, change the limit with "
                                         f"torque off).")

    # -- models and registers --

    def table(self, servo_id: ServoRef) -> ControlTable:
        """The control table of a servo's model, found by ping (Model Number) and cached."""
        servo_id = self._sid(servo_id)
        table = self._tables.get(servo_id)
        if table is None:
            self.ping(servo_id)
            table = self._tables[servo_id]
        return table

    def _known_register(self, servo_id: int, register) -> None:
        """Refuse a register that no model has before any servo is asked."""
        if isinstance(register, Register):
            return
        if not isinstance(register, str):
            raise ArgumentTypeError(f"register: {arguments.show(register)} is not a register "
                                    f"name; give one such as 'present_position'")
        if register not in _KNOWN:
            raise UnknownRegister(servo_id, f"no servo register is called {register!r}."
                                            f"{suggest_registers(register)}")

    def register(self, servo_id: ServoRef, register: str | Register) -> Register:
        """A register of a servo's model, by name."""
        servo_id = self._sid(servo_id)
        if isinstance(register, Register):
            return register
        self._known_register(servo_id, register)
        table = self.table(servo_id)
        try:
            return table[register]
        except KeyError as exc:
            raise UnknownRegister(servo_id, f"{servo_label(servo_id)} is an {table.model_name}: "
                                            f"{exc.args[0]}") from None

    def _eeprom_value(self, servo_id: int, name: str) -> int:
        cache = self._eeprom.setdefault(servo_id, {})
        if name not in cache:
            cache[name] = self.read(servo_id, name, check_alert=False)
        return cache[name]

    def _time_based(self, servo_id: int) -> bool:
        return bool(self._eeprom_value(servo_id, "drive_mode") & DriveMode.TIME_BASED_PROFILE)

    def _limit_range(self, servo_id: int, reg: Register) -> tuple[int, int]:
        """The run-time range of a Goal register (position, velocity, current, PWM limits)."""
        if reg.limit_by is None:
            return reg.min, reg.max
        key = (servo_id, reg.name)
        cached = self._ranges.get(key)
        if cached is None:
            cached = self._ranges[key] = self._limit_range_uncached(servo_id, reg)
        return cached

    def _limit_range_uncached(self, servo_id: int, reg: Register) -> tuple[int, int]:
        lo, hi = reg.min, reg.max
        if reg.name == "goal_position" and \
                self._eeprom_value(servo_id, "operating_mode") != OperatingMode.POSITION:
            return lo, hi   # the position limits apply in (single-turn) position mode only
        bounds = []
        for name in reg.limit_by:
            v = self._eeprom_value(servo_id, name.lstrip("-"))
            bounds.append(-v if name.startswith("-") else v)
        return max(lo, bounds[0]), min(hi, bounds[1])

    def _remember_eeprom(self, servo_id: int, name: str, value: int) -> None:
        self._eeprom.setdefault(servo_id, {})[name] = value
        self._ranges.clear()   # a limit register may have changed

    # -- values: checks and SI --

    def _conversion(self, servo_id: int, reg: Register) -> Conversion | None:
        return conversion(reg, time_based=" or " in reg.unit and self._time_based(servo_id))

    def _to_si(self, servo_id: int, reg: Register, value):
        c = self._conversion(servo_id, reg)
        return c.to_si(value) if c else value

    def _range_text(self, servo_id: int, reg: Register, lo: int, hi: int) -> str:
        narrowed = "" if (lo, hi) == (reg.min, reg.max) else f", narrowed by {_limit_names(reg)}"
        unit = "" if reg.unit in NO_SI_UNIT else f" {reg.unit}"
        c = self._conversion(servo_id, reg)
        if c is None or c.si_unit == "bps":
            return f"{lo}..{hi}{unit}{narrowed}"
        return f"{c.to_si(lo):.4g}..{c.to_si(hi):.4g} {c.si_unit} ({lo}..{hi}{unit}{narrowed})"

    def _check_value(self, servo_id: int, reg: Register, value, given: str | None = None) -> int:
        """The raw value to send, or an error before anything is sent."""
        if not reg.writable:
            raise ServoAccessError(servo_id, f"{servo_label(servo_id)}: {reg.name} is read-only "
                                             f"(the servo would answer Access Error 0x07).")
        if type(value) is int:   # the control-loop case
            raw = value
        else:
            try:
                raw = as_register_int(reg, value)
            except (ArgumentError, ArgumentTypeError) as exc:
                raise type(exc)(f"{servo_label(servo_id)}: {exc}") from None
        lo, hi = self._limit_range(servo_id, reg)
        if not lo <= raw <= hi:
            shown = given or arguments.show(raw, 30)
            raise ServoRangeError(
                servo_id, f"{servo_label(servo_id)}: {shown} is outside {reg.name}'s allowed "
                          f"range {self._range_text(servo_id, reg, lo, hi)}; nothing was sent.")
        return raw

    def _raw_values(self, ids: tuple[int, ...], regs: list[Register], values: list,
                    si: bool) -> list[int]:
        """The raw values for one register of several servos, every one checked first."""
        if not si:
            return [self._check_value(i, r, v) for i, r, v in zip(ids, regs, values)]
        convs = [self._conversion(i, r) for i, r in zip(ids, regs)]
        xs = []
        for i, r, c, v in zip(ids, regs, convs, values):
            if c is None or c.si_unit == "bps":
                xs.append(v)
                continue
            x = float(v)   # a finite number: _precheck saw to it
            lo, hi = self._si_bounds(i, r, c)
            if not lo <= x <= hi:
                lo_t, hi_t = self._limit_range(i, r)
                raise ServoRangeError(i, f"{servo_label(i)}: {x!r} {c.si_unit} is outside "
                                         f"{r.name}'s allowed range "
                                         f"{self._range_text(i, r, lo_t, hi_t)}; nothing was "
                                         f"sent.")
            xs.append(x)
        if convs[0] is not None and convs[0].si_unit != "bps" and \
                all(c is convs[0] for c in convs):
            raws = np.asarray(convs[0].from_si(np.array(xs, dtype=float))).reshape(-1).tolist()
        else:
            raws = [c.from_si(x) if c else x for c, x in zip(convs, xs)]
        return [self._check_value(i, r, raw, f"{x!r} {c.si_unit} ({r.name} {raw})" if c else None)
                for i, r, c, x, raw in zip(ids, regs, convs, xs, raws)]

    def _precheck(self, ids: tuple[int, ...], register: str | Register, values: list,
                  si: bool) -> None:
        """Refuse values of the wrong form (NaN, a string, a non-integer raw value) and unknown
        register names before any servo is asked."""
        self._known_register(ids[0], register)
        reg = register if isinstance(register, Register) else register_named(register)
        fast = reg.unit != "baud code"
        for i, v in zip(ids, values):
            if fast and (type(v) is int or (si and type(v) is float and v - v == 0.0)):
                continue   # an int, or a finite float in SI: the control-loop case
            try:
                check_form(reg, v, si)
            except (ArgumentError, ArgumentTypeError) as exc:
                raise type(exc)(f"{servo_label(i)}: {exc}") from None

    def _si_bounds(self, servo_id: int, reg: Register, c: Conversion) -> tuple[float, float]:
        """The SI span of a register's allowed range, widened by one register unit (rounding
        decides the edges)."""
        key = (servo_id, reg.name, c.si_unit)
        cached = self._ranges.get(key)
        if cached is None:
            lo, hi = self._limit_range(servo_id, reg)
            a, b = sorted((c.to_si(lo), c.to_si(hi)))
            step = abs(c.to_si(1) - c.to_si(0))
            cached = self._ranges[key] = (a - step, b + step)
        return cached

    def _after_write(self, servo_id: int, reg: Register, raw: int) -> None:
        if reg.area == "EEPROM":
            self._remember_eeprom(servo_id, reg.name, raw)
        if reg.name == "status_return_level":
            no_reply = raw < StatusReturnLevel.ALL
            (self._no_reply_writes.add if no_reply else self._no_reply_writes.discard)(servo_id)

    # -- single-servo reads and writes --

    def read(self, servo_id: ServoRef, register: str | Register, *, si: bool = False,
             check_alert: bool = True) -> int | float:
        """A register's value: **raw** register units (signed where the register is) unless
        ``si=True`` (SI; see ``register_units``).

        >>> bus = ServoBus("sim")
        >>> bus.read(4, "model_number"), bus.read(1, "baud_rate", si=True)
        (1060, 1000000)
        """
        servo_id = self._sid(servo_id)
        reg = self.register(servo_id, register)
        data, _ = self._transact(
            servo_id, self._txrx(servo_id, "readTxRx", reg.address, reg.size), register=reg,
            check_alert=check_alert, n_reply=STATUS_OVERHEAD + reg.size)
        if len(data) < reg.size:
            raise self._garbled(servo_id, reg.name, 1)
        value = decode(reg, data)
        if reg.area == "EEPROM":
            self._remember_eeprom(servo_id, reg.name, value)
        return self._to_si(servo_id, reg, value) if si else value

    def read_block(self, servo_id: ServoRef, address: int, length: int, *,
                   check_alert: bool = True) -> bytes:
        """``length`` raw bytes of the control table from ``address``, in one Read."""
        servo_id = self._sid(servo_id)
        address = arguments.integer(address, "address", lo=0, hi=TABLE_SIZE - 1,
                                    errors=ARGUMENT_ERRORS)
        length = arguments.integer(length, "length", lo=1, hi=TABLE_SIZE - address,
                                   errors=ARGUMENT_ERRORS)
        what = f"{length} bytes at address {address}"
        data, _ = self._transact(servo_id, self._txrx(servo_id, "readTxRx", address, length),
                                 what=what, check_alert=check_alert,
                                 n_reply=STATUS_OVERHEAD + length)
        if len(data) < length:
            raise self._garbled(servo_id, what, 1)
        return bytes(data)

    def write(self, servo_id: ServoRef, register: str | Register, value: float, *,
              si: bool = False, check_alert: bool = True) -> None:
        """Write a register (**raw** register units, or SI with ``si=True``), checked against its
        range and the servo's limits first.

        >>> bus = ServoBus("sim")
        >>> bus.write(2, "goal_position", 99999)
        Traceback (most recent call last):
        ...
        rx150lab.dynamixel.errors.ServoRangeError: servo 2 (shoulder): 99999 is outside ...
        """
        servo_id = self._sid(servo_id)
        if isinstance(value, np.ndarray) and value.ndim == 0:
            value = value.item()
        self._precheck((servo_id,), register, [value], si)
        reg = self.register(servo_id, register)
        raw = self._raw_values((servo_id,), [reg], [value], si)[0]
        data = list(raw.to_bytes(reg.size, "little", signed=reg.signed))
        if servo_id in self._no_reply_writes:   # Status Return Level < 2: no status to wait for
            result = self._locked(lambda: self.ph.writeTxOnly(self.port, servo_id, reg.address,
                                                              reg.size, data))
            if result != COMM_SUCCESS:
                raise self._comm_failure(result)
        else:
            self._transact(servo_id, self._txrx(servo_id, "writeTxRx", reg.address, reg.size,
                                                data),
                           register=reg, value=raw, check_alert=check_alert)
        self._after_write(servo_id, reg, raw)

    def hardware_error_status(self, servo_id: ServoRef) -> int:
        """Hardware Error Status (70): bit 0 Input Voltage, 2 Overheating, 3 Motor Encoder,
        4 Electrical Shock, 5 Overload (0 when healthy). Decode with ``hardware_errors``."""
        servo_id = self._sid(servo_id)
        reg = _HARDWARE_ERROR_STATUS
        data, _ = self._transact(servo_id, self._txrx(servo_id, "readTxRx", reg.address, 1),
                                 what=reg.name, check_alert=False, n_reply=STATUS_OVERHEAD + 1)
        if not data:
            raise self._garbled(servo_id, reg.name, 1)
        return data[0]

    def hardware_errors(self, servo_id: ServoRef) -> list[str]:
        """The names of the hardware errors a servo reports ([] when healthy).

        >>> ServoBus("sim").hardware_errors(2)
        []
        """
        return hardware_error_names(self.hardware_error_status(servo_id))

    # -- the named readings, in SI --

    def read_positions(self, ids: Ids = None, *, fast: bool = False, si: bool = True,
                       check_alert: bool = True) -> np.ndarray:
        """Present Position of several servos in one Sync Read: rad (ticks with ``si=False``).
        ``ids=None`` is the arm's joints, so ``fk(bus.read_positions())`` works; add the
        gripper by name or ID (``ids="all"``: all six). Like every named reading, it raises
        ``ServoHardwareError`` for a servo in alarm unless ``check_alert=False`` (to see where a
        tripped arm stands)."""
        return self.sync_read(ids, "present_position", si=si, fast=fast, check_alert=check_alert)

    def write_positions(self, ids: Ids, positions: ArrayLike, *, si: bool = True) -> None:
        """Goal Position of several servos in one Sync Write: rad (ticks with ``si=False``),
        one per servo, each checked against its limits first (one bad value: nothing is sent).
        ``ids=None`` is the arm's joints."""
        self._sync_write(ids, "goal_position", positions, si, "positions")

    def read_velocities(self, ids: Ids = None, *, si: bool = True,
                        check_alert: bool = True) -> np.ndarray:
        """Present Velocity of several servos: rad/s (0.229 rev/min units with ``si=False``)."""
        return self.sync_read(ids, "present_velocity", si=si, check_alert=check_alert)

    def read_voltage(self, servo_id: ServoRef, *, si: bool = True,
                     check_alert: bool = True) -> float:
        """Present Input Voltage: V (0.1 V units with ``si=False``; ``check_alert=False`` reads
        it from a servo in alarm, e.g. after an Input Voltage Error)."""
        return self.read(servo_id, "present_input_voltage", si=si, check_alert=check_alert)

    def read_current(self, servo_id: ServoRef, *, si: bool = True,
                     check_alert: bool = True) -> float:
        """Present Current: A (XM430 only: the XL430 has ``read_load`` instead)."""
        return self.read(servo_id, "present_current", si=si, check_alert=check_alert)

    def read_load(self, servo_id: ServoRef, *, si: bool = True,
                  check_alert: bool = True) -> float:
        """Present Load: a fraction of the maximum torque, -1..1 (XL430 only: the XM430 has
        ``read_current``)."""
        return self.read(servo_id, "present_load", si=si, check_alert=check_alert)

    def read_temperature(self, servo_id: ServoRef, *, check_alert: bool = True) -> float:
        """Present Temperature: °C (the register's unit is 1 °C; ``check_alert=False`` reads it
        from a servo in alarm, e.g. one that overheated).

        >>> 0 < ServoBus("sim").read_temperature("waist") < 80
        True
        """
        return self.read(servo_id, "present_temperature", si=True, check_alert=check_alert)

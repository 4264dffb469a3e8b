"""A simulated servo's control table as bytes: registers by name, and the rules a write obeys.

``RegisterFile`` holds the 662 bytes of one servo's control table (``control_table.py`` gives
the layout) and knows what the firmware checks before a write lands: a write starts at a
register and covers whole registers, read-only registers and (with torque on) the EEPROM area are
locked, values stay inside each register's range and inside the limits other registers set
(Goal Position within the position limits, Goal PWM within PWM Limit...). What a write then
*does* (torque, motion) is the servo's business (``servo.py``).

>>> from rx150lab.dynamixel.control_table import XL430_W250
>>> regs = RegisterFile(XL430_W250)
>>> regs.get("id"), regs.check(116, (5000).to_bytes(4, "little"), torque_on=False)[0]
(1, 6)
"""

from __future__ import annotations

import functools
import struct

from ..dynamixel import protocol as P
from ..dynamixel.control_table import (
    DRIVE_MODE_BITS,
    INDIRECT_RANGES,
    OPERATING_MODES,
    TABLE_SIZE,
    XM430_W350,
    ControlTable,
    Register,
)

__all__ = ["RegisterFile", "RESULT_FAIL", "INSTRUCTION", "CRC", "DATA_RANGE", "DATA_LENGTH",
           "DATA_LIMIT", "ACCESS", "GOALS", "as_bytes"]

# Error numbers as plain ints (status packets carry them; IntEnum reprs would leak into results)
RESULT_FAIL, INSTRUCTION, CRC, DATA_RANGE, DATA_LENGTH, DATA_LIMIT, ACCESS = (
    int(P.ErrorCode[n]) for n in ("RESULT_FAIL", "INSTRUCTION", "CRC", "DATA_RANGE",
                                  "DATA_LENGTH", "DATA_LIMIT", "ACCESS"))
#: the goal registers (a tripped bus watchdog refuses them)
GOALS = ("goal_pwm", "goal_current", "goal_velocity", "goal_position")
#: addresses of the 1-byte registers the simulator reads on every step (the same on both models)
(ADDR_ID, ADDR_BAUD_RATE, ADDR_RETURN_DELAY, ADDR_DRIVE_MODE, ADDR_OPERATING_MODE,
 ADDR_SECONDARY_ID, ADDR_SHUTDOWN, ADDR_TORQUE, ADDR_STATUS_RETURN_LEVEL, ADDR_REGISTERED,
 ADDR_HARDWARE_ERROR, ADDR_WATCHDOG) = (XM430_W350[n].address for n in (
    "id", "baud_rate", "return_delay_time", "drive_mode", "operating_mode", "secondary_id",
    "shutdown", "torque_enable", "status_return_level", "registered_instruction",
    "hardware_error_status", "bus_watchdog"))
_MODES = {name: value for value, name in OPERATING_MODES.items()}
#: Operating Mode values
MODE_VELOCITY, MODE_POSITION, MODE_PWM = _MODES["velocity"], _MODES["position"], _MODES["pwm"]
#: the modes that track Goal Position
POSITION_MODES = (MODE_POSITION, _MODES["extended_position"], _MODES["current_based_position"])
_BITS = {name: 1 << bit for bit, name in DRIVE_MODE_BITS.items()}
#: Drive Mode bits
DRIVE_REVERSE, DRIVE_TIME_BASED, DRIVE_TORQUE_ON_BY_GOAL = (
    _BITS["reverse"], _BITS["time_based_profile"], _BITS["torque_on_by_goal_update"])
#: (size, signed) -> the little-endian Struct of a register
_FORMATS = {(size, signed): struct.Struct("<" + (code if signed else code.upper()))
            for size, code in ((1, "b"), (2, "h"), (4, "i")) for signed in (False, True)}
#: first Indirect Data address: reads at or past it may need the indirection
INDIRECT_DATA_START = min(data0 for _a, data0, _n in INDIRECT_RANGES)


def as_bytes(value, name: str) -> bytes:
    """Bytes for the wire or the table: bytes, bytearray, memoryview or a list of ints 0-255
    (what the SDK passes), or a TypeError/ValueError naming ``name``."""
    if type(value) is list:  # what the SDK passes: bytes() checks each int is 0-255
        try:
            return bytes(value)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must hold ints 0-255 ({exc})") from None
    if isinstance(value, (bytes, bytearray, memoryview)):
        return bytes(value)
    if isinstance(value, str) or not hasattr(value, "__iter__"):
        raise TypeError(f"{name} must be bytes (or a list of ints 0-255), got "
                        f"{type(value).__name__} {value!r:.60}")
    try:
        return bytes(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must hold ints 0-255 ({exc})") from None


@functools.cache
def _limit_refs(limit_by: tuple[str, str]) -> tuple[tuple[int, str], tuple[int, str]]:
    """("-pwm_limit", "pwm_limit") -> ((-1, "pwm_limit"), (1, "pwm_limit"))."""
    lo, hi = ((-1 if r.startswith("-") else 1, r.lstrip("-")) for r in limit_by)
    return lo, hi


class _Layout:
    """What every servo of one model shares: its default image and the lookups by name."""

    def __init__(self, table: ControlTable):
        self.image = bytes(table.default_image())
        # Registers are read and set by name on every goal write: per register,
        # (unpack_from, address) and (pack_into, address, lowest, highest storable value).
        self.readers = {r.name: (_FORMATS[r.size, r.signed].unpack_from, r.address)
                        for r in table}
        self.packers = {
            r.name: (_FORMATS[r.size, r.signed].pack_into, r.address,
                     -(1 << (8 * r.size - 1)) if r.signed else 0,
                     (1 << (8 * r.size - (1 if r.signed else 0))) - 1)
            for r in table}
        self.starts = {r.address: r for r in table}  # the register starting at an address
        self.limit_by = {r.name: _limit_refs(r.limit_by) for r in table if r.limit_by}


_LAYOUTS: dict[int, _Layout] = {}
#: Indirect Data address -> the address of the Indirect Address register naming its target
_INDIRECT = {data0 + i: addr0 + 2 * i
             for addr0, data0, count in INDIRECT_RANGES for i in range(count)}


def default_image(table: ControlTable) -> bytearray:
    """A fresh copy of a model's factory control table (``ControlTable.default_image``, cached)."""
    layout = _LAYOUTS.get(table.model_number)
    if layout is None:
        layout = _LAYOUTS[table.model_number] = _Layout(table)
    return bytearray(layout.image)


class RegisterFile:
    """One servo's control table: ``mem`` (the bytes), typed access by name, write checks."""

    def __init__(self, table: ControlTable):
        if not isinstance(table, ControlTable):
            raise TypeError(f"table must be a ControlTable (control_table.XM430_W350 or "
                            f"XL430_W250), got {type(table).__name__}")
        self.table = table
        self.mem = default_image(table)
        layout = _LAYOUTS[table.model_number]
        self._readers, self._layout = layout.readers, layout.packers
        self.starts, self._limit_by = layout.starts, layout.limit_by
        self.indirect = _INDIRECT

    def get(self, name: str) -> int:
        """A register's value (signed where the register is)."""
        try:
            unpack, address = self._readers[name]
        except (KeyError, TypeError):
            self.table[name]  # raises the KeyError that names the model and the nearest names
            raise
        return unpack(self.mem, address)[0]

    def set(self, name: str, value: int) -> int:
        """Store a value without any checks, clamped to what the register holds; returns it."""
        try:
            pack, address, lo, hi = self._layout[name]
        except (KeyError, TypeError):
            self.table[name]
            raise
        v = max(lo, min(hi, int(value)))
        pack(self.mem, address, v)
        return v

    def read(self, address: int, length: int) -> tuple[int, bytes]:
        """The bytes a Read returns (Indirect Data resolved); Access Error past the table."""
        if address < 0 or length < 0 or address + length > TABLE_SIZE:
            return ACCESS, b""
        end = address + length
        mem = self.mem
        if end <= INDIRECT_DATA_START:
            return 0, bytes(mem[address:end])
        data = bytearray(mem[address:end])
        for a in range(address, end):
            pointer = self.indirect.get(a)
            if pointer is not None:
                data[a - address] = mem[int.from_bytes(mem[pointer:pointer + 2], "little")
                                        % TABLE_SIZE]
        return 0, bytes(data)

    def limit(self, reg: Register) -> tuple[int, int] | None:
        """The run-time range other registers set for ``reg`` (None: only its own range)."""
        refs = self._limit_by.get(reg.name)
        if refs is None:
            return None
        if reg.name == "goal_position" and self.mem[ADDR_OPERATING_MODE] != MODE_POSITION:
            return None  # extended position and current-based position: no position limits
        (sign_lo, lo), (sign_hi, hi) = refs
        return sign_lo * self.get(lo), sign_hi * self.get(hi)

    def check(self, address: int, data: bytes, torque_on: bool,
              goals_locked: bool = False) -> tuple[int, list[tuple[Register, int]]]:
        """Validate a write without applying it -> (error code, [(register, value), ...]).

        ``torque_on`` locks the EEPROM area; ``goals_locked`` (a tripped bus watchdog) refuses
        the goal registers with Data Range Error.
        """
        end = address + len(data)
        if not data:
            return DATA_LENGTH, []
        starts = self.starts
        if address < 0 or end > TABLE_SIZE or address not in starts:
            return ACCESS, []
        reg = starts[address]
        if reg.size == len(data):  # one whole register (every goal write): no scan needed
            items = [(reg, int.from_bytes(data, "little", signed=reg.signed))]
        else:
            items = self.split(address, data)
            if items is None:
                return DATA_LENGTH, []
        for reg, _value in items:
            if not reg.writable:
                return ACCESS, []
            if reg.area == "EEPROM" and torque_on:
                return ACCESS, []
            if reg.address in self.indirect and not self._indirect_ok(reg):
                return ACCESS, []
        for reg, value in items:
            if goals_locked and reg.name in GOALS:
                return DATA_RANGE, []
            if reg.min is not None and not reg.min <= value <= reg.max:
                return DATA_RANGE, []
            if reg.name == "operating_mode" and value not in self.table.operating_modes:
                return DATA_RANGE, []
            lim = self.limit(reg)
            if lim is not None and not lim[0] <= value <= lim[1]:
                return DATA_LIMIT, []
        return 0, items

    def split(self, address: int, data: bytes) -> list[tuple[Register, int]] | None:
        """The registers a multi-register write covers, with their values; None when it ends
        inside a register (Data Length Error)."""
        starts, end = self.starts, address + len(data)
        items: list[tuple[Register, int]] = []
        a = address
        while a < end:
            reg = starts.get(a)
            if reg is None:  # a reserved byte between registers: ignored
                a += 1
                continue
            reg_end = a + reg.size
            if reg_end > end:
                return None
            raw = data[a - address:reg_end - address]
            items.append((reg, int.from_bytes(raw, "little", signed=reg.signed)))
            a = reg_end
        return items

    def indirect_target(self, reg: Register) -> int:
        """The address an Indirect Data register points at."""
        pointer = self.indirect[reg.address]
        return int.from_bytes(self.mem[pointer:pointer + 2], "little")

    def _indirect_ok(self, reg: Register) -> bool:
        target = self.table.covering(self.indirect_target(reg))
        return target is not None and target.writable and target.address not in self.indirect

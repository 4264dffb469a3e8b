"""Register units <-> SI: one table, keyed by the unit strings of the control tables.

Every register of ``control_table`` carries its unit as the e-manual gives it ("tick",
"0.229 rev/min", "2.69 mA", ...). ``REGISTER_UNITS`` says, for each of those strings, the SI unit
and the two conversions, so a register's SI value follows from its unit alone. A unit written
"A or B" (Profile Velocity, Profile Acceleration) is A in the velocity-based profile and B in the
time-based one (Drive Mode bit 2). Units without a physical meaning ("-", "address": IDs, modes,
flags, addresses) have no conversion: their values stay as they are.

SI here means rad, rad/s, rad/s², s, A, V and bps; °C for temperatures and a fraction (1.0 =
100 %) for PWM and load.

>>> register_to_si("present_position", 3072)
1.5707963267948966
>>> register_to_si("profile_velocity", 2000, time_based=True)
2.0
>>> register_to_si("baud_rate", 3)
1000000
>>> si_to_register("goal_position", 0.0), si_unit("present_current")
(2048, 'A')
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments, units
from ..arguments import show
from .control_table import BAUD_RATES, Register, register_named
from .errors import ARGUMENT_ERRORS, ArgumentError, ArgumentTypeError

__all__ = [
    "Conversion",
    "REGISTER_UNITS",
    "NO_SI_UNIT",
    "conversion",
    "si_unit",
    "register_to_si",
    "si_to_register",
    "as_register_int",
    "check_form",
    "si_units_text",
    "decode",
]


@dataclass(frozen=True)
class Conversion:
    """How the values of one register unit become SI and back.

    ``to_si(raw)`` and ``from_si(si)`` take a scalar (and give a Python number) or an array (and
    give an array); ``from_si`` rounds to the nearest register value and refuses (ValueError,
    from ``rx150lab.units``) a value that no register of the unit can hold.
    """

    si_unit: str
    to_si: Callable
    from_si: Callable


def _like(x: np.ndarray, like):
    return x.item() if np.ndim(like) == 0 else x


def _scaled(si_unit: str, si_per_unit: float) -> Conversion:
    """A unit that is a plain multiple of its SI unit (0.1 V, 2 us, ...)."""
    def to_si(raw):
        return _like(np.asarray(raw, dtype=float) * si_per_unit, raw)

    def from_si(si):
        return _like(np.rint(np.asarray(si, dtype=float) / si_per_unit).astype(np.int64), si)

    return Conversion(si_unit, to_si, from_si)


def _baud_code(baud_rate) -> int:
    for code, bps in BAUD_RATES.items():
        if bps == baud_rate:
            return code
    raise ArgumentError(f"baud_rate: {baud_rate!r} bps is not an X-series baud rate; choose one "
                        f"of {', '.join(str(b) for b in BAUD_RATES.values())}")


#: Control-table unit string -> its SI conversion.
REGISTER_UNITS: dict[str, Conversion] = {
    # Absolute positions: 2048 is 0 rad (Interbotix's convention); an offset has no 2048.
    "tick": Conversion("rad", units.ticks_to_rad, units.rad_to_ticks),
    "tick offset": _scaled("rad", units.RAD_PER_TICK),
    "0.229 rev/min": Conversion("rad/s", units.velocity_units_to_rad_s,
                                units.rad_s_to_velocity_units),
    "214.577 rev/min²": Conversion("rad/s²", units.acceleration_units_to_rad_s2,
                                   units.rad_s2_to_acceleration_units),
    "1 ms": Conversion("s", units.profile_ms_to_seconds, units.seconds_to_profile_ms),
    "2.69 mA": Conversion("A", units.current_units_to_amps, units.amps_to_current_units),
    "0.113 %": _scaled("fraction", units.PWM_UNIT_PERCENT / 100),
    "0.1 %": _scaled("fraction", units.LOAD_UNIT_PERCENT / 100),
    "0.1 V": _scaled("V", units.VOLTAGE_UNIT_V),
    "1 °C": _scaled("°C", 1.0),
    "2 us": _scaled("s", units.RETURN_DELAY_UNIT_S),
    "20 ms": _scaled("s", units.WATCHDOG_UNIT_S),
    "baud code": Conversion("bps", lambda code: BAUD_RATES.get(code, code), _baud_code),
}
#: Units that have no SI meaning: IDs, modes, flags, gains, addresses.
NO_SI_UNIT = frozenset({"-", "address"})


@cache
def _conversion_of(unit: str, time_based: bool) -> Conversion | None:
    if " or " in unit:
        velocity_based, time_based_unit = unit.split(" or ")
        unit = time_based_unit if time_based else velocity_based
    if unit in NO_SI_UNIT:
        return None
    return REGISTER_UNITS[unit]


def _register(register: str | Register) -> Register:
    if isinstance(register, Register):
        return register
    if not isinstance(register, str):
        raise ArgumentTypeError(f"register: {register!r} is not a register name; give one such "
                                f"as 'present_position'")
    try:
        return register_named(register)
    except KeyError as exc:
        raise ArgumentError(f"register: {exc.args[0]}") from None


def conversion(register: str | Register, *, time_based: bool = False) -> Conversion | None:
    """The SI conversion of a register (None for registers without a physical unit).

    >>> conversion("present_input_voltage").to_si(120)
    12.0
    >>> conversion("operating_mode") is None
    True
    """
    return _conversion_of(_register(register).unit, bool(time_based))


def si_unit(register: str | Register, *, time_based: bool = False) -> str:
    """The SI unit ``register_to_si`` returns for a register ('' when it has none).

    >>> si_unit("present_position"), si_unit("profile_velocity", time_based=True)
    ('rad', 's')
    """
    c = conversion(register, time_based=time_based)
    return c.si_unit if c else ""


def register_to_si(register: str | Register, value: ArrayLike, *,
                   time_based: bool = False) -> float | int | np.ndarray:
    """A register value (register units) in SI; values of registers without a physical unit (IDs,
    modes, flags) come back unchanged.

    ``time_based`` says whether the servo uses the time-based profile (Drive Mode bit 2), where
    Profile Velocity/Acceleration are milliseconds rather than 0.229 rev/min and 214.577 rev/min².

    >>> register_to_si("present_current", -100)
    -0.269
    """
    c = conversion(register, time_based=time_based)
    return c.to_si(value) if c else value


def si_to_register(register: str | Register, value: float, *, time_based: bool = False) -> int:
    """The register value (nearest integer, register units) for one SI value; the inverse of
    ``register_to_si``. NaN, infinity and values no register can hold are refused.

    >>> si_to_register("profile_acceleration", 0.3, time_based=True)
    300
    >>> si_to_register("goal_position", float("nan"))
    Traceback (most recent call last):
    ...
    rx150lab.dynamixel.errors.ArgumentError: goal_position = nan: goal_position must be ...
    """
    reg = _register(register)
    c = _conversion_of(reg.unit, bool(time_based))
    if c is None:
        return as_register_int(reg, value)
    if c.si_unit == "bps":
        return c.from_si(value)
    x = _finite(reg, value, c.si_unit)
    try:
        raw = int(c.from_si(x))
    except (ValueError, OverflowError) as exc:  # units refuses what no register can hold
        raise ArgumentError(f"{reg.name}: {x!r} {c.si_unit} is far outside any value the "
                            f"register can hold ({exc})") from None
    if not -(2 ** 31) <= raw < 2 ** 32:
        raise ArgumentError(f"{reg.name}: {x!r} {c.si_unit} is far outside any value the "
                            f"register can hold; give a value in {c.si_unit}")
    return raw


def _finite(reg: Register, value, unit: str) -> float:
    return arguments.real_scalar(value, reg.name, f"a value in {unit}", errors=ARGUMENT_ERRORS)


def si_units_text(reg: Register) -> str:
    """The SI unit(s) of a register, as messages say them ("rad/s or s" where the profile type
    decides).

    >>> si_units_text(register_named("profile_velocity"))
    'rad/s (s in a time-based profile)'
    """
    units_ = [c.si_unit if c else "register units" for c in
              (_conversion_of(reg.unit, False), _conversion_of(reg.unit, True))]
    return units_[0] if units_[0] == units_[1] else f"{units_[0]} ({units_[1]} in a time-based " \
                                                    f"profile)"


def check_form(reg: Register, value: object, si: bool) -> float | int:
    """Refuse a value of the wrong form for ``reg`` before any servo is asked: with ``si`` a
    finite number (a baud rate in bps, an integer for unitless registers), else an integer in
    register units. Returns the value (a float in SI, an int raw).

    >>> check_form(register_named("goal_position"), float("inf"), si=True)
    Traceback (most recent call last):
    ...
    rx150lab.dynamixel.errors.ArgumentError: goal_position = inf: goal_position must be ...
    """
    if si and reg.unit not in NO_SI_UNIT:
        if reg.unit == "baud code":
            _baud_code(value)
            return value
        return _finite(reg, value, si_units_text(reg))
    return as_register_int(reg, value)


def as_register_int(reg: Register, value: object) -> int:
    """A raw register value as an int (an integral float is fine); anything else is refused.

    >>> as_register_int(register_named("led"), 1.0)
    1
    """
    if isinstance(value, (bool, np.bool_)):
        raise ArgumentTypeError(f"{reg.name}: {value!r} is a bool; register values are integers "
                                f"(1 for on, 0 for off)")
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real) and math.isfinite(value) and float(value).is_integer():
        return int(value)
    if isinstance(value, numbers.Real):
        raise ArgumentError(f"{reg.name}: {show(value)} is not an integer register value; "
                            f"register values are integers in register units ({reg.unit}); pass "
                            f"si=True to give an SI value")
    raise ArgumentTypeError(f"{reg.name}: {show(value)} is not a number; register values are "
                            f"integers in register units ({reg.unit})")


def decode(reg: Register, data: bytes | Sequence[int]) -> int:
    """A register's value from its little-endian bytes (signed where the register is)."""
    return int.from_bytes(bytes(data[:reg.size]), "little", signed=reg.signed)

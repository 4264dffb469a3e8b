"""Servo register units <-> SI units. Ticks live only in the bus layer; everything above is SI.

X-series position: 4096 ticks per turn, 2048 is 0 rad, pi/2048 rad per tick (the convention of
Interbotix's driver and DYNAMIXEL Workbench). Every function takes a scalar or an array and
returns the same shape: a Python number for a scalar, a numpy array otherwise. Each refuses NaN,
infinity and values its register cannot hold with a ValueError that names the value and the
register's range (the ranges are the ROBOTIS e-manual's for the XM430-W350 and XL430-W250).

>>> int(rad_to_ticks(0.0)), float(ticks_to_rad(3072))
(2048, 1.5707963267948966)
>>> round(float(velocity_units_to_rad_s(131)), 4)      # Interbotix's Velocity_Limit
3.1415
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .arguments import real_array

__all__ = [
    "TICKS_PER_REV", "CENTER_TICKS", "RAD_PER_TICK", "MAX_TICKS",
    "VELOCITY_UNIT_RPM", "ACCELERATION_UNIT_RPM2", "CURRENT_UNIT_MA", "LOAD_UNIT_PERCENT",
    "PWM_UNIT_PERCENT", "VOLTAGE_UNIT_V", "RETURN_DELAY_UNIT_S", "WATCHDOG_UNIT_S", "PROFILE_MAX",
    "ticks_to_rad", "rad_to_ticks", "ticks_to_deg", "deg_to_ticks",
    "velocity_units_to_rad_s", "rad_s_to_velocity_units",
    "acceleration_units_to_rad_s2", "rad_s2_to_acceleration_units",
    "seconds_to_profile_ms", "profile_ms_to_seconds",
    "velocity_profile_accel_time",
    "current_units_to_amps", "amps_to_current_units",
    "to_signed", "to_unsigned",
]

TICKS_PER_REV = 4096
CENTER_TICKS = 2048
MAX_TICKS = 4095
RAD_PER_TICK = math.pi / 2048
#: Profile Velocity / Velocity registers: 0.229 rev/min per unit
VELOCITY_UNIT_RPM = 0.229
#: Profile Acceleration (velocity-based profile): 214.577 rev/min^2 per unit
ACCELERATION_UNIT_RPM2 = 214.577
#: Present/Goal Current (XM430): 2.69 mA per unit
CURRENT_UNIT_MA = 2.69
#: Present Load (XL430): 0.1 % of the maximum torque per unit
LOAD_UNIT_PERCENT = 0.1
#: Goal/Present PWM: 885 = 100 %
PWM_UNIT_PERCENT = 100 / 885
#: Present Input Voltage and the voltage limits: 0.1 V per unit
VOLTAGE_UNIT_V = 0.1
#: Return Delay Time: 2 us per unit
RETURN_DELAY_UNIT_S = 2e-6
#: Bus Watchdog: 20 ms per unit
WATCHDOG_UNIT_S = 0.020

_RPM_TO_RAD_S = 2 * math.pi / 60
_RPM2_TO_RAD_S2 = 2 * math.pi / 3600
_VEL_UNIT_RAD_S = VELOCITY_UNIT_RPM * _RPM_TO_RAD_S
_ACC_UNIT_RAD_S2 = ACCELERATION_UNIT_RPM2 * _RPM2_TO_RAD_S2

_INT32 = (-(1 << 31), (1 << 31) - 1)
_INT16 = (-(1 << 15), (1 << 15) - 1)
#: Profile Velocity / Profile Acceleration (either profile type) and Acceleration Limit
PROFILE_MAX = 32767

_POSITION_RANGE = ("a Position register holds -2,147,483,648..2,147,483,647 ticks; Goal Position "
                   "takes 0..4095 in position mode and -1,048,575..1,048,575 (±256 turns) in "
                   "extended position mode")
_ACCEL_RANGE = ("Profile Acceleration and Acceleration Limit hold 0..32767 (0.3745 rad/s² per "
                "unit; 0 means no limit)")
_PROFILE_MS_RANGE = ("in the time-based profile Profile Velocity (moving_time) and Profile "
                     "Acceleration (accel_time) hold 0..32767 ms, i.e. 0 to 32.767 s")
_CURRENT_RANGE = ("Goal/Present Current are 2-byte signed registers (-32768..32767 units of "
                  "2.69 mA); the XM430-W350's Current Limit is 1193 (3.2 A)")
_VELOCITY_RANGE = ("the velocity registers hold -2,147,483,648..2,147,483,647 units; Profile "
                   "Velocity takes 0..32767 and Velocity Limit 0..1023")


def _number(value, name: str):
    """(True, float) for a plain Python number, (False, float array) otherwise; refuses NaN,
    infinity, strings and None with the argument's name. One ``math.isfinite`` on the fast path."""
    if isinstance(value, float) or (isinstance(value, int) and not isinstance(value, bool)):
        try:
            v = float(value)
        except OverflowError:
            raise ValueError(f"{name} = {value} is too large to convert") from None
        if not math.isfinite(v):
            raise ValueError(f"{name} is {v!r}: the conversion needs a finite number")
        return True, v
    a = real_array(value, name)
    return a.ndim == 0, (float(a) if a.ndim == 0 else a)


def _register(value, name: str, lo: int, hi: int, what: str):
    """A register value (scalar or array), finite and within [lo, hi]."""
    scalar, v = _number(value, name)
    if scalar:
        if not lo <= v <= hi:
            raise ValueError(f"{name} = {value!r} is outside {lo}..{hi}: {what}")
        return v
    bad = (v < lo) | (v > hi)
    if bad.any():
        i = tuple(np.argwhere(bad)[0])
        raise ValueError(f"{name}[{', '.join(map(str, i))}] = {v[i]!r} is outside {lo}..{hi}: "
                         f"{what}")
    return v


def _rounded(scalar: bool, y, name: str, value, lo: int, hi: int, what: str):
    """Nearest integer(s) of y, refusing results outside [lo, hi] with the register's range."""
    if scalar:
        if not lo - 0.5 <= y <= hi + 0.5:
            raise ValueError(f"{name} = {value!r} converts to {y:.6g}, outside {lo}..{hi}: {what}")
        return int(round(y))    # round half to even, as np.rint
    bad = (y < lo - 0.5) | (y > hi + 0.5)
    if bad.any():
        i = tuple(np.argwhere(bad)[0])
        raise ValueError(f"{name}[{', '.join(map(str, i))}] = {np.asarray(value)[i]!r} converts to "
                         f"{y[i]:.6g}, outside {lo}..{hi}: {what}")
    return np.rint(y).astype(np.int64)


def ticks_to_rad(ticks: ArrayLike) -> float | np.ndarray:
    """Position register value to joint angle (rad): (ticks - 2048) * pi / 2048.

    >>> float(ticks_to_rad(2048)), float(ticks_to_rad(0))
    (0.0, -3.141592653589793)
    """
    t = _register(ticks, "ticks", *_INT32, _POSITION_RANGE)
    return (t - CENTER_TICKS) * RAD_PER_TICK


def rad_to_ticks(rad: ArrayLike) -> int | np.ndarray:
    """Joint angle (rad) to the nearest position register value (an integer).

    Rounds to the nearest tick (Interbotix's driver truncates toward 2048, up to one tick off), so
    ``rad_to_ticks(ticks_to_rad(t)) == t`` for every t.

    >>> int(rad_to_ticks(-1.80))   # the sleep pose's shoulder (the driver's truncation gives 874)
    875
    """
    scalar, r = _number(rad, "rad")
    return _rounded(scalar, r / RAD_PER_TICK + CENTER_TICKS, "rad", rad, *_INT32, _POSITION_RANGE)


def ticks_to_deg(ticks: ArrayLike) -> float | np.ndarray:
    """Position register value to degrees, 2048 = 0° (0.087890625° per tick).

    >>> float(ticks_to_deg(1024))
    -90.0
    """
    t = _register(ticks, "ticks", *_INT32, _POSITION_RANGE)
    return (t - CENTER_TICKS) * (360.0 / TICKS_PER_REV)


def deg_to_ticks(deg: ArrayLike) -> int | np.ndarray:
    """Degrees to the nearest position register value.

    >>> int(deg_to_ticks(90))
    3072
    """
    scalar, d = _number(deg, "deg")
    return _rounded(scalar, d * (TICKS_PER_REV / 360.0) + CENTER_TICKS, "deg", deg, *_INT32,
                    _POSITION_RANGE)


def velocity_units_to_rad_s(units: ArrayLike) -> float | np.ndarray:
    """Velocity register value (0.229 rev/min per unit) to rad/s."""
    u = _register(units, "units", *_INT32, _VELOCITY_RANGE)
    return u * VELOCITY_UNIT_RPM * _RPM_TO_RAD_S


def rad_s_to_velocity_units(rad_s: ArrayLike) -> int | np.ndarray:
    """rad/s to the nearest velocity register value (0.229 rev/min per unit).

    >>> rad_s_to_velocity_units(3.1416)
    131
    """
    scalar, v = _number(rad_s, "rad_s")
    return _rounded(scalar, v / _VEL_UNIT_RAD_S, "rad_s", rad_s, *_INT32, _VELOCITY_RANGE)


def acceleration_units_to_rad_s2(units: ArrayLike) -> float | np.ndarray:
    """Profile Acceleration (velocity-based profile, 214.577 rev/min² per unit) to rad/s²."""
    u = _register(units, "units", 0, PROFILE_MAX, _ACCEL_RANGE)
    return u * ACCELERATION_UNIT_RPM2 * _RPM2_TO_RAD_S2


def rad_s2_to_acceleration_units(rad_s2: ArrayLike) -> int | np.ndarray:
    """rad/s² to the nearest Profile Acceleration value (velocity-based profile), 0..32767.

    >>> rad_s2_to_acceleration_units(5.62)
    15
    """
    scalar, a = _number(rad_s2, "rad_s2")
    return _rounded(scalar, a / _ACC_UNIT_RAD_S2, "rad_s2", rad_s2, 0, PROFILE_MAX, _ACCEL_RANGE)


def seconds_to_profile_ms(seconds: ArrayLike) -> int | np.ndarray:
    """Time-based profile: seconds to the Profile Velocity/Acceleration value (ms, an integer).

    Interbotix's ``set_trajectory_time`` does ``int(moving_time * 1000)``; we round instead, so that
    0.3 s is 300 and not 299. The registers hold 0..32767 ms.

    >>> int(seconds_to_profile_ms(2.0)), int(seconds_to_profile_ms(0.3))
    (2000, 300)
    """
    scalar, s = _number(seconds, "seconds")
    return _rounded(scalar, s * 1000.0, "seconds", seconds, 0, PROFILE_MAX, _PROFILE_MS_RANGE)


def profile_ms_to_seconds(ms: ArrayLike) -> float | np.ndarray:
    """Time-based profile: Profile Velocity/Acceleration value (ms) to seconds."""
    m = _register(ms, "ms", 0, PROFILE_MAX, _PROFILE_MS_RANGE)
    return m / 1000.0


def velocity_profile_accel_time(profile_velocity: ArrayLike,
                                profile_acceleration: ArrayLike) -> float | np.ndarray:
    """Velocity-based profile: the ramp time t1 = 64 ms · PV / PA (e-manual), in seconds.

    0.229 rev/min ÷ 214.577 rev/min² = 64.03 ms, which the firmware rounds to 64. PA = 0 means
    no ramp (0 s). Both registers hold 0..32767.

    >>> velocity_profile_accel_time(100, 50)
    0.128
    """
    s_pv, pv = _number(profile_velocity, "profile_velocity")
    s_pa, pa = _number(profile_acceleration, "profile_acceleration")
    for name, v, given in (("profile_velocity", pv, profile_velocity),
                           ("profile_acceleration", pa, profile_acceleration)):
        if np.any(np.asarray(v) < 0) or np.any(np.asarray(v) > PROFILE_MAX):
            raise ValueError(f"{name} must be a register value in 0..32767; got {given!r}")
    if s_pv and s_pa:
        return 0.064 * pv / pa if pa > 0 else 0.0
    try:
        pv, pa = np.broadcast_arrays(np.asarray(pv, dtype=float), np.asarray(pa, dtype=float))
    except ValueError:
        raise ValueError(f"profile_velocity (shape {np.shape(pv)}) and profile_acceleration "
                         f"(shape {np.shape(pa)}) must have the same shape") from None
    return np.where(pa > 0, 0.064 * pv / np.where(pa > 0, pa, 1.0), 0.0)


def current_units_to_amps(units: ArrayLike) -> float | np.ndarray:
    """XM430 Present/Goal Current register (signed, 2.69 mA per unit) to amperes."""
    u = _register(units, "units", *_INT16, _CURRENT_RANGE)
    return u * CURRENT_UNIT_MA / 1000.0


def amps_to_current_units(amps: ArrayLike) -> int | np.ndarray:
    """Amperes to the nearest XM430 current register value (2 bytes, signed).

    >>> amps_to_current_units(3.209)
    1193
    """
    scalar, a = _number(amps, "amps")
    return _rounded(scalar, a * 1000.0 / CURRENT_UNIT_MA, "amps", amps, *_INT16, _CURRENT_RANGE)


def _register_ints(value, size, name: str = "value"):
    """(scalar?, int64 array, bits) for to_signed/to_unsigned, with the checks they share."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size not in (1, 2, 4):
        raise ValueError(f"size must be a register size in bytes: 1, 2 or 4; got {size!r}")
    bits = 8 * int(size)
    if isinstance(value, int) and not isinstance(value, bool):
        v = value
        if not -(1 << (bits - 1)) <= v <= (1 << bits) - 1:
            raise ValueError(f"{value} does not fit in a {size}-byte register "
                             f"({-(1 << (bits - 1))}..{(1 << bits) - 1})")
        return True, np.int64(v), bits
    a = real_array(value, name)
    if a.size and not np.all(a == np.round(a)):
        raise ValueError(f"{name} must hold whole register values; got {value!r}")
    lo, hi = -(1 << (bits - 1)), (1 << bits) - 1
    if np.any(a < lo) or np.any(a > hi):
        raise ValueError(f"{value} does not fit in a {size}-byte register ({lo}..{hi})")
    return a.ndim == 0, a.astype(np.int64), bits


def to_signed(value: ArrayLike, size: int) -> int | np.ndarray:
    """An unsigned register value of ``size`` bytes as two's-complement signed.

    The SDK's ``GroupSyncRead.getData`` returns unsigned integers; Present Velocity, Present
    Current/Load and Goal Position (in extended mode) are signed. A value that is already
    negative is returned as it is.

    >>> to_signed(0xFFFFFFFF, 4), to_signed(0x8000, 2), to_signed(5, 1)
    (-1, -32768, 5)
    """
    scalar, v, bits = _register_ints(value, size)
    v = v & ((1 << bits) - 1)
    out = np.where(v >= (1 << (bits - 1)), v - (1 << bits), v)
    return int(out) if scalar else out


def to_unsigned(value: ArrayLike, size: int) -> int | np.ndarray:
    """A signed value as the unsigned register value of ``size`` bytes (two's complement).

    >>> to_unsigned(-1, 2), to_unsigned(-32768, 2)
    (65535, 32768)
    """
    scalar, v, bits = _register_ints(value, size)
    out = v & ((1 << bits) - 1)
    return int(out) if scalar else out

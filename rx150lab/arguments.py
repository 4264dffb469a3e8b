"""Argument checks, written once for the whole library: a wrong argument becomes one error that
names the argument, shows its value and says what to give instead.

Every check returns the cleaned value (a float, an int, a fresh float array) or raises. Every
message has one shape, ``name = value: name must be ...``, followed by the caller's hint::

    moving_time = nan: moving_time must be a finite number between 0 and 32.737 s

Which exception is the caller's choice: ``errors`` is a pair, the class for a value of the wrong
kind (a string where a number goes) and the class for a wrong value (NaN, out of range, the wrong
shape), or one class for both. ``TypeError`` and ``ValueError`` by default; each layer passes
the classes its users catch (``dynamixel.errors.ARGUMENT_ERRORS``, ``errors=TrajectoryError``,
``errors=WorldError``), which are subclasses of these two, so ``except ValueError`` works
everywhere. The hot paths
(``kinematics.fk``, ``units.rad_to_ticks``, the bus's goal writes) test the common case in a
line and call these only to word the error.

>>> real_scalar(0.5, "accel_time", lo=0, hi=32.737, unit="s")
0.5
>>> real_scalar(float("nan"), "moving_time", lo=0, hi=32.737, unit="s")
Traceback (most recent call last):
...
ValueError: moving_time = nan: moving_time must be a finite number between 0 and 32.737 s
>>> integer(300, "servo_id", "a servo ID", lo=0, hi=252)
Traceback (most recent call last):
...
ValueError: servo_id = 300: servo_id must be from 0 to 252
>>> real_array([0.0, "1"], "q0", (2,), "joint angles (rad)")
Traceback (most recent call last):
...
TypeError: q0 = [0.0, '1']: q0 must be joint angles (rad), not str values
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

__all__ = [
    "Errors", "ErrorClasses", "STANDARD", "show", "real_scalar", "positive", "duration",
    "integer", "flag", "choice", "function", "real_array", "rotation_matrix", "pose_rows",
    "pose_matrix", "MIN_DURATION", "MAX_JOINT_ANGLE", "bounded_angles",
]


class Errors(NamedTuple):
    """The exception classes a check raises: ``type`` for a value of the wrong kind, ``value``
    for a wrong value of the right kind."""

    type: type[Exception]
    value: type[Exception]


#: TypeError for the wrong kind of value, ValueError for a wrong value
STANDARD = Errors(TypeError, ValueError)
#: ``errors=``: a pair, or one class for both kinds (``errors=TrajectoryError``)
ErrorClasses = Errors | type[Exception]
#: The shortest duration (s) ``duration`` accepts: anything shorter is a unit mix-up
MIN_DURATION = 1e-6

_ARRAY_KINDS = {"b": "bool", "U": "str", "S": "bytes", "c": "complex", "O": "mixed or "
                "non-numeric", "M": "datetime", "m": "timedelta", "V": "structured"}


def _float_text(x: float) -> str:
    """The shortest exact text of a number, for limits: '1e+09', '-1', '0.25', 'nan'."""
    short = f"{x:g}"
    return short if not math.isfinite(x) or float(short) == x else repr(x)


def _value_text(x: float) -> str:
    """A float as short as exact, and still a float: '1e+09', '-1.0', '0.25', 'nan'."""
    short = _float_text(x)
    return short + ".0" if short.lstrip("-").isdigit() else short


def show(value: object, limit: int = 80) -> str:
    """A short text of ``value`` for a message: floats as short as exact, long things cut.

    >>> show(1e9), show(-1.0), show([1.0, float("nan")]), show("abc"), show(list(range(40)), 20)
    ('1e+09', '-1', '[1.0, nan]', "'abc'", '[0, 1, 2, 3, 4, ...')
    """
    if isinstance(value, (float, np.floating)):
        text = _float_text(float(value))
    elif isinstance(value, np.ndarray):
        text = np.array2string(value, threshold=8, edgeitems=2, precision=6, separator=", ")
    else:
        text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 4] + " ..."


def short_values(values: object, decimals: int = 3) -> str:
    """A vector rounded for a repr: ``[0.1, -0.25, 0]``; more than 8 values are elided.

    >>> short_values([0.12345, -0.25, 0.0]), short_values(range(12))
    ('[0.123, -0.25, 0]', '[0, 1, 2, ..., 9, 10, 11]')
    """
    a = np.round(np.asarray(values, dtype=float).reshape(-1), decimals) + 0.0  # no "-0."
    text = np.array2string(a, threshold=8, edgeitems=3, separator=", ",
                           formatter={"float_kind": lambda v: f"{v:.{decimals}f}".rstrip("0")
                                      .rstrip(".")})
    return " ".join(text.split())


def _kind(value: object) -> str:
    """What a value is, for 'not ...': 'str', 'None', 'bool', 'an array of complex'."""
    if value is None:
        return "None"
    if isinstance(value, np.ndarray):
        return f"an array of {_ARRAY_KINDS.get(value.dtype.kind, value.dtype.name)}"
    return type(value).__name__


def _pair(errors: ErrorClasses) -> Errors:
    return errors if isinstance(errors, Errors) else Errors(errors, errors)


def _tail(hint: str) -> str:
    return f"; {hint}" if hint else ""


def _span(lo: float | None, hi: float | None, unit: str, whole: bool = False) -> str:
    """'between 0 and 32.737 s', 'at least 1 Hz', 'at most 5', 'from 0 to 252' (integers)."""
    u = f" {unit}" if unit else ""
    f = str if whole else _float_text
    if lo is not None and hi is not None:
        return f"from {lo} to {hi}{u}" if whole else f"between {f(lo)} and {f(hi)}{u}"
    if lo is not None:
        return f"at least {f(lo)}{u}"
    if hi is not None:
        return f"at most {f(hi)}{u}"
    return ""


def _is_real(value: object) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, numbers.Real):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def real_scalar(value: object, name: str, what: str | None = None, *, lo: float | None = None,
                hi: float | None = None, unit: str = "", allow_inf: bool = False,
                hint: str = "", errors: ErrorClasses = STANDARD) -> float:
    """``value`` as a finite Python float (``allow_inf``: +inf too), within [lo, hi] if given.
    ``what`` says what the value is ("a time in seconds"; default "a number").

    >>> real_scalar("2", "moving_time", lo=0, hi=32.737, unit="s")
    Traceback (most recent call last):
    ...
    TypeError: moving_time = '2': moving_time must be a number between 0 and 32.737 s, not str
    """
    errors = _pair(errors)
    span = _span(lo, hi, unit)
    if not _is_real(value):
        want = what or "a number"
        raise errors.type(f"{name} = {show(value)}: {name} must be {want}"
                          f"{' ' + span if span else ''}, not {_kind(value)}{_tail(hint)}")
    x = float(value)
    if not (math.isfinite(x) or (allow_inf and x == math.inf)):
        want = f"{what}, a finite number" if what else "a finite number"
        raise errors.value(f"{name} = {show(value)}: {name} must be {want}"
                           f"{' or inf' if allow_inf else ''}{' ' + span if span else ''}"
                           f"{_tail(hint)}")
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        raise errors.value(f"{name} = {show(value)}{' ' + unit if unit else ''}: {name} must "
                           f"be {span}{_tail(hint)}")
    return x


def positive(value: object, name: str, what: str | None = None, *, unit: str = "",
             allow_inf: bool = False, hint: str = "", errors: ErrorClasses = STANDARD) -> float:
    """A finite number (``allow_inf``: or +inf) greater than 0.

    >>> positive(0, "v_max")
    Traceback (most recent call last):
    ...
    ValueError: v_max = 0: v_max must be positive
    """
    errors = _pair(errors)
    x = real_scalar(value, name, what, unit=unit, allow_inf=allow_inf, hint=hint, errors=errors)
    if not x > 0:
        raise errors.value(f"{name} = {show(value)}{' ' + unit if unit else ''}: {name} must "
                           f"be positive{_tail(hint)}")
    return x


def duration(value: object, name: str, *, minimum: float = MIN_DURATION,
             errors: ErrorClasses = STANDARD) -> float:
    """A duration in seconds: a finite float of at least ``minimum`` (1 µs by default: anything
    shorter is a unit mix-up, and samples over it would not be distinct).

    >>> duration(2, "moving_time")
    2.0
    >>> duration(0, "moving_time")
    Traceback (most recent call last):
    ...
    ValueError: moving_time = 0: a duration in seconds must be a finite number greater than 0, \
e.g. moving_time=2.0
    """
    errors = _pair(errors)
    fix = f"a duration in seconds must be a finite number greater than 0, e.g. {name}=2.0"
    if not _is_real(value):
        raise errors.type(f"{name} = {show(value)}: {fix}")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise errors.value(f"{name} = {_float_text(x)}: {fix}")
    if x < minimum:
        shortest = "1 µs" if minimum == 1e-6 else f"{_float_text(minimum)} s"
        raise errors.value(f"{name} = {_float_text(x)} s is shorter than {shortest}: give the "
                           f"duration in seconds, e.g. {name}=2.0")
    return x


def integer(value: object, name: str, what: str | None = None, *, lo: int | None = None,
            hi: int | None = None, hint: str = "", errors: ErrorClasses = STANDARD) -> int:
    """An int (numpy integers too; not a bool, not a float such as 61.0) within [lo, hi].

    >>> integer(61.0, "n", lo=2, hi=100_000)
    Traceback (most recent call last):
    ...
    TypeError: n = 61.0: n must be an integer from 2 to 100000, not float
    """
    errors = _pair(errors)
    span = _span(lo, hi, "", whole=True)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        shown = _value_text(float(value)) if isinstance(value, float) else show(value)
        raise errors.type(f"{name} = {shown}: {name} must be {what or 'an integer'}"
                          f"{' ' + span if span else ''}, not {_kind(value)}{_tail(hint)}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise errors.value(f"{name} = {v}: {name} must be {span}{_tail(hint)}")
    return v


def flag(value: object, name: str, *, errors: ErrorClasses = STANDARD) -> bool:
    """True or False (numpy bools too), never a truthy string or number.

    >>> flag(1, "pace_wire")
    Traceback (most recent call last):
    ...
    TypeError: pace_wire = 1: pace_wire must be True or False, not int
    """
    errors = _pair(errors)
    if not isinstance(value, (bool, np.bool_)):
        raise errors.type(f"{name} = {show(value)}: {name} must be True or False, not "
                          f"{_kind(value)}")
    return bool(value)


def choice(value: object, name: str, options: Sequence[str], *,
           errors: ErrorClasses = STANDARD) -> str:
    """One of a few strings.

    >>> choice("fast", "method", ("cubic", "quintic"))
    Traceback (most recent call last):
    ...
    ValueError: method = 'fast': method must be one of 'cubic', 'quintic'
    """
    errors = _pair(errors)
    if not isinstance(value, str) or value not in options:
        valid = ", ".join(repr(o) for o in options)
        raise errors.value(f"{name} = {show(value)}: {name} must be one of {valid}")
    return value


def function(value: object, name: str, signature: str, *, optional: bool = True,
             errors: ErrorClasses = STANDARD) -> Callable | None:
    """A callable (or None, if ``optional``); ``signature`` shows how it is called.

    >>> function(42, "collision", "collision(q) -> bool")
    Traceback (most recent call last):
    ...
    TypeError: collision = 42: collision must be a function collision(q) -> bool or None, not int
    """
    errors = _pair(errors)
    if (value is None and optional) or callable(value):
        return value
    raise errors.type(f"{name} = {show(value)}: {name} must be a function {signature}"
                      f"{' or None' if optional else ''}, not {_kind(value)}")


def _first_bad(a: np.ndarray, bad: np.ndarray, name: str) -> tuple[str, float]:
    index = tuple(int(i) for i in np.argwhere(bad)[0])
    where = f"{name}[{', '.join(map(str, index))}]" if a.ndim else name
    return where, float(a[index])


def _shape_text(s: tuple) -> str:
    return str(tuple("N" if w == -1 else w for w in s)).replace("'", "")


def real_array(value: object, name: str, shape: tuple | Sequence[tuple] | None = None,
               what: str | None = None, *, ndim: Sequence[int] | None = None,
               finite: bool | str = True, hint: str = "",
               errors: ErrorClasses = STANDARD) -> np.ndarray:
    """``value`` as a fresh float array of real numbers (no strings, bools, None or complex;
    sympy numbers and Fractions are fine), of ``shape`` (one shape, or a list of the allowed
    ones; -1 matches any length) or with ``ndim`` dimensions. ``finite``: True refuses NaN and
    ±inf, "no-nan" only NaN (inf may mean no limit), False neither (the caller checks).
    ``what`` says what the values are ("joint angles (rad)"; default "numbers").

    >>> real_array([1, 2], "q", [(3,), (-1, 3)], "positions (m)")
    Traceback (most recent call last):
    ...
    ValueError: q has shape (2,): q must have shape (3,) or (N, 3) (positions (m))
    >>> real_array([0.0, float("inf")], "waypoints", what="joint angles (rad)")
    Traceback (most recent call last):
    ...
    ValueError: waypoints[1] = inf: waypoints must be joint angles (rad), all finite (no NaN or \
infinity)
    """
    errors = _pair(errors)
    what_ = what or "real numbers"
    if value is None or isinstance(value, (str, bytes, dict, set, frozenset)):
        raise errors.type(f"{name} = {show(value)}: {name} must be {what_}, not "
                          f"{_kind(value)}{_tail(hint)}")
    try:
        raw = np.asarray(value)
    except (ValueError, TypeError) as exc:   # ragged nested lists
        raise errors.value(f"{name} = {show(value)}: {name} must be {what_} in a regular array "
                           f"({exc}){_tail(hint)}") from None
    if raw.dtype.kind in "iuf":
        a = np.array(raw, dtype=float)
    else:
        a = None
        if raw.dtype.kind == "O":    # sympy numbers, Fractions, Decimals
            try:
                a = raw.astype(float)
            except (TypeError, ValueError):
                a = None
        if a is None:
            raise errors.type(f"{name} = {show(value)}: {name} must be {what_}, not "
                              f"{_ARRAY_KINDS.get(raw.dtype.kind, raw.dtype.name)} values"
                              f"{_tail(hint)}")
    if ndim is not None and a.ndim not in ndim:
        dims = " or ".join(f"{d}-D" if d else "a scalar" for d in ndim)
        raise errors.value(f"{name} has shape {a.shape}: {name} must be {dims} ({what_})"
                           f"{_tail(hint)}")
    if shape is not None:
        shapes = [shape] if (not shape or isinstance(shape[0], int)) else list(shape)
        if not any(len(s) == a.ndim and all(w in (-1, n) for w, n in zip(s, a.shape))
                   for s in shapes):
            want = " or ".join(_shape_text(s) for s in shapes)
            about = f" ({what})" if what else ""
            raise errors.value(f"{name} has shape {a.shape}: {name} must have shape {want}"
                               f"{about}{_tail(hint)}")
    if finite is True:
        bad = ~np.isfinite(a)
        if bad.any():
            where, x = _first_bad(a, bad, name)
            raise errors.value(f"{where} = {_float_text(x)}: {name} must be {what_}, all finite "
                               f"(no NaN or infinity){_tail(hint)}")
    elif finite == "no-nan":
        bad = np.isnan(a)
        if bad.any():
            where, _ = _first_bad(a, bad, name)
            raise errors.value(f"{where} = nan: {name} must be {what_}, numbers (inf for no "
                               f"limit), not NaN{_tail(hint)}")
    return a


#: the largest joint angle (rad) accepted anywhere: beyond it a value is a mistake (no joint
#: turns a million radians, and sums of such angles overflow to inf and NaN)
MAX_JOINT_ANGLE = 1e6


def bounded_angles(a: np.ndarray, name: str, hint: str = "", first: int = 0, *,
                   errors: ErrorClasses = STANDARD) -> None:
    """Raise naming the first angle of ``a`` (finite, from ``real_array``; ``name``'s entries
    from index ``first`` on) beyond ``MAX_JOINT_ANGLE``. One check for FK, the IK's start
    configuration and the Arm's joint vectors.

    >>> bounded_angles(np.array([0.0, 3e6]), "q", "q holds joint angles in rad")
    Traceback (most recent call last):
    ...
    ValueError: q[1] = 3e+06 rad: q must be joint angles within ±1e+06 rad; q holds joint \
angles in rad
    """
    big = np.argwhere(np.abs(a) > MAX_JOINT_ANGLE)
    if big.size:
        where = tuple(int(i) for i in big[0])
        index = ", ".join(map(str, (where[0] + first, *where[1:]) if a.ndim == 1 else where))
        raise _pair(errors).value(f"{name}[{index}] = {a[where]:g} rad: {name} must be joint "
                                  f"angles within ±{MAX_JOINT_ANGLE:g} rad{_tail(hint)}")


def _rotation_error(R9) -> tuple[float, float]:
    """(max |RᵀR − I|, det R) of a row-major 3x3 given as 9 floats, in plain math (cheap)."""
    a, b, c, d, e, f, g, h, i = R9
    err = max(abs(a * a + d * d + g * g - 1.0), abs(b * b + e * e + h * h - 1.0),
              abs(c * c + f * f + i * i - 1.0), abs(a * b + d * e + g * h),
              abs(a * c + d * f + g * i), abs(b * c + e * f + h * i))
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return err, det


def rotation_matrix(R, name: str, tol: float = 1e-6, *, errors: ErrorClasses = STANDARD) -> None:
    """Refuse a 3x3 that is not a rotation (RᵀR = I, det +1), saying what is wrong. ``R`` is a
    3x3 array or its 9 entries row by row, as a tuple (finite)."""
    errors = _pair(errors)
    R9 = R if isinstance(R, tuple) else np.asarray(R, dtype=float).ravel().tolist()
    err, det = _rotation_error(R9)
    if not err <= tol:
        raise errors.value(f"{name} is not a rotation: its columns are not orthonormal (RᵀR "
                           f"differs from the identity by {err:.3g}). Build poses with "
                           f"kinematics.pose_from_components(...) or kinematics.pose_5dof(...)")
    if det < 0:
        raise errors.value(f"{name} is a reflection (determinant -1), not a rotation: one axis "
                           f"is flipped. Build poses with kinematics.pose_from_components(...)")


def pose_rows(T, name: str, *, errors: ErrorClasses = STANDARD) -> list[list[float]]:
    """A 4x4 homogeneous transform as nested lists of floats, checked: finite, rotation block a
    rotation, last row [0, 0, 0, 1]. Plain-math checks, so a pose costs a few microseconds.

    >>> pose_rows(np.diag([1.0, 1.0, -1.0, 1.0]), "base_pose")
    Traceback (most recent call last):
    ...
    ValueError: base_pose's rotation (upper-left 3x3) is a reflection (determinant -1), not a ...
    """
    errors = _pair(errors)
    if type(T) is np.ndarray and T.shape == (4, 4) and T.dtype.kind == "f":
        rows = T.tolist()
    else:
        rows = real_array(T, name, (4, 4), "a 4x4 pose (rotation, and position in m)",
                          finite=False, errors=errors).tolist()
    total = sum(rows[0]) + sum(rows[1]) + sum(rows[2]) + sum(rows[3])
    if total - total != 0.0:          # NaN or infinity somewhere (or a huge sum: checked fully)
        real_array(T, name, (4, 4), "a 4x4 pose (rotation, and position in m)", errors=errors)
    last = rows[3]
    if abs(last[0]) + abs(last[1]) + abs(last[2]) + abs(last[3] - 1.0) > 1e-9:
        raise errors.value(f"{name}'s last row must be [0, 0, 0, 1]; got {show(last)}. A pose "
                           f"is [[R, p], [0, 0, 0, 1]] with R a rotation and p a position in "
                           f"metres")
    R9 = (*rows[0][:3], *rows[1][:3], *rows[2][:3])
    err, det = _rotation_error(R9)
    if not (err <= 1e-6 and det > 0):
        rotation_matrix(R9, f"{name}'s rotation (upper-left 3x3)", errors=errors)
    return rows


def pose_matrix(T, name: str, *, errors: ErrorClasses = STANDARD) -> np.ndarray:
    """``pose_rows`` as a fresh float array."""
    return np.array(pose_rows(T, name, errors=errors))

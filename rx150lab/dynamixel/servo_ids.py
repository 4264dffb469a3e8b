"""Servo IDs and per-servo values as ServoBus takes them, checked before anything is sent.

Each refusal is an ``ArgumentError`` (a ValueError) or ``ArgumentTypeError`` (a TypeError) whose
message names the argument, the value and the fix.

>>> servo_ids([1, "elbow"], RX150)
(1, 3)
>>> servo_ids(None, RX150)                    # where a joint vector is meant: the arm's joints
(1, 2, 3, 4, 5)
>>> servo_ids([1, 1], RX150)
Traceback (most recent call last):
...
rx150lab.dynamixel.errors.ArgumentError: ids: [1, 1] names servo 1 (waist) twice; ...
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from ..arguments import show
from ..model import RX150, ArmModel
from .errors import ArgumentError, ArgumentTypeError, servo_label
from .protocol import BROADCAST_ID, MAX_ID, RESERVED_ID

__all__ = ["servo_ids", "servo_id", "per_servo_values", "ALL", "ServoRef", "Ids"]

#: ``ids="all"``: every servo of the model, the gripper included.
ALL = "all"
#: One servo: its ID or its joint name ("shoulder").
ServoRef = int | str
#: Servos: one, several, None (the arm's joints) or "all".
Ids = ServoRef | Iterable[ServoRef] | None
_RANGE_TEXT = re.compile(r"^\s*(\d+)\s*(?:-|\.\.|:)\s*(\d+)\s*$")


def _names(model: ArmModel) -> str:
    return ", ".join(model.servo_ids)


def _one_id(item, model: ArmModel, what: str) -> int:
    """One servo ID from an int or a joint name."""
    if isinstance(item, str):
        if item in model.servo_ids:
            return model.servo_ids[item]
        m = _RANGE_TEXT.match(item)
        if m:
            a, b = sorted(int(g) for g in m.groups())
            raise ArgumentTypeError(f"{what}: {item!r} is a string, not servo IDs; for IDs {a} to "
                                    f"{b} pass range({a}, {b + 1}) or a list such as [{a}, {b}]")
        close = difflib.get_close_matches(item, model.servo_ids, n=2, cutoff=0.6)
        hint = f"Did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
        raise ArgumentError(f"{what}: {item!r} is not an {model.name} servo. {hint}The servos are "
                            f"{_names(model)} (or their IDs {min(model.servo_ids.values())}-"
                            f"{max(model.servo_ids.values())}).")
    if isinstance(item, (bool, np.bool_)) or not isinstance(item, numbers.Integral):
        if isinstance(item, numbers.Real) and math.isfinite(item) and float(item).is_integer():
            fix = f"give {int(item)}, not {item!r}"
        else:
            fix = f"give an ID 0-{MAX_ID} or a joint name ({_names(model)})"
        shown = repr(item) if isinstance(item, float) else show(item)   # 2.0, not 2
        raise ArgumentTypeError(f"{what}: {shown} is not a servo ID: IDs are integers; "
                                f"{fix}")
    value = int(item)
    if value == BROADCAST_ID:
        raise ArgumentError(f"{what}: {value} is the broadcast ID: every servo would obey and "
                            f"none can answer for itself. Name the servos instead (ids=None is "
                            f"the arm's joints, ids='all' every servo); `bus.scan()` pings all.")
    if value == RESERVED_ID:
        raise ArgumentError(f"{what}: {value} (0xFD) cannot be a servo ID: it is a byte of the "
                            f"packet header. Servo IDs are 0-{MAX_ID}.")
    if not 0 <= value <= MAX_ID:
        raise ArgumentError(f"{what}: {show(value)} is not a servo ID; servo IDs are 0-{MAX_ID} "
                            f"(the {model.name} uses {min(model.servo_ids.values())}-"
                            f"{max(model.servo_ids.values())}).")
    return value


def servo_id(item: ServoRef, model: ArmModel = RX150, what: str = "servo_id") -> int:
    """One servo ID from an ID or a joint name ("shoulder" -> 2).

    >>> servo_id("shoulder"), servo_id(7)
    (2, 7)
    """
    return _one_id(item, model, what)


def servo_ids(ids: Ids, model: ArmModel = RX150, *, what: str = "ids",
              default: tuple[int, ...] | None = None) -> tuple[int, ...]:
    """Servo IDs from one ID, a joint name, or a sequence of either; ``None`` is ``default``
    (the arm's joints, without the gripper, unless said otherwise) and ``"all"`` every servo of
    ``model``. Refuses an empty selection, duplicates, IDs outside 0-252 and the broadcast ID.

    >>> servo_ids("all", RX150), servo_ids(range(3, 5), RX150)
    ((1, 2, 3, 4, 5, 6), (3, 4))
    """
    if ids is None:
        return default if default is not None else tuple(model.servo_ids[j]
                                                         for j in model.joint_names)
    if isinstance(ids, str) and ids == ALL:
        return tuple(model.servo_ids.values())
    if isinstance(ids, (str, numbers.Integral)) or (isinstance(ids, np.ndarray) and ids.ndim == 0):
        return (_one_id(ids.item() if isinstance(ids, np.ndarray) else ids, model, what),)
    if isinstance(ids, np.ndarray) and ids.ndim != 1:
        raise ArgumentError(f"{what}: an array of shape {ids.shape}; give a flat list of IDs")
    if isinstance(ids, (bytes, bytearray, dict, set, frozenset)) or not isinstance(ids, Iterable):
        kind = "a set has no order" if isinstance(ids, (set, frozenset)) else \
            f"{type(ids).__name__} is not a list of servos"
        raise ArgumentTypeError(f"{what}: {show(ids)}: {kind}; give an ID, a joint name, or a "
                                f"list of them, e.g. [1, 2, 3]")
    items = list(ids)
    if not items:
        hint = ""
        if isinstance(ids, range) and ids.start > ids.stop and ids.step > 0:
            hint = (f" ({show(ids)} counts up from {ids.start} to below {ids.stop}: reversed? "
                    f"range({ids.stop}, {ids.start + 1}) counts {ids.stop}..{ids.start})")
        raise ArgumentError(f"{what}: no servos given{hint}; give at least one ID or joint name "
                            f"(ids=None is the arm's joints)")
    out = tuple(_one_id(i, model, what) for i in items)
    if len(set(out)) != len(out):
        twice = next(i for i in out if out.count(i) > 1)
        raise ArgumentError(f"{what}: {show(items)} names {servo_label(twice)} twice; give each "
                            f"servo once per call")
    return out


def per_servo_values(values: ArrayLike, ids: tuple[int, ...], what: str) -> list:
    """One value per servo: a scalar (the same for all) or a flat sequence as long as ``ids``.

    >>> per_servo_values(0.5, (1, 2), "positions"), per_servo_values([1, 2], (1, 2), "values")
    ([0.5, 0.5], [1, 2])
    """
    if isinstance(values, (str, bytes, dict, set)):
        raise ArgumentTypeError(f"{what}: {show(values)} is not a number or a list of numbers")
    try:
        arr = np.asarray(values)
    except (ValueError, TypeError) as exc:   # ragged nested lists
        raise ArgumentError(f"{what}: {show(values)} is not a flat list of numbers "
                            f"({exc})") from None
    if arr.ndim == 0:
        return [arr.item()] * len(ids)
    if arr.shape != (len(ids),):
        raise ArgumentError(f"{what}: {len(ids)} servos ({list(ids)}) but {what} has shape "
                            f"{arr.shape}; give one value per servo, in the order of the IDs")
    if arr.dtype.kind not in "iuf":
        raise ArgumentTypeError(f"{what}: {show(values)} are not numbers (dtype {arr.dtype})")
    return arr.tolist()

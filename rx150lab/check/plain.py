"""Plain data: what crosses between a student's code and the code that judges it.

A value a student's function returns is turned into JSON-safe data (numbers, strings, lists,
dicts, and numpy arrays as ``{"__ndarray__": [...], "dtype": ..., "shape": [...]}``) by
``to_plain`` in the student's process, sent as JSON text, and rebuilt by ``from_plain`` in the
grader's process. Nothing is ever pickled: JSON can only describe data, never code, so nothing
the student's process sends can run in the grader.

>>> import numpy as np
>>> from_plain(json.loads(json.dumps(to_plain({"q": np.zeros(2), "ok": True}))))
{'q': array([0., 0.]), 'ok': True}
"""

from __future__ import annotations

import base64
import json
import math
from collections.abc import Mapping

import numpy as np

__all__ = ["to_plain", "from_plain", "dumps", "loads", "PlainDataError", "MAX_ITEMS"]

#: the most numbers one value may hold (a (1000, 5) trajectory is 5,000): a runaway result is
#: refused instead of filling the grader's memory
MAX_ITEMS = 1_000_000
_MAX_DEPTH = 20
_ARRAY_KEY = "__ndarray__"
_FLOAT_KEY = "__float__"  # nan, inf and -inf, which JSON cannot spell


class PlainDataError(TypeError):
    """A value that cannot travel as plain data (an object, a function, too big or too deep)."""


def _float(x: float):
    if math.isfinite(x):
        return x
    return {_FLOAT_KEY: repr(x)}  # 'nan', 'inf', '-inf'


def to_plain(value, _depth: int = 0, _count: list | None = None, *, binary: bool = False):
    """Turn a returned value into JSON-safe plain data (see the module docstring).

    Accepts None, bool, int, float, complex (as [re, im]), str, numpy scalars and arrays of
    numbers or booleans, sympy numbers and matrices without free symbols (as floats), and
    lists, tuples and dicts (string keys) of these. Anything else raises ``PlainDataError``
    naming its type.

    ``binary=True`` writes large real or boolean arrays as their bytes in base64 (a camera
    frame in a few milliseconds instead of a hundred): only for what the grader sends its
    sandbox, which reads it with ``from_plain(..., binary=True)``; what a student's code sends
    back is never read that way.
    """
    count = _count if _count is not None else [0]
    if _depth > _MAX_DEPTH:
        raise PlainDataError(f"the value is nested more than {_MAX_DEPTH} levels deep")
    count[0] += 1
    if count[0] > MAX_ITEMS:
        raise PlainDataError(f"the value holds more than {MAX_ITEMS:,} items")
    if value is None or isinstance(value, (bool, str)):
        if isinstance(value, str) and len(value) > MAX_ITEMS:
            raise PlainDataError(f"the string is longer than {MAX_ITEMS:,} characters")
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        v = int(value)
        return v if abs(v) < 2**63 else float(v)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return _float(float(value))
    if isinstance(value, (complex, np.complexfloating)):
        return [_float(value.real), _float(value.imag)]
    if isinstance(value, np.ndarray):
        return _array(value, count, binary)
    sympy_value = _from_sympy(value)
    if sympy_value is not None:
        return to_plain(sympy_value, _depth + 1, count, binary=binary)
    if isinstance(value, (list, tuple)):
        return [to_plain(v, _depth + 1, count, binary=binary) for v in value]
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise PlainDataError(f"dict keys must be strings, got {type(k).__name__} {k!r}")
            if k in (_ARRAY_KEY, _FLOAT_KEY):
                raise PlainDataError(f"the key {k!r} is reserved")
            out[k] = to_plain(v, _depth + 1, count, binary=binary)
        return out
    raise PlainDataError(f"a {type(value).__module__}.{type(value).__qualname__} cannot be "
                         f"checked: return numbers, lists or numpy arrays")


def _array(a: np.ndarray, count: list, binary: bool = False) -> dict:
    if a.size > MAX_ITEMS:
        raise PlainDataError(f"the array holds {a.size:,} numbers (the most is {MAX_ITEMS:,})")
    count[0] += a.size
    if a.dtype == object:
        a = _object_array(a)
    if binary and a.size >= _BINARY_FROM and a.dtype.kind in "biuf":
        dtype = _BINARY_DTYPES[a.dtype.kind]
        data = base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")
        return {_ARRAY_KEY: data, "dtype": dtype, "shape": list(a.shape), "encoding": "base64"}
    if a.dtype.kind == "b":
        data = a.astype(bool).ravel().tolist()
        dtype = "bool"
    elif a.dtype.kind in "iu":
        data = a.astype(np.int64).ravel().tolist()
        dtype = "int64"
    elif a.dtype.kind == "f":
        data = a.astype(float).ravel()
        finite = bool(np.isfinite(data).all())   # (the common case: no item to spell out)
        data = data.tolist() if finite else [_float(x) for x in data.tolist()]
        dtype = "float64"
    elif a.dtype.kind == "c":
        data = [[_float(x.real), _float(x.imag)] for x in a.astype(complex).ravel().tolist()]
        dtype = "complex128"
    else:
        raise PlainDataError(f"an array of {a.dtype} cannot be checked: use numbers")
    return {_ARRAY_KEY: data, "dtype": dtype, "shape": list(a.shape)}


def _object_array(a: np.ndarray) -> np.ndarray:
    # e.g. np.array(sympy_matrix): numbers in disguise, or symbols (refused)
    try:
        return np.array([complex(x) if isinstance(x, complex) else float(x) for x in a.ravel()]
                        ).reshape(a.shape)
    except (TypeError, ValueError) as exc:
        raise PlainDataError(f"the array holds objects that are not numbers ({exc})") from None


def _from_sympy(value):
    """A sympy number or matrix as floats; None when ``value`` is not sympy."""
    if not type(value).__module__.startswith("sympy"):
        return None
    import sympy  # only when a sympy value is returned

    if isinstance(value, sympy.MatrixBase):
        if value.free_symbols:
            raise PlainDataError(
                f"the matrix still holds the symbols {sorted(map(str, value.free_symbols))}: "
                f"substitute numbers first (e.g. M.subs(...)) or return a numpy function's result")
        return np.array(value.evalf(), dtype=float)
    if isinstance(value, sympy.Expr):
        if value.free_symbols:
            raise PlainDataError(f"the expression still holds the symbols "
                                 f"{sorted(map(str, value.free_symbols))}: substitute numbers")
        c = complex(value.evalf())
        return c.real if c.imag == 0 else c
    if isinstance(value, sympy.logic.boolalg.BooleanAtom):
        return bool(value)
    raise PlainDataError(f"a sympy {type(value).__name__} cannot be checked")


def from_plain(data, *, binary: bool = False):
    """Rebuild a value from plain data: arrays become numpy arrays, the rest stays as it is.

    Raises ``PlainDataError`` for data that ``to_plain`` could not have made (a wrong shape, an
    unknown dtype), so nothing malformed reaches a check. Arrays in base64 are read only with
    ``binary=True`` (the sandbox reading what the grader sent).
    """
    if isinstance(data, list):
        return [from_plain(v, binary=binary) for v in data]
    if isinstance(data, dict):
        if _FLOAT_KEY in data:
            text = data[_FLOAT_KEY]
            if set(data) != {_FLOAT_KEY} or text not in ("nan", "inf", "-inf"):
                raise PlainDataError(f"malformed float {data!r}")
            return float(text)
        if _ARRAY_KEY in data:
            if "encoding" in data:
                if not binary:
                    raise PlainDataError("malformed array: base64 is not accepted here")
                return _binary_array_from(data)
            return _array_from(data)
        return {k: from_plain(v, binary=binary) for k, v in data.items()}
    if data is None or isinstance(data, (bool, int, float, str)):
        return data
    raise PlainDataError(f"not plain data: {type(data).__name__}")


#: arrays this large or larger go as base64 where ``binary=True`` (a small one reads better)
_BINARY_FROM = 256
_BINARY_DTYPES = {"b": "bool", "i": "int64", "u": "int64", "f": "float64"}
_ITEM_BYTES = {"bool": 1, "int64": 8, "float64": 8}


def _binary_array_from(data: dict) -> np.ndarray:
    if set(data) != {_ARRAY_KEY, "dtype", "shape", "encoding"} or data["encoding"] != "base64":
        raise PlainDataError("malformed array")
    shape, dtype, text = data["shape"], data["dtype"], data[_ARRAY_KEY]
    if (not isinstance(shape, list) or not all(isinstance(n, int) and n >= 0 for n in shape)
            or dtype not in _ITEM_BYTES or not isinstance(text, str)
            or math.prod(shape) > MAX_ITEMS):
        raise PlainDataError("malformed array")
    try:
        raw = base64.b64decode(text, validate=True)
    except ValueError:
        raise PlainDataError("malformed array: not base64") from None
    if len(raw) != math.prod(shape) * _ITEM_BYTES[dtype]:
        raise PlainDataError("malformed array: its shape does not match its data")
    return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()


#: the item types an array of each dtype holds when it has no nan or inf to spell out
_PLAIN_ITEMS = {"float64": {int, float}, "int64": {int}, "bool": {bool}}


def _array_from(data: dict) -> np.ndarray:
    if set(data) != {_ARRAY_KEY, "dtype", "shape"}:
        raise PlainDataError("malformed array")
    shape, dtype, items = data["shape"], data["dtype"], data[_ARRAY_KEY]
    if (not isinstance(shape, list) or not all(isinstance(n, int) and n >= 0 for n in shape)
            or not isinstance(items, list) or math.prod(shape) != len(items)):
        raise PlainDataError("malformed array: its shape does not match its data")
    if dtype == "complex128":
        values = [complex(from_plain(re), from_plain(im)) for re, im in items]
    elif dtype in ("float64", "int64", "bool"):
        kinds = set(map(type, items))
        if kinds <= _PLAIN_ITEMS[dtype]:   # nothing to rebuild item by item
            return np.array(items, dtype=dtype).reshape(shape)
        values = [from_plain(x) for x in items]
    else:
        raise PlainDataError(f"unknown dtype {dtype!r}")
    if not all(isinstance(x, (int, float, complex)) for x in values):
        raise PlainDataError("malformed array: its items are not numbers")
    return np.array(values, dtype=dtype).reshape(shape)


def dumps(value) -> str:
    """``to_plain`` then JSON text (strict: no NaN literals)."""
    return json.dumps(to_plain(value), allow_nan=False, separators=(",", ":"))


def loads(text: str | bytes):
    """JSON text (as ``dumps`` writes it) back to a value; refuses anything else."""
    def no_constants(name):
        raise PlainDataError(f"{name} is not plain JSON")

    return from_plain(json.loads(text, parse_constant=no_constants))

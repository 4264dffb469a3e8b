"""Hard limits on what a submission can send and take: bounded JSON, and the cells' time.

**Bounded JSON.** Text from a submission's side is decoded only within hard limits.

Everything the grader reads that a submission could have written (a sandbox's replies and
events, a submitted notebook, a previous run's ``results.json`` on ``--resume``) goes through
``loads``. Before ``json.loads`` sees a byte, the raw text is measured: its size, how deep its
brackets nest and how many items it holds, so no input can make the decoder recurse past
Python's stack (``[`` * 200000 is a ``RecursionError`` in ``json.loads``, not a ``ValueError``),
fill the grader's memory or take longer than a linear pass. Whatever is refused raises
``JSONRefused`` (a ``ValueError``) with a plain reason, which the caller turns into that one
check's failure, an ``invalid`` row or a re-grade.

The scan is vectorised with numpy, in chunks: 7 MB takes about a tenth of a second of CPU.

**The cells' time.** The notebook's cells together get ``Limits.timeout_s``; once it is spent,
each later cell gets ``LATE_CELL_S`` out of a pool of ``LATE_POOL_S`` (``cell_limit``, which the
sandbox's worker and the grader both use), so a notebook whose plots call a hanging function
still defines the functions below them. The checks' time is their own (``Check.timeout_s``).

>>> loads(b'{"id": "x", "value": [1, [2, [3]]]}')
{'id': 'x', 'value': [1, [2, [3]]]}
>>> loads(b'[' * 100 + b']' * 100)
Traceback (most recent call last):
...
rx150lab.grading.limits.JSONRefused: the text nests 100 levels deep (at most 64 are accepted)
"""

from __future__ import annotations

import json
import re

import numpy as np

__all__ = ["loads", "measure", "JSONRefused", "MAX_BYTES", "MAX_DEPTH", "MAX_ITEMS",
           "cell_limit", "LATE_CELL_S", "LATE_POOL_S"]

#: the largest text accepted (a reply's value holds at most a million numbers: about 25 MB)
MAX_BYTES = 64 * 2**20
#: the deepest nesting accepted: plain data nests at most 20 levels (rx150lab.check.plain), a
#: reply adds two, a notebook or results.json five
MAX_DEPTH = 64
#: the most items (values in lists and objects) accepted: a million numbers and their wrapping
MAX_ITEMS = 4_000_000

#: once the notebook's cells have used up ``Limits.timeout_s``, each later cell gets this
#: long (s): enough to define a function or import a module, not to run an experiment ...
LATE_CELL_S = 2.0
#: ... out of this pool (s) for all of them together; cells after it are not run
LATE_POOL_S = 30.0

_CHUNK = 1 << 20
_ESCAPE = re.compile(rb"\\.", re.S)
_QUOTE, _COMMA = ord('"'), ord(",")
_OPEN = (ord("["), ord("{"))
_CLOSE = (ord("]"), ord("}"))


class JSONRefused(ValueError):
    """Text that is not accepted as JSON within the limits; the message says why."""


def measure(data: bytes) -> tuple[int, int]:
    """(deepest nesting, items) of JSON text, counted on the raw bytes (strings skipped), without
    decoding anything. Items are counted as containers plus the commas between values (an upper
    bound of the values the text holds, never less)."""
    if b"\\" in data:   # an escaped quote or bracket is inside a string: blank the pairs out
        data = _ESCAPE.sub(b"__", data)
    raw = np.frombuffer(data, dtype=np.uint8)
    inside = False     # within a string at the start of the chunk
    depth = deepest = 0
    items = 1
    for start in range(0, len(raw), _CHUNK):
        chunk = raw[start:start + _CHUNK]
        # odd parity of the quotes so far: inside a string (a quote itself counts as inside,
        # which is harmless: it is no bracket and no comma)
        string = (np.cumsum(chunk == _QUOTE, dtype=np.int64) + inside) % 2 == 1
        inside = bool(string[-1])
        outside = ~string
        opens = ((chunk == _OPEN[0]) | (chunk == _OPEN[1])) & outside
        closes = ((chunk == _CLOSE[0]) | (chunk == _CLOSE[1])) & outside
        steps = opens.astype(np.int32) - closes.astype(np.int32)
        if steps.any():
            levels = depth + np.cumsum(steps, dtype=np.int64)
            deepest = max(deepest, int(levels.max()))
            depth = int(levels[-1])
        items += int(np.count_nonzero(opens)) + int(np.count_nonzero((chunk == _COMMA) & outside))
    return deepest, items


def _reject_constant(name: str):
    raise ValueError(f"{name} is not plain JSON")


def loads(data: bytes | str, *, max_bytes: int = MAX_BYTES, max_depth: int = MAX_DEPTH,
          max_items: int = MAX_ITEMS, what: str = "the text"):
    """``json.loads(data)`` once ``data`` is within the limits (size in bytes, nesting depth,
    items); ``JSONRefused`` with the reason otherwise, or when it is not JSON (NaN and Infinity
    literals included: plain data spells them otherwise)."""
    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else bytes(data)
    if len(raw) > max_bytes:
        raise JSONRefused(f"{what} is {_size(len(raw))} (at most {_size(max_bytes)} is accepted)")
    deepest, items = measure(raw)
    if deepest > max_depth:
        raise JSONRefused(f"{what} nests {deepest} levels deep (at most {max_depth} are "
                          f"accepted)")
    if items > max_items:
        raise JSONRefused(f"{what} holds {items:,} items (at most {max_items:,} are accepted)")
    try:
        return json.loads(data, parse_constant=_reject_constant)
    except RecursionError:   # cannot happen within max_depth; never let it escape regardless
        raise JSONRefused(f"{what} nests too deep") from None
    except json.JSONDecodeError as exc:
        raise JSONRefused(f"{what} is not JSON ({exc.msg} at line {exc.lineno}, column "
                          f"{exc.colno})") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise JSONRefused(f"{what} is not JSON ({str(exc)[:200]})") from None


def _size(n: int) -> str:
    if n >= 2**20:
        return f"{n / 2**20:.0f} MiB"
    if n >= 1024:
        return f"{n / 1024:.0f} KiB"
    return f"{n} bytes"


def cell_limit(main_left: float, late_left: float, cell_timeout: float) -> tuple[float, bool]:
    """The limit of the next cell (s) and whether it runs on the late pool, from what is left
    of the cells' budget and of the late pool; a limit of 0: no time is left for it.

    >>> cell_limit(250.0, 30.0, 60.0), cell_limit(0.5, 30.0, 60.0), cell_limit(0.0, 0.0, 60.0)
    ((60.0, False), (2.0, True), (0.0, True))
    """
    if main_left >= LATE_CELL_S:
        return min(cell_timeout, main_left), False
    return max(0.0, min(cell_timeout, LATE_CELL_S, main_left + late_left)), True

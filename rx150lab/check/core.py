"""Checks: a student's function, named inputs, and a verdict on what it returned.

A ``Check`` names the student's function, the plain-data inputs to give it, and a ``verify``
function that judges the returned value. ``verify`` only ever sees plain data (see
``rx150lab.check.plain``), so the same check runs in a student's notebook (everything in one
process) and in the grader (the student's function in a sandboxed process, ``verify`` in the
grader's own process, where no student code runs).

Either way a call ends in a **reply**, plain data: ``{"ok": True, "value": ...}``, or
``{"ok": False, "kind": ..., "text": ...}`` with, for an exception, its type's name, the names
of its base classes and its message (``describe_exception``). ``verdict(check, reply)`` turns
a reply into a ``CheckResult``; the notebook and the grader share it, so a check says the same
thing in both. A check with ``raises=ValueError`` passes when the function raises that (or a
subclass of it), judged from the names alone.

>>> c = Check("double(2) is 4", "double", args=(2,), verify=lambda v: None if v == 4 else "not 4")
>>> run_check(c, {"double": lambda x: 2 * x}).passed
True
>>> def ik(x):
...     raise ValueError(f"{x} m is out of reach")
>>> run_check(Check("ik(9) refuses", "ik", args=(9,), raises=ValueError), {"ik": ik}).passed
True
"""

from __future__ import annotations

import _thread
import contextlib
import math
import numbers
import os
import signal
import sysconfig
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .plain import PlainDataError, from_plain, to_plain

__all__ = [
    "Check", "CheckResult", "VISIBILITIES", "run_check", "run_checks", "summary_line",
    "CheckTimeout", "describe_call", "judge", "failure", "verdict", "validate_check",
    "describe_exception", "exception_names",
]

#: Gradescope's visibility values that a check may carry
VISIBILITIES = ("visible", "hidden", "after_due_date", "after_published")

#: what a verify function returns: None when the value is right, else what was wrong (the
#: expected value, what came back, and a hint), in words a student understands
Verdict = str | None

#: the longest exception message a reply carries
_MESSAGE_CHARS = 300


def exception_names(cls: type) -> list[str]:
    """The names a raised exception is known by: its class and every base class, builtins by
    their plain name (``ValueError``), others with their module (``numpy.linalg.LinAlgError``).

    >>> exception_names(ZeroDivisionError)
    ['ZeroDivisionError', 'ArithmeticError', 'Exception', 'BaseException']
    """
    return [c.__qualname__ if c.__module__ == "builtins" else f"{c.__module__}.{c.__qualname__}"
            for c in cls.__mro__ if c is not object]


def _expected_exceptions(raises) -> tuple[str, ...]:
    """``raises`` (a class, a name, or a tuple of them) as a tuple of names."""
    items = raises if isinstance(raises, (tuple, list)) else (raises,)
    names = []
    for item in items:
        if isinstance(item, type) and issubclass(item, BaseException):
            if issubclass(item, NotImplementedError):
                raise ValueError("raises=NotImplementedError would pass on the released stubs; "
                                 "expect the error a finished function raises")
            names.append(exception_names(item)[0])
        elif isinstance(item, str) and item and all(p.isidentifier() for p in item.split(".")):
            names.append(item)
        else:
            raise ValueError(f"raises must be an exception class (ValueError), its name, or a "
                             f"tuple of them, got {item!r}")
    return tuple(names)


def validate_check(check, what: str = "check") -> None:
    """Check, at definition, the fields every graded item shares (``Check`` and
    ``rx150lab.grading.TaskCheck``): a readable name, a function name, a visibility, points,
    a time limit, a verify function or expected exceptions (``raises``, made a tuple of names)
    and inputs that can cross to a sandbox as plain data (made plain here, so a check fails
    when it is written, not at grading)."""
    if not check.name or not isinstance(check.name, str):
        raise ValueError(f"a {what} needs a name students can read")
    if not isinstance(check.function, str) or not check.function.isidentifier():
        raise ValueError(f"function must be a Python name, got {check.function!r}")
    if check.visibility not in VISIBILITIES:
        raise ValueError(f"visibility must be one of {VISIBILITIES}, got {check.visibility!r}")
    if not (isinstance(check.points, numbers.Real) and math.isfinite(check.points)
            and check.points >= 0):
        raise ValueError(f"points must be a finite number >= 0, got {check.points!r}")
    if not (isinstance(check.timeout_s, numbers.Real) and math.isfinite(check.timeout_s)
            and 0 < check.timeout_s <= 3600):
        raise ValueError(f"timeout_s must be in (0, 3600] s, got {check.timeout_s!r}")
    if check.verify is not None and not callable(check.verify):
        raise TypeError(f"verify must be a function verify(value) -> None | str, got "
                        f"{check.verify!r}")
    raises = getattr(check, "raises", ())
    if raises:
        object.__setattr__(check, "raises", _expected_exceptions(raises))
    elif hasattr(check, "raises"):
        object.__setattr__(check, "raises", ())
    if check.verify is None and not raises:
        raise ValueError(f"{what} {check.name!r} needs verify= (a function judging the value) "
                         f"or raises= (the exception the call must raise)")
    object.__setattr__(check, "args", tuple(from_plain(to_plain(list(check.args)))))
    object.__setattr__(check, "kwargs", dict(from_plain(to_plain(dict(check.kwargs)))))


@dataclass(frozen=True)
class Check:
    """One graded call of a student's function.

    ``name`` is what the student reads ("fk at the sleep pose"); ``function`` the name of the
    exercise's function in their notebook; ``args``/``kwargs`` plain data passed to it;
    ``verify(value) -> None | str`` judges the returned value (as plain data); ``points`` it is
    worth; ``visibility`` one of ``VISIBILITIES`` ("visible" checks are the public ones students
    run); ``hint`` is shown when it fails; ``timeout_s`` bounds the call.

    ``raises`` (an exception class, its name, or a tuple of them) makes it a check that the call
    *raises*: it passes when the function raises one of them or a subclass, and fails when it
    returns. ``verify`` is then optional and, if given, judges
    ``{"raised": "ValueError", "message": "..."}``.
    """

    name: str
    function: str
    verify: Callable[[Any], Verdict] | None = None
    args: tuple = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    points: float = 1.0
    visibility: str = "visible"
    hint: str = ""
    timeout_s: float = 10.0
    raises: tuple[str, ...] = ()

    def __post_init__(self):
        validate_check(self)


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check: what Gradescope calls a test."""

    name: str
    function: str
    passed: bool
    score: float
    max_score: float
    message: str
    visibility: str = "visible"

    def gradescope(self) -> dict:
        """This result as one entry of a Gradescope ``results.json`` ``tests`` list."""
        return {"name": self.name, "score": self.score, "max_score": self.max_score,
                "status": "passed" if self.passed else "failed", "output": self.message,
                "visibility": self.visibility}


class CheckTimeout(Exception):
    """A student's function ran longer than its check allows."""


#: the items kept at each level of an argument shown in a message: a repr of that many is over
#: 60 characters, so the shown text is the same as the whole argument's (a camera frame's
#: million numbers are never turned into text to show 57 characters of them)
_HEAD = 24


def _rounded(v):   # 1.5708, not 1.5707963267948966: messages are read, not parsed
    """``v``'s first ``_HEAD`` items at every level, floats to 6 significant digits."""
    if isinstance(v, float):
        return float(f"{v:.6g}")
    if isinstance(v, (list, tuple)):
        return [_rounded(x) for x in v[:_HEAD]]
    return v


def _short(v) -> str:
    if hasattr(v, "tolist"):
        try:   # an array: its first items along every axis
            v = v[(slice(0, _HEAD),) * v.ndim] if v.ndim else v
        except (AttributeError, TypeError, IndexError, ValueError, NotImplementedError):
            pass   # something else with a tolist: all of it, as before
        v = v.tolist()
    text = repr(_rounded(v))
    return text if len(text) <= 60 else text[:57] + "..."


def describe_call(check: Check) -> str:
    """``function(arg, ..., key=value)`` with short reprs, for messages."""
    parts = [_short(a) for a in check.args] + [f"{k}={_short(v)}" for k, v in check.kwargs.items()]
    if getattr(check, "world", None) is not None:   # a task check: the world's port comes first
        parts.insert(0, "<simulated arm>")
    return f"{check.function}({', '.join(parts)})"


#: where library code lives: the standard library, installed packages and rx150lab itself
_LIBRARY_DIRS = tuple(sorted({str(Path(p).resolve()) + os.sep for p in (
    *(sysconfig.get_paths()[k] for k in ("stdlib", "platstdlib", "purelib", "platlib")),
    Path(__file__).resolve().parent.parent)}))


def _is_library(filename: str) -> bool:
    if filename.startswith("<"):
        return filename.startswith("<frozen")
    try:
        return str(Path(filename).resolve()).startswith(_LIBRARY_DIRS)
    except (OSError, ValueError):
        return False


def describe_exception(exc: BaseException) -> dict:
    """What a student's function raised, as a reply (plain data): ``kind`` ("not_implemented",
    "exit", "memory" or "error"), ``text`` for messages, and for an error the exception's
    ``type``, the ``types`` it is an instance of (``exception_names``) and its ``message``.
    The grader's sandbox and ``run_check`` both describe exceptions with this."""
    if isinstance(exc, NotImplementedError):
        return {"ok": False, "kind": "not_implemented", "text": "raised NotImplementedError"}
    if isinstance(exc, SystemExit):
        return {"ok": False, "kind": "exit", "text": f"called sys.exit({exc.code!r})"}
    if isinstance(exc, MemoryError):
        return {"ok": False, "kind": "memory", "text": "ran out of memory"}
    try:   # a syntax error's own words, without the grader's name for the cell
        message = exc.msg if isinstance(exc, SyntaxError) and exc.msg else str(exc)
    except Exception:  # noqa: BLE001 - a student's __str__ that fails
        message = "(its message could not be read)"
    if len(message) > _MESSAGE_CHARS:
        message = message[:_MESSAGE_CHARS - 3] + "..."
    names = exception_names(type(exc))
    text = f"{type(exc).__name__}: {message}"
    frames = traceback.extract_tb(exc.__traceback__)
    # the student's own line: the last frame outside the libraries (a notebook cell is
    # "<cell 3>" or ipykernel's "/tmp/ipykernel_123/456.py"), never a library's or the
    # grader's ("line 90 of ast_parse" would send the student into IPython's code); a syntax
    # error names its line in the cell itself
    where = next((f for f in reversed(frames) if not _is_library(f.filename)), None)
    if isinstance(exc, SyntaxError) and exc.lineno:
        text += f" (line {exc.lineno})"
    elif where is not None:
        text += f" (line {where.lineno}" + ("" if where.name == "<module>" else
                                            f" of {where.name}") + ")"
    return {"ok": False, "kind": "error", "text": text, "type": names[0], "types": names,
            "message": message}


@contextlib.contextmanager
def _time_limit(seconds: float):
    # SIGALRM interrupts a runaway loop in pure Python; only the main thread may set it (a
    # notebook kernel runs cells there). Elsewhere the call simply runs unbounded.
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if not hasattr(signal, "setitimer"):  # Windows: no SIGALRM
        with _time_limit_by_interrupt(seconds):
            yield
        return

    def expire(_signum, _frame):
        raise CheckTimeout(f"took longer than {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextlib.contextmanager
def _time_limit_by_interrupt(seconds: float):
    # Where there is no SIGALRM, a timer thread interrupts the main thread as Ctrl-C would
    # (a KeyboardInterrupt between two bytecodes); one that the timer did not cause is the
    # user's own Ctrl-C and goes on up.
    fired = threading.Event()

    def expire():
        fired.set()
        _thread.interrupt_main()

    timer = threading.Timer(seconds, expire)
    timer.daemon = True
    timer.start()
    try:
        yield
    except KeyboardInterrupt:
        if not fired.is_set():
            raise
        raise CheckTimeout(f"took longer than {seconds:g} s") from None
    finally:
        timer.cancel()
        if fired.is_set():   # the interrupt may still be on its way: let it land here
            try:
                time.sleep(0.05)
            except KeyboardInterrupt:
                pass


def failure(check, message: str) -> CheckResult:
    """A failed ``check`` (no points) with ``message``, and its hint after it."""
    hint = f" Hint: {check.hint}" if check.hint else ""
    return CheckResult(check.name, check.function, False, 0.0, check.points,
                       f"{message}{hint}", check.visibility)


def _passed(check) -> CheckResult:
    return CheckResult(check.name, check.function, True, check.points, check.points, "passed",
                       check.visibility)


def judge(check: Check, plain_value) -> CheckResult:
    """Apply ``check.verify`` to a returned value that has already crossed as plain data.

    The grader calls this in its own process; ``run_check`` calls it in the notebook.
    """
    if check.verify is None:
        return _passed(check)
    try:
        problem = check.verify(from_plain(plain_value))
    except Exception as exc:  # a verify bug, or a value of the wrong kind: a failed check
        problem = f"the returned value could not be checked ({type(exc).__name__}: {exc})"
    if problem is None:
        return _passed(check)
    return failure(check, f"{describe_call(check)}: {problem}.")


def _expected_text(check) -> str:
    return " or ".join(n.rsplit(".", 1)[-1] for n in check.raises)


def verdict(check, reply: Mapping, observation: Mapping | None = None) -> CheckResult:
    """The result of one call of ``check.function`` from its ``reply`` (plain data, see the
    module docstring). For a task check, ``observation`` is what its world observed
    afterwards; ``verify`` then judges ``{"returned": value, **observation}`` (or, for an
    expected exception, ``{"raised": ..., "message": ..., **observation}``)."""
    call = describe_call(check)
    raises = getattr(check, "raises", ())
    if reply.get("ok") is True:
        value = reply.get("value")
        if raises:
            return failure(check, f"{call} returned {_short(from_plain(value))}, but it should "
                                  f"raise {_expected_text(check)}.")
        if observation is not None:
            value = {"returned": value, **observation}
        return judge(check, value)
    kind, text = reply.get("kind"), str(reply.get("text", ""))[:400]
    if kind == "not_implemented":
        return failure(check, f"{check.function} is not written yet (it raised "
                              f"NotImplementedError).")
    if kind == "timeout":
        return failure(check, f"{call} took longer than {check.timeout_s:g} s and was stopped: "
                              f"is there an endless loop?")
    if kind == "memory":
        return failure(check, f"{call} {text}.")
    if kind == "exit":
        return failure(check, f"{call} {text}: a function should return its answer.")
    if kind in ("not_callable", "unplain"):
        return failure(check, f"{call}: {text}.")
    if raises:
        types = reply.get("types")
        if isinstance(types, list) and set(map(str, types)) & set(raises):
            return judge(check, {"raised": str(reply.get("type", "")),
                                 "message": str(reply.get("message", "")),
                                 **(observation or {})})
        return failure(check, f"{call} raised {text}, but it should raise "
                              f"{_expected_text(check)}.")
    return failure(check, f"{call} raised {text}.")


#: objects students return by mistake instead of the numbers inside them
_KNOWN_OBJECTS = {"IKResult": "rx150lab.ik.solve returns an IKResult; its joint angles are "
                              "result.q (and result.success says whether it reached)"}


def _known_object(exc: Exception) -> str:
    return "".join(f"; {words}" for name, words in _KNOWN_OBJECTS.items()
                   if f"'{name}'" in str(exc) or f" {name}" in str(exc))


def _call(check, fn, args: Sequence) -> dict:
    """``fn(*args, **check.kwargs)`` in this process, as a reply."""
    try:
        with _time_limit(check.timeout_s):
            value = fn(*args, **check.kwargs)
        return {"ok": True, "value": to_plain(value)}
    except CheckTimeout as exc:
        return {"ok": False, "kind": "timeout", "text": str(exc)}
    except PlainDataError as exc:
        return {"ok": False, "kind": "unplain",
                "text": f"returned a value that cannot be checked: {exc}{_known_object(exc)}"}
    except Exception as exc:
        return describe_exception(exc)


def _run_task_check(check, fn) -> CheckResult:
    """A task check (``rx150lab.grading.TaskCheck``) in this process: its world is built here,
    the function gets the world's ports (opened in this process where the world can, so no
    pseudo-terminal is needed), and ``verify`` judges the returned value with what the world
    observed afterwards, as the grader does."""
    world = check.world()
    try:
        start = getattr(world, "start_in_process", None) or world.start
        reply = _call(check, fn, [*start(), *check.args])
        return verdict(check, reply, to_plain(world.observe()))
    finally:
        world.close()


def run_check(check: Check, namespace: Mapping[str, Any]) -> CheckResult:
    """Run one check in this process against the functions in ``namespace`` (a notebook's).
    A task check (one with a ``world``) runs on a simulated world built for it here."""
    fn = namespace.get(check.function)
    if fn is None:
        return failure(check, f"{check.function} is not defined: run the cell that defines "
                              f"it, then check again.")
    if not callable(fn):
        return failure(check, f"{check.function} is a {type(fn).__name__}, not a function.")
    if getattr(check, "world", None) is not None:
        return _run_task_check(check, fn)
    return verdict(check, _call(check, fn, check.args))


def run_checks(checks: Sequence[Check], namespace: Mapping[str, Any]) -> list[CheckResult]:
    """Run checks in order; one failing never stops the others."""
    return [run_check(c, namespace) for c in checks]


def summary_line(results: Sequence[CheckResult], public: bool = True) -> str:
    """'public checks passed: 3/3 (more checks run at grading)'."""
    passed = sum(r.passed for r in results)
    if public:
        return f"public checks passed: {passed}/{len(results)} (more checks run at grading)"
    return f"checks passed: {passed}/{len(results)}"

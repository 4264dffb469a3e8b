"""Exercises whose answer rx150lab ships: no points for handing the library's answer back.

rx150lab contains the answers to several exercises (``RX150.dh_table``, ``kinematics.fk``,
``units.ticks_to_deg``, ...), because the rest of the course builds on them. A suite names them
per exercise, in its checks module (the public ``rx150lab.check.labNN`` or the hidden
``grading/labNN/checks.py``)::

    LIBRARY_ANSWERS = {"rx150_dh_table": ["rx150lab.model:RX150.dh_table"],
                       "fk_rx150": ["rx150lab.kinematics:fk"]}

Each entry is ``"module:attribute.path"``. Those names are forbidden **in that exercise**: every
other library function stays allowed there, and every library function stays allowed in every
other exercise (a plot that compares ``fk_rx150`` with ``fk`` is fine).

The rules, checked in the sandbox right after the call (``probe``, on the student's own objects;
no student code is trusted with a verdict) and judged in the grader (``verdict``) from the plain
data that crosses:

- **is**: the exercise's function *is* the library's object: the same object (``fk_rx150 = fk``),
  a wrapper of it (``__wrapped__``, ``functools.partial``, a bound method), or a function made
  from its code object;
- **returns**: it returned the library's object itself (``return RX150.dh_table``);
- **uses**: its code names the library's object: a global it reads, an attribute of a module or
  object it reads (``RX150.dh_table``, ``kinematics.fk``), a value it closes over, or any of
  these in the notebook's own functions it calls (``lambda: [tuple(r) for r in
  RX150.dh_table]``).

A verdict says which rule and which name: "rx150_dh_table uses the library's RX150.dh_table
(rx150lab.model); this exercise asks you to derive it, without that name". It is a guard
against handing the library's answer in, not a proof: code that hides the name (``getattr``
with a computed string) is not caught, and the instructor still reads the notebooks.
"""

from __future__ import annotations

import functools
import importlib
import types

__all__ = ["parse_option", "probes", "probe", "verdict", "RULES"]

#: how a function can hand back the library's answer, as the feedback words it
RULES = {"is": "is", "returns": "returns", "uses": "uses"}
_MAX_FUNCTIONS = 50   # the notebook's own functions followed from the exercise's


def parse_option(value, where: str) -> dict[str, tuple[str, ...]]:
    """A suite's ``LIBRARY_ANSWERS``, checked: {function: ("module:attr.path", ...)}; each name
    must resolve here (a misspelt one would guard nothing). ``ValueError`` says what is wrong."""
    if not isinstance(value, dict):
        raise ValueError(f"{where}: LIBRARY_ANSWERS must be a dict {{function name: "
                         f"['module:attribute', ...]}}")
    out = {}
    for function, targets in value.items():
        if not isinstance(function, str) or not function.isidentifier():
            raise ValueError(f"{where}: LIBRARY_ANSWERS key {function!r} is not a function name")
        targets = (targets,) if isinstance(targets, str) else tuple(targets)
        for target in targets:
            module, _, attr = str(target).partition(":")
            if not module or not attr:
                raise ValueError(f"{where}: LIBRARY_ANSWERS[{function!r}] holds {target!r}; "
                                 f"write 'module:attribute' (e.g. 'rx150lab.kinematics:fk')")
            try:
                resolve(target)
            except Exception as exc:  # noqa: BLE001 - the instructor's name: say which
                raise ValueError(f"{where}: LIBRARY_ANSWERS[{function!r}]: {target!r} does not "
                                 f"resolve ({type(exc).__name__}: {exc})") from None
        out[function] = targets
    return out


def probes(suite) -> dict[str, list[str]]:
    """What the sandbox is asked to probe, per function (plain data)."""
    return {f: list(t) for f, t in getattr(suite, "library_answers", {}).items()}


def resolve(target: str):
    """The object ``"module:attr.path"`` names."""
    module, _, attr = target.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


# --- in the sandbox -----------------------------------------------------------------------------


def _unwrapped(fn):
    """``fn`` and what it wraps (``__wrapped__``, partials, bound methods), at most 10 deep."""
    seen = []
    for _ in range(10):
        if fn is None or any(fn is s for s in seen):
            break
        seen.append(fn)
        if isinstance(fn, functools.partial):
            fn = fn.func
        elif isinstance(fn, types.MethodType):
            fn = fn.__func__
        else:
            fn = getattr(fn, "__wrapped__", None)
    return seen


def _is(fn, obj) -> bool:
    code = getattr(obj, "__code__", None)
    for f in _unwrapped(fn):
        if f is obj or (code is not None and getattr(f, "__code__", None) is code):
            return True
    return False


def _codes(code: types.CodeType):
    """A code object and the ones nested in it (comprehensions, lambdas, inner functions)."""
    todo = [code]
    while todo:
        c = todo.pop()
        yield c
        todo += [k for k in c.co_consts if isinstance(k, types.CodeType)]


def _uses(fn, targets: dict, namespace) -> str | None:
    """The target a function's code names (see the module docstring), following the notebook's
    own functions it calls."""
    todo, seen = [fn], set()
    while todo and len(seen) < _MAX_FUNCTIONS:
        f = todo.pop()
        f = getattr(f, "__func__", f)
        code = getattr(f, "__code__", None)
        if not isinstance(code, types.CodeType) or id(f) in seen:
            continue
        seen.add(id(f))
        scope = getattr(f, "__globals__", None) or namespace
        names = set()
        for c in _codes(code):
            names.update(c.co_names)
        values = [scope.get(n) for n in names if n in scope]
        for cell in getattr(f, "__closure__", None) or ():
            try:
                values.append(cell.cell_contents)
            except ValueError:
                pass
        for value in values:
            for target, obj in targets.items():
                if value is obj:
                    return target
            for name in names:   # an attribute read of a module or object it names
                try:
                    attr = getattr(value, name) if isinstance(value, types.ModuleType) else \
                        _static(value, name)
                except Exception:  # noqa: BLE001 - a student's object: any error, no match
                    continue
                for target, obj in targets.items():
                    if attr is obj:
                        return target
            if isinstance(value, types.FunctionType) and value.__globals__ is scope:
                todo.append(value)   # the notebook's own function: follow it
    return None


def _static(value, name: str):
    """``value.name`` without running a property or ``__getattr__`` (an instance's own field,
    or a class attribute)."""
    import inspect

    found = inspect.getattr_static(value, name)
    if isinstance(found, (property, types.MemberDescriptorType, types.GetSetDescriptorType)):
        return getattr(value, name) if isinstance(found, types.MemberDescriptorType) else None
    return found


def probe(fn, value, targets: list[str], namespace) -> dict | None:
    """In the sandbox, after ``value = fn(...)``: ``{"target": ..., "rule": ...}`` when ``fn``
    hands back one of ``targets`` by one of the rules, else None. Never raises."""
    resolved = {}
    for t in targets:
        try:
            resolved[t] = resolve(t)
        except Exception:  # noqa: BLE001 - the library lacks it in this install: not a match
            continue
    try:
        for t, obj in resolved.items():
            if _is(fn, obj):
                return {"target": t, "rule": "is"}
        for t, obj in resolved.items():
            if not callable(obj) and value is obj:
                return {"target": t, "rule": "returns"}
        t = _uses(fn, resolved, namespace)
        return {"target": t, "rule": "uses"} if t else None
    except Exception:  # noqa: BLE001 - the student's objects may be anything
        return None


# --- in the grader --------------------------------------------------------------------------


def verdict(check, reply: dict, suite) -> str | None:
    """The failure message when ``reply`` says the call handed back a library answer the suite
    forbids for this exercise (judged from the grader's own list: a target it did not ask about
    counts for nothing), else None."""
    forbidden = getattr(suite, "library_answers", {}).get(check.function, ())
    found = reply.get("library") if reply.get("ok") is True else None
    if not forbidden or not isinstance(found, dict):
        return None
    target, rule = found.get("target"), found.get("rule")
    if target not in forbidden or rule not in RULES:
        return None
    module, _, attr = target.partition(":")
    return (f"{check.function} {RULES[rule]} the library's {attr} ({module}); this exercise "
            f"asks you to derive it, without that name (other library functions are fine).")

"""Denavit-Hartenberg kinematics with sympy: link matrices, symbolic FK of any table, lambdify.

A DH table is a sequence of rows ``(theta, d, a, alpha)`` (``rx150lab.model.DHRow`` or plain
tuples), one per revolute joint. The joint variable q_i is added to ``theta``, so a row's theta is
the joint's *offset*; a row may instead write theta as an expression in q_i itself (e.g.
``q2 - phi``), and is then used as written. Entries may be numbers or sympy symbols, so a
student's own table with symbolic lengths works too. Numbers must be finite; strings are refused
(``sympy.Symbol("l1")`` makes a symbol), and every error names the row and entry.

>>> import sympy
>>> l1, l2 = sympy.symbols("l1 l2", positive=True)
>>> T = fk_symbolic([(0, 0, l1, 0), (0, 0, l2, 0)])          # the planar 2-link arm
>>> T[0, 3]
l1*cos(q1) + l2*cos(q1 + q2)
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence

import numpy as np
import sympy
from sympy.simplify.fu import TR10i

from . import arguments
from .kinematics.dh_chain import dh_rows

#: a DH entry: a number or a sympy expression
Expr = float | sympy.Basic

__all__ = [
    "dh_matrix",
    "mdh_matrix",
    "joint_symbols",
    "fk_symbolic",
    "link_transforms",
    "lambdify_fk",
    "to_latex",
    "show",
]


#: the longest DH table accepted (symbolic simplification grows fast with the chain)
MAX_ROWS = 12


def _entry(x, name: str = "entry"):
    """A table entry, angle or length as sympy: a finite number or a sympy expression."""
    if isinstance(x, sympy.Basic):
        if x.has(sympy.nan, sympy.zoo, sympy.oo, -sympy.oo):
            raise ValueError(f"{name} is {x}: NaN and infinity are not allowed")
        return _exact(x)
    if isinstance(x, bool) or not isinstance(x, (numbers.Real, np.integer, np.floating)):
        hint = (f"; make a symbol with sympy.Symbol({x!r})" if isinstance(x, str) else "")
        raise TypeError(f"{name} must be a number or a sympy expression, not "
                        f"{type(x).__name__} {arguments.show(x)}{hint}")
    if not math.isfinite(float(x)):
        raise ValueError(f"{name} is {float(x)!r}: NaN and infinity are not allowed")
    return _exact(x)


def _exact(x):
    """Numbers that are clearly integers or simple multiples of π (π/2, -π/2, π/4, ...) become
    exact sympy values, so cos(-π/2) is 0 and not 6e-17 and a tool matrix of 1.0s and 0.0s stays
    clean; every other number or expression is passed to sympy unchanged."""
    if isinstance(x, (float, np.floating, sympy.Float)):
        v = float(x)
        if abs(v - round(v)) < 1e-12:
            return sympy.Integer(round(v))
        k = v / (math.pi / 12)
        if abs(k - round(k)) < 1e-9:
            return sympy.Rational(round(k), 12) * sympy.pi
        return sympy.Float(v)
    return sympy.sympify(x)


def dh_matrix(theta: Expr, d: Expr, a: Expr, alpha: Expr) -> sympy.Matrix:
    """Link transform of the standard (distal) Denavit-Hartenberg convention.

    A = Rz(theta) · Tz(d) · Tx(a) · Rx(alpha): rotate about the previous z by the joint angle,
    slide along it by d, along the new x by the link length a, and twist about that x by alpha.
    Works with numbers or sympy symbols.

    >>> dh_matrix(0, 0.10457, 0, -sympy.pi / 2)[2, 3]
    0.104570000000000
    >>> dh_matrix(0, 0.10457, 0, -sympy.pi / 2)[1, 2]         # exact zeros and ones
    1
    """
    th, d, a, al = (_entry(v, n) for v, n in ((theta, "theta"), (d, "d"), (a, "a"),
                                              (alpha, "alpha")))
    ct, st, ca, sa = sympy.cos(th), sympy.sin(th), sympy.cos(al), sympy.sin(al)
    return sympy.Matrix([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0, sa, ca, d],
        [0, 0, 0, 1],
    ])


def mdh_matrix(theta: Expr, d: Expr, a: Expr, alpha: Expr) -> sympy.Matrix:
    """Link transform of the modified (proximal, Craig) DH convention.

    A = Rx(alpha_{i-1}) · Tx(a_{i-1}) · Rz(theta_i) · Tz(d_i): the twist and length of the
    *previous* link come first, then the joint. Here ``a`` and ``alpha`` are a_{i-1}, alpha_{i-1}.

    >>> mdh_matrix(0, 0, 0.15, 0)[0, 3]
    0.150000000000000
    """
    th, d, a, al = (_entry(v, n) for v, n in ((theta, "theta"), (d, "d"), (a, "a"),
                                              (alpha, "alpha")))
    ct, st, ca, sa = sympy.cos(th), sympy.sin(th), sympy.cos(al), sympy.sin(al)
    return sympy.Matrix([
        [ct, -st, 0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0, 0, 0, 1],
    ])


def joint_symbols(n: int) -> tuple[sympy.Symbol, ...]:
    """The joint variables q1 ... qn (real symbols).

    >>> joint_symbols(3)
    (q1, q2, q3)
    """
    n = arguments.integer(n, "n", lo=1, hi=MAX_ROWS)
    return sympy.symbols(f"q1:{n + 1}", real=True)


def _rows(table) -> list[tuple]:
    """The table's rows as tuples of sympy entries, checked (row and entry named on error): the
    shape by ``kinematics.dh_rows`` (the one DH-table check), the entries here."""
    rows = dh_rows(table)
    if len(rows) > MAX_ROWS:
        raise ValueError(f"the DH table has {len(rows)} rows; at most {MAX_ROWS} are accepted "
                         f"(the symbolic product grows too large to simplify)")
    return [tuple(_entry(v, f"row {i} {n}")
                  for v, n in zip(r, ("theta", "d", "a", "alpha"), strict=True))
            for i, r in enumerate(rows, 1)]


def _as_matrix(tool) -> sympy.Matrix:
    if isinstance(tool, sympy.MatrixBase):
        if tool.shape != (4, 4):
            raise ValueError(f"the tool transform must be 4x4; got {tool.shape}")
        return tool.applyfunc(lambda v: _entry(v, "tool entry"))
    shape = np.shape(tool) if not isinstance(tool, (str, bytes)) else ()
    if shape != (4, 4):
        raise ValueError(f"the tool transform must be 4x4; got shape {shape}")
    if np.asarray(tool).dtype.kind == "O":   # symbols inside: check entry by entry
        return sympy.Matrix([[_entry(v, "tool entry") for v in row] for row in tool])
    T = arguments.pose_matrix(tool, "tool")
    return sympy.Matrix(T.tolist()).applyfunc(_exact)


def link_transforms(table: Iterable, modified: bool = False,
                    q: Sequence[sympy.Symbol] | None = None) -> list[sympy.Matrix]:
    """The table's link matrices A_1 ... A_n, with theta_i = q_i + offset (see the module doc).

    >>> A = link_transforms([(0, 0.1, 0, 0)])
    >>> A[0][0, 0]
    cos(q1)
    """
    rows = _rows(table)
    q = joint_symbols(len(rows)) if q is None else tuple(q)
    if len(q) != len(rows):
        raise ValueError(f"{len(rows)} DH rows but {len(q)} joint symbols")
    if not all(isinstance(v, sympy.Symbol) for v in q):
        raise TypeError(f"q must be sympy symbols, e.g. dh.joint_symbols({len(rows)}); got {q}")
    if not isinstance(modified, (bool, np.bool_)):
        raise TypeError(f"modified must be True or False; got {arguments.show(modified)}")
    link = mdh_matrix if modified else dh_matrix
    out = []
    for qi, (theta, d, a, alpha) in zip(q, rows, strict=True):
        th = _exact(theta)
        if qi not in th.free_symbols:
            th = qi + th
        out.append(link(th, d, a, alpha))
    return out


def _clean_numbers(expr):
    """Floats that are integers up to rounding (1.0 from cos²φ + sin²φ) become integers, and
    round-off dust (|x| < 1e-12) becomes 0."""
    subs = {}
    for f in expr.atoms(sympy.Float):
        v = float(f)
        if abs(v) < 1e-12:
            subs[f] = sympy.Integer(0)
        elif abs(v - round(v)) < 1e-12:
            subs[f] = sympy.Integer(round(v))
    return expr.xreplace(subs) if subs else expr


def _has_trig_power(expr) -> bool:
    """Whether a power of sin or cos is left, where only a Pythagorean rewrite can help."""
    return any(isinstance(p.base, (sympy.sin, sympy.cos)) for p in expr.atoms(sympy.Pow))


def _tidy(expr):
    # A chain product is a sum of products of sines and cosines of single angles: expanding it
    # and folding cos(a)cos(b) - sin(a)sin(b) into cos(a + b) (fu's TR10i) gives the joint sums
    # a student writes, cos(q2 + q3 + q4), in a fraction of trigsimp's time; factor_terms pulls
    # out the common cos(q1). Only when a sin² or cos² is left (twists that cancel) does the
    # general trigsimp run, and then on the much smaller folded form. The numbers a student typed
    # stay as they are (no nsimplify).
    if not expr.free_symbols:
        return _clean_numbers(expr)
    folded = TR10i(sympy.expand(sympy.expand_trig(_clean_numbers(expr))))
    folded = _clean_numbers(sympy.factor_terms(folded))
    if _has_trig_power(folded):
        folded = _clean_numbers(sympy.trigsimp(folded))
    return folded


def fk_symbolic(table: Iterable, tool: object = None, modified: bool = False, simplify: bool = True,
                q: Sequence[sympy.Symbol] | None = None) -> sympy.Matrix:
    """Product of the table's link matrices (and the tool transform): base -> end effector.

    With ``simplify`` each entry is expanded and its products of sines and cosines folded into
    sums of joint angles, as a student would write them (cos(q2 + q3 + q4), not products of
    cosines); a full trigsimp runs only on an entry where a sin² or cos² is left, so the RX150's
    chain takes a fraction of a second. Display it in a notebook with ``show(T)``.

    >>> from rx150lab.model import RX150
    >>> T = fk_symbolic(RX150.dh_table, RX150.tool)
    >>> T[2, 0]
    -sin(q2 + q3 + q4)
    """
    rows = _rows(table)
    if not isinstance(simplify, (bool, np.bool_)):
        raise TypeError(f"simplify must be True or False; got {arguments.show(simplify)}")
    T = sympy.eye(4)
    for A in link_transforms(rows, modified=modified, q=q):
        T = T * A
    if tool is not None:
        T = T * _as_matrix(tool)
    return T.applyfunc(_tidy) if simplify else T


def lambdify_fk(table: Iterable, tool: object = None, modified: bool = False,
                params: Mapping | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """A fast numpy function q -> 4x4 (or (N, n) -> (N, 4, 4)) of a DH table's forward kinematics.

    Symbols other than the joint variables must be given numbers through ``params``.
    ``lambdify_fk(RX150.dh_table, RX150.tool)`` equals ``rx150lab.kinematics.fk``.

    >>> from rx150lab.model import RX150
    >>> f = lambdify_fk(RX150.dh_table, RX150.tool)
    >>> np.round(f(np.zeros(5))[:3, 3], 6)
    array([0.358575, 0.      , 0.25457 ])
    """
    rows = _rows(table)
    q = joint_symbols(len(rows))
    T = fk_symbolic(rows, tool, modified=modified, simplify=False, q=q)
    if params is not None and not isinstance(params, Mapping):
        raise TypeError(f"params must be a dict of symbol -> number, e.g. {{'l1': 0.1}}; got "
                        f"{arguments.show(params)}")
    if params:
        subs = {}
        for k, v in params.items():
            if not isinstance(k, (str, sympy.Symbol)):
                raise TypeError(f"params keys are symbol names or sympy symbols; got {k!r}")
            subs[sympy.Symbol(k) if isinstance(k, str) else k] = arguments.real_scalar(
                v, f"params[{str(k)!r}]", "a length in m or an angle in rad")
        # a symbol in the table may carry assumptions (positive=True): match by name too
        by_name = {str(s): s for s in T.free_symbols}
        T = T.subs({by_name.get(str(k), k): v for k, v in subs.items()})
    free = T.free_symbols - set(q)
    if free:
        names = ", ".join(sorted(str(s) for s in free))
        raise ValueError(f"the table still has symbols {names}: give them numbers, e.g. "
                         f"lambdify_fk(table, params={{{sorted(map(str, free))[0]!r}: 0.1}})")
    entries = sympy.lambdify(q, list(T), modules="numpy", cse=True)
    n = len(rows)

    def fk_numeric(qv: np.ndarray) -> np.ndarray:
        qv = arguments.real_array(qv, "q", [(n,), (-1, n)], f"{n} joint angles in rad")
        vals = entries(*np.moveaxis(qv, -1, 0))
        vals = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in vals])
        return np.stack(vals, axis=-1).reshape(qv.shape[:-1] + (4, 4))

    fk_numeric.__doc__ = f"FK of a {n}-joint DH table: q ({n},) or (N, {n}) -> 4x4 pose(s)."
    return fk_numeric


def to_latex(expr: object, name: str | None = None) -> str:
    """LaTeX of a sympy expression or matrix, optionally as ``name = ...``.

    >>> to_latex(sympy.Symbol("q1") + 1, "x")
    'x = q_{1} + 1'
    """
    if name is not None and not isinstance(name, str):
        raise TypeError(f"name must be a string such as 'T' or None; got {arguments.show(name)}")
    if not isinstance(expr, (sympy.Basic, sympy.MatrixBase, numbers.Number)):
        raise TypeError(f"expr must be a sympy expression or matrix; got {arguments.show(expr)}")
    body = sympy.latex(expr)
    return f"{name} = {body}" if name else body


def show(expr: object, name: str | None = None) -> object:
    """Display ``expr`` as typeset maths in a notebook (returns an IPython ``Math`` object);
    outside IPython, returns the LaTeX string."""
    text = to_latex(expr, name)   # checks the arguments
    try:
        from IPython.display import Math
    except ImportError:  # plain Python: the string is the best we can do
        return text
    return Math(text)

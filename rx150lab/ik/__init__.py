"""Inverse kinematics for the RX150 and the arms of its family: the closed form (every branch), a
general numeric solver for any DH table, and the thesis's optimisation method, all returning
results that say why a target failed. Every solver takes ``model=`` (the RX150 by default) and
uses that arm's lengths and limits.

Where to find what:

- ``closed_form.py`` — full poses in closed form: ``analytic`` (every branch), ``analytic_batch``
  (N targets, numpy); ``position.py`` — positions only (the closed form picks the pitch);
  ``nearest.py`` — the nearest point the arm can reach, the best attempt at an unreachable target;
- ``damped_least_squares.py`` — ``numeric``: damped least squares with limits and restarts, for
  any arm (a DH table through ``kinematics.DHChain``, or your own fk);
- ``thesis.py`` — ``thesis_slsqp``: the thesis's SLSQP, with its proposed regularisation;
- ``result.py`` — ``IKResult`` and ``IKUnreachable``; this file — ``solve`` and ``solve_path``,
  which check the target and pick a solver.

The RX150's geometry makes IK a planar problem. The waist points the arm's vertical plane at the
target; shoulder, elbow and wrist_angle turn about parallel horizontal axes, so the gripper's
pitch is s = q2 + q3 + q4; wrist_rotate rolls the gripper about its own x axis:

    R = Rz(q1) · Ry(q2 + q3 + q4) · Rx(q5)

Given the pitch, the wrist axis sits 0.158575 m behind the gripper centre, and the upper arm
(0.158 m, with its 5 cm elbow offset φ) and forearm (0.15 m) reach it as a two-link arm, elbow
up or down. The waist can also turn the other way (q1 + π) with the arm reaching back over the
top, so a pose has up to four solutions. A position alone leaves the pitch free: ``solve`` picks
the feasible pitch nearest the reference one, exactly. The lengths come from the model's URDF
joints (``kinematics.planar_chain``, read once per model, in ``_rx150.geometry``) and every
answer is measured with that model's FK.

Joint signs are Interbotix's (a positive pitch points the gripper down); metres and radians.

>>> import numpy as np
>>> from rx150lab.kinematics import fk
>>> res = solve([0.25, 0.0, 0.15])                  # position only: pitch chosen for you
>>> res.success, round(res.position_error, 12)
(True, 0.0)
>>> sols = analytic([0.25, 0.0, 0.15], pitch=0.5)   # every in-limit solution of that pose
>>> len(sols), bool(np.allclose(fk(sols[0])[:3, 3], [0.25, 0.0, 0.15]))
(1, True)
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..model import RX150, ArmModel, check_model
from ._rx150 import MAX_REACH, geometry, parse_q0, parse_target, tolerance
from .closed_form import _solve_pose, analytic, analytic_batch
from .damped_least_squares import NUMERIC_OPTIONS, numeric
from .position import _solve_position
from .result import IKResult, IKUnreachable
from .thesis import THESIS_OPTIONS, thesis_slsqp

__all__ = [
    "IKResult",
    "IKUnreachable",
    "analytic",
    "analytic_batch",
    "solve",
    "solve_path",
    "numeric",
    "thesis_slsqp",
    "MAX_REACH",
    "METHODS",
]

#: ``solve``'s methods and the extra keyword options each takes
METHODS = {"auto": (), "analytic": (), "numeric": NUMERIC_OPTIONS, "slsqp": THESIS_OPTIONS}


def _check_options(method, options: dict) -> None:
    if method == "auto" and not options:
        return   # the common call: nothing to check
    arguments.choice(method, "method", tuple(METHODS))
    unknown = sorted(set(options) - set(METHODS[method]))
    if unknown:
        takes = "; ".join(
            f"method={m!r} takes " + (", ".join(o) if o else "no options")
            for m, o in METHODS.items() if m != "auto")
        raise TypeError(f"solve(method={method!r}) got unknown option(s) "
                        f"{', '.join(map(repr, unknown))}. Besides target, q0, tol_position and "
                        f"tol_orientation: {takes} ('auto' is 'analytic').")


def solve(target: ArrayLike, q0: ArrayLike | None = None, method: str = "auto", *,
          tol_position: float | None = None, tol_orientation: float | None = None,
          model: ArmModel = RX150, **options) -> IKResult:
    """Joint angles that put the gripper at ``target``: a 4x4 pose or an (x, y, z) position.

    ``model`` is the arm (the RX150 by default; any arm of its family, with its own lengths and
    limits). ``method``: "auto" / "analytic" (the closed form: exact, every branch, the one nearest
    ``q0`` wins), "numeric" (damped least squares with limits and restarts, see ``numeric``) or
    "slsqp" (the thesis's optimisation, position only, see ``thesis_slsqp``); ``options`` go to
    that solver, and an option it does not take is refused (``METHODS`` lists them). ``q0=None``
    means the home pose. For a position the pitch is free: the feasible pitch nearest q0's (home:
    horizontal) is chosen on each branch, wrist_rotate keeps q0's angle, and the branch nearest
    q0 wins, so warm-starting along a path never jumps branch needlessly. A pose must be one a
    5-DOF arm can take (yaw along the arm, see ``kinematics.pose_5dof``); a 4x4 whose rotation is
    not a rotation is refused.

    Success means every joint inside its limits and FK of ``q`` within ``tol_position`` (m) and
    ``tol_orientation`` (rad) of the target (None: the method's own default, 1e-6 for the closed
    form, 1e-10 for numeric, 1e-4 m for slsqp); the errors in the result are measured by FK. A
    target out of reach gives ``success=False``, a reason that says why and by how much, and, as
    ``q``, the configuration that brings the gripper nearest the target.

    >>> res = solve([0.6, 0.0, 0.1])
    >>> res.success, res.reason[:40]
    (False, '(0.600, 0.000, 0.100) is out of reach by')
    """
    _check_options(method, options)
    if method in ("auto", "analytic"):
        g = geometry(model)
        parsed = parse_target(target)
        q0t = parse_q0(q0)
        tol_p = 1e-6 if tol_position is None else tolerance(tol_position, "tol_position")
        tol_o = (1e-6 if tol_orientation is None else
                 tolerance(tol_orientation, "tol_orientation"))
        if parsed[0] == "position":
            return _solve_position(g, parsed[1], q0t, tol_p)
        return _solve_pose(g, parsed[1], parsed[2], q0t, tol_p, tol_o)
    tols = {k: v for k, v in (("tol_position", tol_position),
                              ("tol_orientation", tol_orientation)) if v is not None}
    if method == "numeric":
        return numeric(target, q0=q0, model=model, **tols, **options)
    if np.shape(target) == (4, 4):
        raise ValueError("method='slsqp' (the thesis's method) solves positions only; pass "
                         "target[:3, 3] or use method='auto'")
    if "tol_orientation" in tols:
        raise TypeError("method='slsqp' solves positions only: tol_orientation does not apply")
    return thesis_slsqp(target, q0=check_model(model).home if q0 is None else q0, model=model,
                        **tols, **options)


def solve_path(targets: Iterable, q0: ArrayLike | None = None, method: str = "auto", *,
               model: ArmModel = RX150, **options) -> list[IKResult]:
    """Solve a sequence of targets, each warm-started from the previous answer.

    ``targets`` is a list (or an (N, 3) / (N, 4, 4) array) of what ``solve`` takes, for the arm
    ``model``; an error names the target it is about (``targets[7]: ...``).

    >>> res = solve_path([[0.25, 0.0, 0.15 + 0.01 * k] for k in range(5)])
    >>> all(r.success for r in res)
    True
    """
    _check_options(method, {k: v for k, v in options.items()
                            if k not in ("tol_position", "tol_orientation")})
    if targets is None or isinstance(targets, (str, bytes, dict)):
        raise TypeError(f"targets must be a sequence of positions or poses; got "
                        f"{arguments.show(targets)}")
    if np.shape(targets) in ((3,), (4, 4)):
        raise ValueError("targets is a single target; solve_path takes a sequence of them: use "
                         "solve(target) or solve_path([target])")
    try:
        items = list(targets)
    except TypeError:
        raise TypeError(f"targets must be a sequence of positions or poses; got "
                        f"{arguments.show(targets)}") from None
    out, q = [], q0
    for i, t in enumerate(items):
        try:
            res = solve(t, q0=q, method=method, model=model, **options)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"targets[{i}]: {exc}") from exc
        out.append(res)
        if res.success:
            q = res.q
    return out

"""The thesis's IK by optimisation, in Python: minimise eᵀQe within the joint limits with SLSQP
(the scipy counterpart of MATLAB's fmincon 'sqp'), optionally with the joint-space
regularisation the thesis proposed. Positions only, as in the thesis."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..kinematics import jacobian as _jacobian
from ..kinematics import planar_chain
from ..model import RX150, ArmModel, check_model
from ._rx150 import MAX_COORDINATE, parse_q0, tolerance
from .result import IKResult

__all__ = ["thesis_slsqp", "THESIS_OPTIONS"]

#: the keyword options ``thesis_slsqp`` takes besides position, q0 and tol_position
THESIS_OPTIONS = ("Q", "regularization", "gradient", "fk", "jacobian", "lower", "upper", "ftol",
                  "maxiter", "time_limit")


class _OutOfTime(Exception):
    pass


def _model_position(model: ArmModel):
    """(position, position and Jacobian) of the model's gripper centre, by ``kinematics``'
    scalar FK and Jacobian (the objective needs no more)."""
    fk_math = planar_chain(model).fk_math

    def position(q: np.ndarray) -> np.ndarray:
        return np.array(fk_math(*q.tolist())[:3])

    def position_and_jacobian(q: np.ndarray):
        return position(q), _jacobian(q, model)[:3]

    return position, position_and_jacobian


def thesis_slsqp(position: ArrayLike, q0: ArrayLike, Q: ArrayLike | None = None,
                 regularization: float = 0.0, *, gradient: str = "analytic",
                 fk: Callable | None = None, jacobian: Callable | None = None,
                 lower: ArrayLike | None = None, upper: ArrayLike | None = None,
                 ftol: float = 1e-14, maxiter: int = 200, tol_position: float = 1e-4,
                 time_limit: float = 10.0, model: ArmModel = RX150) -> IKResult:
    """The thesis's IK by optimisation: minimise eᵀQe within the joint limits with SLSQP (the
    scipy counterpart of MATLAB's fmincon 'sqp'), e = p_target − p(q) in metres, started at q0
    (warm-start it with the previous solution along a trajectory, as the thesis did).

    ``regularization`` λ adds λ‖q − q0‖², the joint-space term the thesis proposed: it keeps
    successive solutions close (smooth, branch-stable paths) at the price of a small bias
    away from the exact target when λ is not small. ``gradient`` "analytic" (−2Jᵀ Q e + 2λ(q − q0))
    or "fd" (finite differences, what fmincon does by default). Defaults: Q = I, the position FK
    and limits of ``model`` (the RX150, or another arm of its family); pass ``fk`` / ``jacobian``
    callables (4x4 and 6xn) for an arm of another layout.
    Q must be a symmetric positive semi-definite 3x3. At most ``maxiter`` SLSQP iterations and
    ``time_limit`` seconds. Success: within the limits and ‖e‖ < ``tol_position``.

    >>> from rx150lab.kinematics import fk
    >>> res = thesis_slsqp(fk([0.2, 0.3, 0.2, 0.1, 0.0])[:3, 3], q0=[0.15, 0.25, 0.25, 0.1, 0.0])
    >>> res.success
    True
    """
    from scipy.optimize import minimize

    pt = arguments.real_array(position, "position", (3,), "a position in m",
                            hint="the thesis's method solves positions only: (x, y, z) in m")
    if np.abs(pt).max() > MAX_COORDINATE:
        raise ValueError(f"position {arguments.show(pt.tolist())} is more than "
                         f"{MAX_COORDINATE:g} m from the base: positions are in metres")
    if fk is None and jacobian is not None:
        raise ValueError("jacobian needs the fk it belongs to: thesis_slsqp(..., fk=f, "
                         "jacobian=J)")
    if fk is not None and (not callable(fk) or (jacobian is not None and not callable(jacobian))):
        raise TypeError("fk and jacobian must be functions q -> 4x4 pose and q -> 6xn Jacobian")
    probe = lower if lower is not None else upper
    n = 5 if fk is None or probe is None else int(np.size(probe))
    if q0 is None:
        raise TypeError(f"q0 is None: the thesis's method needs a start configuration ({n} joint "
                        f"angles in rad), e.g. the previous solution or RX150.home")
    q0 = np.array(parse_q0(q0, n))
    Qm = np.eye(3) if Q is None else arguments.real_array(Q, "Q", (3, 3))
    if (not np.allclose(Qm, Qm.T, atol=1e-12)
            or np.linalg.eigvalsh(0.5 * (Qm + Qm.T)).min() < -1e-12):
        raise ValueError(f"Q must be a symmetric positive semi-definite 3x3 weight (e.g. "
                         f"np.diag([1, 1, 4])); got {arguments.show(Qm.tolist())}")
    if np.abs(Qm).max() > 1e6:
        raise ValueError("Q's entries must be at most 1e6 (only their ratios matter)")
    lam = arguments.real_scalar(regularization, "regularization", lo=0.0, hi=1e6,
                              hint="λ‖q − q0‖² keeps answers near q0; 1e-3 is already strong")
    arguments.choice(gradient, "gradient", ("analytic", "fd"))
    use_grad = gradient == "analytic"
    if use_grad and fk is not None and jacobian is None:
        raise ValueError("gradient='analytic' with your own fk needs a jacobian callable too "
                         "(or gradient='fd')")
    ftol = arguments.positive(ftol, "ftol")
    maxiter = arguments.integer(maxiter, "maxiter", lo=1, hi=100_000)
    tol_position = tolerance(tol_position, "tol_position")
    time_limit = arguments.positive(time_limit, "time_limit")
    model = check_model(model)
    if fk is None:
        pos, pj = _model_position(model)
        lo_d, hi_d = model.lower, model.upper
    else:
        def pos(q):
            return arguments.real_array(fk(q), "fk(q)", (4, 4), hint="fk must return a 4x4 "
                                      "pose of finite numbers")[:3, 3]

        def pj(q):
            return pos(q), arguments.real_array(jacobian(q), "jacobian(q)", (6, n))[:3]
        lo_d, hi_d = np.full(n, -math.pi), np.full(n, math.pi)
    lo = lo_d if lower is None else arguments.real_array(lower, "lower", (n,))
    hi = hi_d if upper is None else arguments.real_array(upper, "upper", (n,))
    if not np.all(lo <= hi):
        raise ValueError("every lower limit must be at most its upper limit")
    deadline = time.monotonic() + time_limit
    seen = [math.inf, np.clip(q0, lo, hi)]   # the best point SLSQP evaluated, for a time-out

    def f(q):
        if time.monotonic() > deadline:
            raise _OutOfTime
        e = pt - pos(q)
        dq = q - q0
        v = float(e @ Qm @ e) + lam * float(dq @ dq)
        if v < seen[0]:
            seen[0], seen[1] = v, q.copy()
        return v

    def grad(q):
        p, J = pj(q)
        e = pt - p
        return -2.0 * J.T @ (Qm @ e) + 2.0 * lam * (q - q0)

    try:
        res = minimize(f, np.clip(q0, lo, hi), jac=grad if use_grad else None, method="SLSQP",
                       bounds=list(zip(lo, hi, strict=True)),
                       options={"ftol": ftol, "maxiter": maxiter})
        x, nit, message = res.x, int(res.nit), res.message
    except _OutOfTime:
        x, nit, message = seen[1], 0, f"stopped at the time limit of {time_limit:g} s"
    q = np.clip(x, lo, hi)
    if not np.all(np.isfinite(q)):
        q = np.clip(q0, lo, hi)
    ep = float(np.linalg.norm(pt - pos(q)))
    ok = ep < tol_position
    reason = (f"solved: SLSQP, {nit} iterations" if ok else
              f"SLSQP stopped {1000 * ep:.1f} mm from the target after {nit} iterations "
              f"({message}); from this start the limits block the way (a local minimum) or the "
              f"target is out of reach. Warm-start from a nearby solution or use solve(target).")
    return IKResult(q, ok, ep, 0.0, nit, reason, "slsqp")

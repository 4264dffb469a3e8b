"""Numeric IK for any arm: damped least squares (Levenberg-Marquardt) with joint limits and
seeded random restarts, on a DH table (``kinematics.DHChain``) or on the user's own ``fk`` /
``jacobian`` callables. Every search is bounded: ``max_iterations`` per start, ``restarts``
starts, and ``time_limit`` seconds in all.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..kinematics import DHChain
from ..model import RX150, ArmModel, check_model
from ._rx150 import _TWO_PI, parse_q0, parse_target, tolerance
from .result import IKResult

__all__ = ["numeric", "NUMERIC_OPTIONS"]

#: the keyword options ``numeric`` takes besides target, q0 and the tolerances
NUMERIC_OPTIONS = ("table", "tool", "modified", "fk", "jacobian", "lower", "upper",
                   "max_iterations", "restarts", "seed", "orientation_scale", "time_limit")


def _rotation_log(M: np.ndarray) -> np.ndarray:
    """Rotation vector ω with exp([ω]) = M (axis × angle), accurate near 0 and π."""
    v = 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    s = math.sqrt(v @ v)
    c = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    th = math.atan2(s, c)
    if s > 1e-6 or c > 0:
        return v * (th / s) if s > 1e-300 else v
    # near π: axis from the symmetric part, M + I ≈ 2 k kᵀ
    B = 0.5 * (M + np.eye(3))
    i = int(np.argmax(np.diag(B)))
    k = B[:, i] / math.sqrt(max(B[i, i], 1e-300))
    if k @ v < 0:
        k = -k
    return k * th


def _user_evaluator(fk: Callable, n: int, jacobian: Callable | None):
    """(T, J) from a user's fk (and jacobian) callables, their output checked; J by central
    differences if no jacobian is given."""

    def call(f, q, name, shape):
        try:
            out = f(q)
        except Exception as exc:   # the user's code: say whose error it is
            raise ValueError(f"your {name} raised {type(exc).__name__} at q = "
                             f"{arguments.show(q.tolist())}: {exc}") from exc
        return arguments.real_array(out, f"{name}(q)", shape,
                                  hint=f"{name} must return a {shape[0]}x{shape[1]} array of "
                                       f"finite numbers for {n} joint angles")

    def evaluate(q):
        T = call(fk, q, "fk", (4, 4))
        if jacobian is not None:
            return T, call(jacobian, q, "jacobian", (6, n))
        J = np.empty((6, n))
        h = 1e-7
        for i in range(n):
            dq = np.zeros(n)
            dq[i] = h
            Tp, Tm = call(fk, q + dq, "fk", (4, 4)), call(fk, q - dq, "fk", (4, 4))
            J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T[:3, :3].T
            J[3:, i] = 0.5 * np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0],
                                       dR[1, 0] - dR[0, 1]])
        return T, J

    return evaluate


_CHAINS: dict[int, tuple[ArmModel, DHChain]] = {}


def _model_chain(model: ArmModel) -> DHChain:
    """The DH chain of ``model``'s standard table and tool, made once per model."""
    entry = _CHAINS.get(id(model))
    if entry is None or entry[0] is not model:
        if len(_CHAINS) >= 64:
            _CHAINS.clear()
        entry = _CHAINS[id(model)] = (model, DHChain(model.dh_table, model.tool))
    return entry[1]


def _into_limits(q, lower, upper, periodic):
    """Project q into the limits: a revolute angle first tries its 2π-equivalent, else clips."""
    if ((q >= lower) & (q <= upper)).all():
        return q
    w = lower + np.mod(q - lower, _TWO_PI)
    q = np.where(periodic & ((q < lower) | (q > upper)) & (w <= upper), w, q)
    return np.minimum(np.maximum(q, lower), upper)


def _damped_step(J, e, lam, q, lower, upper):
    """LM step (JᵀJ + λI)⁻¹Jᵀe with joints pinned at a limit (and pushing out) held still, so
    the others can still close the error exactly when the solution lies on a limit."""
    n = q.size
    dq = np.linalg.solve(J.T @ J + lam * np.eye(n), J.T @ e)
    if ((q > lower) & (q < upper)).all():
        return dq      # the usual case: no joint at a limit
    free = np.ones(n, dtype=bool)
    for _ in range(n):
        Jf = J[:, free]
        dq = np.zeros(n)
        dq[free] = np.linalg.solve(Jf.T @ Jf + lam * np.eye(Jf.shape[1]), Jf.T @ e)
        out = free & (((q <= lower) & (dq < 0)) | ((q >= upper) & (dq > 0)))
        if not out.any() or out.sum() == free.sum():
            return dq
        free &= ~out
    return dq


def _limits(lower, upper, n: int, model: ArmModel | None):
    if lower is None and upper is None and model is not None:
        return model.lower, model.upper
    lo = np.full(n, -math.pi) if lower is None else arguments.real_array(lower, "lower", (n,))
    hi = np.full(n, math.pi) if upper is None else arguments.real_array(upper, "upper", (n,))
    if not np.all(lo <= hi):
        i = int(np.argmin(hi - lo))
        raise ValueError(f"lower[{i}] = {lo[i]:g} is above upper[{i}] = {hi[i]:g}: give each "
                         f"joint's lower limit first")
    return lo, hi


def numeric(target: ArrayLike, q0: ArrayLike | None = None, *,
            table: ArrayLike | None = None, tool: ArrayLike | None = None,
            modified: bool = False, fk: Callable | None = None,
            jacobian: Callable | None = None, lower: ArrayLike | None = None,
            upper: ArrayLike | None = None, tol_position: float = 1e-10,
            tol_orientation: float = 1e-10, max_iterations: int = 40, restarts: int = 100,
            seed: int = 0, orientation_scale: float = 0.2, time_limit: float = 10.0,
            model: ArmModel = RX150) -> IKResult:
    """Damped least squares (Levenberg-Marquardt) IK with joint limits and random restarts, for
    any arm described by a DH table (or by ``fk`` / ``jacobian`` callables).

    The error e stacks the position error (m) and the rotation vector log(R_target Rᵀ) (rad,
    times ``orientation_scale`` m so both weigh alike); a 3-vector target uses the position rows
    only. Each step solves (JᵀJ + λI) dq = Jᵀe with λ = ½‖e‖² + 1e-9 (the damping fades as the
    error does, so the last steps are Gauss-Newton and converge quadratically), then projects q
    into the limits. A start that stalls is abandoned for a random in-limit start (seeded: the
    same call gives the same answer). At most ``max_iterations`` steps per start, ``restarts``
    restarts and ``time_limit`` seconds (the RX150 never needs more than a fraction of one; a
    slow ``fk`` of your own might). Defaults: the DH table, tool and limits of ``model`` (the
    RX150's unless another ``ArmModel`` is given); ``lower``/``upper`` replace the limits, which
    are ±π for a ``table`` or ``fk`` with another number of joints than the model's.

    >>> from rx150lab.kinematics import fk
    >>> res = numeric(fk([0.3, 0.2, 0.4, -0.3, 0.1]))
    >>> res.success, res.position_error < 1e-10
    (True, True)
    """
    if fk is not None:
        if not callable(fk) or (jacobian is not None and not callable(jacobian)):
            raise TypeError("fk and jacobian must be functions q -> 4x4 pose and q -> 6xn "
                            "Jacobian")
        if table is not None:
            raise ValueError("give either table (a DH table) or fk (your own function), not both")
        probe = lower if lower is not None else (upper if upper is not None else q0)
        n = np.size(probe) if probe is not None else 5
        evaluate = _user_evaluator(fk, n, jacobian)
    elif jacobian is not None:
        raise ValueError("jacobian needs the fk it belongs to: numeric(target, fk=..., "
                         "jacobian=...)")
    elif table is not None:
        chain = DHChain(table, tool, modified)
        n, evaluate = chain.n, chain.evaluate_checked
    else:
        if tool is not None or modified:
            raise ValueError("tool and modified describe a DH table: pass table=... too")
        chain = _model_chain(check_model(model))
        n, evaluate = chain.n, chain.evaluate_checked
    model = check_model(model)
    lower, upper = _limits(lower, upper, n, model if n == model.n_joints else None)
    tol_position = tolerance(tol_position, "tol_position")
    tol_orientation = tolerance(tol_orientation, "tol_orientation")
    max_iterations = arguments.integer(max_iterations, "max_iterations", lo=1, hi=100_000)
    restarts = arguments.integer(restarts, "restarts", lo=0, hi=100_000)
    seed = arguments.integer(seed, "seed", lo=0)
    orientation_scale = arguments.positive(orientation_scale, "orientation_scale")
    time_limit = arguments.positive(time_limit, "time_limit")
    parsed = parse_target(target)
    position_only = parsed[0] == "position"
    pt = np.array(parsed[1])
    Rt = None if position_only else parsed[3][:3, :3]
    q0t = parse_q0(q0, n)
    periodic = np.ones(n, dtype=bool)   # every DH joint is revolute: q and q ± 2π are alike
    q = np.zeros(n) if q0t is None else np.array(q0t)
    q = _into_limits(q, lower, upper, periodic)
    rng = np.random.default_rng(seed)
    best = (math.inf, q, math.inf, math.inf)
    iterations = 0
    deadline = time.monotonic() + time_limit
    stopped = ""
    for attempt in range(restarts + 1):
        if attempt:
            q = rng.uniform(lower, upper)
        prev = math.inf
        for _ in range(max_iterations):
            iterations += 1
            T, J = evaluate(q)
            ep = pt - T[:3, 3]
            if position_only:
                e, Jw, eo_n = ep, J[:3], 0.0
            else:
                eo = _rotation_log(Rt @ T[:3, :3].T)
                eo_n = math.sqrt(eo @ eo)
                e = np.concatenate([ep, orientation_scale * eo])
                Jw = np.vstack([J[:3], orientation_scale * J[3:]])
            ep_n = math.sqrt(ep @ ep)
            E = 0.5 * float(e @ e)
            if E < best[0]:
                best = (E, q, ep_n, eo_n)
            if ep_n <= tol_position and eo_n <= tol_orientation:
                return IKResult(q.copy(), True, ep_n, eo_n, iterations,
                                f"solved: damped least squares, {attempt} restarts", "numeric")
            if E > 0.999 * prev:
                break          # stalled (usually pinned at a limit): restart elsewhere
            prev = E
            dq = _damped_step(Jw, e, E + 1e-9, q, lower, upper)
            q = _into_limits(q + dq, lower, upper, periodic)
        if time.monotonic() > deadline:
            stopped = f" (stopped at the time limit of {time_limit:g} s after {attempt} restarts)"
            break
    E, q, ep_n, eo_n = best
    what = "position" if position_only else "pose"
    if not stopped:
        stopped = f" after {restarts} random restarts"
    return IKResult(q.copy(), False, ep_n, eo_n, iterations,
                    f"no configuration within the joint limits reached the {what}{stopped}; the "
                    f"best attempt is {1000 * ep_n:.2f} mm and {math.degrees(eo_n):.2f}° from it, "
                    f"so it is probably out of reach. For the RX150, solve(target) gives the "
                    f"exact reason.", "numeric")

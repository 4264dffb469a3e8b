"""The closed-form IK of the RX150 (and any arm of its family, ``model=``) for a full pose:
every branch (elbow up/down, waist facing the target or turned by π to reach back over the top),
one at a time (``analytic``) or for N targets at once (``analytic_batch``), and the reason and
best attempt when a pose cannot be reached.

Given the pitch, the wrist axis sits a fixed distance behind the gripper centre (0.158575 m on
the RX150), and the upper arm (with its elbow offset φ) and forearm reach it as a two-link arm.
The lengths come from the model's URDF joints (``kinematics.planar_chain``); every answer is
checked with that model's FK.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..model import RX150, ArmModel
from ._rx150 import (
    _C_TOL,
    _LIMIT_TOL,
    _TWO_PI,
    ArmGeometry,
    _clip,
    _dist2,
    _errors,
    _fmt_len,
    _fmt_p,
    _inside,
    _limit_words,
    _planar,
    _total_violation,
    _wrap,
    geometry,
    parse_target,
)
from .nearest import nearest_planar
from .position import nearest_position
from .result import IKResult

__all__ = ["analytic", "analytic_batch"]


def _waist_line(g: ArmGeometry, p, R, q1_ref: float) -> float:
    """The waist angle (mod π) the pose dictates: the arm's plane must contain both the gripper
    centre and the gripper's x axis. Both give a direction in the xy plane; the principal axis
    of the two (position weighted as is, the axis by the wrist length) is well conditioned
    whichever of them vanishes. Both vanish only for a gripper pointing straight up or down
    over the waist axis; then any waist works and the reference one is kept."""
    ux, uy = p[0], p[1]
    wx, wy = g.l4 * R[0], g.l4 * R[3]
    sxx = ux * ux + wx * wx
    syy = uy * uy + wy * wy
    sxy = ux * uy + wx * wy
    if sxx + syy < 1e-24:
        return q1_ref
    return 0.5 * math.atan2(2.0 * sxy, sxx - syy)


def _pose_candidates(g: ArmGeometry, p, R, q1_ref: float):
    """Every (q, branch, c, r) for pose (p, R), limits not yet checked; the planes (waist, pitch
    sum, roll) that give the orientation; the sideways residual; the waist line."""
    theta = _waist_line(g, p, R, q1_ref)
    out, planes, sideways = [], [], 0.0
    for q1, side in ((theta, "front"), (_wrap(theta + math.pi), "back")):
        c1, s1 = math.cos(q1), math.sin(q1)
        r = p[0] * c1 + p[1] * s1
        lateral = -p[0] * s1 + p[1] * c1
        # R' = Rz(-q1) R must be Ry(s) Rx(q5) = [[c, s·s5, s·c5], [0, c5, -s5], [-s, c·s5, c·c5]]
        r00 = c1 * R[0] + s1 * R[3]
        r10 = -s1 * R[0] + c1 * R[3]
        r11 = -s1 * R[1] + c1 * R[4]
        r12 = -s1 * R[2] + c1 * R[5]
        pitch = math.atan2(-R[6], r00)
        q5 = _wrap(math.atan2(-r12, r11)) + 0.0   # + 0.0: no -0.0
        sideways = max(sideways, min(abs(lateral), abs(r10)))
        planes.append((_wrap(q1), pitch, q5))
        for elbow, name in ((1, "up"), (-1, "down")):
            q2, q3, q4, c = _planar(g, r, g.h - p[2], pitch, elbow)
            q = (_wrap(q1), q2, q3, _wrap(q4), q5)
            out.append((q, f"elbow {name}, {side}", c, r))
    return out, planes, sideways, theta


def _solve_pose(g: ArmGeometry, p, R, q0, tol_p: float, tol_o: float) -> IKResult:
    q_ref = q0 if q0 is not None else g.home
    cands, planes, sideways, theta = _pose_candidates(g, p, R, q_ref[0])
    good = [(q, b) for q, b, c, _ in cands if abs(c) <= 1.0 + _C_TOL and _inside(g, q)]
    if good:
        q, branch = min(good, key=lambda qb: _dist2(qb[0], q_ref))
        q = _clip(g, q)
        ep, eo = _errors(g, q, p, R)
        if ep <= tol_p and eo <= tol_o:
            return IKResult(np.array(q), True, ep, eo, 0, f"solved: closed form, {branch}",
                            "analytic")
    return _pose_failure(g, p, R, q_ref, cands, planes, sideways, theta, tol_p, tol_o)


def _best_at_orientation(g: ArmGeometry, p, R, q_ref):
    """The in-limit configuration nearest position p with rotation R held (as far as the
    limits allow): an exact solution when one exists, else the nearest point at that
    orientation (``nearest.nearest_planar`` with the pitch held)."""
    cands, planes, _, _ = _pose_candidates(g, p, R, q_ref[0])
    good = [q for q, _, c, _ in cands if abs(c) <= 1.0 + _C_TOL and _inside(g, q)]
    if good:
        return _clip(g, min(good, key=lambda q: _dist2(q, q_ref)))
    best = None
    for q1, pitch, roll in planes:
        q1c = min(max(q1, g.model.lower[0]), g.model.upper[0])
        c1, s1 = math.cos(q1c), math.sin(q1c)
        along, lateral = p[0] * c1 + p[1] * s1, -p[0] * s1 + p[1] * c1
        found = nearest_planar(g, along, g.h - p[2], pitch=pitch)
        if found is None:
            continue
        q = _clip(g, (q1c, *found[1], roll))
        # a waist at its ±π stop turns the orientation (by 1e-5 rad): only if nothing else works
        key = (q1c != q1 or q[4] != roll, math.hypot(found[0], lateral), _dist2(q, q_ref))
        if best is None or key < best[0]:
            best = (key, q)
    return None if best is None else best[1]


def _attempt(g: ArmGeometry, q, p, R) -> tuple[float, float, str]:
    """(position error, orientation error, words) of the best attempt q."""
    ep, eo = _errors(g, q, p, R)
    x, y, z, _ = g.fk_math(*q)
    ori = "" if eo < 1e-9 else f", its orientation {math.degrees(eo):.2g}° off"
    return ep, eo, f"The best attempt puts the gripper at {_fmt_p((x, y, z))}{ori}."


def _pose_failure(g: ArmGeometry, p, R, q_ref, cands, planes, sideways, theta, tol_p,
                  tol_o) -> IKResult:
    """The best attempt and the reason a full pose was not reached; every distance the reason
    gives for the best attempt is its ``position_error``."""
    where = _fmt_p(p)
    if sideways > min(tol_p, tol_o):
        # re-aim the waist at the position and keep what the arm can of the orientation
        q1_pos = math.atan2(p[1], p[0]) if math.hypot(p[0], p[1]) > 1e-12 else theta
        R_arm = _aim(g, R, q1_pos)
        q = _best_at_orientation(g, p, R_arm, q_ref)
        ep, eo, words = _attempt(g, q, p, R)
        yaw_need = math.degrees(math.atan2(p[1], p[0]))
        yaw_have = math.degrees(math.atan2(R[3], R[0]))
        back = yaw_need - math.copysign(180, yaw_need)
        reach = (" with the yaw the arm can have" if ep < 1e-9 else
                 f"; the position is out of reach by {_fmt_len(ep)} even then")
        reason = (f"a 5-DOF arm cannot point the gripper sideways here (yaw must be atan2(y, x) "
                  f"= {yaw_need:.1f}°, or {back:.1f}° reaching back over the top; the target's "
                  f"yaw is {yaw_have:.1f}°). Use kinematics.pose_5dof(x, y, z, pitch, roll) or "
                  f"give a position only. {words[:-1]}{reach}.")
        return IKResult(np.array(q), False, ep, eo, 0, reason, "analytic")
    q = _best_at_orientation(g, p, R, q_ref)
    if q is None:   # no configuration has this orientation at all: get the position nearest
        q, _ = nearest_position(g, p, q_ref)
    ep, eo, words = _attempt(g, q, p, R)
    reach = [abs(c) - 1.0 for _, _, c, _ in cands]
    if min(reach) > _C_TOL:
        qc, _, c, r = min(cands, key=lambda t: abs(t[2]))
        # the gripper's pitch, in (-180°, 180°] for the message (the sum may pass ±π)
        pitch = math.remainder(qc[1] + qc[2] + qc[3], 2 * math.pi)
        d = math.hypot(r - g.l4 * math.cos(pitch), g.h - p[2] - g.l4 * math.sin(pitch))
        if c > 0:
            reason = (f"{where} is out of reach by {_fmt_len(ep)} at this orientation (pitch "
                      f"{math.degrees(pitch):.1f}°): the wrist axis, {100 * g.l4:.1f} cm behind "
                      f"the gripper centre, would be {100 * d:.1f} cm from the shoulder axis, and "
                      f"the upper arm and forearm reach {100 * (g.l2 + g.l3):.1f} cm. Move the "
                      f"target closer or change the pitch. {words}")
        else:
            reason = (f"{where} is too close to the shoulder by {_fmt_len(ep)} at this "
                      f"orientation (pitch {math.degrees(pitch):.1f}°): the wrist axis would be "
                      f"{100 * d:.1f} cm from the shoulder axis, and the folded arm cannot get "
                      f"nearer than {100 * (g.l2 - g.l3):.1f} cm. Move the target away or change "
                      f"the pitch. {words}")
    else:
        reachable = [t for t in cands if abs(t[2]) <= 1.0 + _C_TOL]
        qc, branch, _, _ = min(reachable, key=lambda t: _total_violation(g, t[0]))
        if ep > tol_p or eo > tol_o:
            reason = (f"{where} is out of reach by {_fmt_len(ep)} at this orientation within "
                      f"the joint limits: the closest solution ({branch}) needs "
                      f"{_limit_words(g, qc)}. Try another pitch or roll, or a position only. "
                      f"{words}")
        else:   # the solution is there but not to the tolerance asked for
            reason = (f"{where}: the closed form reaches it to {ep:.2g} m and {eo:.2g} rad, "
                      f"outside the tolerances asked for ({tol_p:g} m, {tol_o:g} rad).")
    return IKResult(np.array(q), False, ep, eo, 0, reason, "analytic")


def _aim(g: ArmGeometry, R, q1: float):
    """Project rotation R onto those the arm can take with waist q1 (drop the sideways part)."""
    c1, s1 = math.cos(q1), math.sin(q1)
    r00 = c1 * R[0] + s1 * R[3]
    r11 = -s1 * R[1] + c1 * R[4]
    r12 = -s1 * R[2] + c1 * R[5]
    s, q5 = math.atan2(-R[6], r00), math.atan2(-r12, r11)
    return g.fk_math(q1, 0.0, 0.0, s, q5)[3]


def analytic(position: ArrayLike, pitch: float, roll: float = 0.0,
             model: ArmModel = RX150) -> list[np.ndarray]:
    """Every joint solution (5,) inside the limits that puts the gripper centre at ``position``
    with pitch ``pitch`` and roll ``roll``; [] when there is none.

    The orientation is R = Rz(yaw) Ry(pitch) Rx(roll) with yaw = atan2(y, x), the only yaw a
    5-DOF arm has at (x, y) (0 on the waist axis). Solutions: elbow up and down, and the waist
    turned to yaw + π with the arm reaching back over the top (pitch π − pitch, roll + π, the
    same orientation). Nearest the home pose first. ``model``: the arm (the RX150 by default).

    >>> sols = analytic([-0.185, -0.215, 0.188], pitch=1.06)   # behind the base, to the right
    >>> [np.round(q[:4], 3).tolist() for q in sols]           # both elbows, one waist in limits
    [[-2.281, 0.245, -0.875, 1.69], [-2.281, 0.609, -1.623, 2.074]]
    """
    g = geometry(model)
    kind, p = parse_target(position, "position")[:2]
    if kind != "position":
        raise ValueError("position must be (x, y, z) in metres; for a 4x4 pose use solve(T)")
    pitch = arguments.real_scalar(pitch, "pitch", "the gripper's pitch in rad (positive "
                                  "points it down)")
    roll = arguments.real_scalar(roll, "roll", "the gripper's roll in rad")
    return _analytic(g, p, pitch, roll, None)


def _analytic(g: ArmGeometry, p, pitch, roll, q_ref):
    yaw = math.atan2(p[1], p[0])
    R = g.fk_math(yaw, 0.0, 0.0, pitch, roll)[3]
    q_ref = g.home if q_ref is None else q_ref
    cands, _, _, _ = _pose_candidates(g, p, R, q_ref[0])
    sols = []
    for q, _, c, _ in cands:
        if abs(c) <= 1.0 + _C_TOL and _inside(g, q):
            q = _clip(g, q)
            if all(_dist2(q, o) > 1e-12 for o in sols):   # a straight arm: up == down
                sols.append(q)
    sols.sort(key=lambda q: _dist2(q, q_ref))
    return [np.array(q) for q in sols]


def analytic_batch(positions: ArrayLike, pitch: ArrayLike, roll: ArrayLike = 0.0,
                   elbow: str = "up", waist: str = "front",
                   model: ArmModel = RX150) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form IK for N targets at once: (N, 3) positions, pitch and roll scalars or (N,).

    Returns q (N, 5) and ok (N,) bool (reachable and inside every joint limit); one branch for
    all: ``elbow`` "up" or "down", ``waist`` "front" (q1 = atan2(y, x)) or "back" (q1 + π, the
    arm reaching back over the top with pitch π − pitch and roll + π: the same orientation).
    Whole-array numpy, no Python loop over N. ``model``: the arm (the RX150 by default).

    >>> q, ok = analytic_batch([[0.25, 0.0, 0.15], [0.9, 0.0, 0.1]], pitch=0.5)
    >>> ok.tolist(), q.shape
    ([True, False], (2, 5))
    """
    g = geometry(model)
    P = arguments.real_array(positions, "positions", (-1, 3),
                             what="one (x, y, z) row per target, in metres")
    arguments.choice(elbow, "elbow", ("up", "down"))
    arguments.choice(waist, "waist", ("front", "back"))
    n = P.shape[0]
    s = arguments.real_array(pitch, "pitch", [(), (n,)], f"one pitch (rad) or {n}, one per "
                             f"position")
    roll = arguments.real_array(roll, "roll", [(), (n,)], f"one roll (rad) or {n}")
    if np.abs(P).max(initial=0.0) > 1e3:
        raise ValueError("positions are in metres; some are more than 1000 m from the base (did "
                         "you give millimetres?)")
    x, y, z = P[:, 0], P[:, 1], P[:, 2]
    q = np.empty((n, 5))
    q1 = np.arctan2(y, x)
    r = np.hypot(x, y)
    if waist == "back":
        q1 = q1 - np.copysign(math.pi, q1)
        r = -r
        s = math.pi - s
        roll = roll + math.pi
    wr = r - g.l4 * np.cos(s)
    wY = (g.h - z) - g.l4 * np.sin(s)
    c = (wr * wr + wY * wY - (g.l2 * g.l2 + g.l3 * g.l3)) / (2.0 * g.l2 * g.l3)
    reach = np.abs(c) <= 1.0 + _C_TOL
    c = np.clip(c, -1.0, 1.0)
    sg = np.sqrt(1.0 - c * c)
    if elbow == "down":
        sg = -sg
    A = g.l2 + g.l3 * c
    B = g.l3 * sg
    ux = wr * A + wY * B
    uy = wY * A - wr * B
    q[:, 0] = q1
    q[:, 1] = np.arctan2(uy * g.cphi + ux * g.sphi, ux * g.cphi - uy * g.sphi)
    q[:, 2] = np.arctan2(sg, c) - g.phi
    q4 = s - q[:, 1] - q[:, 2]
    q[:, 3] = q4 - _TWO_PI * np.rint(q4 / _TWO_PI)
    q[:, 4] = roll - _TWO_PI * np.rint(roll / _TWO_PI)
    lo, hi = g.model.lower, g.model.upper
    ok = reach & np.all((q >= lo - _LIMIT_TOL) & (q <= hi + _LIMIT_TOL), axis=1)
    return q, ok

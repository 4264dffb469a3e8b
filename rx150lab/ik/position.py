"""The closed-form IK of the RX150 (and its family) for a position only: the pitch is free, so
``solve`` picks, on each branch, the feasible pitch nearest the reference one, exactly (the edges
of the feasible pitch set are computed in closed form, see ``_critical_pitches``). When no pitch
works, the best attempt is the nearest point the arm can reach (``nearest_position``) and the
reason says how far that is and what blocks the target.
"""

from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np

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
    _limit_words,
    _planar,
    _total_violation,
    _units_hint,
    _violation,
    _wrap,
)
from .nearest import nearest_planar
from .result import IKResult


def _two_link(tx: float, ty: float, la: float, lb: float):
    """Angles (a, δ) with la·e(a) + lb·e(a + δ) = (tx, ty), both elbow signs; [] if unreachable."""
    d2 = tx * tx + ty * ty
    c = (d2 - la * la - lb * lb) / (2.0 * la * lb)
    if not -1.0 - _C_TOL <= c <= 1.0 + _C_TOL or d2 == 0.0:
        return []
    c = min(max(c, -1.0), 1.0)   # a stretched pair (the workspace's edge) is still an event
    base = math.atan2(ty, tx)
    out = []
    for sign in (1.0, -1.0):
        sd = sign * math.sqrt(1.0 - c * c)
        out.append((base - math.atan2(lb * sd, la + lb * c), math.atan2(sd, c)))
    return out


def _critical_pitches(g: ArmGeometry, r: float, Y: float) -> list[float]:
    """Every pitch sum s in [s_lo, s_hi] at which some joint reaches a limit or the wrist leaves
    the two-link arm's reach, for the gripper centre at (r, Y) of the arm plane.

    Between two consecutive values feasibility cannot change (joint angles are continuous in s
    on each elbow branch), so testing one point per interval finds the feasible pitch set
    exactly. Each event is itself a two-link problem with one joint frozen:
    shoulder at a limit -> forearm + gripper reach from the fixed elbow; elbow at a limit (or
    straight / folded: the reach boundary) -> upper arm and forearm are one rigid link;
    wrist_angle at a limit -> forearm and gripper are one rigid link.
    """
    ss = []
    for q2 in (g.lo[1], g.hi[1]):
        ex, ey = g.l2 * math.cos(q2 - g.phi), g.l2 * math.sin(q2 - g.phi)
        ss += [a + d for a, d in _two_link(r - ex, Y - ey, g.l3, g.l4)]
    for gam in (g.lo[2] + g.phi, g.hi[2] + g.phi, 0.0, math.pi):
        vx, vy = g.l2 + g.l3 * math.cos(gam), g.l3 * math.sin(gam)
        ss += [a + d for a, d in _two_link(r, Y, math.hypot(vx, vy), g.l4)]
    for q4 in (g.lo[3], g.hi[3]):
        vx, vy = g.l3 + g.l4 * math.cos(q4), g.l4 * math.sin(q4)
        off = math.atan2(vy, vx)
        ss += [a + d - off + q4 for a, d in _two_link(r, Y, g.l2, math.hypot(vx, vy))]
    out = [g.s_lo, g.s_hi]
    for s in ss:
        s = g.s_lo + math.fmod(s - g.s_lo, _TWO_PI) % _TWO_PI
        while s < g.s_hi:
            out.append(s)
            s += _TWO_PI
    out.sort()
    return out


def _feasible(g: ArmGeometry, r, Y, s, elbow):
    """(q2, q3, q4) inside the limits for pitch sum s on this branch, else None."""
    q2, q3, q4, c = _planar(g, r, Y, s, elbow)
    if abs(c) > 1.0 + _C_TOL:
        return None
    lo, hi = g.lo, g.hi
    if not (lo[1] - _LIMIT_TOL <= q2 <= hi[1] + _LIMIT_TOL
            and lo[2] - _LIMIT_TOL <= q3 <= hi[2] + _LIMIT_TOL
            and lo[3] - _LIMIT_TOL <= q4 <= hi[3] + _LIMIT_TOL):
        return None
    return q2, q3, q4


def _nearest_feasible(g: ArmGeometry, r, Y, elbow, s_ref, crit):
    """The feasible pitch sum nearest s_ref on one branch and its joints, or None."""
    sol = _feasible(g, r, Y, s_ref, elbow)
    if sol is not None:
        return s_ref, sol
    if crit[0] is None:
        crit[0] = _critical_pitches(g, r, Y)
    cs = crit[0]
    k = bisect_left(cs, s_ref)
    left, right = k - 1, k   # intervals (cs[left], cs[left+1]) going left, (cs[right-1], cs[right])
    while left >= 0 or right < len(cs):
        dl = s_ref - cs[left + 1] if left >= 0 and left + 1 < len(cs) else math.inf
        dr = cs[right - 1] - s_ref if 0 < right < len(cs) else math.inf
        if dl == math.inf and dr == math.inf:
            break
        if dl <= dr:
            a, b, left = cs[left], cs[left + 1], left - 1
            near = b
        else:
            a, b, right = cs[right - 1], cs[right], right + 1
            near = a
        if b - a < 1e-12:
            continue
        mid = 0.5 * (a + b)
        if _feasible(g, r, Y, mid, elbow) is None:
            continue
        # the interval is feasible: take its end nearest s_ref, nudged inside against round-off
        eps = min(1e-10, 0.25 * (b - a))
        s = min(max(s_ref, a + eps), b - eps) if a < s_ref < b else (
            near + eps if near == a else near - eps)
        sol = _feasible(g, r, Y, s, elbow)
        return (s, sol) if sol is not None else (mid, _feasible(g, r, Y, mid, elbow))
    # feasible only at isolated pitches (a boundary case): test the events themselves
    for s in sorted(cs, key=lambda v: abs(v - s_ref)):
        sol = _feasible(g, r, Y, s, elbow)
        if sol is not None:
            return s, sol
    return None


def _position_waists(g: ArmGeometry, p, q_ref, only_inside: bool = True):
    """(q1, r) pairs: the waist facing the target, and turned by π to reach back over the top."""
    rxy = math.hypot(p[0], p[1])
    if rxy > 1e-12:
        az = math.atan2(p[1], p[0])
        pairs = [(az, rxy, "front"), (_wrap(az + math.pi), -rxy, "back")]
    else:   # on the waist axis: any waist works; keep the reference one
        pairs = [(q_ref[0], 0.0, "front"), (_wrap(q_ref[0] + math.pi), 0.0, "back")]
    if not only_inside:
        return pairs
    return [t for t in pairs if g.lo[0] - _LIMIT_TOL <= t[0] <= g.hi[0] + _LIMIT_TOL]


def _solve_position(g: ArmGeometry, p, q0, tol_p: float) -> IKResult:
    q_ref = q0 if q0 is not None else g.home
    s_ref = min(max(q_ref[1] + q_ref[2] + q_ref[3], g.s_lo), g.s_hi)
    Y = g.h - p[2]
    best = None
    for q1, r, side in _position_waists(g, p, q_ref):
        crit = [None]   # shared by both elbows of this waist branch, computed only if needed
        for elbow, name in ((1, "up"), (-1, "down")):
            found = _nearest_feasible(g, r, Y, elbow, s_ref, crit)
            if found is None:
                continue
            q = (q1, *found[1], q_ref[4])
            d = _dist2(q, q_ref)
            if best is None or d < best[0]:
                best = (d, q, f"elbow {name}, {side}, pitch {math.degrees(found[0]):.1f}°")
    if best is not None:
        q = _clip(g, best[1])
        ep, _ = _errors(g, q, p)
        if ep <= tol_p:
            return IKResult(np.array(q), True, ep, 0.0, 0, f"solved: closed form, {best[2]}",
                            "analytic")
    return _position_failure(g, p, q_ref, s_ref, tol_p)


def nearest_position(g: ArmGeometry, p, q_ref):
    """(q, distance): the in-limit configuration whose gripper centre is nearest position p.

    The waist faces the target or turns by π (clipped into its limits, which stop 1e-5 rad short
    of ±π); in that plane the target is either reachable at some pitch (distance: only the
    sideways offset a clipped waist leaves) or not, and then ``nearest.nearest_planar`` gives
    the nearest point of the plane's workspace. wrist_rotate keeps q_ref's angle.
    """
    if math.hypot(p[0], p[1]) > 1e-12:
        az = math.atan2(p[1], p[0])
    else:
        az = q_ref[0]
    s_ref = min(max(q_ref[1] + q_ref[2] + q_ref[3], g.s_lo), g.s_hi)
    best = None
    for q1 in (az, _wrap(az + math.pi)):
        q1 = min(max(q1, g.lo[0]), g.hi[0])
        c1, s1 = math.cos(q1), math.sin(q1)
        along = p[0] * c1 + p[1] * s1
        Y = g.h - p[2]
        found, crit = None, [None]
        for elbow in (1, -1):
            f = _nearest_feasible(g, along, Y, elbow, s_ref, crit)
            if f is not None and (found is None or abs(f[0] - s_ref) < abs(found[0] - s_ref)):
                found = f
        if found is not None:
            planar = (0.0, found[1])
        else:
            planar = nearest_planar(g, along, Y)
        if planar is None:
            continue
        q = _clip(g, (q1, *planar[1], q_ref[4]))
        key = (_errors(g, q, p)[0], _dist2(q, q_ref))
        if best is None or key < best[0]:
            best = (key, q)
    return best[1], best[0][0]


def _position_failure(g: ArmGeometry, p, q_ref, s_ref, tol_p) -> IKResult:
    where = _fmt_p(p)
    Y = g.h - p[2]
    d = math.hypot(math.hypot(p[0], p[1]), Y)
    below = " It lies below the table top (z < 0)." if p[2] < 0 else ""
    q, ep = nearest_position(g, p, q_ref)
    x, y, z, _ = g.fk_math(*q)
    nearest = f"The best attempt goes to the nearest point the arm can reach, {_fmt_p((x, y, z))}."
    if ep <= tol_p:   # on the edge of the workspace: the nearest point is within tolerance
        return IKResult(np.array(q), True, ep, 0.0, 0, f"solved: closed form, the nearest "
                        f"point the arm can reach, {ep:.2g} m away", "analytic")
    if d > g.max_reach:
        pointing = "" if ep <= d - g.max_reach + 1e-6 else (
            "; the joint limits keep the stretched arm from pointing straight at it")
        reason = (f"{where} is out of reach by {_fmt_len(ep)}: it is {100 * d:.1f} cm from the "
                  f"shoulder axis (z = {100 * g.h:.1f} cm), and the stretched arm reaches "
                  f"{100 * g.max_reach:.1f} cm{pointing}. {nearest}{below}{_units_hint(p)}")
        return IKResult(np.array(q), False, ep, 0.0, 0, reason, "analytic")
    trials = []   # (worst violation, q) over every branch and every interval of pitch
    for q1, r, _ in _position_waists(g, p, q_ref, only_inside=False):
        cs = _critical_pitches(g, r, Y)
        pts = cs + [0.5 * (a + b) for a, b in zip(cs, cs[1:], strict=False)]
        pts += [g.s_lo + k * (g.s_hi - g.s_lo) / 64 for k in range(65)]
        for s in pts:
            for elbow in (1, -1):
                q2, q3, q4, c = _planar(g, r, Y, s, elbow)
                qt = (q1, q2, q3, q4, q_ref[4])
                trials.append((max(abs(c) - 1.0, 0.0), _total_violation(g, qt), qt))
    reachable = [t for t in trials if t[0] <= _C_TOL]
    if not reachable:
        blocked = "the arm cannot put its gripper centre there at any pitch"
        hint = ""
    else:
        _, _, qt = min(reachable, key=lambda t: t[1])
        blocked = (f"it cannot be reached within the joint limits at any pitch: the closest "
                   f"configuration needs {_limit_words(g, qt)}")
        hint = (" The waist stops 1e-5 rad short of ±180°, so a target straight behind the base "
                "(y = 0, x < 0) can only be reached over the top; move it slightly off y = 0."
                if _violation(g, 0, qt[0]) > 0 else "")
    reason = f"{where} is out of reach by {_fmt_len(ep)}: {blocked}. {nearest}{below}{hint}"
    return IKResult(np.array(q), False, ep, 0.0, 0, reason, "analytic")

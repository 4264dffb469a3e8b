"""The nearest point an arm of the RX150's family can reach: the best attempt at a target it
cannot reach.

When a target is out of reach, the answer a student can use is the reachable point closest to
it (and how far that is). The waist turns the arm's plane towards the target, so the question
becomes planar: the nearest point of the plane's workspace, the set the shoulder, elbow and
wrist_angle reach within their limits, to the target in that plane.

That is a smooth distance minimised over a box of joint angles, so the minimum lies where the
distance is stationary on some face of the box: some joints at a limit, the others free. With
the free joints' links grouped into rigid pieces (a joint at its limit welds its two links), the
gradient vanishes only when every piece that can still turn points along the line from the
fixed part's end to the target, towards it or away from it. So each face has at most 2^m
candidate configurations (m turning pieces), found in closed form; the nearest of all the
candidates of all the faces that lies within the limits is the nearest reachable point, exactly.
The same argument with the gripper's pitch held (a pose's orientation) gives the nearest
position the arm can reach at that orientation. The tests check both against dense samples of
the workspace.
"""

from __future__ import annotations

import itertools
import math

from ._rx150 import _LIMIT_TOL, ArmGeometry, _wrap


def _planar_ee(arm: ArmGeometry, q2: float, q3: float, q4: float) -> tuple[float, float]:
    """Gripper centre (r, Y) from the shoulder axis, Y down, for the planar joints."""
    a2, a3 = q2 - arm.phi, q2 + q3
    a4 = a3 + q4
    return (arm.l2 * math.cos(a2) + arm.l3 * math.cos(a3) + arm.l4 * math.cos(a4),
            arm.l2 * math.sin(a2) + arm.l3 * math.sin(a3) + arm.l4 * math.sin(a4))


def _group_vector(arm: ArmGeometry, g, start_angle: float, rel: dict) -> tuple[float, float]:
    """Sum of the links of a welded group of nodes whose first node is at ``start_angle``."""
    lengths, offsets = (arm.l2, arm.l3, arm.l4), (-arm.phi, 0.0, 0.0)
    x = y = 0.0
    for k in g:
        if k:
            a = start_angle + rel[k] + offsets[k - 1]
            x += lengths[k - 1] * math.cos(a)
            y += lengths[k - 1] * math.sin(a)
    return x, y


def nearest_planar(arm: ArmGeometry, cr: float, cY: float, pitch: float | None = None):
    """(distance, (q2, q3, q4)) of the in-limit planar configuration of ``arm`` whose gripper
    centre is nearest (cr, cY) (shoulder axis at the origin, Y down); with ``pitch`` the pitch
    sum q2 + q3 + q4 is held at it (mod 2π). None when no configuration has that pitch."""
    # the planar joints (shoulder, elbow, wrist_angle): their limits
    jlo, jhi = arm.lo[1:4], arm.hi[1:4]
    best = None
    for fixed in itertools.product(*[(None, lo, hi) for lo, hi in zip(jlo, jhi)]):
        # groups of nodes 0..3 welded by fixed joints; node j starts a group when joint j is free
        groups, cur = [], [0]
        for j, a in enumerate(fixed, start=1):
            if a is None:
                groups.append(cur)
                cur = [j]
            else:
                cur.append(j)
        groups.append(cur)
        # angles of each group's nodes relative to its first node
        rel = {}
        for g in groups:
            acc = 0.0
            rel[g[0]] = 0.0
            for j in g[1:]:
                acc += fixed[j - 1]
                rel[j] = acc
        base = {}   # group start node -> absolute angle of that node, for anchored groups
        if pitch is not None and 3 in groups[-1]:
            start = groups[-1][0]
            ang = pitch - rel[3]
            if start == 0:   # every joint fixed: their sum must be the pitch
                if abs(_wrap(ang)) > 1e-9:
                    continue
                ang = 0.0
            base[start] = ang
        base[0] = 0.0
        anchored = [g for g in groups if g[0] in base]
        turning = [g for g in groups if g[0] not in base]

        Cx = Cy = 0.0
        for g in anchored:
            vx, vy = _group_vector(arm, g, base[g[0]], rel)
            Cx += vx
            Cy += vy
        if turning:
            dx, dy = cr - Cx, cY - Cy
            if math.hypot(dx, dy) < 1e-15:
                continue     # every direction is as near; the faces around it cover this
            beta = math.atan2(dy, dx)
            shapes = [math.atan2(*_group_vector(arm, g, 0.0, rel)[::-1]) for g in turning]
            sign_sets = itertools.product((0.0, math.pi), repeat=len(turning))
        else:
            sign_sets, shapes, beta = [()], [], 0.0
        for signs in sign_sets:
            start_angle = dict(base)
            for g, shape, flip in zip(turning, shapes, signs, strict=True):
                start_angle[g[0]] = beta + flip - shape
            theta = [0.0] * 4
            for g in groups:
                for k in g:
                    theta[k] = start_angle[g[0]] + rel[k]
            q = []
            for j in range(1, 4):
                v = fixed[j - 1] if fixed[j - 1] is not None else _wrap(theta[j] - theta[j - 1])
                if not jlo[j - 1] - _LIMIT_TOL <= v <= jhi[j - 1] + _LIMIT_TOL:
                    break
                q.append(min(max(v, jlo[j - 1]), jhi[j - 1]))
            else:
                er, eY = _planar_ee(arm, *q)
                d = math.hypot(er - cr, eY - cY)
                if best is None or d < best[0]:
                    best = (d, tuple(q))
    return best

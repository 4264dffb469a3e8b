"""An arm of the RX150's family as the closed-form solvers see it: its lengths (from
``kinematics.planar_chain`` of the model given), its limits, its scalar FK and the planar
inverse both closed forms build on (``_planar``: the arm-plane joints for a gripper point and a
pitch), small helpers that word the reasons, and the checks every solver applies to a target and
a start configuration.

``geometry(model)`` makes an ``ArmGeometry`` once per model and keeps it; every solver function
takes one as its first argument, so one solver serves the RX150 (the default everywhere) and
any arm of the Interbotix 5-DOF layout with its own lengths and limits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import arguments
from ..arguments import MAX_JOINT_ANGLE, bounded_angles
from ..kinematics import PlanarChain, planar_chain
from ..model import RX150, ArmModel

_TWO_PI = 2.0 * math.pi
_LIMIT_TOL = 1e-9   # as ArmModel.within_limits
_C_TOL = 1e-9       # |cos(elbow)| overshoot treated as round-off (< 1e-10 m)
#: targets farther than this from the base (m) are refused as a units mistake
MAX_COORDINATE = 1000.0


@dataclass(frozen=True, eq=False)
class ArmGeometry:
    """What the closed-form solvers need of one arm, computed once from its model: the planar
    chain's lengths (shoulder height ``h``, upper arm ``l2`` with its offset angle ``phi``,
    forearm ``l3``, wrist to gripper centre ``l4``), the joint limits as tuples, the range of the
    pitch sum q2 + q3 + q4 they allow, the stretched arm's reach and the scalar FK."""

    model: ArmModel
    chain: PlanarChain
    h: float
    l2: float
    l3: float
    l4: float
    phi: float
    cphi: float
    sphi: float
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    names: tuple[str, ...]
    s_lo: float
    s_hi: float
    max_reach: float
    home: tuple[float, ...]
    fk_math: Callable

    @classmethod
    def of(cls, model: ArmModel) -> ArmGeometry:
        chain = planar_chain(model)
        h, ex, ez, l3, l4 = chain.lengths
        l2, phi = math.hypot(ex, ez), math.atan2(ez, ex)
        lo = tuple(float(v) for v in model.lower)
        hi = tuple(float(v) for v in model.upper)
        return cls(model, chain, h, l2, l3, l4, phi, math.cos(phi), math.sin(phi), lo, hi,
                   model.joint_names, lo[1] + lo[2] + lo[3], hi[1] + hi[2] + hi[3],
                   l2 + l3 + l4, tuple(float(v) for v in model.home), chain.fk_math)


_RX150 = ArmGeometry.of(RX150)
_GEOMETRIES: dict[int, ArmGeometry] = {}


def geometry(model: ArmModel = RX150) -> ArmGeometry:
    """The ``ArmGeometry`` of ``model`` (checked: an ``ArmModel`` of the RX150's family), made on
    first use and kept."""
    if model is RX150:
        return _RX150
    g = _GEOMETRIES.get(id(model))
    if g is None or g.model is not model:
        g = ArmGeometry.of(model)
        if len(_GEOMETRIES) >= 64:
            _GEOMETRIES.clear()
        _GEOMETRIES[id(model)] = g
    return g


#: the RX150's shoulder axis to gripper centre with everything stretched out (m);
#: ``geometry(model).max_reach`` for another arm
MAX_REACH = _RX150.max_reach


def _wrap(a: float) -> float:
    """Angle into (-π, π]."""
    if -math.pi < a <= math.pi:
        return a
    a = math.fmod(a + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


def _errors(g: ArmGeometry, q, p, R=None) -> tuple[float, float]:
    """(position error, orientation error) of configuration ``q`` against target p (and R),
    measured by the arm's scalar FK."""
    x, y, z, Rq = g.fk_math(*q)
    ep = math.hypot(x - p[0], y - p[1], z - p[2])
    if R is None:
        return ep, 0.0
    # geodesic angle from the chordal distance: ‖Ra − Rb‖_F = 2√2 sin(θ/2), exact near 0
    chord = math.sqrt(sum((a - b) ** 2 for a, b in zip(Rq, R, strict=True)))
    return ep, 2.0 * math.asin(min(1.0, chord / (2.0 * math.sqrt(2.0))))


def _violation(g: ArmGeometry, i: int, v: float) -> float:
    """How far joint i's angle v lies outside its limits (0 inside)."""
    if v < g.lo[i]:
        return g.lo[i] - v
    if v > g.hi[i]:
        return v - g.hi[i]
    return 0.0


def _total_violation(g: ArmGeometry, q) -> float:
    return sum(_violation(g, i, v) for i, v in enumerate(q))


def _inside(g: ArmGeometry, q) -> bool:
    lo, hi = g.lo, g.hi
    return all(lo[i] - _LIMIT_TOL <= v <= hi[i] + _LIMIT_TOL for i, v in enumerate(q))


def _clip(g: ArmGeometry, q) -> list[float]:
    lo, hi = g.lo, g.hi
    return [min(max(v, lo[i]), hi[i]) for i, v in enumerate(q)]


def _deg(a: float) -> str:
    return f"{math.degrees(a):+.0f}°" if abs(math.degrees(a) - round(math.degrees(a))) < 0.05 \
        else f"{math.degrees(a):+.1f}°"


def _limit_words(g: ArmGeometry, q) -> str:
    """'elbow beyond its +95° limit by 12.3°' for each joint of q outside its limits."""
    parts = []
    for i, v in enumerate(q):
        over = _violation(g, i, v)
        if over > _LIMIT_TOL:
            lim = g.hi[i] if v > g.hi[i] else g.lo[i]
            by = math.degrees(over)
            by_s = f"{by:.1f}°" if by >= 0.1 else f"{by:.2g}°"
            parts.append(f"{g.names[i]} beyond its {_deg(lim)} limit by {by_s}")
    return " and ".join(parts)


def _fmt_p(p) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in p) + ")"


def _fmt_len(d: float) -> str:
    """A distance in words: '7.3 cm', '2.4 mm', '1.6 µm', '12.00 m'."""
    if d >= 10.0:
        return f"{d:.2f} m"
    if d >= 0.01:
        return f"{100 * d:.1f} cm"
    if d >= 1e-3:
        return f"{1000 * d:.1f} mm"
    return f"{1e6 * d:.2g} µm"


def _dist2(q, q0) -> float:
    return sum((a - b) ** 2 for a, b in zip(q, q0, strict=True))


def _units_hint(p) -> str:
    d = math.hypot(*p)
    if d > 2.0:
        return (f" Positions are in metres: {_fmt_p(p)} is {d:.1f} m from the base (did you give "
                f"millimetres? {_fmt_p([v / 1000 for v in p])} m would be).")
    return ""


def parse_target(target, name: str = "target"):
    """('position', p) or ('pose', p, R, T) from a (3,) position or a 4x4 pose, checked: numbers,
    finite, within MAX_COORDINATE, and a pose's rotation a rotation (plain-math checks: a few
    microseconds)."""
    if type(target) is np.ndarray and target.dtype.kind == "f" and target.shape == (4, 4):
        T = target
    else:
        T = arguments.real_array(target, name, [(3,), (4, 4)],
                                 hint="give an (x, y, z) position in metres or a 4x4 pose, e.g. "
                                      "kinematics.pose_5dof(x, y, z, pitch)")
    if T.shape == (3,):
        p = tuple(T.tolist())
    else:
        rows = arguments.pose_rows(T, name)
        p = (rows[0][3], rows[1][3], rows[2][3])
    if not (-MAX_COORDINATE <= p[0] <= MAX_COORDINATE and -MAX_COORDINATE <= p[1]
            <= MAX_COORDINATE and -MAX_COORDINATE <= p[2] <= MAX_COORDINATE):
        raise ValueError(f"{name} position {arguments.show(list(p))} is more than "
                         f"{MAX_COORDINATE:g} m from the base: positions are in metres (did you "
                         f"give millimetres?)")
    if T.shape == (3,):
        return "position", p
    R = (*rows[0][:3], *rows[1][:3], *rows[2][:3])
    return "pose", p, R, T


def parse_q0(q0, n: int = 5, name: str = "q0"):
    """q0 as a tuple of n finite floats (None stays None)."""
    if q0 is None:
        return None
    if type(q0) is np.ndarray and q0.shape == (n,) and q0.dtype.kind == "f":
        q = q0.tolist()
        if sum(map(abs, q)) <= MAX_JOINT_ANGLE:   # finite and not absurd: the common case
            return tuple(q)
    hint = f"{name} is the start (and reference) configuration, or None for the home pose"
    q = arguments.real_array(q0, name, (n,), f"{n} joint angles in rad", hint=hint)
    bounded_angles(q, name, hint)   # a distance to 1e154 rad would overflow when squared
    return tuple(q.tolist())


def tolerance(value, name: str) -> float:
    """A success threshold: finite, at least 1e-12 (double precision cannot do better)."""
    return arguments.real_scalar(value, name, lo=1e-12,
                                 hint="double precision cannot confirm less")


def _planar(g: ArmGeometry, r: float, Y: float, s: float, elbow: int):
    """(q2, q3, q4, c) putting the gripper centre at (r, Y) of the arm plane with pitch sum s.

    (r, Y) is measured from the shoulder axis, Y positive *down*, so every angle below is an
    ordinary counter-clockwise angle (a link at angle a points along (cos a, sin a)). ``elbow`` is
    +1 (up) or -1 (down). c is the cosine of the elbow's inner angle: outside [-1, 1] the wrist
    is out of the two-link arm's reach and the angles are those of the stretched / folded arm.
    """
    l2, l3, l4, cphi, sphi = g.l2, g.l3, g.l4, g.cphi, g.sphi
    wr = r - l4 * math.cos(s)
    wY = Y - l4 * math.sin(s)
    c = (wr * wr + wY * wY - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
    cc = 1.0 if c > 1.0 else (-1.0 if c < -1.0 else c)
    sgam = elbow * math.sqrt(1.0 - cc * cc)
    gam = math.atan2(sgam, cc)
    A, B = l2 + l3 * cc, l3 * sgam
    # q2 = angle(w) - angle(A + iB) + φ, as one atan2 so it lands in (-π, π]
    ux, uy = wr * A + wY * B, wY * A - wr * B
    q2 = math.atan2(uy * cphi + ux * sphi, ux * cphi - uy * sphi)
    q3 = gam - g.phi
    return q2, q3, s - q2 - q3, c

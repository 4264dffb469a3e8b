"""The RX150 as the closed-form solvers see it: the lengths from ``kinematics.chain_lengths``,
the limits from the model, the scalar FK from ``kinematics``, small helpers that word the
reasons, and the checks every solver applies to a target and a start configuration."""

from __future__ import annotations

import math

import numpy as np

from .. import arguments
from ..kinematics import MAX_JOINT_ANGLE, _fk_math, _refuse_huge_angles, chain_lengths
from ..model import RX150

_H, _EX, _EZ, _L3, _L4 = chain_lengths(RX150)
_L2 = math.hypot(_EX, _EZ)          # shoulder axis -> elbow axis
_PHI = math.atan2(_EZ, _EX)         # the upper arm's offset angle
_CPHI, _SPHI = math.cos(_PHI), math.sin(_PHI)
_LO = tuple(float(v) for v in RX150.lower)
_HI = tuple(float(v) for v in RX150.upper)
_NAMES = RX150.joint_names
#: range of the pitch sum q2 + q3 + q4 the joint limits allow
_S_LO, _S_HI = _LO[1] + _LO[2] + _LO[3], _HI[1] + _HI[2] + _HI[3]
_TWO_PI = 2.0 * math.pi
#: shoulder axis to gripper centre with everything stretched out (m)
MAX_REACH = _L2 + _L3 + _L4
_LIMIT_TOL = 1e-9   # as RX150.within_limits
_C_TOL = 1e-9       # |cos(elbow)| overshoot treated as round-off (< 1e-10 m)
_HOME = tuple(float(v) for v in RX150.home)
#: targets farther than this from the base (m) are refused as a units mistake
MAX_COORDINATE = 1000.0


def _wrap(a: float) -> float:
    """Angle into (-π, π]."""
    if -math.pi < a <= math.pi:
        return a
    a = math.fmod(a + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


def _errors(q, p, R=None) -> tuple[float, float]:
    """(position error, orientation error) of configuration ``q`` against target p (and R),
    measured by ``kinematics``' scalar FK."""
    x, y, z, Rq = _fk_math(*q)
    ep = math.hypot(x - p[0], y - p[1], z - p[2])
    if R is None:
        return ep, 0.0
    # geodesic angle from the chordal distance: ‖Ra − Rb‖_F = 2√2 sin(θ/2), exact near 0
    chord = math.sqrt(sum((a - b) ** 2 for a, b in zip(Rq, R, strict=True)))
    return ep, 2.0 * math.asin(min(1.0, chord / (2.0 * math.sqrt(2.0))))


def _violation(i: int, v: float) -> float:
    """How far joint i's angle v lies outside its limits (0 inside)."""
    if v < _LO[i]:
        return _LO[i] - v
    if v > _HI[i]:
        return v - _HI[i]
    return 0.0


def _total_violation(q) -> float:
    return sum(_violation(i, v) for i, v in enumerate(q))


def _inside(q) -> bool:
    return all(_LO[i] - _LIMIT_TOL <= v <= _HI[i] + _LIMIT_TOL for i, v in enumerate(q))


def _clip(q) -> list[float]:
    return [min(max(v, _LO[i]), _HI[i]) for i, v in enumerate(q)]


def _deg(a: float) -> str:
    return f"{math.degrees(a):+.0f}°" if abs(math.degrees(a) - round(math.degrees(a))) < 0.05 \
        else f"{math.degrees(a):+.1f}°"


def _limit_words(q) -> str:
    """'elbow beyond its +95° limit by 12.3°' for each joint of q outside its limits."""
    parts = []
    for i, v in enumerate(q):
        over = _violation(i, v)
        if over > _LIMIT_TOL:
            lim = _HI[i] if v > _HI[i] else _LO[i]
            by = math.degrees(over)
            by_s = f"{by:.1f}°" if by >= 0.1 else f"{by:.2g}°"
            parts.append(f"{_NAMES[i]} beyond its {_deg(lim)} limit by {by_s}")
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
    _refuse_huge_angles(q, name, hint)   # a distance to 1e154 rad would overflow when squared
    return tuple(q.tolist())


def tolerance(value, name: str) -> float:
    """A success threshold: finite, at least 1e-12 (double precision cannot do better)."""
    return arguments.real_scalar(value, name, lo=1e-12,
                                 hint="double precision cannot confirm less")

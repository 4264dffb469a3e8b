"""The closed-form kinematics of the RX150 and every arm of its family (the Interbotix 5-DOF
layout: waist, shoulder, elbow, wrist_angle, wrist_rotate), with the lengths of the model given.

The waist turns the whole arm about z; shoulder, elbow and wrist_angle all turn about the same
horizontal axis (the arm's plane), so the gripper's pitch is q2 + q3 + q4; wrist_rotate rolls
the gripper about its own x axis. Hence

    R = Rz(q1) · Ry(q2 + q3 + q4) · Rx(q5)

and the position is a planar 3-link chain (upper arm with its elbow offset, forearm, wrist to
gripper centre) swung round by the waist. The in-plane chain is written once for one
configuration (``plane``, pure ``math``: one FK costs a few microseconds) and once for arrays
(``plane_array``), as closures over one model's lengths (``chain_lengths``, from its URDF
joints); ``PlanarChain`` holds them, made once per model (``planar_chain`` keeps it), and
``fk``, ``jacobian``, ``planar_points``, the IK, the arm's body and the simulator's gravity are
built on those two.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import arguments
from ..arguments import MAX_JOINT_ANGLE, bounded_angles
from ..model import RX150, ArmModel, check_model, planar_lengths

__all__ = [
    "PlanarChain",
    "planar_chain",
    "chain_lengths",
    "planar_points",
    "fk",
    "jacobian",
    "MAX_JOINT_ANGLE",
]

_Q_WHAT = "the 5 joint angles (waist, shoulder, elbow, wrist_angle, wrist_rotate) in rad"
_Q_HINT = "q holds the 5 joint angles (waist, shoulder, elbow, wrist_angle, wrist_rotate) in rad"
_FAMILY = ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate")


def chain_lengths(model: ArmModel = RX150) -> tuple[float, float, float, float, float]:
    """The planar chain's lengths from the URDF, in m: (shoulder height, elbow offset along x and
    z in the upper-arm frame, forearm, wrist axis to gripper centre).

    Works for any arm of the Interbotix 5-DOF layout (waist, shoulder, elbow, wrist_angle,
    wrist_rotate), e.g. a model of the ReactorX 200; another layout gets a ValueError.

    >>> np.round(chain_lengths(), 6)
    array([0.10457 , 0.05    , 0.15    , 0.15    , 0.158575])
    """
    return planar_chain(model).lengths


def _closed_form(h: float, ex: float, ez: float, lf: float, lt: float):
    """The closed form with these lengths, as functions of plain floats: (plane, plane_array,
    fk_math, jacobian_math). Closures over the lengths: as fast as module constants, one set per
    model (see ``PlanarChain``)."""

    def plane(q2: float, q3: float, q4: float):
        # the one scalar copy of the geometry
        c2, s2 = math.cos(q2), math.sin(q2)
        q23 = q2 + q3
        g = q23 + q4
        cg, sg = math.cos(g), math.sin(g)
        r_el, z_el = ex * c2 + ez * s2, h - ex * s2 + ez * c2
        r_wr, z_wr = r_el + lf * math.cos(q23), z_el - lf * math.sin(q23)
        return r_el, z_el, r_wr, z_wr, r_wr + lt * cg, z_wr - lt * sg, cg, sg

    def plane_array(q2: np.ndarray, q3: np.ndarray, q4: np.ndarray):
        c2, s2 = np.cos(q2), np.sin(q2)
        q23 = q2 + q3
        g = q23 + q4
        cg, sg = np.cos(g), np.sin(g)
        r_el, z_el = ex * c2 + ez * s2, h - ex * s2 + ez * c2
        r_wr, z_wr = r_el + lf * np.cos(q23), z_el - lf * np.sin(q23)
        return r_el, z_el, r_wr, z_wr, r_wr + lt * cg, z_wr - lt * sg, cg, sg

    def fk_math(q1: float, q2: float, q3: float, q4: float, q5: float):
        r_el, z_el, r_wr, z_wr, r, z, cg, sg = plane(q2, q3, q4)
        c1, s1 = math.cos(q1), math.sin(q1)
        c5, s5 = math.cos(q5), math.sin(q5)
        return r * c1, r * s1, z, (c1 * cg, c1 * sg * s5 - s1 * c5, c1 * sg * c5 + s1 * s5,
                                   s1 * cg, s1 * sg * s5 + c1 * c5, s1 * sg * c5 - c1 * s5,
                                   -sg, cg * s5, cg * c5)

    def jacobian_math(q1: float, q2: float, q3: float, q4: float, _q5: float) -> np.ndarray:
        c1, s1 = math.cos(q1), math.sin(q1)
        r_el, z_el, r_wr, z_wr, r_ee, z_ee, cg, sg = plane(q2, q3, q4)
        # pitch joints turn about (-s1, c1, 0) through in-plane points (r_i, z_i): the gripper
        # centre moves by w x (p_ee - p_i) = ((z_ee - z_i) c1, (z_ee - z_i) s1, -(r_ee - r_i))
        dz2, dr2 = z_ee - h, r_ee
        dz3, dr3 = z_ee - z_el, r_ee - r_el
        dz4, dr4 = z_ee - z_wr, r_ee - r_wr
        # columns: waist, the three pitch joints, and roll (its axis runs through the gripper
        # centre, so rolling does not move the centre); built flat, column by column
        return np.array((
            -r_ee * s1, r_ee * c1, 0.0, 0.0, 0.0, 1.0,
            dz2 * c1, dz2 * s1, -dr2, -s1, c1, 0.0,
            dz3 * c1, dz3 * s1, -dr3, -s1, c1, 0.0,
            dz4 * c1, dz4 * s1, -dr4, -s1, c1, 0.0,
            0.0, 0.0, 0.0, c1 * cg, s1 * cg, -sg,
        )).reshape(5, 6).T

    return plane, plane_array, fk_math, jacobian_math


@dataclass(frozen=True, eq=False)
class PlanarChain:
    """One arm's closed form: its model, the five lengths of its planar chain (m) and the
    functions of plain floats built on them, made once per model by ``planar_chain``:

    - ``plane(q2, q3, q4)``: (r, z) of the elbow, wrist and gripper centre in the arm's plane,
      and cos/sin of the pitch q2 + q3 + q4 (``plane_array`` the same for numpy arrays);
    - ``fk_math(q1, ..., q5)``: position and rotation (row-major 9-tuple) of ee_gripper_link;
    - ``jacobian_math(q1, ..., q5)``: the (6, 5) geometric Jacobian.

    They do no checks (they are the inner loop of FK, IK, gravity and contacts); the module's
    public functions check their input first.

    >>> c = planar_chain(RX150)
    >>> [round(v, 6) for v in c.plane(0.0, 0.0, 0.0)[4:6]]     # gripper centre (r, z) at home
    [0.358575, 0.25457]
    """

    model: ArmModel
    lengths: tuple[float, float, float, float, float]
    plane: Callable
    plane_array: Callable
    fk_math: Callable
    jacobian_math: Callable

    @classmethod
    def of(cls, model: ArmModel) -> PlanarChain:
        """The chain of ``model`` (an arm of the Interbotix 5-DOF layout), checked."""
        model = check_model(model)
        if model.joint_names != _FAMILY:
            raise ValueError(f"{model.name}'s joints are {model.joint_names}; the closed form "
                             f"needs the Interbotix 5-DOF layout {_FAMILY}. For another arm "
                             f"write its DH table and use kinematics.DHChain")
        lengths = planar_lengths(model.urdf_joints)
        return cls(model, lengths, *_closed_form(*lengths))


_RX150_CHAIN = PlanarChain.of(RX150)
#: the chains of the other models asked about, by id (each holds its model, so an id is never
#: reused while its entry lives); a program uses one or two models
_CHAINS: dict[int, PlanarChain] = {}
_MAX_CHAINS = 64


def planar_chain(model: ArmModel = RX150) -> PlanarChain:
    """The ``PlanarChain`` of ``model``, made on first use and kept (its lengths are read from
    the URDF joints once, not per call).

    >>> planar_chain().lengths == chain_lengths(RX150)
    True
    """
    if model is RX150:
        return _RX150_CHAIN
    chain = _CHAINS.get(id(model))
    if chain is None or chain.model is not model:
        chain = PlanarChain.of(model)
        if len(_CHAINS) >= _MAX_CHAINS:
            _CHAINS.clear()
        _CHAINS[id(model)] = chain
    return chain


def planar_points(q: ArrayLike, model: ArmModel = RX150) -> dict[str, tuple[float, float] | float]:
    """The arm in its own plane: (radial distance, height) of the shoulder, elbow and wrist axes
    and of the gripper centre, in m, and the gripper's pitch q2 + q3 + q4 in rad.

    The waist swings this plane round the base's z axis; everything that needs the arm's shape
    (gravity, the table check, the IK's geometry) starts here. ``model`` is the arm (the RX150 by
    default, or another of its family); ``q`` holds at least the four joints waist..wrist_angle
    (plain floats are fastest).

    >>> pts = planar_points([0.0, 0.0, 0.0, 0.0, 0.0])
    >>> [round(v, 6) for v in pts["elbow"]], [round(v, 6) for v in pts["ee"]]
    ([0.05, 0.25457], [0.358575, 0.25457])
    """
    chain = _RX150_CHAIN if model is RX150 else planar_chain(model)
    try:
        q2, q3, q4 = float(q[1]), float(q[2]), float(q[3])
        ok = abs(q2) + abs(q3) + abs(q4) <= MAX_JOINT_ANGLE and not isinstance(q, (str, bytes))
    except (TypeError, ValueError, IndexError, KeyError):
        ok = False
    if not ok:
        qa = arguments.real_array(q, "q", what=_Q_WHAT)
        if qa.ndim != 1 or qa.size < 4:
            raise ValueError(f"q must hold at least the 4 joints waist..wrist_angle (rad); got "
                             f"shape {qa.shape}")
        bounded_angles(qa[1:4], "q", _Q_HINT, first=1)
        q2, q3, q4 = (float(v) for v in qa[1:4])   # finite and bounded, or raised above
    r_el, z_el, r_wr, z_wr, r_ee, z_ee, _, _ = chain.plane(q2, q3, q4)
    return {"shoulder": (0.0, chain.lengths[0]), "elbow": (r_el, z_el), "wrist": (r_wr, z_wr),
            "ee": (r_ee, z_ee), "pitch": q2 + q3 + q4}



def _joint_vector(q):
    """A list of 5 floats (one configuration) or an (N, 5) float array, checked. The fast path
    costs one sum of absolute values (finite and bounded, NaN fails the comparison); anything
    unusual goes to the general check, which words the error (naming ``q``, the shape or the bad
    entry)."""
    a = q
    if type(a) is not np.ndarray and type(a) in (list, tuple):
        try:
            a = np.asarray(a)
        except (ValueError, TypeError):
            a = None
    if type(a) is np.ndarray and a.dtype.kind in "iuf":
        if a.shape == (5,):
            ql = a.tolist()
            if abs(ql[0]) + abs(ql[1]) + abs(ql[2]) + abs(ql[3]) + abs(ql[4]) <= MAX_JOINT_ANGLE:
                return ql
        elif a.ndim == 2 and a.shape[1] == 5:
            a = a.astype(float, copy=False)
            if np.isfinite(a).all() and np.abs(a).max(initial=0.0) <= MAX_JOINT_ANGLE:
                return a
    a = arguments.real_array(q, "q", [(5,), (-1, 5)], _Q_WHAT)
    bounded_angles(a, "q", _Q_HINT)
    return a.tolist() if a.ndim == 1 else a


def fk(q: ArrayLike, model: ArmModel = RX150) -> np.ndarray:
    """Pose of ee_gripper_link in base_link: (5,) -> (4, 4), or (N, 5) -> (N, 4, 4), for the
    arm ``model`` (the RX150 by default; any arm of its family, with that model's lengths).

    Metres and radians, Interbotix joint signs. Batched input is computed with whole-array numpy
    operations (no Python loop over N). NaN, infinity, strings or a wrong shape raise an error
    that names ``q``.

    >>> T = fk([0.0, 0.0, 0.0, np.pi / 2, 0.0])     # wrist bent 90°: gripper points straight down
    >>> np.round(T[:3, 3], 6), np.round(T[2, 0], 6)
    (array([0.2     , 0.      , 0.095995]), np.float64(-1.0))
    """
    chain = _RX150_CHAIN if model is RX150 else planar_chain(model)
    q = _joint_vector(q)
    if type(q) is list:
        x, y, z, R = chain.fk_math(*q)
        # one flat tuple and a reshape: half the cost of a nested list for a 4x4
        return np.array((R[0], R[1], R[2], x, R[3], R[4], R[5], y, R[6], R[7], R[8], z,
                         0.0, 0.0, 0.0, 1.0)).reshape(4, 4)
    q1, q2, q3, q4, q5 = q.T
    _, _, _, _, r, z, cg, sg = chain.plane_array(q2, q3, q4)
    c1, s1 = np.cos(q1), np.sin(q1)
    c5, s5 = np.cos(q5), np.sin(q5)
    T = np.zeros((q.shape[0], 4, 4))
    T[:, 0, 0] = c1 * cg
    T[:, 1, 0] = s1 * cg
    T[:, 2, 0] = -sg
    sgs5, sgc5 = sg * s5, sg * c5
    T[:, 0, 1] = c1 * sgs5 - s1 * c5
    T[:, 1, 1] = s1 * sgs5 + c1 * c5
    T[:, 2, 1] = cg * s5
    T[:, 0, 2] = c1 * sgc5 + s1 * s5
    T[:, 1, 2] = s1 * sgc5 - c1 * s5
    T[:, 2, 2] = cg * c5
    T[:, 0, 3] = r * c1
    T[:, 1, 3] = r * s1
    T[:, 2, 3] = z
    T[:, 3, 3] = 1.0
    return T


def jacobian(q: ArrayLike, model: ArmModel = RX150) -> np.ndarray:
    """Geometric Jacobian at ee_gripper_link in base_link: (5,) -> (6, 5), (N, 5) -> (N, 6, 5),
    for the arm ``model`` (the RX150 by default).

    Rows are (vx, vy, vz, wx, wy, wz): the velocity of the gripper centre and the angular velocity,
    both in the base frame, per unit joint speed. Column i is [ω_i × (p_ee − p_i); ω_i] for joint
    axis ω_i through point p_i — computed from the geometry, not by finite differences.

    >>> J = jacobian(np.zeros(5))
    >>> np.round(J[:, 0], 6) + 0.0      # waist: the gripper centre moves sideways; turns about z
    array([0.      , 0.358575, 0.      , 0.      , 0.      , 1.      ])
    """
    chain = _RX150_CHAIN if model is RX150 else planar_chain(model)
    q = _joint_vector(q)
    if type(q) is list:
        return chain.jacobian_math(*q)
    q1, q2, q3, q4, _q5 = q.T
    c1, s1 = np.cos(q1), np.sin(q1)
    zero, one = np.zeros_like(q1), np.ones_like(q1)
    r_el, z_el, r_wr, z_wr, r_ee, z_ee, cg, sg = chain.plane_array(q2, q3, q4)
    p_ee = np.stack([r_ee * c1, r_ee * s1, z_ee], axis=-1)
    w_pitch = np.stack([-s1, c1, zero], axis=-1)  # shoulder, elbow and wrist_angle axes
    axes = [np.stack([zero, zero, one], axis=-1), w_pitch, w_pitch, w_pitch,
            np.stack([c1 * cg, s1 * cg, -sg], axis=-1)]
    points = [
        np.zeros_like(p_ee),
        np.stack([zero, zero, np.full_like(q1, chain.lengths[0])], axis=-1),
        np.stack([r_el * c1, r_el * s1, z_el], axis=-1),
        np.stack([r_wr * c1, r_wr * s1, z_wr], axis=-1),
        np.stack([r_wr * c1, r_wr * s1, z_wr], axis=-1),  # the roll axis passes through the wrist
    ]
    J = np.empty((q.shape[0], 6, 5))
    for i, (w, p) in enumerate(zip(axes, points, strict=True)):
        J[:, :3, i] = np.cross(w, p_ee - p)
        J[:, 3:, i] = w
    return J

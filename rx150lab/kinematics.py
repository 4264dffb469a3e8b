"""Numeric forward kinematics, link frames, the geometric Jacobian and pose helpers for the RX150.

The RX150 is simple enough to write out: the waist turns the whole arm about z; shoulder, elbow
and wrist_angle all turn about the same horizontal axis (the arm's plane), so the gripper's pitch
is q2 + q3 + q4; wrist_rotate rolls the gripper about its own x axis. Hence

    R = Rz(q1) · Ry(q2 + q3 + q4) · Rx(q5)

and the position is a planar 3-link chain (upper arm with its 5 cm elbow offset, forearm, wrist to
gripper centre) swung round by the waist. Every length comes from ``rx150lab.model.RX150`` (the
URDF joint origins) through ``chain_lengths``; the in-plane chain is written once for one
configuration (``_plane``, pure ``math``: one FK costs a few microseconds) and once for arrays
(``_plane_array``), and everything else (``fk``, ``jacobian``, ``planar_points``, the IK, the
simulator's gravity) is built on those two. The tests hold both to the general URDF chain walk
(``link_frames``), which works for any ``ArmModel``, to the product of exponentials and to both
DH tables. ``DHChain`` is FK and Jacobian of any DH table, for arms without a closed form.

Every function checks its input (shape, numbers, finite) and says which argument is wrong.

>>> import numpy as np
>>> from rx150lab.model import RX150
>>> np.round(fk(RX150.home)[:3, 3], 6)            # the "L" pose: M of the PoE model
array([0.358575, 0.      , 0.25457 ])
>>> np.round(fk(RX150.sleep)[:3, 3], 6)
array([0.123089, 0.      , 0.073408])
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from . import arguments
from .model import RX150, ArmModel, _chain_lengths

__all__ = [
    "LINK_NAMES",
    "DHChain",
    "chain_lengths",
    "planar_points",
    "fk",
    "link_frames",
    "jacobian",
    "rotation_x", "rotation_y", "rotation_z",
    "rpy_to_matrix",
    "matrix_to_rpy",
    "pose_from_components",
    "components_from_pose",
    "pose_5dof",
    "reachable_yaw",
    "pose_error",
]

_Q_HINT = "q holds the 5 joint angles (waist, shoulder, elbow, wrist_angle, wrist_rotate) in rad"
_Q_WHAT = "the 5 joint angles (waist, shoulder, elbow, wrist_angle, wrist_rotate) in rad"


def _model(model) -> ArmModel:
    if not isinstance(model, ArmModel):
        raise TypeError(f"model must be an rx150lab.model.ArmModel such as RX150; got "
                        f"{arguments.show(model)}")
    return model


def chain_lengths(model: ArmModel = RX150) -> tuple[float, float, float, float, float]:
    """The planar chain's lengths from the URDF, in m: (shoulder height, elbow offset along x and
    z in the upper-arm frame, forearm, wrist axis to gripper centre).

    Works for any arm of the Interbotix 5-DOF layout (waist, shoulder, elbow, wrist_angle,
    wrist_rotate), e.g. a model of the ReactorX 200; another layout gets a ValueError.

    >>> np.round(chain_lengths(), 6)
    array([0.10457 , 0.05    , 0.15    , 0.15    , 0.158575])
    """
    return _chain_lengths(_model(model).urdf_joints)


_H, _EX, _EZ, _LF, _LT = chain_lengths(RX150)
_LENGTHS = (_H, _EX, _EZ, _LF, _LT)


def _plane(q2: float, q3: float, q4: float, h: float = _H, ex: float = _EX, ez: float = _EZ,
           lf: float = _LF, lt: float = _LT):
    """The in-plane chain for one configuration, in ``math``: (r, z) of the elbow, wrist and
    gripper centre, and cos/sin of the pitch q2 + q3 + q4. The one scalar copy of the geometry."""
    c2, s2 = math.cos(q2), math.sin(q2)
    q23 = q2 + q3
    g = q23 + q4
    cg, sg = math.cos(g), math.sin(g)
    r_el, z_el = ex * c2 + ez * s2, h - ex * s2 + ez * c2
    r_wr, z_wr = r_el + lf * math.cos(q23), z_el - lf * math.sin(q23)
    return r_el, z_el, r_wr, z_wr, r_wr + lt * cg, z_wr - lt * sg, cg, sg


def _plane_array(q2: np.ndarray, q3: np.ndarray, q4: np.ndarray):
    """``_plane`` for arrays of configurations (whole-array numpy)."""
    c2, s2 = np.cos(q2), np.sin(q2)
    q23 = q2 + q3
    g = q23 + q4
    cg, sg = np.cos(g), np.sin(g)
    r_el, z_el = _EX * c2 + _EZ * s2, _H - _EX * s2 + _EZ * c2
    r_wr, z_wr = r_el + _LF * np.cos(q23), z_el - _LF * np.sin(q23)
    return r_el, z_el, r_wr, z_wr, r_wr + _LT * cg, z_wr - _LT * sg, cg, sg


def planar_points(q: ArrayLike, lengths: tuple[float, float, float, float, float] | None = None
                  ) -> dict[str, tuple[float, float] | float]:
    """The arm in its own plane: (radial distance, height) of the shoulder, elbow and wrist axes
    and of the gripper centre, in m, and the gripper's pitch q2 + q3 + q4 in rad.

    The waist swings this plane round the base's z axis; everything that needs the arm's shape
    (gravity, the table check, the IK's geometry) starts here. ``lengths`` are
    ``chain_lengths(model)`` for another arm (the RX150's by default); ``q`` holds at least the
    four joints waist..wrist_angle (plain floats are fastest).

    >>> pts = planar_points([0.0, 0.0, 0.0, 0.0, 0.0])
    >>> [round(v, 6) for v in pts["elbow"]], [round(v, 6) for v in pts["ee"]]
    ([0.05, 0.25457], [0.358575, 0.25457])
    """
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
        _refuse_huge_angles(qa[1:4], first=1)
        q2, q3, q4 = (float(v) for v in qa[1:4])   # finite and bounded, or raised above
    if lengths is None:
        lengths = _LENGTHS
    else:
        lengths = tuple(float(v) for v in arguments.real_array(
            lengths, "lengths", (5,), hint="pass kinematics.chain_lengths(model)"))
    r_el, z_el, r_wr, z_wr, r_ee, z_ee, _, _ = _plane(q2, q3, q4, *lengths)
    return {"shoulder": (0.0, lengths[0]), "elbow": (r_el, z_el), "wrist": (r_wr, z_wr),
            "ee": (r_ee, z_ee), "pitch": q2 + q3 + q4}


#: The frames ``link_frames`` returns, in order (the URDF's links from base to gripper centre).
LINK_NAMES = RX150.link_names


#: the largest joint angle (rad) FK accepts: beyond it a value is a mistake (and sums of such
#: angles overflow to inf and NaN)
MAX_JOINT_ANGLE = 1e6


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
    _refuse_huge_angles(a)
    return a.tolist() if a.ndim == 1 else a


def _refuse_huge_angles(a: np.ndarray, name: str = "q", hint: str = _Q_HINT,
                       first: int = 0) -> None:
    """Raise naming the first angle of ``a`` (finite; ``name``'s entries from index ``first``
    on) beyond ``MAX_JOINT_ANGLE``: no joint turns a million radians, and sums of such angles
    overflow. One check for FK, the IK's start configuration and the Arm's joint vectors."""
    big = np.argwhere(np.abs(a) > MAX_JOINT_ANGLE)
    if big.size:
        where = tuple(int(i) for i in big[0])
        index = ", ".join(map(str, (where[0] + first, *where[1:]) if a.ndim == 1 else where))
        raise ValueError(f"{name}[{index}] = {a[where]:g} rad: {name} must be joint angles "
                         f"within ±{MAX_JOINT_ANGLE:g} rad; {hint}")


def _fk_math(q1: float, q2: float, q3: float, q4: float, q5: float):
    """Position and rotation (row-major 9-tuple) of ee_gripper_link for one configuration, with
    ``math``: the scalar FK that ``fk`` and the IK's error checks share."""
    r_el, z_el, r_wr, z_wr, r, z, cg, sg = _plane(q2, q3, q4)
    c1, s1 = math.cos(q1), math.sin(q1)
    c5, s5 = math.cos(q5), math.sin(q5)
    return r * c1, r * s1, z, (c1 * cg, c1 * sg * s5 - s1 * c5, c1 * sg * c5 + s1 * s5,
                               s1 * cg, s1 * sg * s5 + c1 * c5, s1 * sg * c5 - c1 * s5,
                               -sg, cg * s5, cg * c5)


def fk(q: ArrayLike) -> np.ndarray:
    """Pose of ee_gripper_link in base_link: (5,) -> (4, 4), or (N, 5) -> (N, 4, 4).

    Metres and radians, Interbotix joint signs. Batched input is computed with whole-array numpy
    operations (no Python loop over N). NaN, infinity, strings or a wrong shape raise an error
    that names ``q``.

    >>> T = fk([0.0, 0.0, 0.0, np.pi / 2, 0.0])     # wrist bent 90°: gripper points straight down
    >>> np.round(T[:3, 3], 6), np.round(T[2, 0], 6)
    (array([0.2     , 0.      , 0.095995]), np.float64(-1.0))
    """
    q = _joint_vector(q)
    if type(q) is list:
        x, y, z, R = _fk_math(*q)
        # one flat tuple and a reshape: half the cost of a nested list for a 4x4
        return np.array((R[0], R[1], R[2], x, R[3], R[4], R[5], y, R[6], R[7], R[8], z,
                         0.0, 0.0, 0.0, 1.0)).reshape(4, 4)
    q1, q2, q3, q4, q5 = q.T
    _, _, _, _, r, z, cg, sg = _plane_array(q2, q3, q4)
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


def _axis_rotation(axis, angle: np.ndarray) -> np.ndarray:
    """(N,) angles about a unit coordinate axis -> (N, 3, 3) rotations (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def link_frames(q: ArrayLike, model: ArmModel = RX150) -> np.ndarray:
    """All link frames of the URDF chain (for the viewer): (n,) -> (K,4,4), (N,n) -> (N,K,4,4).

    The K frames are ``model.link_names`` (``LINK_NAMES`` for the RX150: base_link ...
    ee_gripper_link), each in base_link. This walks the URDF joint by joint, so it works for any
    ``ArmModel``; the tests hold ``fk`` to its last frame.

    >>> F = link_frames(np.zeros(5))
    >>> LINK_NAMES[3], np.round(F[3][:3, 3], 5)    # the elbow axis at the home pose
    ('forearm_link', array([0.05   , 0.     , 0.25457]))
    """
    model = _model(model)
    n = model.n_joints
    q = arguments.real_array(q, "q", [(n,), (-1, n)],
                           what=f"the {n} joint angles {model.joint_names} in rad")
    single = q.ndim == 1
    qb = np.atleast_2d(q)
    m = qb.shape[0]
    T = np.broadcast_to(np.eye(4), (m, 4, 4)).copy()
    frames = [T.copy()]
    k = 0
    for joint in model.urdf_joints:
        step = np.broadcast_to(np.eye(4), (m, 4, 4)).copy()
        step[:, :3, 3] = joint.xyz
        if joint.type == "revolute":
            step[:, :3, :3] = _axis_rotation(joint.axis, qb[:, k])
            k += 1
        T = T @ step
        frames.append(T)
    out = np.stack(frames, axis=1)
    return out[0] if single else out


def jacobian(q: ArrayLike) -> np.ndarray:
    """Geometric Jacobian at ee_gripper_link in base_link: (5,) -> (6, 5), (N, 5) -> (N, 6, 5).

    Rows are (vx, vy, vz, wx, wy, wz): the velocity of the gripper centre and the angular velocity,
    both in the base frame, per unit joint speed. Column i is [ω_i × (p_ee − p_i); ω_i] for joint
    axis ω_i through point p_i — computed from the geometry, not by finite differences.

    >>> J = jacobian(np.zeros(5))
    >>> np.round(J[:, 0], 6) + 0.0      # waist: the gripper centre moves sideways; turns about z
    array([0.      , 0.358575, 0.      , 0.      , 0.      , 1.      ])
    """
    q = _joint_vector(q)
    if type(q) is list:
        return _jacobian_math(*q)
    q1, q2, q3, q4, _q5 = q.T
    c1, s1 = np.cos(q1), np.sin(q1)
    zero, one = np.zeros_like(q1), np.ones_like(q1)
    r_el, z_el, r_wr, z_wr, r_ee, z_ee, cg, sg = _plane_array(q2, q3, q4)
    p_ee = np.stack([r_ee * c1, r_ee * s1, z_ee], axis=-1)
    w_pitch = np.stack([-s1, c1, zero], axis=-1)  # shoulder, elbow and wrist_angle axes
    axes = [np.stack([zero, zero, one], axis=-1), w_pitch, w_pitch, w_pitch,
            np.stack([c1 * cg, s1 * cg, -sg], axis=-1)]
    points = [
        np.zeros_like(p_ee),
        np.stack([zero, zero, np.full_like(q1, _H)], axis=-1),
        np.stack([r_el * c1, r_el * s1, z_el], axis=-1),
        np.stack([r_wr * c1, r_wr * s1, z_wr], axis=-1),
        np.stack([r_wr * c1, r_wr * s1, z_wr], axis=-1),  # the roll axis passes through the wrist
    ]
    J = np.empty((q.shape[0], 6, 5))
    for i, (w, p) in enumerate(zip(axes, points, strict=True)):
        J[:, :3, i] = np.cross(w, p_ee - p)
        J[:, 3:, i] = w
    return J


def _jacobian_math(q1: float, q2: float, q3: float, q4: float, _q5: float) -> np.ndarray:
    # The same columns as the batched path, in plain math: ~10x faster for one configuration.
    c1, s1 = math.cos(q1), math.sin(q1)
    r_el, z_el, r_wr, z_wr, r_ee, z_ee, cg, sg = _plane(q2, q3, q4)
    # pitch joints turn about (-s1, c1, 0) through in-plane points (r_i, z_i): the gripper centre
    # moves by w x (p_ee - p_i) = ((z_ee - z_i) c1, (z_ee - z_i) s1, -(r_ee - r_i)) per rad.
    dz2, dr2 = z_ee - _H, r_ee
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


# ---------------------------------------------------------------- any DH table


#: the longest link a DH table may have (m): anything longer is a unit mistake
MAX_LINK_LENGTH = 1000.0


class DHChain:
    """FK and geometric Jacobian of a DH table, evaluated together (one pass over the links).

    ``table`` rows are (theta_offset, d, a, alpha) with theta = q_i + theta_offset, standard DH
    (A = Rz(θ) Tz(d) Tx(a) Rx(α)) or ``modified=True`` (A = Rx(α) Tx(a) Rz(θ) Tz(d)); ``tool``
    is a 4x4 rigid transform applied after the last link. All joints revolute. This is the
    numeric twin of ``dh.lambdify_fk`` (which needs sympy); ``ik.numeric`` solves IK with it for
    any arm, a student's own table included.

    >>> chain = DHChain(RX150.dh_table, RX150.tool)
    >>> T, J = chain.evaluate(np.zeros(5))
    >>> np.round(T[:3, 3], 6)
    array([0.358575, 0.      , 0.25457 ])
    """

    def __init__(self, table: ArrayLike, tool: ArrayLike | None = None,
                 modified: bool = False) -> None:
        try:
            rows = [tuple(r) for r in table]
        except TypeError:
            raise TypeError(f"table must be a list of DH rows (theta_offset, d, a, alpha); got "
                            f"{arguments.show(table)}") from None
        if not rows:
            raise ValueError("table has no rows: a DH table has one row (theta_offset, d, a, "
                             "alpha) per joint")
        for i, r in enumerate(rows, 1):
            if len(r) != 4:
                raise ValueError(f"DH row {i} has {len(r)} entries; a row is (theta_offset, d, "
                                 f"a, alpha)")
        arr = arguments.real_array(rows, "table", (-1, 4),
                                 hint="entries are numbers in m and rad (use dh.lambdify_fk for "
                                      "symbols)")
        if not isinstance(modified, (bool, np.bool_)):
            raise TypeError(f"modified must be True or False; got {arguments.show(modified)}")
        # a link longer than a kilometre is a unit mistake, and 1e308 would overflow the FK
        big = np.argwhere(np.abs(arr[:, 1:3]) > MAX_LINK_LENGTH)
        if big.size:
            i, j = big[0]
            raise ValueError(f"DH row {i + 1} {'da'[j]} = {arr[i, j + 1]:g} m: links are at most "
                             f"{MAX_LINK_LENGTH:g} m long (give lengths in metres)")
        self.n = arr.shape[0]
        self.offset, self.d, self.a, alpha = arr.T
        self.ca, self.sa = np.cos(alpha), np.sin(alpha)
        self.tool = np.eye(4) if tool is None else arguments.pose_matrix(tool, "tool")
        self.modified = bool(modified)

    def _q(self, q) -> np.ndarray:
        return arguments.real_array(q, "q", (self.n,),
                                  what=f"the chain's {self.n} joint angles in rad")

    def links(self, q: ArrayLike) -> np.ndarray:
        """(n, 4, 4) link matrices A_i(q_i)."""
        return self._links(self._q(q))

    def _links(self, q: np.ndarray) -> np.ndarray:
        th = q + self.offset
        ct, st = np.cos(th), np.sin(th)
        ca, sa, a, d = self.ca, self.sa, self.a, self.d
        A = np.zeros((self.n, 4, 4))
        if self.modified:
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 3] = ct, -st, a
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st * ca, ct * ca, -sa, -sa * d
            A[:, 2, 0], A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = st * sa, ct * sa, ca, ca * d
        else:
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a * ct
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a * st
            A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        A[:, 3, 3] = 1.0
        return A

    def fk(self, q: ArrayLike) -> np.ndarray:
        """4x4 pose of the tool frame."""
        return self._evaluate(self._q(q))[0]

    def evaluate(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(4x4 pose, 6xn geometric Jacobian at the tool frame in the base frame)."""
        return self._evaluate(self._q(q))

    def _evaluate(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        A = self._links(q)
        frames = [np.eye(4)]
        for Ai in A:
            frames.append(frames[-1] @ Ai)
        # standard DH: joint i turns about z of frame i-1; modified: about z of frame i
        F = np.array(frames[1:] if self.modified else frames[:-1])
        axes, points = F[:, :3, 2], F[:, :3, 3]
        T = frames[-1] @ self.tool
        J = np.empty((6, self.n))
        v = T[:3, 3] - points
        J[0] = axes[:, 1] * v[:, 2] - axes[:, 2] * v[:, 1]
        J[1] = axes[:, 2] * v[:, 0] - axes[:, 0] * v[:, 2]
        J[2] = axes[:, 0] * v[:, 1] - axes[:, 1] * v[:, 0]
        J[3:] = axes.T
        return T, J


# ---------------------------------------------------------------- pose helpers


def rotation_x(angle: float) -> np.ndarray:
    """3x3 rotation about x (roll).

    >>> rotation_x(np.pi / 2) @ [0, 1, 0]
    array([0.000000e+00, 6.123234e-17, 1.000000e+00])
    """
    angle = arguments.real_scalar(angle, "angle", "an angle in rad")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotation_y(angle: float) -> np.ndarray:
    """3x3 rotation about y (pitch; positive tips x down towards -z)."""
    angle = arguments.real_scalar(angle, "angle", "an angle in rad")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotation_z(angle: float) -> np.ndarray:
    """3x3 rotation about z (yaw)."""
    angle = arguments.real_scalar(angle, "angle", "an angle in rad")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) · Ry(pitch) · Rx(roll): Interbotix's (static 'sxyz') convention.

    >>> np.allclose(rpy_to_matrix(0, np.pi / 2, 0) @ [1, 0, 0], [0, 0, -1])
    True
    """
    roll = arguments.real_scalar(roll, "roll", "an angle in rad")
    pitch = arguments.real_scalar(pitch, "pitch", "an angle in rad")
    yaw = arguments.real_scalar(yaw, "yaw", "an angle in rad")
    return rotation_z(yaw) @ rotation_y(pitch) @ rotation_x(roll)


def matrix_to_rpy(R: ArrayLike) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll); pitch in [-π/2, π/2].

    At pitch = ±π/2 (gripper straight down or up) roll and yaw turn about the same axis; the
    angle is then reported as yaw with roll = 0.

    >>> np.round(matrix_to_rpy(rpy_to_matrix(0.1, 0.2, 0.3)), 12)
    array([0.1, 0.2, 0.3])
    """
    R = arguments.real_array(R, "R", (3, 3), "a 3x3 rotation matrix")
    arguments.rotation_matrix(R, "R")
    cp = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], cp)
    if cp > 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])


def pose_from_components(x: float = 0.0, y: float = 0.0, z: float = 0.0, roll: float = 0.0,
                         pitch: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """4x4 pose from a position (m) and roll, pitch, yaw (rad), R = Rz(yaw) Ry(pitch) Rx(roll).

    >>> pose_from_components(0.25, 0, 0.15, pitch=0.5)[:3, 3]
    array([0.25, 0.  , 0.15])
    """
    for name, v in (("x", x), ("y", y), ("z", z)):
        arguments.real_scalar(v, name, "a position in metres")
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(roll, pitch, yaw)
    T[:3, 3] = (x, y, z)
    return T


def components_from_pose(T: ArrayLike) -> tuple[float, float, float, float, float, float]:
    """(x, y, z, roll, pitch, yaw) of a 4x4 pose; the inverse of ``pose_from_components``.

    >>> np.round(components_from_pose(fk(RX150.sleep)), 6)
    array([0.123089, 0.      , 0.073408, 0.      , 0.55    , 0.      ])
    """
    T = arguments.pose_matrix(T, "T")
    roll, pitch, yaw = matrix_to_rpy(T[:3, :3])
    return float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), roll, pitch, yaw


def reachable_yaw(x: float, y: float) -> float:
    """The only yaw a 5-DOF RX150 can give the gripper at (x, y): it points along the waist.

    Interbotix's ``set_ee_pose_components`` overrides any yaw with this for arms with fewer than
    six joints. (The arm can also reach over its top to point backwards: yaw + π with pitch
    mirrored, which is the same orientation written as π − pitch.)

    >>> round(reachable_yaw(0.2, 0.2), 6)
    0.785398
    """
    return math.atan2(arguments.real_scalar(y, "y", "a position in metres"),
                      arguments.real_scalar(x, "x", "a position in metres"))


def pose_5dof(x: float, y: float, z: float, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """A pose the 5-DOF arm can reach: yaw set to ``reachable_yaw(x, y)``.

    >>> np.round(pose_5dof(0.0, 0.25, 0.2)[:3, 0], 6)   # gripper x axis points along +y
    array([0., 1., 0.])
    """
    return pose_from_components(x, y, z, roll, pitch, reachable_yaw(x, y))


def pose_error(T: ArrayLike, T_target: ArrayLike) -> tuple[float, float]:
    """(position error in m, orientation error in rad) between two poses.

    The orientation error is the geodesic angle of R_targetᵀ R, computed stably for small angles.

    >>> np.round(pose_error(np.eye(4), pose_from_components(0.03, 0.04, 0, roll=0.1)), 12)
    array([0.05, 0.1 ])
    """
    T = arguments.pose_matrix(T, "T")
    T_target = arguments.pose_matrix(T_target, "T_target")
    dp = float(np.linalg.norm(T[:3, 3] - T_target[:3, 3]))
    R = T_target[:3, :3].T @ T[:3, :3]
    # atan2(|sin|, cos) stays accurate near 0 and π, unlike acos of the trace.
    s = 0.5 * math.sqrt((R[2, 1] - R[1, 2]) ** 2 + (R[0, 2] - R[2, 0]) ** 2
                        + (R[1, 0] - R[0, 1]) ** 2)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    return dp, math.atan2(s, c)

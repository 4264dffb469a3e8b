"""The checks every move passes before anything is sent to a servo, with the reason when refused.

Three questions, in this order:

1. **Joint limits.** Is every goal inside the joint's URDF limits and the servo's own Min/Max
   Position Limit (read from its EEPROM at startup)? The two differ by less than a tick at some
   edges: the URDF allows the shoulder +100°, the servo's Max Position Limit 3185 is +99.93°, and
   +100° rounds to tick 3186, which the servo refuses. A goal inside the URDF limits is clamped
   to the servo's limit (at most one tick, 0.09°), as Interbotix's driver does by truncating
   toward 0; a goal further out is refused.
2. **Joint speeds.** In the time-based profile a joint cruises at |Δq| / (moving_time −
   accel_time) (``trajectory.time_based_profile`` gives the times the servo really runs, in whole
   ms). Above the joint's velocity limit the servo would stretch the move and the joints would
   arrive at different times, so such a move is refused with the moving_time that would do.
3. **The table and the base.** The path the servos will run (``trajectory.trapezoid_profile``,
   sampled so that no joint turns more than ``PATH_STEP_RAD`` between samples) is checked with
   the arm's body, the one the simulator uses too (``rx150lab.body.ArmBody`` of the Arm's model:
   the elbow, the wrist, the gripper and the corners of both finger pads; the base column round
   the waist and shoulder): every point must stay ``TABLE_MARGIN`` above the table top (world
   z = 0, with the arm's base pose) and nothing may enter the base column. So a move the Arm
   accepts never meets the simulated table, and the margin covers the sampling and a real
   servo's tracking.
   A move that starts low may go up but not further down, and one that starts in the base
   column may leave it, so an arm that got there can always be moved out.

What is simplified: links are segments and fingers rectangles, with the body's estimates of
the pad size and the base column (``rx150lab.body``); the fingers are taken fully open for the table
(the lowest their corners reach) and closed for the base column (the nearest they come to the
waist axis), so a move is safe wherever the gripper is; blocks are not obstacles here (the Arm
does not know where they are; the simulator does, and stops the arm on them).

>>> from rx150lab.model import RX150
>>> lim = Limits.of(RX150)
>>> float(joint_goal([0, 1.7453292519943295, 0, 0, 0], lim)[1])  # +100°: the servo's last tick
1.744136155825974
>>> joint_goal([0, 0, 1.8, 0, 0], lim)
Traceback (most recent call last):
...
rx150lab.arm.errors.JointLimitError: elbow (servo 3) cannot go to +103.1° (1.8000 rad): its ...
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..body import ArmBody, arm_body
from ..model import RX150, ArmModel
from ..trajectory import Trajectory, first_violation, time_based_profile, trapezoid_profile
from ..units import RAD_PER_TICK, seconds_to_profile_ms
from .errors import CollisionError, JointLimitError, SpeedLimitError

__all__ = [
    "Limits",
    "joint_goal",
    "check_speeds",
    "check_trajectory",
    "move_path",
    "body_points",
    "check_clearance",
    "BODY_POINTS",
    "TABLE_MARGIN",
    "arm_body",
    "PATH_STEP_RAD",
    "MAX_PATH_SAMPLES",
]

#: how far above the table top (m) every point of the arm must stay during a move
TABLE_MARGIN = 0.002
#: the most any joint turns between two checked samples of a path (rad): a point 0.45 m from the
#: shoulder then moves at most 2.3 mm between checks
PATH_STEP_RAD = 0.005
#: at most this many samples per checked path (a full-range move of every joint needs ~1300)
MAX_PATH_SAMPLES = 4000
#: below the table by less than this (m) is rounding, not contact
_DEPTH_TOL = 1e-6
#: the parts ``ArmBody.pose(...).points()`` returns, in order (for messages)
BODY_POINTS = ("the elbow", "the wrist", "the gripper") + ("the left finger",) * 4 + \
    ("the right finger",) * 4

def _deg(rad: float) -> str:
    return f"{math.degrees(rad):+.1f}°"


@dataclass(frozen=True)
class Limits:
    """What the checks need to know about one arm: its joints and their servos, the URDF limits,
    the servos' position limits (rad, from their EEPROM) and the speed caps (rad/s)."""

    names: tuple[str, ...]
    ids: tuple[int, ...]
    lower: np.ndarray
    upper: np.ndarray
    servo_lower: np.ndarray
    servo_upper: np.ndarray
    velocity: np.ndarray

    @classmethod
    def of(cls, model: ArmModel = RX150, ids=None, servo_lower=None, servo_upper=None,
           velocity=None) -> Limits:
        """The model's limits, with the servos' own where known (by default the position limits
        Interbotix's driver writes, and the URDF velocity limits)."""
        n = model.n_joints
        ids = tuple(ids) if ids is not None else tuple(model.servo_ids[j]
                                                       for j in model.joint_names)
        ticks = np.array([model.position_limit_ticks[j] for j in model.joint_names], dtype=float)
        lo = (ticks[:, 0] - 2048) * RAD_PER_TICK if servo_lower is None else servo_lower
        hi = (ticks[:, 1] - 2048) * RAD_PER_TICK if servo_upper is None else servo_upper
        v = model.velocity_limits if velocity is None else velocity
        arrays = [np.array(a, dtype=float).reshape(n) for a in (lo, hi, v)]
        return cls(model.joint_names, ids, model.lower, model.upper, *arrays)

    def label(self, j: int) -> str:
        """'shoulder (servo 2)'."""
        return f"{self.names[j]} (servo {self.ids[j]})"


def joint_goal(q: ArrayLike, limits: Limits) -> np.ndarray:
    """The goal to send for joint angles ``q`` (finite, (n,)): inside the URDF limits, clamped to
    the servos' position limits where it is within a tick past them; else ``JointLimitError``."""
    q = np.array(q, dtype=float)
    for j, v in enumerate(q.tolist()):
        lo, hi = float(limits.lower[j]), float(limits.upper[j])
        if not lo - 1e-9 <= v <= hi + 1e-9:
            raise JointLimitError(
                f"{limits.label(j)} cannot go to {_deg(v)} ({v:.4f} rad): its range is "
                f"{_deg(lo)}..{_deg(hi)} ({lo:.4f}..{hi:.4f} rad). Command an angle inside it.",
                joint=limits.names[j], servo_id=limits.ids[j])
        s_lo, s_hi = float(limits.servo_lower[j]), float(limits.servo_upper[j])
        if not s_lo - RAD_PER_TICK <= v <= s_hi + RAD_PER_TICK:
            which, lim = ("Max", s_hi) if v > s_hi else ("Min", s_lo)
            raise JointLimitError(
                f"{limits.label(j)} cannot go to {_deg(v)}: the servo's {which} Position Limit "
                f"(EEPROM) is {_deg(lim)}, narrower than the joint's range. Command an angle "
                f"inside {_deg(s_lo)}..{_deg(s_hi)}, or check the servo's limits with "
                f"`rx150lab info {limits.ids[j]}`.", joint=limits.names[j],
                servo_id=limits.ids[j])
        q[j] = min(max(v, s_lo), s_hi)
    return q


def check_speeds(q0: ArrayLike, q1: ArrayLike, moving_time: float, accel_time: float,
                 limits: Limits) -> None:
    """Refuse a move whose cruise speed |Δq| / (moving_time − accel_time), with the times the
    servos really run, exceeds a joint's velocity limit (``SpeedLimitError`` with the fix)."""
    mt, at = time_based_profile(int(seconds_to_profile_ms(moving_time)),
                                int(seconds_to_profile_ms(accel_time)))
    dq = np.abs(np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float))
    cruise = mt - at
    for j, d in enumerate(dq.tolist()):
        if d < 1e-9:
            continue
        v, vmax = (d / cruise if cruise > 0 else math.inf), float(limits.velocity[j])
        if v > vmax * (1 + 1e-9):
            need = math.ceil((accel_time + d / vmax) * 100) / 100
            raise SpeedLimitError(
                f"{limits.label(j)} would turn {d:.2f} rad in {mt:g} s (cruising at {v:.2f} "
                f"rad/s), faster than its {vmax:.4g} rad/s limit. Give the move moving_time >= "
                f"{max(need, 2 * at):.2f} s (moving_time=... or arm.set_trajectory_time).",
                joint=limits.names[j], servo_id=limits.ids[j])


def check_trajectory(traj: Trajectory, limits: Limits) -> None:
    """A streamed trajectory's positions and speeds against the limits (joint goals are also
    clamped one by one with ``joint_goal`` when sent)."""
    v = first_violation(traj, limits.lower, limits.upper, limits.velocity)
    if v is None:
        return
    j = v.joint_index
    text = v.message.replace(v.servo, limits.label(j))
    cls = JointLimitError if v.kind == "position" else SpeedLimitError
    raise cls(f"{text}.", joint=limits.names[j], servo_id=limits.ids[j])


def move_path(q0: ArrayLike, q1: ArrayLike, moving_time: float, accel_time: float,
              limits: Limits) -> Trajectory:
    """The joint path the servos run from ``q0`` to ``q1`` (``trapezoid_profile``), sampled
    finely enough to check (``PATH_STEP_RAD`` per joint between samples)."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    n = int(np.ceil(np.max(np.abs(q1 - q0), initial=0.0) / PATH_STEP_RAD)) + 2
    return trapezoid_profile(q0, q1, moving_time, accel_time, n=min(n, MAX_PATH_SAMPLES),
                             speed_limit=limits.velocity)


def body_points(Q: ArrayLike, finger: float | None = None,
                model: ArmModel = RX150) -> np.ndarray:
    """The ``BODY_POINTS`` in base_link of the arm ``model`` for joint angles Q, fingers
    ``finger`` m from the centre (None: fully open): (n,) -> (P, 3), (N, n) -> (N, P, 3).

    >>> p = body_points(RX150.home)
    >>> BODY_POINTS[2], p[2].round(6).tolist()                  # fingers_link, at home
    ('the gripper', [0.331, 0.0, 0.25457])
    """
    Q = np.asarray(Q, dtype=float)
    body: ArmBody = arm_body(model)
    finger = body.finger_max if finger is None else finger
    pts = np.array([body.pose(q, finger).points() for q in np.atleast_2d(Q).tolist()])
    return pts[0] if Q.ndim == 1 else pts


def _heights(pts: np.ndarray, base_pose: np.ndarray | None) -> np.ndarray:
    if base_pose is None:
        return pts[..., 2]
    b = np.asarray(base_pose, dtype=float)
    return pts @ b[2, :3] + b[2, 3]


def check_clearance(t: ArrayLike, Q: ArrayLike, base_pose: np.ndarray | None = None,
                    finger: float | None = None, q_start: ArrayLike | None = None,
                    margin: float = TABLE_MARGIN, model: ArmModel = RX150) -> None:
    """Refuse a path (times ``t`` (N,), joint angles ``Q`` (N, n)) of the arm ``model`` that
    brings a ``BODY_POINTS`` point within ``margin`` (m) of the table top (world z = 0) or a part
    into the base column (``CollisionError``, naming the part, where and when). ``finger`` is
    the finger distance (m) the table is checked with (None: fully open, the lowest the pads
    reach). ``q_start`` is where the whole move
    starts (``Q[0]`` unless this is a later piece of a long path): a point already low there may
    rise but not sink, and a part already in the base column may leave it."""
    t = np.asarray(t, dtype=float)
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    q0 = Q[0] if q_start is None else np.asarray(q_start, dtype=float)
    body = arm_body(model)
    finger = body.finger_max if finger is None else finger
    start = body.pose(q0.tolist(), finger)
    poses = [body.pose(q, finger) for q in Q.tolist()]
    z = _heights(np.array([p.points() for p in poses]), base_pose)     # (N, P)
    z0 = _heights(np.array(start.points()), base_pose)
    floor = np.minimum(z0, margin) - _DEPTH_TOL                        # may not sink further
    low = z < floor
    if low.any():
        i, p = np.unravel_index(np.argmax(low), low.shape)
        k = int(np.argmin(z[:, p]))
        where = (f"{-z[k, p] * 1000:.0f} mm below the table top" if z[k, p] < 0 else
                 f"within {margin * 1000:.0f} mm of the table top")
        raise CollisionError(
            f"the move would put {BODY_POINTS[p]} {where} (at t = {t[k]:.2f} s of the move; it "
            f"gets too low at t = {t[i]:.2f} s). Choose a goal higher above the table, or go "
            f"there in two moves (up first, then across).")
    # A pad corner nears the waist axis as the fingers close (the column is round), so the
    # column is checked with the fingers closed, whatever ``finger`` the table was checked with.
    closed = body.finger_min
    if body.in_base_column(body.pose(q0.tolist(), closed)) is not None:
        return                                     # already in the base column: may leave it
    for i, q in enumerate(Q.tolist()):
        part = body.in_base_column(body.pose(q, closed))
        if part is not None:
            raise CollisionError(
                f"the move would drive the {part} into the arm's own base (the column within "
                f"{body.base_radius * 1000:.0f} mm of the waist axis, up to the shoulder, at "
                f"t = {t[i]:.2f} s of the move). Keep the gripper in front of the base: move "
                f"the shoulder forward first, or go through the home pose.")

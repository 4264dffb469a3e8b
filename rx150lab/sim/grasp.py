"""How the blocks of a ``World`` meet its arms, step by step: contacts with what the fingers
carry and with the blocks in the way, fingers that stop on a block in the jaw (pushing a free one
onto the jaw's centre line), holding it while the gripper squeezes, letting go, and where a
released block lands.

``Grasping`` is the half of ``World`` that ``SimArm`` calls from inside its physics steps
(``_contact``, ``_jaw_stop``, ``_after_substep``); ``world.py`` is the half users call. None of
this steps the clock: it sees the arms as they are in the step being taken.
"""

from __future__ import annotations

import math

import numpy as np

from .blocks import (
    Block,
    Box,
    box_of,
    boxes_overlap,
    corners,
    footprints_overlap,
    point_in_box,
    segment_hits_box,
    transform_box,
    upright,
)
from .physics import SimArm
from .registers import ADDR_OPERATING_MODE, ADDR_TORQUE, MODE_PWM

__all__ = ["Grasping", "CONTACT_TOL_M", "HOLD_TOL_M"]

#: surfaces this close (m) touch without overlapping (a block put down exactly on another)
CONTACT_TOL_M = 1e-4
#: fingers this far (m) open past a block's faces have let it go
HOLD_TOL_M = 1e-3


class Grasping:
    """The world's blocks against its arms (mixed into ``World``, which sets up ``_blocks``,
    ``_arms``, ``_held``, ``_pending``, ``_boxes`` and ``_stepping``)."""

    _blocks: dict[str, Block]
    _arms: list[SimArm]
    _held: dict[int, list[Block]]
    _pending: dict[int, tuple]
    _boxes: dict[tuple[int, str], Box]
    _stepping: int

    def _changed(self) -> None:
        """Blocks moved: every arm re-checks where it stands, cached boxes are stale."""
        self._boxes.clear()
        for arm in self._arms:
            arm._colliding = None

    # -- geometry ------------------------------------------------------------------------------
    def _gripper_frame(self, arm: SimArm) -> np.ndarray:
        """The gripper centre's frame (ee_gripper_link) in the world, as the arm is now."""
        from ..kinematics import fk

        T = fk(arm._q(), arm.model)
        return T if arm._base_identity else arm._base_pose @ T

    def _box_in(self, arm: SimArm, block: Block) -> Box:
        """A block's box in the arm's base frame (cached while the block rests)."""
        key = (id(arm), block.name)
        carried = bool(block._carrier()._holders)
        box = None if carried else self._boxes.get(key)
        if box is None:
            box = box_of(block._pose_now(), block.half)
            if not arm._base_identity:
                box = transform_box(box, np.linalg.inv(arm._base_pose).tolist())
            if not carried:
                self._boxes[key] = box
        return box

    def _carried_by(self, arm: SimArm) -> set[str]:
        """Names of the blocks this arm's fingers hold, and of the blocks stacked on them."""
        out = set()
        for b in self._blocks.values():
            if any(a is arm for a in b._carrier()._holders):
                out.add(b.name)
        return out

    def _contact(self, arm: SimArm, pose) -> tuple[str, str] | None:
        """What the arm at ``pose`` (body.BodyPose, base frame) meets among the blocks, and what
        the blocks its fingers carry meet (table, base, other blocks)."""
        if not self._blocks:
            return None
        self._stepping += 1
        try:
            return self._contact_blocks(arm, pose)
        finally:
            self._stepping -= 1

    def _contact_blocks(self, arm: SimArm, pose) -> tuple[str, str] | None:
        mine = self._carried_by(arm)
        pending = self._pending.get(id(arm))
        if pending is not None:  # the block the fingers are closing on (and pushing, if free)
            mine.add(pending[0].name)
        held = self._held[id(arm)]
        carried = carried_box = None
        # Each exact test below is skipped when the two bounding spheres (or a sphere and the
        # arm's bounding box) are apart: most physics steps see nothing near.
        if held and held[0]._holders[0] is arm:
            carried = held[0]
            cc, cr = _carried_sphere(pose, carried)
            part = f"block {carried.name}"
            if arm.table:
                cz = cc[2] if arm._base_identity else _height(arm._base_pose, cc)
                if cz - cr < -CONTACT_TOL_M:
                    carried_box = _held_box(pose, carried)
                    world_box = carried_box if arm._base_identity else transform_box(
                        carried_box, arm._base_pose.tolist())
                    if any(c[2] < -CONTACT_TOL_M for c in corners(world_box)):
                        return "table", part
            body = arm.body
            if arm.base_column and math.hypot(cc[0], cc[1]) < cr + body.base_radius and \
                    cc[2] - cr < body.base_height:
                carried_box = carried_box or _held_box(pose, carried)
                if _box_in_column(carried_box, body):
                    return "base", part
        reach = arm.body.pad_reach
        lo, hi = _reach_bounds(pose, reach)
        segments = None
        for b in self._blocks.values():
            if b.name in mine:
                continue
            box = self._box_in(arm, b)
            c, _, e = box
            r = e * _SQRT3 + CONTACT_TOL_M
            if carried is not None and \
                    _dist2(c, cc) < (r + cr) * (r + cr):
                carried_box = carried_box or _held_box(pose, carried)
                if boxes_overlap(carried_box, box, CONTACT_TOL_M):
                    return f"block {b.name}", f"block {carried.name}"
            if any(c[k] < lo[k] - r or c[k] > hi[k] + r for k in range(3)):
                continue
            if segments is None:
                segments = pose.segments()
            # the links first; the pads only when the block is within their reach
            near = _dist2(c, pose.links[3]) < (r + reach) * (r + reach)
            for part, p0, p1 in (segments if near else segments[:3]):
                if segment_hits_box(p0, p1, box, CONTACT_TOL_M):
                    return f"block {b.name}", part
        return None

    def _jaw_stop(self, arm: SimArm, f_old: float, f_new: float) -> float | None:
        """Where closing fingers (from ``f_old`` to ``f_new``, m from the centre) stop on a block
        whose centre is in the jaw, or None. A free block off the jaw's centre line is pushed
        along by the nearer finger until both touch it. Remembers what happens to the block for
        ``_after_substep``."""
        self._pending.pop(id(arm), None)
        if f_new >= f_old or not self._blocks:
            return None
        body = arm.body
        pose = body.pose(arm._q(), f_old)
        ex, ey, ez = pose.axes
        p = pose.ee
        best = None  # (block, where the fingers stop or None, push along the gripper's y)
        for b in self._blocks.values():
            c, axes, e = self._box_in(arm, b)
            d = (c[0] - p[0], c[1] - p[1], c[2] - p[2])
            cx = d[0] * ex[0] + d[1] * ex[1] + d[2] * ex[2]
            cz = d[0] * ez[0] + d[1] * ez[1] + d[2] * ez[2]
            if abs(cx) > body.fingers_back or abs(cz) > body.pad_half_height:
                continue
            cy = d[0] * ey[0] + d[1] * ey[1] + d[2] * ey[2]
            half_y = e * sum(abs(u[0] * ey[0] + u[1] * ey[1] + u[2] * ey[2]) for u in axes)
            touch = abs(cy) + half_y
            if f_old < touch - CONTACT_TOL_M or f_new >= touch or half_y < body.finger_min:
                continue  # not around the block, not reaching it yet, or too small to hold
            if b._carrier()._holders:  # in another gripper (or on a block in one): it stays
                candidate = (b, touch, 0.0)
            elif f_new <= half_y:      # both fingers on it: it is centred and held
                candidate = (b, half_y, cy)
            else:                      # the nearer finger pushes it towards the centre line
                candidate = (b, None, cy - math.copysign(f_new - half_y, cy))
            if best is None or (candidate[1] or 0.0) > (best[1] or 0.0):
                best = candidate
        if best is None:
            return None
        self._pending[id(arm)] = best
        return best[1]

    def _after_substep(self, arm: SimArm, t: float) -> None:
        """Grasps made and grips lost in the step the arm just took."""
        pending = self._pending.pop(id(arm), None)
        grip = arm.servos[-1]
        f = arm._finger()
        if pending is not None and pending[0].name in self._blocks:
            block, width, shift = pending
            if shift:
                self._push(arm, block, shift)
            if width is not None and grip._blocked and abs(f - width) <= HOLD_TOL_M:
                self._grasp(arm, block, width)
        held = self._held[id(arm)]
        if not held:
            return
        squeezing = bool(grip._mem[ADDR_TORQUE]) and grip._blocked \
            and grip._push_dir == -grip.mount_sign
        for block in list(held):
            if not squeezing or f > block._grip_width[id(arm)] + HOLD_TOL_M:
                self._let_go(block, arm, fall=True)

    def _push(self, arm: SimArm, block: Block, shift: float) -> None:
        """The closing finger moved a free block by ``shift`` towards the jaw's centre line."""
        T = block._pose_now().copy()
        T[:3, 3] -= shift * self._gripper_frame(arm)[:3, 1]
        self._place(block, T)
        self._changed()

    def _grasp(self, arm: SimArm, block: Block, width: float) -> None:
        self._stepping += 1
        try:
            pose = block._pose_now()
            if not any(a is arm for a in block._holders):
                block._holders.append(arm)
                self._held[id(arm)].append(block)
            block._grip_width[id(arm)] = width
            if block._holders[0] is arm:  # the first to hold it carries it (off its support)
                block._grip = np.linalg.inv(self._gripper_frame(arm)) @ pose
                block._support = block._on_support = None
            self._update_loads()
            self._changed()
        finally:
            self._stepping -= 1

    def _let_go(self, block: Block, arm: SimArm, fall: bool) -> None:
        self._stepping += 1
        try:
            pose = block._pose_now()
            block._holders = [a for a in block._holders if a is not arm]
            block._grip_width.pop(id(arm), None)
            self._held[id(arm)] = [b for b in self._held[id(arm)] if b is not block]
            if block._holders:  # another arm's fingers hold it: it goes with that gripper now
                block._grip = np.linalg.inv(self._gripper_frame(block._holders[0])) @ pose
            else:
                block._pose, block._grip = pose, None
                if fall:
                    self._land(block)
            self._update_loads()
            self._changed()
        finally:
            self._stepping -= 1

    def _resume_gripper(self, arm: SimArm) -> None:
        """The block between the fingers is gone: a gripper still pushing closes on."""
        g = arm.servos[-1]
        if g._blocked and g.torque_enabled:
            goal = "goal_pwm" if g._mem[ADDR_OPERATING_MODE] == MODE_PWM else "goal_position"
            g._goal_changed(goal)

    def _update_loads(self) -> None:
        for arm in self._arms:
            kg = 0.0
            for b in self._blocks.values():
                carrier = b._carrier()
                if carrier._holders and carrier._holders[0] is arm:
                    kg += b.mass_kg
            arm._held_kg = kg

    def _place(self, block: Block, pose: np.ndarray) -> None:
        if block._support is None:
            block._pose = pose
        else:
            block._on_support = np.linalg.inv(block._support._pose_now()) @ pose

    def _land(self, block: Block) -> None:
        """Drop a free block straight down onto the table or the highest block under it."""
        pose = upright(block._pose_now())
        support, z = self._landing(pose, block.half, block)
        pose[2, 3] = z
        block._pose = pose
        block._support = support
        block._on_support = None if support is None else \
            np.linalg.inv(support._pose_now()) @ pose

    def _landing(self, pose: np.ndarray, half: float, block: Block | None):
        """(support block or None, centre height) for a cube at ``pose`` dropping straight down."""
        box = box_of(pose, half)
        bottom = pose[2, 3] - half
        best, top = None, 0.0
        for b in self._blocks.values():
            if b is block or b._carrier()._holders or (block is not None and _rests_on(b, block)):
                continue
            other = box_of(b._pose_now(), b.half)
            b_top = other[0][2] + b.half
            if b_top <= bottom + CONTACT_TOL_M and b_top > top \
                    and footprints_overlap(box, other, CONTACT_TOL_M):
                best, top = b, b_top
        return best, top + half

    def _stack_order(self, blocks: list[Block]) -> list[Block]:
        return sorted(blocks, key=lambda b: b._pose_now()[2, 3])



# -- helpers -----------------------------------------------------------------------------------

def _frame(pose) -> np.ndarray:
    """The 4x4 frame of a BodyPose's gripper centre (base frame)."""
    (ax, ay, az), p = pose.axes, pose.ee
    return np.array([[ax[0], ay[0], az[0], p[0]], [ax[1], ay[1], az[1], p[1]],
                     [ax[2], ay[2], az[2], p[2]], [0.0, 0.0, 0.0, 1.0]])

_SQRT3 = math.sqrt(3.0)


def _reach_bounds(pose, pad_reach: float) -> tuple[list[float], list[float]]:
    """A box around every part of ``pose``: its link points, and the pads, which lie within
    ``pad_reach`` of fingers_link."""
    xs, ys, zs = zip(*pose.links)
    fl = pose.links[3]
    return ([min(*xs, fl[0] - pad_reach), min(*ys, fl[1] - pad_reach),
             min(*zs, fl[2] - pad_reach)],
            [max(*xs, fl[0] + pad_reach), max(*ys, fl[1] + pad_reach),
             max(*zs, fl[2] + pad_reach)])


def _held_box(pose, block: Block) -> Box:
    """The box of a block held in ``pose``'s gripper (base frame)."""
    return box_of(_frame(pose) @ block._grip, block.half)


def _carried_sphere(pose, block: Block) -> tuple[tuple[float, float, float], float]:
    """Centre (base frame) and radius of a sphere around a block held in ``pose``'s gripper."""
    (ax, ay, az), p = pose.axes, pose.ee
    gx, gy, gz = block._grip[:3, 3].tolist()
    return ((p[0] + ax[0] * gx + ay[0] * gy + az[0] * gz,
             p[1] + ax[1] * gx + ay[1] * gy + az[1] * gz,
             p[2] + ax[2] * gx + ay[2] * gy + az[2] * gz), block.half * _SQRT3)


def _height(base_pose: np.ndarray, p) -> float:
    """The world height of a base-frame point."""
    row = base_pose[2]
    return float(row[0] * p[0] + row[1] * p[1] + row[2] * p[2] + row[3])


def _dist2(a, b) -> float:
    return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2


def _rests_on(b: Block, base: Block) -> bool:
    """Whether ``b`` rests (directly or up a stack) on ``base``."""
    s = b._support
    while s is not None:
        if s is base:
            return True
        s = s._support
    return False


def _box_in_column(box: Box, body) -> bool:
    """Whether a box (in an arm's base frame) enters its base column: its corners' or centre's
    height range meets the column's and the square seen from above comes within its radius."""
    pts = corners(box)
    z_lo, z_hi = min(p[2] for p in pts), max(p[2] for p in pts)
    if z_hi <= CONTACT_TOL_M or z_lo >= body.base_height - CONTACT_TOL_M:
        return False
    r = body.base_radius - CONTACT_TOL_M
    if point_in_box((0.0, 0.0, min(max(box[0][2], 0.0), body.base_height)), box, CONTACT_TOL_M):
        return True
    # the distance from the axis to the box's footprint, in the plane: along the two box axes
    # that lie most nearly level (a box turned on its side has its own z axis level)
    (cx, cy, _), axes, e = box
    dist = 0.0
    for u in sorted(axes, key=lambda a: a[0] * a[0] + a[1] * a[1])[1:]:
        n = math.hypot(u[0], u[1])
        if n < 1e-9:
            continue
        proj = abs(-cx * u[0] - cy * u[1]) / n
        dist += max(0.0, proj - e * n) ** 2
    return math.sqrt(dist) < r


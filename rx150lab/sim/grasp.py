"""How the blocks of a ``World`` meet its arms, step by step: contacts with what the fingers
carry and with the blocks in the way, fingers that stop on a block in the jaw (pushing a free one
onto the jaw's centre line), holding it while the gripper squeezes, letting go, and where a
released block lands.

``Grasping`` is the half of ``World`` that ``SimArm`` calls from inside its physics steps
(``block_contact``, ``jaw_stop``, ``after_arm_step``, ``has_blocks``); ``world.py`` is the half
users call. None of
this steps the clock: it sees the arms as they are in the step being taken.
"""

from __future__ import annotations

import math

import numpy as np

from ..body import point_segment_distance
from .blocks import (
    Block,
    Box,
    box_gap,
    box_meets_column,
    box_of,
    boxes_overlap,
    corners,
    footprints_overlap,
    segment_hits_box,
    transform_box,
    upright,
)
from .physics import SimArm

__all__ = ["Grasping", "CONTACT_TOL_M", "HOLD_TOL_M", "MIN_PAD_OVERLAP_M"]

#: surfaces this close (m) touch without overlapping (a block put down exactly on another)
CONTACT_TOL_M = 1e-4
#: fingers this far (m) open past a block's faces have let it go
HOLD_TOL_M = 1e-3
#: the least the pads must cover of a block's side, along the fingers and across them (m),
#: for closing fingers to stop on it and hold it: a block the pads only graze slips out
MIN_PAD_OVERLAP_M = 5e-3


class Grasping:
    """The world's blocks against its arms (mixed into ``World``, which sets up ``_blocks``,
    ``_arms``, ``_held``, ``_pending``, ``_boxes`` and ``_stepping``)."""

    _blocks: dict[str, Block]
    _arms: list[SimArm]
    _held: dict[int, list[Block]]
    _pending: dict[int, tuple]
    _boxes: dict[tuple[int, str], Box]
    _stepping: int

    @property
    def has_blocks(self) -> bool:
        """Whether the world has any block (an arm's contact checks skip them all if not)."""
        return bool(self._blocks)

    def _changed(self) -> None:
        """Blocks moved: every arm re-checks where it stands, cached boxes are stale."""
        self._boxes.clear()
        for arm in self._arms:
            arm.note_position_jump()

    # -- geometry ------------------------------------------------------------------------------
    def _box_in(self, arm: SimArm, block: Block) -> Box:
        """A block's box in the arm's base frame (cached while the block rests)."""
        key = (id(arm), block.name)
        carried = block.carried_by() is not None
        box = None if carried else self._boxes.get(key)
        if box is None:
            box = box_of(block.pose_now(), block.half)
            if not arm.base_at_origin:
                box = transform_box(box, np.linalg.inv(arm.base_frame).tolist())
            if not carried:
                self._boxes[key] = box
        return box

    def _carried_by(self, arm: SimArm) -> set[str]:
        """Names of the blocks this arm's fingers hold, and of the blocks stacked on them."""
        out = set()
        for b in self._blocks.values():
            if b.held_with(arm):
                out.add(b.name)
        return out

    def block_contact(self, arm: SimArm, pose) -> tuple[str, str] | None:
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
        if held and held[0].holder is arm:
            carried = held[0]
            cc, cr = _carried_sphere(pose, carried)
            part = f"block {carried.name}"
            if arm.table:
                cz = cc[2] if arm.base_at_origin else _height(arm.base_frame, cc)
                if cz - cr < -CONTACT_TOL_M:
                    carried_box = _held_box(pose, carried)
                    world_box = carried_box if arm.base_at_origin else transform_box(
                        carried_box, arm.base_frame.tolist())
                    depth = -min(c[2] for c in corners(world_box))
                    if depth > CONTACT_TOL_M:
                        if not self._slip_up(arm, pose, carried, depth):
                            return "table", part
                        carried_box = None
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

    def block_clearance(self, arm: SimArm, pose) -> tuple[float, float] | None:
        """(clearance, extent) of the arm at ``pose`` among the blocks: a lower bound on how
        far (m) its parts are from every block, and a block it carries from the table, the
        base column and the other blocks (each block in its bounding ball, the pads in
        ``ArmBody.pad_sphere``); and how far (m) past fingers_link the carried block reaches (0
        with none). None when no bound holds: a block gripped, carried by another arm, held
        by two, or stacked on the one carried."""
        if self._pending.get(id(arm)) is not None:
            return None
        if not self._blocks:
            return math.inf, 0.0
        body = arm.body
        sh, el, wr, fl = pose.links
        pads, reach = body.pad_sphere(pose)
        pad_half = (0.5 * body.pad_length, pose.finger_m, body.pad_half_height)
        held = self._held[id(arm)]
        box = None
        if held:
            block = held[0]
            if len(held) > 1 or block.holder is not arm or any(
                    a is not arm and block.held_with(a) for a in self._arms):
                return None
            box = _held_box(pose, block)
        out, extent = math.inf, 0.0
        if box is not None:
            cc, e = box[0], box[2]
            cr = e * _SQRT3
            extent = math.sqrt(_dist2(cc, fl)) + cr
            if arm.table:
                out = min(c[2] if arm.base_at_origin else _height(arm.base_frame, c)
                          for c in corners(box))
            if arm.base_column:
                out = min(out, body.column_distance(cc) - cr)
        for b in self._blocks.values():
            if box is not None and b is held[0]:
                continue
            if b.carried_by() is not None:
                return None
            c, axes, e = self._box_in(arm, b)
            r = e * _SQRT3 + CONTACT_TOL_M
            d = min(point_segment_distance(c, sh, el), point_segment_distance(c, el, wr),
                    point_segment_distance(c, wr, fl)) - r
            near = math.sqrt(_dist2(c, pads)) - reach - r
            if near < d:   # the pads nearest: their box against the block's is tighter
                near = max(near, box_gap(pads, pose.axes, pad_half, c, axes, (e, e, e))
                           - CONTACT_TOL_M)
            d = min(d, near)
            if box is not None:
                d = min(d, box_gap(box[0], box[1], (box[2],) * 3, c, axes, (e, e, e))
                        - CONTACT_TOL_M)
            out = min(out, d)
        return max(out, 0.0), extent

    def _slip_up(self, arm: SimArm, pose, block: Block, depth: float) -> bool:
        """A held block pressed ``depth`` (m) into the table slips up between the pads (their
        grip is friction, weaker than the arm's push) while they still cover it and it is not
        pushed into the gripper's palm (at fingers_link); False if not (then the table stops
        the arm)."""
        up = (0.0, 0.0, 1.0) if arm.base_at_origin else tuple(arm.base_frame[2, :3])
        shift = [depth * sum(a[k] * up[k] for k in range(3)) for a in pose.axes]
        grip = block.grip_offset
        centre = grip[:3, 3] + np.array(shift)
        rear = centre[0] - block.half * float(np.abs(grip[0, :3]).sum())
        if rear < -arm.body.fingers_back - CONTACT_TOL_M or \
                not _covered(arm.body, centre, grip[:3, :3], block.half):
            return False
        block.slide_in_grip(shift)
        return True

    def jaw_stop(self, arm: SimArm, f_old: float, f_new: float) -> float | None:
        """Where closing fingers (from ``f_old`` to ``f_new``, m from the centre) stop on a block
        whose centre is in the jaw, or None. A free block off the jaw's centre line is pushed
        along by the nearer finger until both touch it. Remembers what happens to the block for
        ``after_arm_step``."""
        self._pending.pop(id(arm), None)
        if f_new >= f_old or not self._blocks:
            return None
        body = arm.body
        pose = body.pose(arm.joints_now(), f_old)
        ex, ey, ez = pose.axes
        p = pose.ee
        best = None  # (block, where the fingers stop or None, push along the gripper's y)
        for b in self._blocks.values():
            c, axes, e = self._box_in(arm, b)
            d = (c[0] - p[0], c[1] - p[1], c[2] - p[2])
            cx = d[0] * ex[0] + d[1] * ex[1] + d[2] * ex[2]
            cz = d[0] * ez[0] + d[1] * ez[1] + d[2] * ez[2]
            # the pads close on any part of the block's side they cover (a block taken by its
            # top, as Interbotix's demos take one, is held as well as one taken at its middle)
            half_x = e * sum(abs(u[0] * ex[0] + u[1] * ex[1] + u[2] * ex[2]) for u in axes)
            half_z = e * sum(abs(u[0] * ez[0] + u[1] * ez[1] + u[2] * ez[2]) for u in axes)
            if not _pads_cover(body, cx, cz, half_x, half_z):
                continue
            cy = d[0] * ey[0] + d[1] * ey[1] + d[2] * ey[2]
            half_y = e * sum(abs(u[0] * ey[0] + u[1] * ey[1] + u[2] * ey[2]) for u in axes)
            touch = abs(cy) + half_y
            if f_old < touch - CONTACT_TOL_M or f_new >= touch or half_y < body.finger_min:
                continue  # not around the block, not reaching it yet, or too small to hold
            if b.carried_by() is not None:  # in another gripper (or on a block in one): it stays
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

    def after_arm_step(self, arm: SimArm, t: float) -> None:
        """Grasps made and grips lost in the step the arm just took (its last call in a step)."""
        pending = self._pending.pop(id(arm), None)
        grip = arm.servos[-1]
        f = arm.finger_now()
        if pending is not None and pending[0].name in self._blocks:
            block, width, shift = pending
            if shift:
                self._push(arm, block, shift)
            if width is not None and grip.stalled and abs(f - width) <= HOLD_TOL_M:
                self._grasp(arm, block, width)
        held = self._held[id(arm)]
        if not held:
            return
        squeezing = grip.pushing() < 0  # stalled on the block, torque on, closing
        for block in list(held):
            if not squeezing or f > block.grip_width(arm) + HOLD_TOL_M:
                self._let_go(block, arm, fall=True)

    def _push(self, arm: SimArm, block: Block, shift: float) -> None:
        """The closing finger moved a free block by ``shift`` towards the jaw's centre line."""
        T = block.pose_now().copy()
        T[:3, 3] -= shift * arm.gripper_frame()[:3, 1]
        block.push_to(T)
        self._changed()

    def _grasp(self, arm: SimArm, block: Block, width: float) -> None:
        self._stepping += 1
        try:
            if block.grasped_by(arm, width):
                self._held[id(arm)].append(block)
            self._update_loads()
            self._changed()
        finally:
            self._stepping -= 1

    def _let_go(self, block: Block, arm: SimArm, fall: bool) -> None:
        self._stepping += 1
        try:
            self._held[id(arm)] = [b for b in self._held[id(arm)] if b is not block]
            if block.released_by(arm) and fall:
                self._land(block)
            self._update_loads()
            self._changed()
        finally:
            self._stepping -= 1

    def _resume_gripper(self, arm: SimArm) -> None:
        """The block between the fingers is gone: a gripper still pushing closes on."""
        arm.servos[-1].resume()

    def _update_loads(self) -> None:
        for arm in self._arms:
            kg = 0.0
            for b in self._blocks.values():
                if b.carried_by() is arm:
                    kg += b.mass_kg
            arm.carry(kg)

    def _land(self, block: Block) -> None:
        """Drop a free block straight down onto the table or the highest block under it."""
        pose = upright(block.pose_now())
        support, z = self._landing(pose, block.half, block)
        pose[2, 3] = z
        block.rest(pose, support)

    def _landing(self, pose: np.ndarray, half: float, block: Block | None):
        """(support block or None, centre height) for a cube at ``pose`` dropping straight down."""
        box = box_of(pose, half)
        bottom = pose[2, 3] - half
        best, top = None, 0.0
        for b in self._blocks.values():
            if b is block or b.carried_by() is not None or (
                    block is not None and _rests_on(b, block)):
                continue
            other = box_of(b.pose_now(), b.half)
            b_top = other[0][2] + b.half
            if b_top <= bottom + CONTACT_TOL_M and b_top > top \
                    and footprints_overlap(box, other, CONTACT_TOL_M):
                best, top = b, b_top
        return best, top + half

    def _stack_order(self, blocks: list[Block]) -> list[Block]:
        return sorted(blocks, key=lambda b: b.pose_now()[2, 3])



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


def _pads_cover(body, cx: float, cz: float, half_x: float, half_z: float) -> bool:
    """Whether the pads cover a block's side by ``MIN_PAD_OVERLAP_M`` along the fingers (x) and
    across them (z): its centre at (cx, cz) and its half-extents in the gripper's frame (m)."""
    return (abs(cx) <= body.fingers_back + half_x - MIN_PAD_OVERLAP_M and
            abs(cz) <= body.pad_half_height + half_z - MIN_PAD_OVERLAP_M)


def _covered(body, centre, rotation, half: float) -> bool:
    """``_pads_cover`` for a block at ``centre`` with axes ``rotation`` in the gripper's frame."""
    R = np.abs(np.asarray(rotation))
    return _pads_cover(body, float(centre[0]), float(centre[2]), half * float(R[0].sum()),
                       half * float(R[2].sum()))


def _held_box(pose, block: Block) -> Box:
    """The box of a block held in ``pose``'s gripper (base frame)."""
    return box_of(_frame(pose) @ block.grip_offset, block.half)


def _carried_sphere(pose, block: Block) -> tuple[tuple[float, float, float], float]:
    """Centre (base frame) and radius of a sphere around a block held in ``pose``'s gripper."""
    (ax, ay, az), p = pose.axes, pose.ee
    gx, gy, gz = block.grip_offset[:3, 3].tolist()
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
    s = b.support
    while s is not None:
        if s is base:
            return True
        s = s.support
    return False


def _box_in_column(box: Box, body) -> bool:
    """Whether a box (in an arm's base frame) enters its base column, the vertical cylinder of
    ``body.base_radius`` about the waist axis from the table to ``body.base_height``; a box
    within ``CONTACT_TOL_M`` of its surface touches it without entering."""
    return box_meets_column(box, body.base_radius - CONTACT_TOL_M, CONTACT_TOL_M,
                            body.base_height - CONTACT_TOL_M)

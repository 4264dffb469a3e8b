"""Blocks on the table: cubes with a pose, and the box geometry contacts and stacking need.

A ``Block`` is a cube of edge ``size`` (m). At rest it stands upright (one face down) on the
table or on another block; held, it moves rigidly with the gripper that holds it; blocks resting
on a held block travel with it. The geometry helpers work on boxes given as (centre, axes, half
edge): a point, a segment or another box against a box, a footprint against a footprint.

>>> import numpy as np
>>> box = ((0.0, 0.0, 0.0), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)), 0.5)
>>> segment_hits_box((-1.0, 0.0, 0.0), (1.0, 0.0, 0.0), box), segment_hits_box(
...     (-1.0, 0.6, 0.0), (1.0, 0.6, 0.0), box)
(True, False)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..body import point_segment_distance
from ..world_state import BlockSnapshot

if TYPE_CHECKING:
    from .physics import SimArm

__all__ = ["Block", "Box", "box_of", "segment_hits_box", "point_in_box", "boxes_overlap", "box_gap",
           "footprints_overlap", "box_meets_column", "upright", "corners", "BLOCK_DENSITY_KG_M3"]

#: density of a block (kg/m³), for the load it puts on the arm: a wooden cube (an estimate)
BLOCK_DENSITY_KG_M3 = 600.0

Vec = tuple[float, float, float]
#: (centre, (x, y, z axes as unit vectors), half edge), all in one frame
Box = tuple[Vec, tuple[Vec, Vec, Vec], float]


class Block:
    """A cube in the world: ``name``, ``size`` (edge, m), ``color`` and ``mass_kg``; ``pose``
    (4x4, its centre) and ``held_by`` (the arm holding it, or None) are the world's state, read
    at the simulator's present time."""

    def __init__(self, world, name: str, size: float, color: str, pose: np.ndarray):
        self._world = world
        self.name = name
        self.size = size
        self.color = color
        self.mass_kg = BLOCK_DENSITY_KG_M3 * size ** 3
        self._pose = pose                 # at rest on the table (world frame)
        self._support: Block | None = None  # the block it rests on, if any
        self._on_support: np.ndarray | None = None  # its pose relative to that block
        self._holders: list[SimArm] = []  # arms whose fingers hold it, the first carries it
        self._grip: np.ndarray | None = None  # its pose relative to the first holder's gripper
        self._grip_width: dict[int, float] = {}  # id(arm) -> finger distance that holds it

    @property
    def half(self) -> float:
        return 0.5 * self.size

    @property
    def pose(self) -> np.ndarray:
        """Where the block's centre is (4x4 in the world), now."""
        with self._world.lock:  # (a grasp half-made in another thread is never seen)
            self._world.sync()
            return self.pose_now().copy()

    @property
    def held_by(self):
        """The arm (a ``SimArm``) whose gripper carries the block, or None."""
        with self._world.lock:
            self._world.sync()
            return self._holders[0] if self._holders else None

    @property
    def holders(self) -> tuple:
        """The arms whose fingers hold it (the first carries it), as the world stands now."""
        return tuple(self._holders)

    @property
    def support(self) -> Block | None:
        """The block it rests on, or None (on the table, or held)."""
        return self._support

    def carrier(self) -> Block:
        """The bottom of the stack this block rests in (itself when on the table or held)."""
        if self._holders or self._support is None:
            return self
        return self._support.carrier()

    @property
    def holder(self) -> SimArm | None:
        """The arm whose fingers carry this block itself (its first holder), or None."""
        return self._holders[0] if self._holders else None

    def carried_by(self) -> SimArm | None:
        """The arm whose gripper carries this block (holding it, or a block it rests on)."""
        if self._holders:
            return self._holders[0]
        return None if self._support is None else self._support.carried_by()

    def held_with(self, arm: SimArm) -> bool:
        """Whether ``arm``'s fingers hold this block, or the block it rests on (up a stack)."""
        if self._holders:
            return any(a is arm for a in self._holders)
        return self._support is not None and self._support.held_with(arm)

    @property
    def grip_offset(self) -> np.ndarray | None:
        """Its pose relative to the carrying gripper's frame while held, else None."""
        return self._grip

    def slide_in_grip(self, shift) -> None:
        """Move it by ``shift`` (m, the carrying gripper's frame) between the fingers: a held
        block pressed onto the table slips up between the pads, as a real one does."""
        if self._grip is None:
            raise ValueError(f"block {self.name!r} is not held: nothing to slide it in")
        self._grip = self._grip.copy()
        self._grip[:3, 3] += np.asarray(shift, dtype=float)

    def grip_width(self, arm: SimArm) -> float:
        """The finger distance (m) at which ``arm``'s fingers hold it."""
        return self._grip_width[id(arm)]

    # -- what the world does to it (no clock step; the world holds its lock) ------------------
    def rest(self, pose: np.ndarray, support: Block | None = None) -> None:
        """At rest at ``pose`` (4x4, world), on ``support`` or (None) on the table."""
        self._pose = pose
        self._support = support
        self._on_support = None if support is None else np.linalg.inv(support.pose_now()) @ pose

    def push_to(self, pose: np.ndarray) -> None:
        """Pushed along to ``pose`` (world), still resting on what it rests on."""
        if self._support is None:
            self._pose = pose
        else:
            self._on_support = np.linalg.inv(self._support.pose_now()) @ pose

    def grasped_by(self, arm: SimArm, width: float) -> bool:
        """``arm``'s fingers close on it at ``width`` (m): the first arm to hold it carries it,
        off its support. True if ``arm`` was not holding it yet."""
        pose = self.pose_now()
        new = not any(a is arm for a in self._holders)
        if new:
            self._holders.append(arm)
        self._grip_width[id(arm)] = width
        if self._holders[0] is arm:
            self._grip = np.linalg.inv(arm.gripper_frame()) @ pose
            self._support = self._on_support = None
        return new

    def released_by(self, arm: SimArm) -> bool:
        """``arm``'s fingers let go where it is now. True if no arm holds it any more (it is
        then free, where it was, for the world to drop); else the next holder carries it."""
        pose = self.pose_now()
        self._holders = [a for a in self._holders if a is not arm]
        self._grip_width.pop(id(arm), None)
        if self._holders:
            self._grip = np.linalg.inv(self._holders[0].gripper_frame()) @ pose
            return False
        self._pose, self._grip = pose, None
        return True

    def state(self, arm_index: Callable[[SimArm], int]) -> BlockSnapshot:
        """The block as the world stands now (no clock step), a frozen ``BlockSnapshot``;
        ``arm_index`` numbers the arms."""
        holders = tuple(arm_index(a) for a in self._holders)
        support = self._support
        carrier = self.carried_by()
        return BlockSnapshot(
            self.name, self.size, self.color, self.mass_kg, self.pose_now(), holders,
            None if holders else ("table" if support is None else support.name),
            None if carrier is None else arm_index(carrier))

    def pose_now(self) -> np.ndarray:
        """The pose at the arms' present state (no clock step)."""
        if self._holders:
            return self._holders[0].gripper_frame() @ self._grip
        if self._support is not None:
            return self._support.pose_now() @ self._on_support
        return self._pose

    def __repr__(self) -> str:
        return f"<Block {self.name!r} {self.size * 1000:g} mm {self.color}>"


# -- boxes ---------------------------------------------------------------------------------------

def box_of(pose: np.ndarray, half: float) -> Box:
    """A box from a 4x4 pose (centre and axes as plain floats) and its half edge."""
    m = pose.tolist()
    return ((m[0][3], m[1][3], m[2][3]),
            ((m[0][0], m[1][0], m[2][0]), (m[0][1], m[1][1], m[2][1]),
             (m[0][2], m[1][2], m[2][2])), half)


def transform_box(box: Box, T: list) -> Box:
    """``box`` in another frame: ``T`` (rows of a 4x4, as nested lists) maps it there."""
    (cx, cy, cz), axes, e = box
    c = tuple(T[i][0] * cx + T[i][1] * cy + T[i][2] * cz + T[i][3] for i in range(3))
    ax = tuple(tuple(T[i][0] * u[0] + T[i][1] * u[1] + T[i][2] * u[2] for i in range(3))
               for u in axes)
    return c, ax, e


def corners(box: Box) -> list[Vec]:
    """The eight corners of a box."""
    c, (u, v, w), e = box
    out = []
    for a in (-e, e):
        for b in (-e, e):
            for d in (-e, e):
                out.append((c[0] + a * u[0] + b * v[0] + d * w[0],
                            c[1] + a * u[1] + b * v[1] + d * w[1],
                            c[2] + a * u[2] + b * v[2] + d * w[2]))
    return out


def point_in_box(p: Vec, box: Box, tol: float = 0.0) -> bool:
    """Whether ``p`` is inside the box shrunk by ``tol``."""
    c, axes, e = box
    e -= tol
    dx, dy, dz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    return all(abs(dx * u[0] + dy * u[1] + dz * u[2]) < e for u in axes)


def segment_hits_box(a: Vec, b: Vec, box: Box, tol: float = 0.0) -> bool:
    """Whether the segment a-b passes through the box shrunk by ``tol`` (slab clipping)."""
    c, axes, e = box
    e -= tol
    if e <= 0.0:
        return False
    ax_, ay_, az_ = a[0] - c[0], a[1] - c[1], a[2] - c[2]
    bx_, by_, bz_ = b[0] - c[0], b[1] - c[1], b[2] - c[2]
    t0, t1 = 0.0, 1.0
    for u in axes:
        pa = ax_ * u[0] + ay_ * u[1] + az_ * u[2]
        pb = bx_ * u[0] + by_ * u[1] + bz_ * u[2]
        d = pb - pa
        if -1e-15 < d < 1e-15:
            if not -e < pa < e:
                return False
            continue
        ta, tb = (-e - pa) / d, (e - pa) / d
        if ta > tb:
            ta, tb = tb, ta
        t0 = ta if ta > t0 else t0
        t1 = tb if tb < t1 else t1
        if t0 >= t1:
            return False
    return True


def boxes_overlap(p: Box, q: Box, tol: float = 0.0) -> bool:
    """Whether two boxes, each shrunk by ``tol``, overlap (separating-axis test: their 3 + 3
    face normals and the 9 cross products of their edges)."""
    (pc, pa, pe), (qc, qa, qe) = p, q
    pe, qe = pe - tol, qe - tol
    if pe <= 0.0 or qe <= 0.0:
        return False
    d = (qc[0] - pc[0], qc[1] - pc[1], qc[2] - pc[2])
    if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= 3.0 * (pe + qe) ** 2:
        return False  # farther apart than their circumscribed spheres
    axes = [*pa, *qa]
    for u in pa:
        for v in qa:
            w = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
            n = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
            if n > 1e-12:
                axes.append(w)
    for w in axes:
        ra = pe * sum(abs(w[0] * a[0] + w[1] * a[1] + w[2] * a[2]) for a in pa)
        rb = qe * sum(abs(w[0] * b[0] + w[1] * b[1] + w[2] * b[2]) for b in qa)
        if abs(d[0] * w[0] + d[1] * w[1] + d[2] * w[2]) >= ra + rb:
            return False
    return True


def box_gap(c1: Vec, axes1, half1, c2: Vec, axes2, half2) -> float:
    """A lower bound on the distance (m) between two boxes, each a centre, three unit axes and
    the half-extent along each: the widest gap between their shadows on one of the six face
    normals (0 when every shadow overlaps).

    >>> I = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    >>> round(box_gap((0.0, 0.0, 0.0), I, (1.0, 1.0, 1.0), (0.0, 0.0, 3.5), I, (1.0, 1.0, 1.0)), 6)
    1.5
    """
    d = (c2[0] - c1[0], c2[1] - c1[1], c2[2] - c1[2])
    gap = 0.0
    for w in (*axes1, *axes2):
        r1 = sum(h * abs(w[0] * a[0] + w[1] * a[1] + w[2] * a[2]) for h, a in zip(half1, axes1))
        r2 = sum(h * abs(w[0] * a[0] + w[1] * a[1] + w[2] * a[2]) for h, a in zip(half2, axes2))
        gap = max(gap, abs(d[0] * w[0] + d[1] * w[1] + d[2] * w[2]) - r1 - r2)
    return gap


def footprints_overlap(p: Box, q: Box, tol: float = 0.0) -> bool:
    """Whether two upright boxes' squares seen from above overlap, each shrunk by ``tol``."""
    (pc, pa, pe), (qc, qa, qe) = p, q
    pe, qe = pe - tol, qe - tol
    if pe <= 0.0 or qe <= 0.0:
        return False
    p2 = [(u[0], u[1]) for u in pa[:2]]
    q2 = [(u[0], u[1]) for u in qa[:2]]
    dx, dy = qc[0] - pc[0], qc[1] - pc[1]
    for ux, uy in (*p2, *q2):
        ra = pe * sum(abs(ux * vx + uy * vy) for vx, vy in p2)
        rb = qe * sum(abs(ux * vx + uy * vy) for vx, vy in q2)
        if abs(dx * ux + dy * uy) >= ra + rb:
            return False
    return True


#: the corner pairs of ``corners`` joined by an edge (their indices differ in one sign)
_EDGES = [(i, i | bit) for bit in (1, 2, 4) for i in range(8) if not i & bit]


def box_meets_column(box: Box, radius: float, z_lo: float, z_hi: float) -> bool:
    """Whether a box reaches inside the vertical cylinder of ``radius`` about the z axis between
    heights ``z_lo`` and ``z_hi`` (open: touching its surface is not inside).

    Exact: the part of the box between the two heights is a convex solid whose corners are the
    box's own corners in that range and the points where its edges cross the two heights; seen
    from above it is the convex hull of those points, and the box is inside the cylinder where
    that polygon comes nearer the axis than ``radius``.
    """
    pts = corners(box)
    if max(p[2] for p in pts) <= z_lo or min(p[2] for p in pts) >= z_hi or radius <= 0.0:
        return False
    flat = [(p[0], p[1]) for p in pts if z_lo <= p[2] <= z_hi]
    for i, j in _EDGES:
        a, b = pts[i], pts[j]
        for h in (z_lo, z_hi):
            if (a[2] - h) * (b[2] - h) < 0.0:
                t = (h - a[2]) / (b[2] - a[2])
                flat.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
    return _distance_to_hull(flat) < radius


def _distance_to_hull(points: list[tuple[float, float]]) -> float:
    """The distance from the origin to the convex hull of plane points (0 inside it)."""
    pts = sorted(set(points))
    if len(pts) == 1:
        return math.hypot(*pts[0])

    def cross(o, a, b) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    # Andrew's monotone chain: the hull counter-clockwise, collinear points dropped
    lower: list[tuple[float, float]] = []
    upper: list[tuple[float, float]] = []
    for chain, seq in ((lower, pts), (upper, reversed(pts))):
        for p in seq:
            while len(chain) >= 2 and cross(chain[-2], chain[-1], p) <= 0.0:
                chain.pop()
            chain.append(p)
    hull = lower[:-1] + upper[:-1]
    edges = list(zip(hull, hull[1:] + hull[:1], strict=True))
    origin = (0.0, 0.0)
    if len(hull) >= 3 and all(cross(a, b, origin) >= 0.0 for a, b in edges):
        return 0.0
    return min(point_segment_distance(origin, a, b) for a, b in edges)


def upright(pose: np.ndarray) -> np.ndarray:
    """The cube's pose turned to stand on the face nearest to down, keeping its heading: a cube
    put down tilted lands flat (how it tips is not simulated)."""
    R = pose[:3, :3]
    k = int(np.argmax(np.abs(R[2])))    # the cube axis closest to vertical
    i = (k + 1) % 3                      # another axis: its heading gives the yaw
    yaw = math.atan2(R[1, i], R[0, i])
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    out[:3, 3] = pose[:3, 3]
    return out

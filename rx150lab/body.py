"""Where an arm's parts are: its links, its gripper's fingers and its base column.

Two layers use it: the Arm's safety checks (``arm.safety``, above the servo bus: a move must keep
every part clear of the table and the base) and the simulator (``sim.physics``, below it: the
contacts that stop a simulated arm), so both see the same body. Everything comes from the arm's
model: its URDF chain (``kinematics.link_frames`` at the home pose gives the fixed offsets along
the gripper; ``kinematics.planar_chain`` of the model gives the pose of the gripper centre),
plus the finger positions of ``model.gripper``: each finger slides along the gripper's y axis,
its pad facing the other at the finger distance (15-37 mm) from the centre. What the URDF does
not say is an estimate, named below: how tall a finger pad is and how wide the base column is.
``arm_body(model)`` makes one ``ArmBody`` per model and keeps it.

>>> import numpy as np
>>> from rx150lab.model import RX150
>>> b = ArmBody(RX150)
>>> pose = b.pose(RX150.home, 0.02)
>>> [round(v, 6) for v in pose.fingers_link]      # fingers_link at the home pose
[0.331, 0.0, 0.25457]
>>> [round(v, 6) for v in pose.pads[0][0]]        # the left pad's inner back corner, 14.5 mm down
[0.331, 0.02, 0.24007]

A part is a point or a straight segment (links have no thickness here); a pad is a rectangle
given by its four corners.
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import chain_lengths, link_frames, planar_chain
from .model import RX150, ArmModel, check_model

__all__ = ["ArmBody", "BodyPose", "arm_body", "point_segment_distance", "FINGER_PAD_HALF_HEIGHT_M",
           "BASE_RADIUS_M"]

# The gripper's horn (radius r) pushes each finger through an arm (length L): Interbotix's
# finger distance d(θ) = r·sin θ + sqrt(L² - r²·cos² θ) (model.GripperGeometry.finger_position),
# and its inverse sin θ = (d² - L² + r²) / (2·d·r), both monotonic for |θ| <= π/2.

#: Half the height of a finger pad across the jaw, along the gripper's z axis (m): the RX150's
#: finger mesh (interbotix_xsarm_descriptions, rx150_9_gripper_finger.stl) is 29 mm tall, its
#: gripping face 29 mm by 48 mm. The fingers hold a block whose side they cover by at least
#: ``sim.grasp.MIN_PAD_OVERLAP_M`` both ways.
FINGER_PAD_HALF_HEIGHT_M = 0.0145
#: Radius of the base column around the waist axis (m), from the table up to the shoulder axis:
#: an estimate of the RX150's base and waist housing. The arm's links and fingers cannot enter it.
BASE_RADIUS_M = 0.045


class BodyPose:
    """An arm's parts at one configuration, in its base frame (m).

    ``ee`` (gripper centre) and ``axes`` (the gripper's x, y, z unit vectors), ``links`` (the
    points shoulder, elbow, wrist, fingers_link), ``plane`` (the same points as (signed radial
    distance, height) in the arm's vertical plane), ``pads`` (left, right: four corners each,
    computed when first asked for), ``finger_m`` (the finger distance).
    """

    __slots__ = ("finger_m", "ee", "axes", "links", "plane", "_pads", "_body")

    @property
    def fingers_link(self) -> tuple[float, float, float]:
        return self.links[3]

    @property
    def wrist(self) -> tuple[float, float, float]:
        return self.links[2]

    @property
    def pads(self):
        """Each finger pad's corners: back-bottom, front-bottom, front-top, back-top."""
        if self._pads is None:
            fl, (ax, ay, az) = self.links[3], self.axes
            L, h, d = self._body.pad_length, self._body.pad_half_height, self.finger_m
            Lx, Ly, Lz = L * ax[0], L * ax[1], L * ax[2]
            hx, hy, hz = h * az[0], h * az[1], h * az[2]
            pads = []
            for side in (d, -d):
                ox, oy, oz = fl[0] + side * ay[0], fl[1] + side * ay[1], fl[2] + side * ay[2]
                lo = (ox - hx, oy - hy, oz - hz)
                hi = (ox + hx, oy + hy, oz + hz)
                pads.append((lo, (lo[0] + Lx, lo[1] + Ly, lo[2] + Lz),
                             (hi[0] + Lx, hi[1] + Ly, hi[2] + Lz), hi))
            self._pads = tuple(pads)
        return self._pads

    def points(self) -> list[tuple[float, float, float]]:
        """Every point whose height matters against a plane: the link points (the segments
        between them cannot dip lower than their ends) and the pad corners."""
        pads = self.pads
        return [*self.links[1:], *pads[0], *pads[1]]

    def segments(self) -> list[tuple[str, tuple, tuple]]:
        """(part name, start, end) of the links and of each pad's edges and midline."""
        sh, el, wr, fl = self.links
        out = [("upper arm", sh, el), ("forearm", el, wr), ("gripper", wr, fl)]
        for name, (a, b, c, d) in zip(("left finger", "right finger"), self.pads):
            out += [(name, a, b), (name, d, c), (name, a, d), (name, b, c),
                    (name, _mid(a, d), _mid(b, c))]
        return out


def _mid(a, b):
    return ((a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5, (a[2] + b[2]) * 0.5)


class ArmBody:
    """The geometry of one arm model, precomputed from its URDF chain."""

    def __init__(self, model: ArmModel = RX150):
        self.model = check_model(model)
        #: the model's in-plane chain for one configuration (``kinematics.PlanarChain.plane``)
        self._plane = planar_chain(model).plane
        frames = link_frames(np.zeros(model.n_joints), model)
        names = model.link_names
        ee = frames[names.index("ee_gripper_link")][:3, 3]

        def behind_ee(link: str) -> float:
            return float(np.linalg.norm(ee - frames[names.index(link)][:3, 3]))

        #: the in-plane chain (shoulder height, elbow offsets, forearm, wrist to gripper centre)
        self.lengths = chain_lengths(model)
        #: distances (m) back from the gripper centre, along the gripper's x axis
        self.wrist_back = behind_ee("wrist_link")
        self.fingers_back = behind_ee("fingers_link")
        #: the pads reach as far in front of the gripper centre as fingers_link is behind it
        self.pad_length = 2.0 * self.fingers_back
        self.pad_half_height = FINGER_PAD_HALF_HEIGHT_M
        #: the base column: radius and height (the shoulder axis) above base_link
        self.base_radius = BASE_RADIUS_M
        self.base_height = float(frames[names.index("upper_arm_link")][2, 3])
        g = model.gripper
        self.finger_min, self.finger_max = g.finger_min, g.finger_max
        self._r, self._L = g.horn_radius, g.arm_length
        #: how far a pad corner can be from fingers_link (m)
        self.pad_reach = math.hypot(self.pad_length, self.finger_max, self.pad_half_height)
        home = self.pose(np.zeros(model.n_joints), self.finger_max)
        sh, el, wr, fl = (np.array(p) for p in home.links)
        upper, fore, grip = (float(np.linalg.norm(b - a)) for a, b in
                             ((sh, el), (el, wr), (wr, fl)))
        self._chain = (upper, fore, grip)

    def finger_m(self, horn_angle: float) -> float:
        """Finger distance from the centre (m) at a gripper horn angle (rad): the model's
        ``gripper.finger_position`` without its argument checks (it runs every physics step)."""
        r, L = self._r, self._L
        a1 = r * math.sin(horn_angle)
        c2 = r * r - a1 * a1
        return a1 + math.sqrt(max(0.0, L * L - c2))

    def horn_angle(self, finger_m: float) -> float:
        """The horn angle (rad, |θ| <= π/2) that puts the fingers at ``finger_m`` (m)."""
        r, L = self._r, self._L
        s = (finger_m * finger_m - L * L + r * r) / (2.0 * finger_m * r)
        return math.asin(max(-1.0, min(1.0, s)))

    def pose(self, q, finger_m: float) -> BodyPose:
        """The arm's parts at joint angles ``q`` (5 floats, rad) with the fingers at
        ``finger_m`` from the centre, in the base frame."""
        q1, q2, q3, q4, q5 = q
        h = self.lengths[0]
        r_el, z_el, r_wr, z_wr, r_ee, z_ee, cg, sg = self._plane(q2, q3, q4)
        c1, s1 = math.cos(q1), math.sin(q1)
        c5, s5 = math.cos(q5), math.sin(q5)
        ax = (c1 * cg, s1 * cg, -sg)
        ay = (c1 * sg * s5 - s1 * c5, s1 * sg * s5 + c1 * c5, cg * s5)
        az = (c1 * sg * c5 + s1 * s5, s1 * sg * c5 - c1 * s5, cg * c5)
        r_fl = r_ee - self.fingers_back * cg
        z_fl = z_ee + self.fingers_back * sg
        p = BodyPose()
        p._body = self
        p._pads = None
        p.finger_m = finger_m
        p.ee = (r_ee * c1, r_ee * s1, z_ee)
        p.axes = (ax, ay, az)
        p.plane = ((0.0, h), (r_el, z_el), (r_wr, z_wr), (r_fl, z_fl))
        p.links = ((0.0, 0.0, h), (r_el * c1, r_el * s1, z_el), (r_wr * c1, r_wr * s1, z_wr),
                   (r_fl * c1, r_fl * s1, z_fl))
        return p

    def clear_of_table_and_base(self, q, table: bool = True, column: bool = True) -> bool:
        """A quick test in the arm's plane: True when no part can touch the table (base_link on
        it) or the base column at ``q``, whatever the fingers do; False means look closer."""
        r_el, z_el, r_wr, z_wr, r_ee, z_ee, cg, sg = self._plane(q[1], q[2], q[3])
        fb, reach = self.fingers_back, self.pad_reach
        r_fl, z_fl = r_ee - fb * cg, z_ee + fb * sg
        if table and (z_el < 0.0 or z_wr < 0.0 or z_fl < reach):
            return False
        if column:
            R, H = self.base_radius, self.base_height
            for (ra, za), (rb, zb) in (((r_el, z_el), (r_wr, z_wr)), ((r_wr, z_wr), (r_fl, z_fl))):
                if not ((za >= H and zb >= H) or (ra >= R and rb >= R) or (ra <= -R and rb <= -R)):
                    return False
            if z_fl - reach < H and abs(r_fl) - reach < R:
                return False
        return True

    # -- the table and the base column, in the base frame ----------------------------------------
    def below_table(self, pose: BodyPose, row=None) -> str | None:
        """The first part of ``pose`` below the table top, or None. ``row`` is the third row of
        the base pose (the world height of a base-frame point), None for a base on the table."""
        links, reach = pose.links, self.pad_reach
        if row is None:
            for name, i in (("elbow", 1), ("wrist", 2), ("gripper", 3)):
                if links[i][2] < 0.0:
                    return name
            if links[3][2] > reach:  # the pads cannot reach down that far
                return None
            for name, corners in zip(_PAD_NAMES, pose.pads):
                for c in corners:
                    if c[2] < 0.0:
                        return name
            return None
        b0, b1, b2, b3 = row
        for name, i in (("elbow", 1), ("wrist", 2), ("gripper", 3)):
            p = links[i]
            if b0 * p[0] + b1 * p[1] + b2 * p[2] + b3 < 0.0:
                return name
        for name, corners in zip(_PAD_NAMES, pose.pads):
            for c in corners:
                if b0 * c[0] + b1 * c[1] + b2 * c[2] + b3 < 0.0:
                    return name
        return None

    def in_base_column(self, pose: BodyPose, tol: float = 0.0) -> str | None:
        """The part of ``pose`` inside the base column, or None. Links are checked as segments in
        the arm's plane (the column is a rectangle there), the pads by their corners."""
        R, H = self.base_radius - tol, self.base_height - tol
        plane = pose.plane
        for name, i in (("forearm", 1), ("gripper", 2)):
            a, b = plane[i], plane[i + 1]
            if (a[1] >= H and b[1] >= H) or (a[0] >= R and b[0] >= R) \
                    or (a[0] <= -R and b[0] <= -R):
                continue
            if _segment_in_rect(a, b, R, H):
                return name
        fl = plane[3]
        if fl[1] - self.pad_reach >= H or abs(fl[0]) - self.pad_reach >= R:
            return None
        for name, corners in zip(_PAD_NAMES, pose.pads):
            for c in corners:
                if 0.0 < c[2] < H and c[0] * c[0] + c[1] * c[1] < R * R:
                    return name
        return None

    def joint_reach(self, extent: float = 0.0) -> tuple[float, ...]:
        """How far (m) any part can be from each arm joint's axis, whatever the joints do, with
        the parts past fingers_link within ``max(extent, pad_reach)`` of it (a block in the
        gripper may reach further than the pads): a turn of dq about joint i moves no part
        further than ``joint_reach()[i] * |dq|``.

        >>> [round(r, 3) for r in arm_body().joint_reach()]
        [0.507, 0.507, 0.349, 0.199, 0.068]
        """
        e = max(extent, self.pad_reach)
        upper, fore, grip = self._chain
        return (upper + fore + grip + e,) * 2 + (fore + grip + e, grip + e, e)

    def joint_reach_at(self, pose: BodyPose, extent: float = 0.0) -> list[float]:
        """How far (m) the parts of ``pose`` are from each arm joint (from its axis for the
        waist), with a block carried within ``extent`` of fingers_link: a tighter
        ``joint_reach`` for the pose as it stands. (The joints past joint i change these
        distances by no more than they move the parts.)"""
        sh, el, wr, fl = pose.links
        corners = (*pose.pads[0], *pose.pads[1])
        out = [max(max(math.hypot(p[0], p[1]) for p in (el, wr, *corners)),
                   math.hypot(fl[0], fl[1]) + extent)]
        for o, parts in ((sh, (el, wr)), (el, (wr,)), (wr, ())):
            out.append(max(max(math.dist(o, p) for p in (*parts, *corners)),
                           math.dist(o, fl) + extent))
        out.append(max(self.pad_reach, extent))
        return out

    def column_distance(self, p) -> float:
        """How far (m) the base-frame point ``p`` is from the base column (0 inside it)."""
        return _point_rect_distance((math.hypot(p[0], p[1]), p[2]), self.base_radius,
                                    self.base_height)

    def pad_sphere(self, pose: BodyPose) -> tuple[tuple[float, float, float], float]:
        """(centre, radius) of a ball that holds both pads of ``pose`` (m)."""
        fl, ax = pose.links[3], pose.axes[0]
        half = 0.5 * self.pad_length
        return ((fl[0] + half * ax[0], fl[1] + half * ax[1], fl[2] + half * ax[2]),
                math.hypot(half, pose.finger_m, self.pad_half_height))

    def table_clearance(self, pose: BodyPose, row=None) -> float:
        """How far (m) the lowest part of ``pose`` is above the table top (negative: below
        it); ``row`` as for ``below_table``."""
        points = pose.points()
        if row is None:
            return min(p[2] for p in points)
        b0, b1, b2, b3 = row
        return min(b0 * p[0] + b1 * p[1] + b2 * p[2] + b3 for p in points)

    def column_clearance(self, pose: BodyPose) -> float:
        """A lower bound on how far (m) the parts ``in_base_column`` checks (forearm, gripper,
        pads) are from the base column; 0 when one may be in it. In the arm's plane the column
        is a rectangle, and distance to it is distance in space."""
        R, H = self.base_radius, self.base_height
        plane = pose.plane
        out = min(self.column_distance(c) for corners in pose.pads for c in corners)
        for i in (1, 2):
            a, b = plane[i], plane[i + 1]
            if _segment_in_rect(a, b, R, H):
                return 0.0
            out = min(out, _point_rect_distance(a, R, H), _point_rect_distance(b, R, H),
                      *(point_segment_distance(c, a, b)
                        for c in ((-R, 0.0), (R, 0.0), (-R, H), (R, H))))
        return max(out, 0.0)


_PAD_NAMES = ("left finger", "right finger")


def _point_rect_distance(p, half_width: float, height: float) -> float:
    """Distance from the 2-D point p to the rectangle |r| <= half_width, 0 <= z <= height."""
    dr = max(-half_width - p[0], 0.0, p[0] - half_width)
    dz = max(-p[1], 0.0, p[1] - height)
    return math.hypot(dr, dz)


def point_segment_distance(p, a, b) -> float:
    """Distance from the point p to the segment a-b (2-D or 3-D tuples).

    >>> point_segment_distance((0.0, 1.0), (-1.0, 0.0), (1.0, 0.0))
    1.0
    >>> point_segment_distance((3.0, 4.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    5.0
    """
    d = [bk - ak for ak, bk in zip(a, b)]
    w = [pk - ak for ak, pk in zip(a, p)]
    dd = sum(x * x for x in d)
    t = 0.0 if dd == 0.0 else max(0.0, min(1.0, sum(x * y for x, y in zip(w, d)) / dd))
    return math.sqrt(sum((wk - t * dk) ** 2 for wk, dk in zip(w, d)))


_BODIES: dict[int, ArmBody] = {}


def arm_body(model: ArmModel = RX150) -> ArmBody:
    """The ``ArmBody`` of ``model``, made on first use and kept (one per model).

    >>> arm_body() is arm_body(RX150), arm_body().base_height
    (True, 0.10457)
    """
    body = _BODIES.get(id(model))
    if body is None or body.model is not model:
        body = ArmBody(model)
        if len(_BODIES) >= 64:
            _BODIES.clear()
        _BODIES[id(model)] = body
    return body


def _segment_in_rect(a, b, half_width: float, height: float) -> bool:
    """Whether the 2-D segment a-b meets the open rectangle |r| < half_width, 0 < z < height
    (Liang-Barsky clipping)."""
    t0, t1 = 0.0, 1.0
    dr, dz = b[0] - a[0], b[1] - a[1]
    for p, q in ((-dr, a[0] + half_width), (dr, half_width - a[0]), (-dz, a[1]),
                 (dz, height - a[1])):
        if p == 0.0:
            if q <= 0.0:
                return False
        else:
            t = q / p
            if p < 0.0:
                if t > t1:
                    return False
                t0 = max(t0, t)
            else:
                if t < t0:
                    return False
                t1 = min(t1, t)
    return t0 < t1

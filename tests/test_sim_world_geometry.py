"""The box geometry the world's contacts use, against brute force: points sampled densely
inside boxes and along segments (an independent check of the separating-axis and slab tests)."""

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rx150lab.body import ArmBody
from rx150lab.kinematics import LINK_NAMES, link_frames, rotation_z, rpy_to_matrix
from rx150lab.model import RX150
from rx150lab.sim.blocks import (
    box_meets_column,
    boxes_overlap,
    footprints_overlap,
    point_in_box,
    segment_hits_box,
    upright,
)

ANGLE = st.floats(-math.pi, math.pi)
COORD = st.floats(-0.1, 0.1)
HALF = st.floats(0.01, 0.05)


def box(c, rpy, e):
    R = rpy_to_matrix(*rpy)
    return (tuple(c), tuple(tuple(R[:, k]) for k in range(3)), e)


def samples(b, n=9):
    """A grid of points filling the box."""
    (c, axes, e) = b
    g = np.linspace(-e, e, n)
    A = np.array(axes)
    pts = np.array(np.meshgrid(g, g, g)).reshape(3, -1).T
    return pts @ A + np.asarray(c)


def inside(b, pts, tol=0.0):
    c, axes, e = b
    local = (pts - np.asarray(c)) @ np.array(axes).T
    return np.all(np.abs(local) < e - tol, axis=1)


@settings(max_examples=150, deadline=None)
@given(c1=st.tuples(COORD, COORD, COORD), r1=st.tuples(ANGLE, ANGLE, ANGLE), e1=HALF,
       c2=st.tuples(COORD, COORD, COORD), r2=st.tuples(ANGLE, ANGLE, ANGLE), e2=HALF)
def test_boxes_overlap_agrees_with_sampled_points(c1, r1, e1, c2, r2, e2):
    a, b = box(c1, r1, e1), box(c2, r2, e2)
    claimed = boxes_overlap(a, b)
    assert claimed == boxes_overlap(b, a)
    shared = inside(b, samples(a)).any() or inside(a, samples(b)).any()
    if shared:  # a sampled point in both: they overlap
        assert claimed
    if not claimed:
        assert not shared
    # shrunk a little more than the grid spacing, an overlap the test missed must be thin
    if claimed and not shared:
        assert not boxes_overlap(a, b, tol=2 * max(e1, e2) / 8)


#: a held cube tilted beside an arm's base, seen from above 47.7 mm from the waist axis at its
#: nearest (sampled: 47.74 mm): outside the 45 mm column, though a test that added distances
#: along two box axes (not at right angles seen from above) called it inside
TILTED_BESIDE_THE_BASE = (
    (-0.011496628394215273, 0.08001125138992732, 0.04053379052633084),
    ((0.6674466504873614, -0.41834099387536355, 0.6160404058148904),
     (-0.7365062283207869, -0.49293134611776923, 0.4632248521606032),
     (0.1098796814606357, -0.7628954717770297, -0.6371161234376449)), 0.02)


def test_a_tilted_cube_beside_the_column_is_outside_it():
    b = TILTED_BESIDE_THE_BASE
    pts = samples(b, 61)
    slab = (pts[:, 2] > 0.0) & (pts[:, 2] < 0.10457)
    nearest = np.hypot(pts[slab, 0], pts[slab, 1]).min()
    assert 0.0477 < nearest < 0.0478
    assert not box_meets_column(b, 0.045, 0.0, 0.10457)
    assert not box_meets_column(b, 0.0477, 0.0, 0.10457)
    assert box_meets_column(b, 0.0478, 0.0, 0.10457)      # the distance is exact, not a bound
    assert not box_meets_column(b, 0.0478, 0.0, 0.0)       # nothing between heights 0 and 0


@settings(max_examples=300, deadline=None)
@given(c=st.tuples(COORD, COORD, st.floats(-0.06, 0.16)), r=st.tuples(ANGLE, ANGLE, ANGLE),
       e=HALF, radius=st.floats(0.005, 0.08), top=st.floats(0.01, 0.12))
@example(c=TILTED_BESIDE_THE_BASE[0], r=(0.0, 0.0, 0.0), e=0.02, radius=0.045, top=0.10457)
def test_box_meets_column_agrees_with_sampled_points(c, r, e, radius, top):
    b = box(c, r, e)
    n = 13
    claimed = box_meets_column(b, radius, 0.0, top)
    pts = samples(b, n)
    shared = ((pts[:, 2] > 0.0) & (pts[:, 2] < top) &
              (np.hypot(pts[:, 0], pts[:, 1]) < radius)).any()
    if shared:  # a sampled point of the box inside the column: they overlap
        assert claimed
    # the column shrunk by the grid spacing (every point of the box is nearer than that to a
    # sample): an overlap the samples missed must be thinner
    step = 2 * e / (n - 1)
    if claimed and not shared:
        assert not box_meets_column(b, radius - step, step, top - step)
    # a box wholly above, below or beside the column never meets it
    lo, hi = c[2] - e * math.sqrt(3), c[2] + e * math.sqrt(3)
    if hi <= 0.0 or lo >= top or math.hypot(c[0], c[1]) >= radius + e * math.sqrt(3):
        assert not claimed


@settings(max_examples=150, deadline=None)
@given(c=st.tuples(COORD, COORD, COORD), r=st.tuples(ANGLE, ANGLE, ANGLE), e=HALF,
       p0=st.tuples(COORD, COORD, COORD), p1=st.tuples(COORD, COORD, COORD))
def test_segment_hits_box_agrees_with_points_along_it(c, r, e, p0, p1):
    b = box(c, r, e)
    pts = np.linspace(p0, p1, 2001)
    along = inside(b, pts).any()
    hit = segment_hits_box(p0, p1, b)
    if along:
        assert hit
    if hit and not along:  # only a sliver the sampling stepped over
        assert not segment_hits_box(p0, p1, b, tol=1e-3)
    assert point_in_box(p0, b) == bool(inside(b, np.array([p0]))[0])


@settings(max_examples=100, deadline=None)
@given(x=COORD, y=COORD, yaw1=ANGLE, yaw2=ANGLE, e1=HALF, e2=HALF)
def test_footprints_are_the_overlap_of_upright_boxes_of_any_height(x, y, yaw1, yaw2, e1, e2):
    a = box((0.0, 0.0, 0.0), (0.0, 0.0, yaw1), e1)
    b = box((x, y, 5.0), (0.0, 0.0, yaw2), e2)          # far above: the footprints only
    level = box((x, y, 0.0), (0.0, 0.0, yaw2), e2)
    assert footprints_overlap(a, b) == boxes_overlap(a, level)


@given(r=st.tuples(ANGLE, ANGLE, ANGLE))
def test_a_tilted_cube_put_down_stands_on_a_face(r):
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(*r)
    T[:3, 3] = (0.1, 0.2, 0.3)
    U = upright(T)
    assert np.allclose(U[:3, 3], T[:3, 3])
    assert np.allclose(U[:3, :3] @ U[:3, :3].T, np.eye(3)) and U[2, 2] == 1.0
    yaw = math.atan2(U[1, 0], U[0, 0])
    assert np.allclose(U[:3, :3], rotation_z(yaw))


@settings(max_examples=300, deadline=None)
@given(q=st.tuples(*(st.floats(lo, hi) for lo, hi in zip(RX150.lower, RX150.upper))),
       finger=st.floats(RX150.gripper.finger_min, RX150.gripper.finger_max))
def test_the_quick_plane_test_never_misses_a_contact(q, finger):
    body = ArmBody()
    pose = body.pose(list(q), finger)
    touching = body.below_table(pose) is not None or body.in_base_column(pose) is not None
    if body.clear_of_table_and_base(list(q)):
        assert not touching
    # and the points the table test uses are the URDF chain's (links) and the pads' corners
    frames = link_frames(np.array(q))
    for name, p in (("elbow", pose.links[1]), ("wrist", pose.links[2])):
        link = {"elbow": "forearm_link", "wrist": "wrist_link"}[name]
        assert np.allclose(p, frames[LINK_NAMES.index(link)][:3, 3], atol=1e-12)

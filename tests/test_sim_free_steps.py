"""Long physics steps where nothing is near: a simulated arm with ideal servos (as the task
checks run) steps up to ``FREE_STEP_S`` at a time, without contact checks, for as long as no
part can reach an obstacle, and 5 ms at a time, checking every step, otherwise. That rests on
three bounds, each checked here against the exact geometry it stands for:

- ``Motion.travel``: how far a profile takes a joint (its path length, turns counted);
- ``ArmBody.joint_reach`` / ``joint_reach_at``: how far a joint's turn can move any part;
- the clearances (``table_clearance``, ``column_clearance``, ``World.block_clearance``): never
  more than the room there is, so a pose they call clear touches nothing.

And then what the long steps change for a user: nothing but the cost. No long step ends in a
contact, a move into the table stops where 5 ms steps stop it, and a free move takes far fewer
steps.
"""

from __future__ import annotations

import numpy as np
import pytest
from _world_rig import DOWN, Rig, grasp_height
from hypothesis import assume, example, given
from hypothesis import strategies as st

from rx150lab.body import arm_body
from rx150lab.dynamixel.errors import ServoHardwareError
from rx150lab.model import RX150
from rx150lab.servo_profile import plan_move
from rx150lab.sim import ManualClock, World, WorldError, physics

BODY = arm_body(RX150)
LO, HI = np.array(RX150.lower), np.array(RX150.upper)


def _q(u) -> np.ndarray:
    return LO + (np.array(u) + 1) / 2 * (HI - LO)


def _parts(q, finger_m=0.03) -> np.ndarray:
    """Every point of the arm's body at ``q``: the link points and the pad corners."""
    pose = BODY.pose(q, finger_m)
    return np.array([*pose.links, *pose.pads[0], *pose.pads[1]])


@given(st.floats(-50, 50), st.floats(-30, 30), st.floats(-80, 80), st.floats(1, 40),
       st.floats(1, 100), st.floats(0, 3), st.floats(0, 3))
@example(0.0, 10.0, -1.0, 10.0, 10.0, 0.0, 5.0)   # brakes, turns back
def test_travel_is_the_path_length_of_the_profile(p0, v0, p1, v_max, a_max, t0, dt):
    m = plan_move(p0, v0, p1, v_max=v_max, a_max=a_max)
    ts = np.linspace(t0, t0 + dt, 4001)
    p = np.array([m.sample(t)[0] for t in ts])
    sampled = float(np.abs(np.diff(p)).sum())
    got = m.travel(t0, t0 + dt)
    assert got >= sampled - 1e-9                   # a bound: never less than the path
    assert got == pytest.approx(sampled, rel=1e-3, abs=1e-3 * (v_max * dt + 1e-3))


units = st.lists(st.floats(-1, 1), min_size=5, max_size=5)


@given(units, st.lists(st.floats(-0.2, 0.2), min_size=5, max_size=5), st.floats(0.015, 0.037))
def test_no_part_moves_further_than_the_joint_reach_allows(u, dq, finger_m):
    q0, dq = _q(u), np.array(dq)
    pose = BODY.pose(q0, finger_m)
    here, reach = BODY.joint_reach_at(pose), BODY.joint_reach()
    loose = float(np.dot(np.abs(dq), reach))    # the bound whatever the pose
    # the tight bound: each joint's distance now, grown by what the joints past it move
    tight = sum(abs(dq[k]) * (here[k] + sum(abs(dq[j]) * reach[j] for j in range(k + 1, 5)))
                for k in range(5))
    assert all(h <= r + 1e-12 for h, r in zip(here, reach))
    base = _parts(q0, finger_m)
    for s in np.linspace(0.0, 1.0, 11)[1:]:   # along the straight path in joint space
        moved = np.linalg.norm(_parts(q0 + s * dq, finger_m) - base, axis=1).max()
        assert moved <= min(tight, loose) + 1e-12


@given(units, st.floats(0.015, 0.037))
def test_a_pose_the_clearances_call_clear_touches_neither_table_nor_base(u, finger_m):
    pose = BODY.pose(_q(u), finger_m)
    assert (BODY.table_clearance(pose) > 0) == (BODY.below_table(pose) is None)
    assert BODY.table_clearance(pose) == pytest.approx(min(p[2] for p in pose.points()))
    if BODY.column_clearance(pose) > 0:
        assert BODY.in_base_column(pose) is None


@given(units, st.floats(0.12, 0.32), st.floats(-0.2, 0.2), st.floats(-1.5, 1.5),
       st.floats(0.02, 0.05))
def test_a_pose_the_block_clearance_calls_clear_touches_no_block(u, bx, by, yaw, size):
    world = World(clock=ManualClock(), ideal_servos=True)
    arm = world.arms[0]
    try:
        world.add_block("b", (bx, by), size=size, yaw=yaw)
    except WorldError:   # (on the arm as it stands)
        assume(False)
    pose = BODY.pose(_q(u), 0.03)
    clear, extent = world.block_clearance(arm, pose)
    assert extent == 0.0 and clear >= 0.0
    if clear > 0:
        assert world.block_contact(arm, pose) is None


def _spy(monkeypatch, steps: list, free_ends_clear: list):
    """Record every step that moved the arm (its length, and whether it was a long one), and
    whether a long one ended with the arm touching anything."""
    original = physics.SimArm._substep

    def spy(self, a, b, contacts=True):
        q = self.joints_now()
        original(self, a, b, contacts)
        if self.joints_now() != q:
            steps.append((b - a, contacts))
            if not contacts:
                free_ends_clear.append(self.contact() is None)

    monkeypatch.setattr(physics.SimArm, "_substep", spy)


def _push_into(free: bool, monkeypatch, block: bool):
    """The gripper, closed, driven down 3 cm into the table or onto a block's top: (joints
    where it stopped, its contact events, the steps it took)."""
    steps, clear = [], []
    with monkeypatch.context() as m:
        if not free:
            m.setattr(physics.SimArm, "_free_until", lambda self, t, now: t)
        world = World(clock=ManualClock(), ideal_servos=True)
        if block:
            world.add_block("red", (0.22, 0.0), size=0.04)
        _spy(m, steps, clear)
        rig = Rig(world, step=0.1, moving_time=2.0, accel_time=0.5)
        rig.close()
        rig.goto((0.22, 0.0, 0.15))
        with pytest.raises(ServoHardwareError, match="Overload"):  # it pushes on it
            rig.goto((0.22, 0.0, -0.03), pitch=DOWN)
        arm = world.arms[0]
        q = np.array(arm.joints_now())
        contacts = [e for e in arm.events if e["kind"] == "contact"]
    assert all(clear)
    return q, contacts, steps


@pytest.mark.parametrize("block", [False, True], ids=["table", "block"])
def test_a_move_into_an_obstacle_stops_where_small_steps_stop_it(monkeypatch, block):
    q_free, hits_free, steps_free = _push_into(True, monkeypatch, block)
    q_fine, hits_fine, steps_fine = _push_into(False, monkeypatch, block)
    assert hits_free and hits_fine
    assert hits_free[0]["obstacle"] == hits_fine[0]["obstacle"] == \
        ("block red" if block else "table")
    assert hits_free[0]["part"] == hits_fine[0]["part"]
    assert abs(hits_free[0]["t"] - hits_fine[0]["t"]) <= physics.SUBSTEP_S + 1e-9
    assert np.abs(q_free - q_fine).max() < 0.01      # one 5 ms step of this move, at most
    assert all(c for _, c in steps_fine)             # (none long without them)
    assert any(not c and h > 3 * physics.SUBSTEP_S for h, c in steps_free)
    assert len(steps_free) < 0.8 * len(steps_fine)


def test_a_pick_and_place_takes_long_steps_only_where_nothing_is_near(monkeypatch):
    world = World(clock=ManualClock(), ideal_servos=True)
    world.add_block("red", (0.22, 0.0), size=0.04)
    steps, clear = [], []
    _spy(monkeypatch, steps, clear)
    rig = Rig(world, step=0.1)
    z = grasp_height(0.04)
    rig.pick((0.22, 0.0, z))
    assert world.observe()["blocks"]["red"]["held_by"] == 0
    rig.place((0.15, 0.15, z))
    seen = world.observe()
    assert seen["blocks"]["red"]["held_by"] is None
    assert np.allclose(seen["blocks"]["red"]["position"][:2], (0.15, 0.15), atol=3e-3)
    assert seen["table_contacts"] == 0
    assert clear and all(clear)           # long steps were taken, and none ended touching
    assert any(c for _, c in steps)       # and 5 ms ones near the block and the table


def test_reads_a_nanosecond_apart_cost_no_step(monkeypatch):
    """The grader's clock, held for one request, ticks 1 ns a reading: reads that close
    together while the arm moves take no physics step of their own, and the move ends where it
    would have."""
    calls = []
    original = physics.SimArm._substep

    def counted(self, a, b, contacts=True):
        calls.append(b - a)
        original(self, a, b, contacts)

    monkeypatch.setattr(physics.SimArm, "_substep", counted)

    def run(reads_between: int):
        calls.clear()
        world = World(clock=ManualClock(), ideal_servos=True)
        rig = Rig(world, step=0.01)
        rig.bus.write_positions(rig.joints, [0.6, -0.3, 0.4, 0.2, 0.5])
        seen = []
        for _ in range(60):
            world.clock.advance(0.01)
            for _ in range(reads_between):
                world.clock.advance(1e-9)
                seen.append(rig.bus.read_positions(rig.joints))
        return np.array(rig.bus.read_positions(rig.joints)), len(calls), seen

    q_plain, n_plain, _ = run(0)
    q_ns, n_ns, seen = run(5)
    assert n_ns <= n_plain + 2            # 300 reads, and no step of their own
    assert np.abs(q_ns - q_plain).max() < 1e-6
    assert np.ptp(np.array(seen)[:, 0]) > 0.3   # (the arm did move while it was read)

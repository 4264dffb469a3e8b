"""The typed state seam: ``SimArm.state()`` and ``World.snapshot()`` are frozen dataclasses of
``rx150lab.world_state``; ``World.observe()`` is their plain-data form."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import dynamixel_sdk as sdk
import numpy as np
import pytest

from rx150lab.dynamixel import open_port
from rx150lab.model import RX150
from rx150lab.sim import ManualClock, SimBus, World, simulated_rx150
from rx150lab.world_state import ArmSnapshot, BlockSnapshot, WorldSnapshot

PH = sdk.PacketHandler(2.0)


def _moved_world() -> World:
    """Two arms, a stack of two blocks, the first arm's elbow moved over the bus."""
    world = World(clock=ManualClock())
    world.add_arm(base_pose=[[1, 0, 0, 0.6], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
                  bus=SimBus(world.clock))
    world.add_block("red", (0.2, 0.1))
    world.add_block("blue", (0.2, 0.1), color="blue")
    port = open_port("sim", bus=world.bus)
    PH.write1ByteTxRx(port, 3, 64, 1)
    PH.write4ByteTxRx(port, 3, 116, 2300)
    world.clock.advance(3.0)
    return world


def test_an_arm_state_is_a_frozen_snapshot_of_what_its_servos_say():
    bus = simulated_rx150(clock=ManualClock())
    arm = bus.arms[0]
    port = open_port("sim", bus=bus)
    PH.write1ByteTxRx(port, 1, 64, 1)
    PH.write4ByteTxRx(port, 1, 116, 2548)
    bus.clock.advance(5.0)
    state = arm.state()
    assert isinstance(state, ArmSnapshot)
    # against the bus: the waist's Present Position, its torque and error registers
    ticks, _, _ = PH.read4ByteTxRx(port, 1, 132)
    assert state.joint_positions[0] == pytest.approx((ticks - 2048) * np.pi / 2048, abs=1e-3)
    assert state.torque == {n: n == "waist" for n in RX150.all_servo_names}
    assert state.hardware_error_status == dict.fromkeys(RX150.all_servo_names, 0)
    assert state.ids == RX150.servo_ids and state.model is RX150
    assert np.allclose(state.joint_positions, arm.joint_positions())
    assert state.finger_position_m == arm.finger_position_m
    assert state.time == 5.0 and state.index is None and state.holding == ()
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.finger_position_m = 0.0
    with pytest.raises(ValueError):
        state.base_pose[0, 3] = 1.0  # read-only, and not the arm's own array
    assert np.array_equal(arm.base_pose, np.eye(4))


def test_state_without_a_step_keeps_the_instant():
    bus = simulated_rx150(clock=ManualClock())
    arm = bus.arms[0]
    arm.state()
    bus.clock.advance(2.0)
    assert arm.state(step=False).time == 0.0
    assert arm.state().time == 2.0


def test_the_world_snapshot_is_typed_and_observe_is_its_plain_form():
    world = _moved_world()
    snap = world.snapshot()
    assert isinstance(snap, WorldSnapshot)
    assert all(isinstance(a, ArmSnapshot) for a in snap.arms)
    assert all(isinstance(b, BlockSnapshot) for b in snap.blocks)
    assert [a.index for a in snap.arms] == [0, 1] and [a.bus for a in snap.arms] == [0, 1]
    assert snap.block("blue").resting_on == "red" and snap.block("red").resting_on == "table"
    assert np.allclose(snap.block("red").pose, world.block_pose("red"))
    assert np.allclose(snap.arms[0].joint_positions, world.arms[0].joint_positions())
    obs = world.observe()
    assert obs == snap.plain()  # the same instant (a manual clock): the same facts
    assert json.loads(json.dumps(obs)) == obs
    assert set(obs) == {"time", "table_z", "blocks", "arms", "table_contacts", "overloads"}
    assert list(obs["arms"][0]) == ["index", "ids", "bus", "base_pose", "joint_positions",
                                    "gripper_position_rad", "finger_position_m", "torque",
                                    "hardware_error_status", "holding", "contacts",
                                    "hardware_errors", "dropped_events"]
    assert list(obs["blocks"]["red"]) == ["size", "color", "mass_kg", "position", "pose",
                                          "held_by", "holders", "resting_on", "carried_by"]
    with pytest.raises(KeyError, match="the blocks are 'red', 'blue'"):
        snap.block("green")


def test_a_snapshot_shares_nothing_with_the_simulator():
    world = World(clock=ManualClock())
    arm = world.arms[0]
    arm.table = True
    # an event on record: the elbow driven into the table
    port = open_port("sim", bus=world.bus)
    for servo_id, goal in ((2, 3000), (3, 1000)):
        PH.write1ByteTxRx(port, servo_id, 64, 1)
        PH.write4ByteTxRx(port, servo_id, 116, goal)
    world.clock.advance(3.0)
    snap = world.snapshot()
    assert snap.arms[0].contacts, "the move should have met the table"
    snap.arms[0].contacts[0]["servo_ids"].append(99)
    snap.plain()["arms"][0]["contacts"][0]["joints"].append("nose")
    again = world.snapshot().arms[0].contacts[0]
    assert 99 not in again["servo_ids"] and "nose" not in again["joints"]
    assert world.snapshot().table_contacts == len([e for e in arm.events
                                                   if e["kind"] == "contact"
                                                   and e["obstacle"] == "table"])


def test_the_physics_step_builds_no_snapshot(monkeypatch):
    from rx150lab.sim import physics

    made = []
    real = physics.ArmSnapshot

    def counting(*args, **kwargs):
        made.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(physics, "ArmSnapshot", counting)
    world = _moved_world()
    port = open_port("sim", bus=world.bus)
    for _ in range(200):
        PH.read4ByteTxRx(port, 3, 132)
        world.clock.advance(0.001)
    assert made == []
    world.arms[0].state()
    assert made == [1]


def test_the_state_types_import_without_the_simulator():
    code = ("import sys\n"
            "import rx150lab.world_state, rx150lab.viewer.source\n"
            "print(sorted(m for m in sys.modules if m.startswith('rx150lab.sim')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def test_a_servo_tells_whoever_gave_it_a_callback():
    from rx150lab.sim import OVERLOAD_TIME_S, SimServo

    clock = ManualClock()
    servo = SimServo("XM430-W350", 1, clock)
    faults, jumps = [], []
    servo.on_fault = lambda s, bit, t: faults.append((s, bit, t))
    servo.on_position_jump = lambda: jumps.append(servo.joint_position_rad)
    servo.write(64, b"\x01")
    servo.external_torque_nm = 2 * servo.table.stall_torque_nm   # past stall: Overload
    clock.advance(OVERLOAD_TIME_S + 0.1)
    assert servo.hardware_error_status == 0x20
    assert faults == [(servo, 0x20, pytest.approx(OVERLOAD_TIME_S, abs=0.11))]
    servo.write(64, b"\x00")
    servo.move_by_hand(0.5)
    assert jumps == [pytest.approx(0.5)]


def test_an_arms_servos_are_stepped_by_the_arm_alone():
    bus = simulated_rx150(clock=ManualClock())
    arm = bus.arms[0]
    elbow = arm.servo("elbow")
    assert elbow.arm is arm and elbow.on_fault == arm.note_fault
    with pytest.raises(ValueError, match="already belongs to an arm"):
        elbow.join(arm, arm.update, 0.0)
    with pytest.raises(ValueError, match="runs on its arm's clock"):
        elbow.use_clock(ManualClock())
    bus.clock.advance(1.0)
    assert arm.state(step=False).time == 0.0
    elbow.register("present_position")   # one servo read: its arm steps all six together
    assert arm.state(step=False).time == 1.0

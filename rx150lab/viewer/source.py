"""What the viewer draws, read from whatever the user has: the seam between the viewer and the arm.

Each frame the viewer reads a ``Snapshot``: every arm (its model, base pose, joint angles and
finger position), every block (name, cube edge, colour, pose, and which arm carries it) and the
time on the source's clock. ``as_source(obj)`` turns what a user passes to ``Viewer(...)`` into
something with ``read() -> Snapshot``. It accepts, by duck type (nothing here imports the
simulator or the Arm, so either can move without breaking this):

- an ``Arm`` on the simulator (``arm.world`` is its ``World``): the world as below, the Arm's own
  arm first;
- an ``InterbotixManipulatorXS``: its ``bot.arm``, as above;
- an ``Arm`` on a real port (``arm.world`` is None): read through its own API,
  ``get_joint_positions()`` and ``gripper.finger_position``, a bus transaction each;
- a ``World`` (``.snapshot()``, ``.arms``, ``.blocks``): every arm and block, from one
  ``world.snapshot()`` a frame (``rx150lab.world_state``'s frozen dataclasses, read as they
  are: no plain-data round trip): one instant of the simulator, read under the world's lock, so a
  block the fingers carry is drawn where the world has it, between the fingers drawn in the same
  frame (reading the world puts no packet on any bus and never moves its clock);
- a simulated arm (``.state()``, an ``ArmSnapshot``): its world, if it has one, else the arm
  alone; or a simulated bus (``.arms``);
- a joint vector (5 angles, rad): a static arm at those angles, at the origin.

>>> snap = as_source([0.0, 0.0, 0.0, 0.0, 0.0]).read()
>>> len(snap.arms), snap.arms[0].q.tolist(), round(snap.arms[0].finger, 6), snap.time
(1, [0.0, 0.0, 0.0, 0.0, 0.0], 0.019494, None)
>>> as_source("arm")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
TypeError: Viewer(...) draws an Arm, a World, a simulated arm or bus, or 5 joint angles ...
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..model import RX150, ArmModel

__all__ = ["ArmState", "BlockState", "Snapshot", "Source", "as_source", "StaticArm"]


@dataclass(frozen=True)
class ArmState:
    """One arm at one instant: model, base pose in the world (4x4), joints (rad), finger (m)."""

    model: ArmModel
    base_pose: np.ndarray
    q: np.ndarray
    finger: float


@dataclass(frozen=True)
class BlockState:
    """A cube on the table: name, edge (m), colour (a CSS name or '#rrggbb'), pose of its centre
    (4x4, world), and ``carried_by``: the index in ``Snapshot.arms`` of the arm whose gripper
    carries it (held, or resting on a held block), or None."""

    name: str
    size: float
    color: str
    pose: np.ndarray
    carried_by: int | None = None


@dataclass(frozen=True)
class Snapshot:
    """Everything drawn in one frame; ``time`` is the source's clock (s): the simulator's time
    for a simulated world (at any speed), None where there is no such clock (a real arm, a
    static one: the viewer then uses the wall clock)."""

    arms: tuple[ArmState, ...]
    blocks: tuple[BlockState, ...] = ()
    time: float | None = None


@dataclass
class Source:
    """Reads a Snapshot. ``movable`` is the object ``joint_sliders`` moves (an Arm), or None."""

    read: Callable[[], Snapshot]
    description: str
    movable: object | None = None


def _pose(value, what: str) -> np.ndarray:
    T = np.eye(4) if value is None else np.asarray(value, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{what} must be a finite 4x4 transform; got shape {T.shape}")
    return T


def _joints(value, model: ArmModel, what: str) -> np.ndarray:
    q = np.asarray(value, dtype=float).reshape(-1)
    if q.shape != (model.n_joints,):
        raise ValueError(f"{what} must be {model.n_joints} joint angles (rad); got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{what} must be finite; got {q.tolist()}")
    return q


def _finger_of(gripper) -> float:
    value = gripper.finger_position
    return float(value() if callable(value) else value)


def _clamp_finger(model: ArmModel, finger: float) -> float:
    g = model.gripper
    if not math.isfinite(finger):
        return g.finger_min
    return min(max(finger, g.finger_min), g.finger_max)


class StaticArm:
    """An arm that is not a robot: a model at fixed joint angles (what ``Viewer(q)`` draws).

    ``set_joint_positions`` just moves it, within the model's limits, so joint sliders work on
    it too (lab 01 explores forward kinematics with no arm at all).

    >>> arm = StaticArm(RX150.sleep)
    >>> arm.set_joint_positions(RX150.home), arm.get_joint_positions().tolist()
    (True, [0.0, 0.0, 0.0, 0.0, 0.0])
    """

    world = None

    def __init__(self, q=None, model: ArmModel = RX150, base_pose=None,
                 finger: float | None = None):
        self.model = model
        self.base_pose = _pose(base_pose, "base_pose")
        self._q = _joints(model.home if q is None else q, model, "the joint angles")
        self._finger = model.gripper.finger_position(0.0) if finger is None else float(finger)

    def get_joint_positions(self) -> np.ndarray:
        return self._q.copy()

    def set_joint_positions(self, q, moving_time: float | None = None, accel_time=None,
                            blocking: bool = True) -> bool:
        q = _joints(q, self.model, "the joint angles")
        if not np.all(self.model.within_limits(q)):
            return False
        self._q = q
        return True

    @property
    def finger_position(self) -> float:
        return self._finger


def _arm_state_from_arm(arm) -> ArmState:
    """An arm read through its API (a real arm: a bus transaction for the joints, one for the
    gripper); ``base_pose`` None is the origin, as the Arm takes it."""
    model = arm.model
    q = _joints(arm.get_joint_positions(), model, "arm.get_joint_positions()")
    if hasattr(arm, "gripper"):
        finger = _finger_of(arm.gripper)
    else:
        finger = float(getattr(arm, "finger_position", model.gripper.finger_min))
    return ArmState(model, _pose(arm.base_pose, "arm.base_pose"), q,
                    _clamp_finger(model, finger))


def _world_reader(world, first: int | None = None) -> Callable[[], Snapshot]:
    """Every arm and block of ``world`` from one ``world.snapshot()`` (a
    ``rx150lab.world_state.WorldSnapshot``: one instant, taken under the world's lock); arm
    ``first`` (an index in ``world.arms``) is drawn as arm 0."""

    def read() -> Snapshot:
        snap = world.snapshot()
        order = list(range(len(snap.arms)))
        if first is not None:
            order.remove(first)
            order.insert(0, first)
        where = {w: i for i, w in enumerate(order)}
        arms = tuple(ArmState(a.model, a.base_pose, np.array(a.joint_positions),
                              _clamp_finger(a.model, a.finger_position_m))
                     for a in (snap.arms[w] for w in order))
        blocks = tuple(BlockState(b.name, b.size, b.color, b.pose, where.get(b.carried_by))
                       for b in snap.blocks)
        return Snapshot(arms, blocks, snap.time)

    return read


def _own_index(arm, world) -> int | None:
    """The index in ``world.arms`` of the simulated arm an Arm drives: the one on the Arm's
    simulated bus answering at the Arm's servo IDs."""
    sim_bus = getattr(getattr(getattr(arm, "bus", None), "port", None), "bus", None)
    ids = getattr(arm, "ids", None)
    for i, s in enumerate(world.arms):
        if sim_bus is not None and getattr(s, "bus", None) is sim_bus and s.ids == ids:
            return i
    return None


def _arm_and_world_reader(arm, world) -> Callable[[], Snapshot]:
    own = _own_index(arm, world)
    if own is not None:
        return _world_reader(world, first=own)
    # not one of its world's arms (an Arm on a port of its own, given a world by hand): the Arm
    # through its API, then the world; never both under one lock (the Arm's bus lock is taken
    # before the world's by every packet, so the other order could deadlock)
    read_world = _world_reader(world)

    def read() -> Snapshot:
        mine = _arm_state_from_arm(arm)
        snap = read_world()
        blocks = tuple(BlockState(b.name, b.size, b.color, b.pose,
                                  None if b.carried_by is None else b.carried_by + 1)
                       for b in snap.blocks)
        return Snapshot((mine, *snap.arms), blocks, snap.time)

    return read


def _sim_reader(sims: list) -> Callable[[], Snapshot]:
    """Simulated arms that are in no world, read under their bus's lock (the one it takes for
    every packet), so a frame never sees a bus half-way through a packet."""
    bus = getattr(sims[0], "bus", None)
    lock = getattr(bus, "lock", None)

    def read() -> Snapshot:
        with lock if lock is not None else contextlib.nullcontext():
            states = [s.state() for s in sims]
            now = float(sims[0].clock.now())
        arms = tuple(ArmState(st.model, st.base_pose, np.array(st.joint_positions),
                              _clamp_finger(st.model, st.finger_position_m)) for st in states)
        return Snapshot(arms, (), now)

    return read


def _is_arm(obj) -> bool:
    return hasattr(obj, "get_joint_positions") and hasattr(obj, "model")


def _is_world(obj) -> bool:
    return all(hasattr(obj, a) for a in ("snapshot", "arms", "blocks"))


def _is_sim_arm(obj) -> bool:
    return hasattr(obj, "state") and hasattr(obj, "finger_position_m")


def as_source(obj) -> Source:
    """What ``Viewer(obj)`` reads each frame (see the module docstring for what ``obj`` may be)."""
    if isinstance(obj, Source):
        return obj
    if not _is_arm(obj) and _is_arm(getattr(obj, "arm", None)):
        obj = obj.arm  # Interbotix's robot object: InterbotixManipulatorXS(...).arm
    if _is_arm(obj):
        world = getattr(obj, "world", None)
        name = obj.model.name
        if world is None:
            return Source(lambda: Snapshot((_arm_state_from_arm(obj),)), f"{name} arm",
                          movable=obj)
        return Source(_arm_and_world_reader(obj, world), f"{name} arm in its world",
                      movable=obj)
    if _is_world(obj):
        return Source(_world_reader(obj), "world")
    if _is_sim_arm(obj):
        world = getattr(obj, "world", None)
        index = next((i for i, a in enumerate(getattr(world, "arms", ())) if a is obj), None)
        if index is not None:
            return Source(_world_reader(world, first=index), "simulated arm in its world")
        return Source(_sim_reader([obj]), "simulated arm")
    if hasattr(obj, "arms") and not isinstance(obj, (str, bytes)):
        sims = list(obj.arms)
        if not sims:
            raise ValueError("this simulated bus has no arm on it; add one with "
                             "simulated_rx150(bus=...) first")
        for i, s in enumerate(sims):
            if not _is_sim_arm(s):
                raise TypeError(f"arms[{i}] is a {type(s).__name__}, not a simulated arm")
        return Source(_sim_reader(sims), "simulated bus")
    if isinstance(obj, (list, tuple, np.ndarray)) and not isinstance(obj, (str, bytes)):
        arm = StaticArm(obj)
        return Source(lambda: Snapshot((_arm_state_from_arm(arm),)), "static arm", movable=arm)
    raise TypeError(
        f"Viewer(...) draws an Arm, a World, a simulated arm or bus, or 5 joint angles (rad); got "
        f"{type(obj).__name__}. Pass rx150lab.Arm() or, to draw a pose, e.g. RX150.sleep.")

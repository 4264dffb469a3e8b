"""Pick and place a cube from above, step by step, with the Arm: what ``rx150lab demo`` runs,
and a reference for lab 04.

The gripper points straight down (pitch π/2) and turns (roll) so that its fingers close on two
faces of the cube; it approaches from ``approach`` m above, goes down until the cube sits between
the finger pads (low enough to hold it, high enough that the pads stay above the table), closes
in PWM mode (the fingers stop on the cube and keep squeezing), lifts, moves above the target,
goes down to the same height (plus ``drop``), opens and lifts again. Every move goes through the
Arm's safety checks; if one is refused, the task stops there and says which step.

>>> from rx150lab import Arm
>>> arm = Arm(speed="max")
>>> _ = arm.world.add_block("red", position=(0.22, 0.08), size=0.04)
>>> result = pick_and_place(arm, arm.world.block_pose("red")[:3, 3], (0.20, -0.12),
...                         size=0.04, say=lambda s: None,
...                         measure=lambda: arm.world.block_pose("red"))
>>> result.ok, bool(result.error_m < 0.005)
(True, True)
>>> arm.close()
"""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field

import numpy as np

from .. import arguments
from ..model import RX150, ArmModel
from .errors import MoveRefused
from .safety import TABLE_MARGIN, arm_body

__all__ = ["pick_and_place", "PickPlaceResult", "grasp_height", "finger_roll"]

#: fingers closed this much (m) past a face of the cube mean they missed it
_MISSED_M = 0.003


@dataclass
class PickPlaceResult:
    """What ``pick_and_place`` did: ``ok``, the step it stopped at (``failed_step``), the
    gripper's grasp width, why it stopped (``reason``, when the Arm raised it or the grasp
    missed), and where the block is (``final``, m) against the ``target`` (from
    ``measure``, when given: on the simulator, the world's block pose)."""

    ok: bool
    steps: list[str] = field(default_factory=list)
    failed_step: str | None = None
    reason: str | None = None
    finger_m: float | None = None
    target: tuple[float, float] | None = None
    final: tuple[float, float, float] | None = None

    @property
    def error_m(self) -> float:
        """Horizontal distance (m) from the block's final centre to the target (inf if
        unknown)."""
        if self.final is None or self.target is None:
            return math.inf
        return math.hypot(self.final[0] - self.target[0], self.final[1] - self.target[1])


def grasp_height(size: float, centre_z: float, model: ArmModel = RX150) -> float:
    """Height (m) of the gripper centre that holds a cube (edge ``size``, centre at
    ``centre_z``) from above: at its centre, or as low as the finger pads allow (their tips stay
    ``TABLE_MARGIN`` plus 3 mm above the table), whichever is higher, for the arm ``model``.

    >>> round(grasp_height(0.04, 0.02), 4)      # the pads reach 27.6 mm below the centre
    0.0326
    """
    body = arm_body(model)
    return max(centre_z, body.fingers_back + TABLE_MARGIN + 0.003)


def finger_roll(x: float, y: float, block_yaw: float = 0.0) -> float:
    """The roll (rad) that turns a downward-pointing gripper at (x, y) so that its fingers close
    on two faces of a cube turned by ``block_yaw``: the gripper's yaw is atan2(y, x) on a 5-DOF
    arm, and a cube looks the same every quarter turn, so the smallest such roll.

    >>> round(finger_roll(0.2, 0.2), 4)          # at 45° the fingers need a 45° turn
    0.7854
    """
    r = math.atan2(y, x) - block_yaw
    return math.remainder(r, math.pi / 2)


def pick_and_place(arm, pick, place, *, size: float = 0.04, block_yaw: float = 0.0,
                   approach: float = 0.05, drop: float = 0.001,
                   say: Callable[[str], None] = print,
                   measure: Callable[[], np.ndarray] | None = None) -> PickPlaceResult:
    """Pick the cube whose centre is at ``pick`` (x, y, z in m, base frame) and put it down with
    its centre above ``place`` (x, y). ``say`` gets one line per step; ``measure()`` (optional)
    returns the cube's centre after placing (the simulator's ``world.block_pose``), for the
    report. Returns a ``PickPlaceResult``; a refused move or a missed grasp stops the task with
    ``ok`` False (the arm then goes back to its sleep pose)."""
    pick = arguments.real_array(pick, "pick", (3,), "the cube's centre (x, y, z) in m")
    place = arguments.real_array(place, "place", [(2,), (3,)], "the target (x, y) in m")
    g = arm.model.gripper
    size = arguments.real_scalar(size, "size", lo=2 * (g.finger_min + 0.001),
                               hi=2 * (g.finger_max - 0.002),
                               hint=f"the cube's edge in m: the fingers close to "
                                    f"{2 * g.finger_min * 1000:.0f} mm and open to "
                                    f"{2 * g.finger_max * 1000:.0f} mm")
    for name, v in (("block_yaw", block_yaw), ("approach", approach), ("drop", drop)):
        arguments.real_scalar(v, name, lo=-10.0 if name == "block_yaw" else 0.0, hi=10.0)
    result = PickPlaceResult(False, target=(float(place[0]), float(place[1])))
    z_grip = grasp_height(size, float(pick[2]), arm.model)
    z_up = z_grip + approach
    down = math.pi / 2

    def step(name: str, action: Callable[[], bool], line: Callable[[], str] | None = None
             ) -> bool:
        result.steps.append(name)
        try:
            ok = action()
        except MoveRefused as exc:   # a strict Arm raises instead of printing
            ok, result.reason = False, str(exc)
        if ok:
            say(line() if line else name)
        else:
            result.failed_step = name
            say(f"{name}: refused; stopping"
                if result.reason else f"{name}: refused (the reason is above); stopping")
        return ok

    def to(x, y, z):
        return lambda: arm.set_ee_pose_components(x=x, y=y, z=z, pitch=down,
                                                  roll=finger_roll(x, y, block_yaw))[1]

    def grasp() -> bool:
        arm.gripper.grasp()
        result.finger_m = arm.gripper.finger_position
        if result.finger_m > size / 2 - _MISSED_M:
            return True
        result.reason = (f"the fingers closed to {2 * result.finger_m * 1000:.1f} mm, narrower "
                         f"than the {size * 1000:.0f} mm block: they missed it")
        return False

    px, py = float(pick[0]), float(pick[1])
    tx, ty = result.target
    result.ok = (step("above the block", to(px, py, z_up))
                 and step("fingers open", _gripper(arm, "release"))
                 and step("down to the block", to(px, py, z_grip))
                 and step("grasped", grasp, lambda: f"grasped: fingers closed on the block at "
                                                    f"{2 * result.finger_m * 1000:.1f} mm apart")
                 and step("lifted", to(px, py, z_up))
                 and step("above the target", to(tx, ty, z_up))
                 and step("down to the target", to(tx, ty, z_grip + drop))
                 and step("released", _gripper(arm, "release"))
                 and step("lifted clear", to(tx, ty, z_up)))
    try:
        arm.go_to_sleep_pose()
    except MoveRefused as exc:
        say(f"back to sleep: refused ({exc})")
    if measure is not None:
        where = np.asarray(measure(), dtype=float)
        result.final = tuple(float(v) for v in (where[:3, 3] if where.shape == (4, 4) else
                                                where[:3]))
    return result


def demo(speed=5.0, block=(0.22, 0.08), target=(0.20, -0.12), size: float = 0.04,
         say: Callable[[str], None] = print,
         watch: Callable[[object], AbstractContextManager] | None = None
         ) -> tuple[PickPlaceResult, float, float]:
    """``rx150lab demo``: a simulated RX150, one block on the table at ``block`` (x, y), picked
    and put down at ``target``. Returns (result, wall seconds, simulated seconds).

    ``watch(arm)`` (optional) returns a context manager the pick and place runs in, from the
    block on the table to the arm back asleep (``rx150lab demo`` records its 3D replay so).

    >>> result, wall, sim = demo(speed="max", say=lambda s: None)
    >>> result.ok, bool(result.error_m < 0.005)
    (True, True)
    """
    import time

    from .core import Arm

    start = time.perf_counter()
    with Arm(speed=speed, strict=True) as arm:
        world = arm.world
        world.add_block("red", position=tuple(block), size=size)
        t0 = world.clock.now()
        found = world.block_pose("red")[:3, 3]
        say(f"block 'red' ({size * 1000:.0f} mm) found at ({_mm(found)}) mm")
        with nullcontext() if watch is None else watch(arm):
            result = pick_and_place(arm, found, target, size=size, say=say,
                                    measure=lambda: world.block_pose("red"))
        sim_s = world.clock.now() - t0
    return result, time.perf_counter() - start, sim_s


def _mm(xyz) -> str:
    return ", ".join(f"{v * 1000:.1f}" for v in xyz)


def _gripper(arm, action: str) -> Callable[[], bool]:
    def act() -> bool:
        getattr(arm.gripper, action)()
        return True

    return act

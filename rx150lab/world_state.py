"""The simulated world at one instant, as plain frozen dataclasses: the seam to its readers.

``SimArm.state()`` is an ``ArmSnapshot`` and ``World.snapshot()`` a ``WorldSnapshot`` (in
``rx150lab.sim``); ``World.observe()`` is ``snapshot().plain()``, the same facts as numbers,
strings, lists and dicts for a grader in another process. This module imports neither the
simulator nor the viewer, so a reader (the viewer, a checker) can take the types without loading
the simulator. A snapshot is built only when asked for: the simulator's physics step never makes
one.

>>> import numpy as np
>>> block = BlockSnapshot("red", 0.04, "red", 0.0384, np.eye(4), holders=(), resting_on="table")
>>> block.plain()["position"], block.held_by
([0.0, 0.0, 0.0], None)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .arguments import short_values

if TYPE_CHECKING:
    from .model import ArmModel

__all__ = ["ArmSnapshot", "BlockSnapshot", "WorldSnapshot", "OVERLOAD_BIT", "event_copy"]

#: Hardware Error Status bit of Overload (bit 5): what ``WorldSnapshot.overloads`` counts
OVERLOAD_BIT = 0x20


def _frozen_pose(pose) -> np.ndarray:
    out = np.array(pose, dtype=float)
    out.flags.writeable = False
    return out


def event_copy(event: Mapping) -> dict:
    """An event with its lists copied, so no snapshot shares a list with the simulator."""
    return {k: list(v) if isinstance(v, list) else v for k, v in event.items()}


@dataclass(frozen=True)
class ArmSnapshot:
    """One simulated arm at one instant.

    ``ids`` (servo ID by joint name, as the servos answer now), ``base_pose`` (4x4, base_link in
    the world; read-only), ``joint_positions`` (the five arm joints, rad, where they physically
    are), ``gripper_position_rad`` (the gripper horn) and ``finger_position_m`` (each finger's
    distance from the gripper centre), ``torque`` and ``hardware_error_status`` by servo name,
    ``events`` (its contacts and hardware errors, oldest first, as ``SimArm.events``) and
    ``dropped_events`` (older ones let go). In a World, ``index`` is its place in
    ``world.arms``, ``bus`` the index of its bus among the world's buses and ``holding`` the
    blocks its fingers hold; for an arm on its own they are None, None and ().
    """

    model: ArmModel
    ids: Mapping[str, int]
    base_pose: np.ndarray
    joint_positions: tuple[float, ...]
    gripper_position_rad: float
    finger_position_m: float
    torque: Mapping[str, bool]
    hardware_error_status: Mapping[str, int]
    events: tuple[dict, ...] = ()
    dropped_events: int = 0
    time: float = 0.0
    index: int | None = None
    bus: int | None = None
    holding: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "base_pose", _frozen_pose(self.base_pose))

    def __repr__(self) -> str:
        # the dataclass repr spells out the whole ArmModel and every event: kilobytes
        where = "" if self.index is None else f" #{self.index}"
        on = sum(bool(v) for v in self.torque.values())
        errors = sum(1 for v in self.hardware_error_status.values() if v)
        extra = "".join([f", {errors} in hardware error" if errors else "",
                         f", {len(self.events)} events" if self.events else "",
                         f", holding {', '.join(self.holding)}" if self.holding else ""])
        return (f"<ArmSnapshot {self.model.name}{where} at {self.time:.3f} s: q "
                f"{short_values(self.joint_positions)} rad, fingers "
                f"{self.finger_position_m * 1000:.1f} mm, torque on {on}/{len(self.torque)}"
                f"{extra}>")

    @property
    def contacts(self) -> list[dict]:
        """The contact events, oldest first."""
        return [e for e in self.events if e["kind"] == "contact"]

    @property
    def hardware_errors(self) -> list[dict]:
        """The hardware-error events, oldest first."""
        return [e for e in self.events if e["kind"] == "hardware_error"]

    def plain(self) -> dict:
        """The arm as plain data (an entry of ``World.observe()["arms"]``)."""
        events = [event_copy(e) for e in self.events]
        return {
            "index": self.index,
            "ids": dict(self.ids),
            "bus": self.bus,
            "base_pose": self.base_pose.tolist(),
            "joint_positions": list(self.joint_positions),
            "gripper_position_rad": self.gripper_position_rad,
            "finger_position_m": self.finger_position_m,
            "torque": dict(self.torque),
            "hardware_error_status": dict(self.hardware_error_status),
            "holding": list(self.holding),
            "contacts": [e for e in events if e["kind"] == "contact"],
            "hardware_errors": [e for e in events if e["kind"] == "hardware_error"],
            "dropped_events": self.dropped_events,
        }


@dataclass(frozen=True)
class BlockSnapshot:
    """One block at one instant: ``name``, ``size`` (edge, m), ``color``, ``mass_kg``, ``pose``
    (4x4 of its centre in the world; read-only), ``holders`` (indices of the arms whose fingers
    hold it, the first carries it), ``resting_on`` ('table', a block's name, or None while
    held) and ``carried_by`` (the arm whose gripper carries it, holding it or a block it rests
    on, or None)."""

    name: str
    size: float
    color: str
    mass_kg: float
    pose: np.ndarray
    holders: tuple[int, ...] = ()
    resting_on: str | None = "table"
    carried_by: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", _frozen_pose(self.pose))

    def __repr__(self) -> str:
        state = (f"held by arm {self.held_by}" if self.held_by is not None
                 else f"on {self.resting_on}" if self.resting_on else "in the air")
        return (f"<BlockSnapshot {self.name!r}: {self.color} {self.size * 1000:.0f} mm at "
                f"{short_values(self.position)} m, {state}>")

    @property
    def held_by(self) -> int | None:
        """The arm whose gripper carries the block (its first holder), or None."""
        return self.holders[0] if self.holders else None

    @property
    def position(self) -> np.ndarray:
        """Where its centre is (m, world)."""
        return self.pose[:3, 3]

    def plain(self) -> dict:
        """The block as plain data (a value of ``World.observe()["blocks"]``, without its name,
        which is the key)."""
        return {
            "size": self.size, "color": self.color, "mass_kg": self.mass_kg,
            "position": self.pose[:3, 3].tolist(), "pose": self.pose.tolist(),
            "held_by": self.held_by, "holders": list(self.holders),
            "resting_on": self.resting_on, "carried_by": self.carried_by,
        }


@dataclass(frozen=True)
class WorldSnapshot:
    """The whole world at one instant: ``time`` on its clock (s), its ``arms`` (in the order
    of ``world.arms``) and ``blocks`` (in the order they were added); the table top is
    ``table_z``."""

    time: float
    arms: tuple[ArmSnapshot, ...]
    blocks: tuple[BlockSnapshot, ...] = field(default=())
    table_z: float = 0.0

    def __repr__(self) -> str:
        # one line; each arm and block has its own short repr (snap.arms[0], snap.block("red"))
        arms = "; ".join(f"{a.model.name} q {short_values(a.joint_positions, 2)}"
                         for a in self.arms[:2]) + ("; ..." if len(self.arms) > 2 else "")
        names = ", ".join(b.name for b in self.blocks[:4]) + (", ..." if len(self.blocks) > 4
                                                               else "")
        return (f"<WorldSnapshot at {self.time:.3f} s: {len(self.arms)} "
                f"arm{'s' if len(self.arms) != 1 else ''} ({arms}), {len(self.blocks)} "
                f"block{'s' if len(self.blocks) != 1 else ''}{f' ({names})' if names else ''}>")

    def block(self, name: str) -> BlockSnapshot:
        """The block called ``name``."""
        for b in self.blocks:
            if b.name == name:
                return b
        known = ", ".join(repr(b.name) for b in self.blocks) or "none"
        raise KeyError(f"there is no block {name!r:.60} in this snapshot; the blocks are {known}")

    @property
    def table_contacts(self) -> int:
        """How many contacts with the table the arms have had."""
        return sum(1 for a in self.arms for e in a.contacts if e["obstacle"] == "table")

    @property
    def overloads(self) -> int:
        """How many Overload errors the arms' servos have set."""
        return sum(1 for a in self.arms for e in a.hardware_errors if e["bit"] & OVERLOAD_BIT)

    def plain(self) -> dict:
        """The world as plain data: exactly ``World.observe()``."""
        return {
            "time": self.time,
            "table_z": self.table_z,
            "blocks": {b.name: b.plain() for b in self.blocks},
            "arms": [a.plain() for a in self.arms],
            "table_contacts": self.table_contacts,
            "overloads": self.overloads,
        }

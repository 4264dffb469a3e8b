"""The servos of one arm share a body: time, gravity, the table and obstacles, a payload.

``SimArm`` ties six ``SimServo`` together. Its geometry comes from the arm's URDF chain
(``rx150lab.body.ArmBody``: ``kinematics`` for the links, the model's gripper for the fingers),
so the simulator, FK and IK share one source. It steps every servo together in small steps while
anything moves, so that a move into the table, the arm's own base column or a world obstacle
stops where the obstacle is (and, pushed on, trips Overload). The five arm joints move by their
rigid-body dynamics (``rx150lab.dynamics`` over the URDF's inertials, what the gripper carries a
point mass at its centre) driven by each servo's firmware (``drive.py``): the PID tracks the
profile with a lag, holding a pose draws the current gravity needs, and with torque off the arm
falls. In a ``World`` the gripper's fingers stop on a block between them and hold it. A hand
can push the arm (``push``: a torque on its joints for a while, through the dynamics).

>>> from rx150lab.model import RX150
>>> table_collision(RX150.sleep), table_collision([0, 1.2, 0.4, 0.6, 0])
(False, True)

What is simplified: the gripper's fingers follow their profile (no dynamics); the joints'
coupling is recomputed every ``drive.COUPLING_S`` while the arm moves. The links are lines
through the joint axes (no thickness), the fingers flat pads. When the arm
meets an obstacle, the servos whose own motion leads into it are blocked (all that were moving,
if none does alone); a move out of a contact is never blocked. Arms do not collide with each
other.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence

import numpy as np

from .. import arguments, dynamics
from ..body import ArmBody
from ..body import arm_body as _body
from ..kinematics import fk
from ..model import RX150, ArmModel
from ..units import RAD_PER_TICK
from ..world_state import ArmSnapshot, event_copy
from .clock import as_clock
from .drive import COUPLING_S, ArmDynamics
from .motion import sign
from .servo import SimServo

__all__ = ["SimArm", "table_collision", "SUBSTEP_S", "MAX_PAYLOAD_KG", "MAX_EVENTS"]

#: largest time step of the lazy update while something moves (collision checks happen per step)
SUBSTEP_S = 0.005
_MAX_SUBSTEPS = 2000
#: a shorter step (s) is left to the next: no register tells it (a clock held for a reply
#: ticks 1 ns a reading)
MIN_STEP_S = 1e-6
#: the longest step where nothing is near (s; ``_free_until``)
FREE_STEP_S = 0.02
_FREE_MARGIN_M = 1e-3
#: a payload heavier than this is not something an RX150 could lift (its rated payload is 50 g)
MAX_PAYLOAD_KG = 100.0
#: the largest torque (N m) a hand's push puts on one joint
MAX_PUSH_NM = 10.0


def table_collision(q, base_pose: np.ndarray | None = None,
                    finger_m: float | None = None) -> bool:
    """True if any part of an RX150 at joint angles ``q`` (5, rad) would be below the table top
    (world z = 0): its elbow, wrist or gripper, or a corner of a finger pad with the fingers at
    ``finger_m`` from the centre (fully open by default). The base stands on the table unless
    ``base_pose``, a 4x4 transform of base_link in the world, says otherwise.

    >>> table_collision(RX150.home)
    False
    """
    q = _angles(q, 5)
    if base_pose is not None:
        base_pose = arguments.pose_matrix(base_pose, "base_pose")
    body = _body(RX150)
    if finger_m is None:
        finger_m = body.finger_max
    finger_m = arguments.real_scalar(finger_m, "finger_m", lo=body.finger_min, hi=body.finger_max,
                                     unit="m")
    return _below_table(body, body.pose(q, finger_m), base_pose) is not None


def _angles(q, n: int) -> list[float]:
    """Joint angles checked (n finite numbers) and brought into [-π, π): the geometry is periodic,
    and sums of huge angles would overflow."""
    a = arguments.real_array(q, "q", (n,), f"{n} joint angles in rad")
    return (np.remainder(a + math.pi, 2 * math.pi) - math.pi).tolist()


def _below_table(body: ArmBody, pose, base_pose: np.ndarray | None) -> str | None:
    """The first part of ``pose`` (a pose of ``body``) below the table top, or None."""
    return body.below_table(pose, None if base_pose is None else base_pose[2].tolist())


def _gripper_stops(model: ArmModel) -> tuple[float, float]:
    """Horn angles (rad) at which the fingers reach their travel limits (15 and 37 mm)."""
    body = _body(model)
    return body.horn_angle(body.finger_min), body.horn_angle(body.finger_max)


#: the most contact and fault events an arm keeps (the oldest are dropped, and counted)
MAX_EVENTS = 1000


class _HandMotion:
    """A hand moving the arm along sampled joint positions: linear between samples, from
    ``t0`` on the simulator's clock; done after the last sample."""

    __slots__ = ("t", "q", "qd", "t0", "t_first", "end")

    def __init__(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, t0: float):
        self.t, self.q, self.qd = t.tolist(), q.tolist(), qd.tolist()
        self.t0, self.t_first = t0, self.t[0]
        self.end = t0 + (self.t[-1] - self.t_first)

    def at(self, now: float) -> tuple[list[float], list[float]]:
        """Joint angles and speeds (rad, rad/s) at ``now``."""
        ts = self.t
        tt = self.t_first + (now - self.t0)
        if tt <= ts[0]:
            return self.q[0], [0.0] * len(self.q[0])
        if tt >= ts[-1]:
            return self.q[-1], [0.0] * len(self.q[-1])
        k = bisect.bisect_right(ts, tt) - 1
        a = (tt - ts[k]) / (ts[k + 1] - ts[k])
        q0, q1, v0, v1 = self.q[k], self.q[k + 1], self.qd[k], self.qd[k + 1]
        return ([x + a * (y - x) for x, y in zip(q0, q1)],
                [x + a * (y - x) for x, y in zip(v0, v1)])


class SimArm:
    """Six servos that form one RX150: shared time, gravity, obstacles and a place in the world.

    Obstacles: the table plane (``table=False`` turns it off), the arm's own base column
    (``base_column``), the blocks of the ``World`` it belongs to, and ``collision(q) -> bool``
    (q: the 5 arm joint angles), a callback for obstacles of your own. ``payload_kg`` is a mass
    held at the gripper centre; ``base_pose`` (4x4) places the arm's base_link in the world.
    ``events`` lists the contacts and hardware errors so far (plain dicts, oldest first).

    >>> from rx150lab.sim import ManualClock, simulated_rx150
    >>> arm = simulated_rx150(clock=ManualClock()).arms[0]
    >>> arm.servo("elbow").servo_id, arm.joint_positions().round(2).tolist()
    (3, [0.0, -1.8, 1.55, 0.8, 0.0])
    """

    #: whether new arms start with ideal servos (``ideal_servos``). True for now: the labs'
    #: checks (labs 00, 03, 04) and the demo were written for servos that track exactly; set
    #: an arm's ``ideal_servos = False`` (or this to False) for the dynamics
    DEFAULT_IDEAL = True

    def __init__(self, servos: Sequence[SimServo], model: ArmModel = RX150,
                 base_pose=None, clock=None):
        if not isinstance(model, ArmModel):
            raise TypeError(f"model must be an ArmModel (rx150lab.model.RX150), got {model!r}")
        servos = list(servos)
        if len(servos) != len(model.all_servo_names):
            raise ValueError(f"an {model.name} has {len(model.all_servo_names)} servos "
                             f"({', '.join(model.all_servo_names)}), got {len(servos)}")
        for i, s in enumerate(servos):
            if not isinstance(s, SimServo):
                raise TypeError(f"servos[{i}] must be a SimServo, got {type(s).__name__}")
            if s.arm is not None:
                raise ValueError(f"servos[{i}] ({s!r}) already belongs to an arm")
        if len({id(s) for s in servos}) != len(servos):
            raise ValueError("servos must be six different SimServo objects")
        self.model = model
        self.body = _body(model)
        self.servos = servos
        self.clock = as_clock(clock) if clock is not None else servos[0].clock
        self._base_pose = np.eye(4)
        self._base_identity = True
        if base_pose is not None:
            self._base_pose = arguments.pose_matrix(base_pose, "base_pose")
            self._base_identity = bool(np.array_equal(self._base_pose, np.eye(4)))
        self._base_pose.flags.writeable = False
        self._collision: Callable[[np.ndarray], bool] | None = None
        self._table = True
        self._base_column = True
        self._payload_kg = 0.0
        self._held_kg = 0.0  # what the gripper carries in a World
        self._colliding: bool | None = None  # whether the present configuration collides
        self._hand: _HandMotion | None = None
        self._t_next = 0.0  # the end of the step being taken (for the events it records)
        self._updating = False
        #: the World this arm stands in (None for an arm on its own), and its bus
        self.world = None
        self.bus = None
        self._events: list[dict] = []
        self.dropped_events = 0
        self._t = self.clock.now()
        self.dynamics = ArmDynamics(servos[:-1], model)
        self._ideal = False
        self._gravity_cache: tuple | None = None
        self._free_end = -math.inf   # (see _free_until)
        for s in servos[:-1]:
            s.dynamic = True
        for s in self.servos:  # the arm keeps its servos' time from now on
            s.join(self, self.update, self._t)
            s.on_position_jump = self.note_position_jump
            s.on_fault = self.note_fault
        self.servos[-1].hard_stops = _gripper_stops(model)
        if self.DEFAULT_IDEAL:
            self.ideal_servos = True

    @property
    def base_pose(self) -> np.ndarray:
        """Where base_link stands in the world (4x4; the table top is world z = 0)."""
        return self._base_pose.copy()

    @base_pose.setter
    def base_pose(self, pose) -> None:
        if pose is None:
            return
        pose = arguments.pose_matrix(pose, "base_pose")
        if self.world is not None:
            self.world.check_base_pose(pose, self)
        self.update(self.clock.now())
        pose.flags.writeable = False
        self._base_pose, self._colliding = pose, None
        self._base_identity = bool(np.array_equal(pose, np.eye(4)))
        if self.world is not None:
            self.world.arm_moved(self)

    @property
    def collision(self) -> Callable[[np.ndarray], bool] | None:
        """Your own obstacle check, ``collision(q) -> bool`` for the 5 arm joint angles."""
        return self._collision

    @collision.setter
    def collision(self, fn: Callable[[np.ndarray], bool] | None) -> None:
        fn = arguments.function(fn, "collision", "collision(q) -> bool")
        self.update(self.clock.now())
        self._collision, self._colliding = fn, None

    @property
    def table(self) -> bool:
        """Whether the table plane z = 0 is an obstacle (True for a fresh arm)."""
        return self._table

    @table.setter
    def table(self, on: bool) -> None:
        on = arguments.flag(on, "table")
        self.update(self.clock.now())
        self._table, self._colliding = on, None

    @property
    def base_column(self) -> bool:
        """Whether the arm's own base column is an obstacle for its links and fingers (True)."""
        return self._base_column

    @base_column.setter
    def base_column(self, on: bool) -> None:
        on = arguments.flag(on, "base_column")
        self.update(self.clock.now())
        self._base_column, self._colliding = on, None

    def servo(self, name: str) -> SimServo:
        """The servo driving a joint ('waist' ... 'gripper')."""
        names = self.model.all_servo_names
        if name not in names:
            raise KeyError(f"{name!r} is not a servo of the {self.model.name}; the servos are "
                           f"{', '.join(names)}")
        return self.servos[names.index(name)]

    @property
    def ids(self) -> dict[str, int]:
        """Servo ID of each joint and of the gripper, as the servos answer now."""
        return {n: s.servo_id for n, s in zip(self.model.all_servo_names, self.servos)}

    @property
    def payload_kg(self) -> float:
        """A mass (kg) held at the gripper centre: it loads the pitch joints (a block the
        fingers hold in a World adds its own mass on top of this)."""
        return self._payload_kg

    @payload_kg.setter
    def payload_kg(self, kg: float) -> None:
        kg = arguments.real_scalar(kg, "payload_kg", lo=0.0, hi=MAX_PAYLOAD_KG, unit="kg")
        self.update(self.clock.now())
        self._payload_kg = kg
        self.dynamics.wake()

    def joint_positions(self) -> np.ndarray:
        """Where the five arm joints physically are (rad)."""
        self.update(self.clock.now())
        return np.array(self.joints_now())

    @property
    def base_frame(self) -> np.ndarray:
        """``base_pose`` without a copy (read-only), for the world's geometry."""
        return self._base_pose

    @property
    def base_at_origin(self) -> bool:
        """Whether base_link is the world frame (the common case: no transform needed)."""
        return self._base_identity

    def carry(self, kg: float) -> None:
        """The mass (kg) the gripper carries in a World: blocks held, and stacked on them."""
        self._held_kg = kg

    def joints_now(self) -> list[float]:
        """The five arm joint angles (rad) as the arm stands: no clock step (the world reads
        them inside the arm's own steps)."""
        return [s.joint_angle(s.shaft_ticks) for s in self.servos[:-1]]

    @property
    def gripper_position_rad(self) -> float:
        """The gripper servo's horn angle (rad)."""
        return self.servos[-1].joint_position_rad

    @property
    def finger_position_m(self) -> float:
        """Each finger's distance from the gripper centre (m, 0.015-0.037 on the RX150)."""
        self.update(self.clock.now())
        return self.finger_now()

    def finger_now(self, phys: float | None = None) -> float:
        """Each finger's distance from the gripper centre (m) as the arm stands (no clock
        step), or with the gripper's shaft at ``phys`` ticks."""
        g = self.servos[-1]
        return self.body.finger_m(g.joint_angle(g.shaft_ticks if phys is None else phys))

    def gripper_frame(self) -> np.ndarray:
        """The gripper centre's frame (ee_gripper_link, 4x4) in the world, as the arm stands
        (no clock step: the world calls it inside the arm's own steps)."""
        T = fk(self.joints_now(), model=self.model)
        return T if self._base_identity else self._base_pose @ T

    def move_by_hand(self, q) -> None:
        """Put the arm joints at ``q`` (rad, 5 values) by hand; every servo must have torque off."""
        n = self.model.n_joints
        q = arguments.real_array(q, "q", (n,), f"{n} joint angles in rad")
        self._check_hands_free()
        self.update(self.clock.now())
        self._hand = None
        for s, angle in zip(self.servos[:-1], q.tolist(), strict=True):
            s.move_by_hand(angle)
        if self.world is not None:
            self.world.arm_moved(self)

    def _check_hands_free(self) -> None:
        held = [s for s in self.servos[:-1] if s.torque_enabled]
        if held:
            raise RuntimeError(f"{', '.join(map(repr, held))} hold torque; turn torque off "
                               f"before moving the arm by hand")

    def start_hand(self, t, q, qd) -> None:
        """Let a hand move the arm along samples (times ``t`` in s, joint angles ``q`` and speeds
        ``qd``, arrays) from now on, its first sample now (``World.move_by_hand`` checks them
        first)."""
        self.update(self.clock.now())
        self._hand = _HandMotion(np.asarray(t), np.asarray(q), np.asarray(qd), self.clock.now())

    def push(self, torques, duration_s: float) -> None:
        """A hand pushes the arm: ``torques`` (5 values, N m, URDF joint signs) on the five arm
        joints for ``duration_s`` from now, through the arm's dynamics. A servo holding a
        position fights the push through its loop (and gives a little); one in current mode, or
        with torque off, gives way. Needs the dynamics (``ideal_servos`` False)."""
        n = self.model.n_joints
        tau = arguments.real_array(torques, "torques", (n,), f"{n} joint torques in N m")
        if np.abs(tau).max() > MAX_PUSH_NM:
            raise ValueError(f"torques {np.round(tau, 3).tolist()} N m: a hand pushes a joint "
                             f"with at most {MAX_PUSH_NM:g} N m (the shoulder's servo stalls "
                             f"at about 4 N m)")
        duration_s = arguments.real_scalar(duration_s, "duration_s", lo=0.0, hi=3600.0, unit="s")
        if self._ideal:
            raise RuntimeError(f"{self!r} has ideal servos, which follow their profiles whatever "
                               f"pushes them: set ideal_servos = False (the dynamics) to push it")
        self.update(self.clock.now())
        now = self.clock.now()
        self.dynamics.push(now, now + duration_s, tau.tolist())

    @property
    def pushing(self) -> bool:
        """Whether a hand (``push``) is pushing the arm, or about to."""
        self.update(self.clock.now())
        return self.dynamics.pushing()

    @property
    def hand_moving(self) -> bool:
        """Whether a hand (``World.move_by_hand``) is moving the arm right now."""
        self.update(self.clock.now())
        return self._hand is not None

    def collides(self, q) -> bool:
        """Whether the arm at ``q`` (5 joint angles, rad, the fingers where they are now) meets
        the table, its base column, a block of its world or the ``collision`` callback."""
        q = _angles(q, self.model.n_joints)
        self.update(self.clock.now())
        return self._contact(q, self.finger_now()) is not None

    def contact(self, q=None) -> tuple[str, str] | None:
        """(obstacle, part) the arm meets at ``q`` (default: where it is), e.g.
        ('table', 'left finger') or ('block red', 'forearm'); None when it is free."""
        self.update(self.clock.now())
        q = self.joints_now() if q is None else _angles(q, self.model.n_joints)
        return self._contact(q, self.finger_now())

    def _quick_clear(self, q) -> bool:
        """The common case, decided in the arm's plane: nothing but the table and the base near,
        and neither within reach."""
        return self._base_identity and self._collision is None and (
            self.world is None or not self.world.has_blocks) and \
            self.body.clear_of_table_and_base(q, self._table, self._base_column)

    def _contact(self, q, finger_m: float) -> tuple[str, str] | None:
        if self._quick_clear(q):
            return None
        return self._contact_full(q, finger_m)

    def _contact_full(self, q, finger_m: float) -> tuple[str, str] | None:
        pose = self.body.pose(q, finger_m)
        if self._table:
            part = _below_table(self.body, pose, None if self._base_identity else self._base_pose)
            if part is not None:
                return "table", part
        if self._base_column:
            part = self.body.in_base_column(pose)
            if part is not None:
                return "base", part
        if self.world is not None:
            hit = self.world.block_contact(self, pose)
            if hit is not None:
                return hit
        if self._collision is not None and self._collision(np.asarray(q, dtype=float)):
            return "obstacle", "arm"
        return None

    def gravity_torques(self, q) -> np.ndarray:
        """Torque gravity applies about each arm joint (N·m, URDF joint signs, (5,)) at ``q``,
        with the payload and what the gripper holds: −``rx150lab.dynamics.gravity_torques``.

        Positive tips a joint forward and down. Waist (vertical axis) and wrist_rotate (the mass
        sits on its axis) feel none.
        """
        q = _angles(q, self.model.n_joints)
        return -dynamics.gravity_torques(q, self._payload_kg + self._held_kg, model=self.model)

    def state(self, *, step: bool = True) -> ArmSnapshot:
        """The arm now as a frozen ``ArmSnapshot``: IDs, base pose, joints, fingers, torque,
        hardware errors and events. ``step=False`` reads it as it was last brought up to,
        without moving its clock (a ``World`` reads all its arms at the instant it took)."""
        if step:
            self.update(self.clock.now())
        names = self.model.all_servo_names
        readings = [s.reading() for s in self.servos]
        return ArmSnapshot(
            model=self.model, ids=self.ids, base_pose=self._base_pose,
            joint_positions=tuple(r[0] for r in readings[:-1]),
            gripper_position_rad=readings[-1][0], finger_position_m=self.finger_now(),
            torque={n: r[1] for n, r in zip(names, readings)},
            hardware_error_status={n: r[2] for n, r in zip(names, readings)},
            events=tuple(event_copy(e) for e in self._events),
            dropped_events=self.dropped_events, time=float(self._t))

    # -- events ------------------------------------------------------------------------------
    @property
    def events(self) -> list[dict]:
        """The contacts and hardware errors so far, oldest first (a copy, up to ``MAX_EVENTS``;
        ``dropped_events`` counts older ones let go): ``{"kind": "contact", "t": s, "obstacle":
        "table", "part": "left finger", "servo_ids": [...], ...}`` or ``{"kind":
        "hardware_error", "t": s, "servo_id": 4, "joint": "wrist_angle", "bit": 32}``."""
        self.update(self.clock.now())
        return [dict(e) for e in self._events]

    def _event(self, kind: str, t: float, **data) -> None:
        if len(self._events) >= MAX_EVENTS:
            del self._events[0]
            self.dropped_events += 1
        self._events.append({"kind": kind, "t": t, **data})

    def note_fault(self, servo: SimServo, bit: int, t: float) -> None:
        """A servo of this arm set a Hardware Error Status bit at ``t`` (its ``on_fault``)."""
        name = self.model.all_servo_names[self.servos.index(servo)]
        self._event("hardware_error", t, servo_id=servo.servo_id, joint=name, bit=bit)

    def note_position_jump(self) -> None:
        """A joint was put somewhere new, not moved there (by hand, a multi-turn clear, blocks
        moved around it): whether the arm collides is checked afresh at its next step, and
        its joints start from there at rest."""
        self._colliding = None
        self._free_end = -math.inf
        dyn = self.dynamics
        dyn.commit(self._t)
        for i, s in enumerate(self.servos[:-1]):
            dyn.sync(i, s.shaft_ticks, 0.0, True)
        dyn.wake()

    # -- time ----------------------------------------------------------------------------------
    def update(self, now: float) -> None:
        """Bring every servo up to ``now``, in small steps while anything moves, so that a move
        into an obstacle stops where the obstacle is."""
        try:
            if now <= self._t or self._updating:  # (a callback reading the arm mid-step: as is)
                return
        except TypeError:
            raise TypeError(f"now must be a time in seconds, got {now!r}") from None
        if not math.isfinite(now):
            raise ValueError(f"now must be a finite time in seconds, got {now!r}")
        bus = self.bus
        if bus is None:
            self._update(now)
            return
        with bus.lock:  # another thread may be stepping this arm
            self._update(now)

    def _update(self, now: float) -> None:
        t = self._t
        if now - t < MIN_STEP_S or self._updating:
            return
        grip, dyn = self.servos[-1], self.dynamics
        self._updating = True
        try:
            ideal = self._ideal
            # until then no part can reach an obstacle: longer steps, no contact checks
            # (note_position_jump, as when the world's blocks change, ends it)
            self._free_end = self._free_until(t, now) if ideal else t
            while t < now:
                if self._hand is not None or grip.active(t) or (
                        any(s.active(t) for s in self.servos[:-1]) if ideal else
                        not dyn.rest_valid(self._payload_kg + self._held_kg)):
                    if t < self._free_end and not grip.active(t):   # (a hand: none)
                        t_next = min(self._free_end, t + FREE_STEP_S)
                        self._substep(t, t_next, contacts=False)
                        t = self._t = t_next
                        continue
                    t_next = min(now, t + max(SUBSTEP_S, (now - t) / _MAX_SUBSTEPS))
                else:
                    t_next = now
                self._substep(t, t_next)
                t = t_next
                self._t = t
        finally:
            self._updating = False
        self._t = now  # and the last _substep brought every servo to now

    def _free_until(self, t: float, now: float) -> float:
        """How far past ``t`` (up to ``now``) the ideal servos may move with no part able to
        reach an obstacle (docs/architecture.md, "Long steps where nothing is near"); ``t``
        when no bound holds or the room is less than two steps' worth."""
        if self._hand is not None or self._collision is not None or \
                self.servos[-1].active(t) or now - t < 2 * SUBSTEP_S:
            return t
        servos, body, world = self.servos[:-1], self.body, self.world
        if not any(s.active(t) for s in servos):
            return t
        pose = body.pose(self.joints_now(), self.finger_now())
        clear, extent = math.inf, 0.0
        if world is not None:
            got = world.block_clearance(self, pose)
            if got is None:
                return t
            clear, extent = got
        if self._table:
            clear = min(clear, body.table_clearance(
                pose, None if self._base_identity else self._base_pose[2].tolist()))
        if self._base_column:
            clear = min(clear, body.column_clearance(pose))
        clear -= _FREE_MARGIN_M
        if clear <= 0.0:
            return t
        here, reach = body.joint_reach_at(pose, extent), body.joint_reach(extent)
        end = now
        for _ in range(3):   # all the way, else a shorter way in proportion to the room
            turns = [s.travel_ticks(t, end) * RAD_PER_TICK for s in servos]
            # each joint's turn moves a part by its distance now, grown by the joints past it
            sweep, beyond = 0.0, 0.0
            for k in range(len(turns) - 1, -1, -1):
                sweep += turns[k] * (here[k] + beyond)
                beyond += turns[k] * reach[k]
            if sweep < clear:
                return end if end - t >= 2 * SUBSTEP_S else t
            end = t + (end - t) * clear / sweep * 0.9
        return t

    def _substep(self, t_prev: float, t: float, contacts: bool = True) -> None:
        servos, joints, grip = self.servos, self.servos[:-1], self.servos[-1]
        self._t_next = t
        dyn = self.dynamics
        payload = self._payload_kg + self._held_kg
        if self._ideal:   # the servos follow their profiles exactly
            cands = [s.propose(t) for s in joints]
        elif dyn.rest_valid(payload):   # nothing moves: only the watchdogs' clocks run
            for s in joints:
                s.watchdog(t)
            dyn.idle(t)
            cands = [(s.shaft_ticks, 0.0) for s in joints]
        else:
            cands = dyn.step(t_prev, t, payload)
        cands.append(grip.propose(t))
        hand = self._hand
        if hand is not None:
            if any(s.torque_enabled for s in joints):
                hand = self._hand = None  # torque came on: the servos hold, the hand lets go
            else:
                q_h, qd_h = hand.at(t)
                for i, s in enumerate(joints):
                    cands[i] = (s.phys_of_joint(q_h[i]), s.mount_sign * qd_h[i] / RAD_PER_TICK)
                if t >= hand.end:
                    self._hand = None
        moved = [abs(p - s.shaft_ticks) > 1e-12 for s, (p, _) in zip(servos, cands)]
        if any(moved):
            world = self.world
            if moved[-1] and world is not None:
                stop = world.jaw_stop(self, self.finger_now(), self.finger_now(cands[-1][0]))
                if stop is not None:  # on a block's faces: stalled there, squeezing it
                    cands[-1] = (grip.phys_of_joint(self.body.horn_angle(stop)), 0.0)
                    grip.stall(-grip.mount_sign)  # closing: pushing on the block
                    moved[-1] = abs(cands[-1][0] - grip.shaft_ticks) > 1e-12
            if not contacts:   # (``_free_until``: nothing within reach of this step)
                self._colliding = False
            elif any(moved):
                self._check_contacts(cands, moved, hand)
            if not self._ideal and (hand is not None or any(s.stalled for s in joints)):
                dyn.commit(t)
                for i, s in enumerate(joints):   # the hand or an obstacle decided where it is
                    dyn.sync(i, cands[i][0], cands[i][1], s.stalled or cands[i][1] == 0.0)
        # the torque gravity and motion put on each joint
        loads = self._ideal_loads(cands, payload, t) if self._ideal else dyn.loads()
        for s, (p, v), hold_nm in zip(joints, cands, loads):
            s.end_step(p, v, t_prev, t, -hold_nm)
        p, v = cands[-1]
        grip.end_step(p, v, t_prev, t, 0.0)   # (the gripper: no load)
        if self.world is not None:
            self.world.after_arm_step(self, t)

    @property
    def ideal_servos(self) -> bool:
        """False (the default): the joints move by their dynamics behind each servo's firmware.
        True: the servos follow their profiles exactly (no lag, no sag), loaded with the
        gravity of the pose: the simulator before it had dynamics, for checks that judge a
        plan's geometry rather than the servos."""
        return self._ideal

    @ideal_servos.setter
    def ideal_servos(self, on: bool) -> None:
        on = arguments.flag(on, "ideal_servos")
        self.update(self.clock.now())
        self._ideal = on
        for s in self.servos[:-1]:
            s.dynamic = not on
        self.note_position_jump()

    def _ideal_loads(self, cands, payload: float, t: float) -> list[float]:
        """The holding torque of the ideal servos' pose, recomputed at most every
        ``drive.COUPLING_S`` while the arm moves (it only feeds Present Current and the overload
        check; a packet loop at 1 kHz would otherwise pay for it every packet)."""
        cache = self._gravity_cache
        key = (*[p for p, _ in cands[:-1]], payload)
        if cache is None or (cache[0] != key and (t - cache[2] >= COUPLING_S
                                                  or cache[0][-1] != payload)):
            q = [s.joint_angle(p) for s, (p, _) in zip(self.servos[:-1], cands)]
            hold = dynamics.gravity_torques(q, payload, model=self.model).tolist()
            cache = self._gravity_cache = (key, hold, t)
        return cache[1]

    def _check_contacts(self, cands, moved, hand) -> None:
        """Block the servos whose motion in this step leads into an obstacle (at its edge)."""
        servos = self.servos
        old = [s.shaft_ticks for s in servos]
        if self._colliding is None:
            self._colliding = self._contact_at(old) is not None
        new = [p for p, _ in cands]
        hit = self._contact_at(new)
        if hit is None or self._colliding:  # a move out of a contact is never blocked
            self._colliding = hit is not None
            return
        idx = [i for i, m in enumerate(moved) if m]
        pushers = [i for i in idx
                   if self._contact_at([new[j] if j == i else old[j] for j in range(6)])]
        if not pushers:
            pushers = idx
        else:
            rest = [new[j] if moved[j] and j not in pushers else old[j] for j in range(6)]
            if self._contact_at(rest) is not None:
                pushers = idx
        for i in pushers:
            s = servos[i]
            if hand is None or i == 5:
                s.stall(sign(cands[i][0] - s.shaft_ticks))
            cands[i] = (s.shaft_ticks, 0.0)
        if hand is not None and any(i < 5 for i in pushers):
            self._hand = None  # the hand cannot push the arm through: it stops there
        self._event("contact", self._t_next, obstacle=hit[0], part=hit[1],
                    servo_ids=[servos[i].servo_id for i in pushers],
                    joints=[self.model.all_servo_names[i] for i in pushers],
                    by_hand=hand is not None)

    def _contact_at(self, phys: list[float]) -> tuple[str, str] | None:
        servos = self.servos
        q = [s.joint_angle(p) for s, p in zip(servos[:-1], phys)]
        if self._quick_clear(q):  # (before the finger distance: it is not needed then)
            return None
        return self._contact_full(q, self.finger_now(phys[-1]))

    def __repr__(self) -> str:
        ids = ", ".join(str(s.servo_id) for s in self.servos)
        return f"<SimArm {self.model.name} IDs {ids}>"

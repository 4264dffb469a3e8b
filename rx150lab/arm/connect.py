"""How an Arm finds its servos: the port (simulated world, a device, or a shared bus), the IDs,
and the startup the Interbotix driver does (models checked, modes and profile type set, torque
on).

What the driver does at startup, and so the Arm (``Drive.start``):

1. ping every ID and check its model (XM430-W350 at waist/shoulder/elbow, XL430-W250 at the
   wrist and gripper): a missing servo is the bus's ``ServoNotResponding``, a garbled reply
   (two servos on one ID) its ``ServoCommunicationError``, another model ``WrongServoModel``;
2. EEPROM: Operating Mode position on the arm joints and PWM on the gripper, Drive Mode with
   the yaml's reverse bits and the time-based profile bit (Interbotix's ``profile_type: time``)
   on the arm joints; written only where they differ, with torque off (the arm goes limp for
   that moment, so it says so first);
3. RAM: Profile Velocity/Acceleration from moving_time/accel_time (ms), gripper effort 0, each
   joint's Goal Position set to where it is (so turning torque on does not jump), torque on.

The servos' own position limits and velocity limits are read (``safety.Limits``); the Arm keeps
inside them.
"""

from __future__ import annotations

import math
import numbers
import sys
from collections.abc import Mapping, Sequence

import numpy as np

from .. import arguments
from ..dynamixel.bus import ServoBus
from ..dynamixel.control_table import DriveMode, OperatingMode
from ..dynamixel.errors import ArgumentError, ServoCommunicationError
from ..dynamixel.protocol import MAX_ID
from ..model import ArmModel
from .errors import WrongServoModel
from .safety import Limits

__all__ = ["parse_ids", "SECOND_ARM_IDS", "MAX_SPEED_WORDS", "check_speed", "open_bus", "re_id",
           "check_servos", "configure_eeprom", "read_limits"]

#: Where lab 05 puts the second arm's servos: IDs 11-16 (re-IDed with ``rx150lab set-id``).
SECOND_ARM_IDS = {"waist": 11, "shoulder": 12, "elbow": 13, "wrist_angle": 14,
                  "wrist_rotate": 15, "gripper": 16}
#: ``speed`` values meaning "as fast as the host can" (a ManualClock advanced by the Arm's waits)
MAX_SPEED_WORDS = ("max",)

_MODE_CODES = {"position": int(OperatingMode.POSITION), "pwm": int(OperatingMode.PWM)}


def parse_ids(ids, model: ArmModel) -> dict[str, int]:
    """Servo IDs by name: None (the model's, 1-6), a dict of some or all names -> ID, or six
    IDs in joint order (waist .. gripper).

    >>> from rx150lab.model import RX150
    >>> parse_ids({"waist": 11}, RX150)["waist"], parse_ids(range(11, 17), RX150)["gripper"]
    (11, 16)
    """
    names = model.all_servo_names
    if ids is None:
        out = dict(model.servo_ids)
    elif isinstance(ids, Mapping):
        unknown = [n for n in ids if n not in names]
        if unknown:
            raise ValueError(f"ids: {unknown} are not {model.name} servos; the servos are "
                             f"{', '.join(names)}")
        out = {**model.servo_ids, **ids}
    elif isinstance(ids, (str, bytes)) or not isinstance(ids, (Sequence, range, np.ndarray)):
        raise TypeError(f"ids must be a dict of servo name -> ID (e.g. rx150lab.arm."
                        f"SECOND_ARM_IDS) or six IDs in joint order, not {arguments.show(ids)}")
    else:
        seq = list(ids)
        if len(seq) != len(names):
            raise ValueError(f"ids: {len(seq)} IDs given; give {len(names)}, one per servo "
                             f"({', '.join(names)})")
        out = dict(zip(names, seq))
    for n in names:
        out[n] = arguments.integer(out[n], f"ids[{n!r}]", "a servo ID", lo=0, hi=MAX_ID)
    if len(set(out.values())) != len(names):
        raise ValueError(f"ids: {out} gives two servos one ID; every servo needs its own")
    return {n: out[n] for n in names}


def check_speed(speed, clock) -> float:
    """A simulator speed: a number > 0 (x real time) or 'max' / inf (as fast as the host can)."""
    if isinstance(speed, str) and speed.strip().lower() in MAX_SPEED_WORDS:
        return math.inf
    if isinstance(speed, bool) or not isinstance(speed, numbers.Real):
        raise TypeError(f"speed must be a number (times real time) or 'max', not "
                        f"{arguments.show(speed)}")
    s = float(speed)
    if not s > 0:   # NaN too
        raise ValueError(f"speed is {speed!r}; give a number > 0 (1 is real time, 10 ten times "
                         f"faster) or 'max'")
    if clock is not None and s != 1.0:
        raise ValueError("give speed or clock, not both: the clock sets the simulator's speed")
    return s


def open_bus(model: ArmModel, port, speed: float, clock, baud_rate: int, ids: dict[str, int],
             base_pose) -> tuple[ServoBus, bool, object, object]:
    """(bus, whether the Arm owns it, the world or None, the clock its waits use)."""
    if isinstance(port, str) and port == "sim":
        from ..dynamixel.port import open_port

        if math.isinf(speed):
            from ..sim import ManualClock

            clock = ManualClock()
        world, sim_bus, clock = _make_world(speed, clock, base_pose)
        bus = ServoBus(open_port("sim", baud_rate, bus=sim_bus), baud_rate)
        if ids != dict(model.servo_ids):
            re_id(bus, ids, model)
        return bus, True, world, clock
    if speed != 1.0:
        raise ArgumentError(f"speed={speed:g}: {port!r} is not the simulator, and real servos "
                            f"move in real time; leave speed out (or use port='sim')")
    if isinstance(port, ServoBus):
        return port, False, None, clock if clock is not None else _port_clock(port.port)
    if isinstance(port, str):
        return ServoBus(port, baud_rate), True, None, clock
    if all(hasattr(port, m) for m in ("writePort", "readPort", "setBaudRate")):
        return ServoBus(port, baud_rate), False, None, clock if clock is not None else \
            _port_clock(port)
    raise TypeError(f"port must be 'sim', a device name ('/dev/ttyUSB0', 'COM5'), a "
                    f"dynamixel_sdk PortHandler or a ServoBus, not {arguments.show(port)}")


def _port_clock(port):
    """The simulator's clock behind a simulated port (None for a real one), so that the Arm's
    waits advance a ManualClock."""
    sim_bus = getattr(port, "bus", None)
    return getattr(sim_bus, "clock", None)


def _make_world(speed: float, clock, base_pose):
    """A simulated world whose first RX150 stands at ``base_pose``: (world, its bus, clock)."""
    from ..sim import World

    world = World(clock=clock) if clock is not None else World(speed=speed)
    if base_pose is not None:
        world.arms[0].base_pose = base_pose
    return world, world.bus, world.clock


def re_id(bus: ServoBus, ids: dict[str, int], model: ArmModel) -> None:
    """Give a factory-ID arm (1-6) the IDs ``ids``, through the bus, as lab 05 does with
    ``rx150lab set-id``: first to spare IDs (so no two servos ever share one), then to ``ids``."""
    spare = {name: 200 + i for i, name in enumerate(model.all_servo_names)}
    for name in model.all_servo_names:
        bus.set_id(model.servo_ids[name], spare[name])
    for name in model.all_servo_names:
        bus.set_id(spare[name], ids[name])


def check_servos(bus: ServoBus, model: ArmModel, ids: dict[str, int]) -> None:
    """Ping every ID and check its servo model (step 1 of the startup)."""
    for name in model.all_servo_names:
        sid = ids[name]
        try:
            info = bus.ping(sid)
        except ServoCommunicationError as exc:
            exc.args = (f"{exc} If two servos share ID {sid} (two arms on one bus), re-ID the "
                        f"second arm first: alone on the bus, `rx150lab set-id {sid} "
                        f"{sid + 10}` for each of its servos, then Arm(port, ids=...).",)
            raise
        want = model.servo_models[name]
        if info.model_name != want:
            raise WrongServoModel(
                f"servo {sid} answers as an {info.model_name} (model number "
                f"{info.model_number}), but the {model.name}'s {name} is an {want}: this is not "
                f"the arm the Arm expects at these IDs. Check the IDs with `rx150lab scan` "
                f"(each joint's ID is in `rx150lab info --model`), or pass ids=... .")


def read_limits(bus: ServoBus, model: ArmModel, ids: dict[str, int]) -> Limits:
    """The joints' limits: the model's, narrowed to the servos' own Min/Max Position Limit and
    Velocity Limit (EEPROM)."""
    servo_lo, servo_hi, vmax = [], [], []
    for name in model.joint_names:
        sid = ids[name]
        servo_lo.append(bus.read(sid, "min_position_limit", si=True))
        servo_hi.append(bus.read(sid, "max_position_limit", si=True))
        cap = bus.read(sid, "velocity_limit", si=True)
        j = model.joint_index(name)
        vmax.append(min(float(model.velocity_limits[j]), cap) if cap > 0 else
                    float(model.velocity_limits[j]))
    joint_ids = tuple(ids[name] for name in model.joint_names)
    return Limits.of(model, joint_ids, servo_lo, servo_hi, vmax)


def configure_eeprom(bus: ServoBus, model: ArmModel, ids: dict[str, int]) -> None:
    """Operating Mode and Drive Mode as the driver sets them (step 2 of the startup)."""
    changes = []
    for name in model.all_servo_names:
        sid = ids[name]
        mode = _MODE_CODES[model.operating_modes[name]]
        drive = bus.read(sid, "drive_mode")
        want = (drive & ~int(DriveMode.REVERSE)) | (int(DriveMode.REVERSE) if model.reverse[name]
                                                     else 0)
        if name in model.joint_names:
            want |= int(DriveMode.TIME_BASED_PROFILE)
        have = bus.read(sid, "operating_mode")
        if have != mode:
            changes.append((sid, name, "operating_mode", have, mode))
        if want != drive:
            changes.append((sid, name, "drive_mode", drive, want))
    if not changes:
        return
    on = [sid for sid, *_ in changes if bus.read(sid, "torque_enable", check_alert=False)]
    what = "; ".join(f"servo {sid} ({name}) {reg} {a} -> {b}" for sid, name, reg, a, b in changes)
    print(f"Arm: setting the servos as Interbotix's driver does (EEPROM): {what}."
          + (f" Torque goes off on servo(s) {sorted(set(on))} for the write: support the arm."
             if on else ""), file=sys.stderr)
    bus.torque_off(sorted({sid for sid, *_ in changes}))
    for sid, _, reg, _, value in changes:
        bus.write(sid, reg, value)

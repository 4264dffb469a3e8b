"""A whole simulated RX150: six servos configured as Trossen ships them and the Interbotix driver
leaves them, on a bus, optionally with their EEPROM kept in a file.

>>> from rx150lab.sim import ManualClock
>>> bus = simulated_rx150(clock=ManualClock())
>>> [s.servo_id for s in bus.servos], bus.servos[1].register("present_position")
([1, 2, 3, 4, 5, 6], 875)
"""

from __future__ import annotations

from .. import arguments
from ..dynamixel import protocol as P
from ..dynamixel.arm_eeprom import expected_eeprom
from ..model import RX150, ArmModel
from .eeprom import EepromFile
from .physics import SimArm
from .servo import SimServo
from .wire import SimBus

__all__ = ["simulated_rx150", "configure_eeprom"]


def configure_eeprom(servo: SimServo, joint: str, model: ArmModel = RX150) -> None:
    """Set a servo's EEPROM as the arm's maker ships it and its driver leaves it.

    The RX150's (Interbotix's ``rx150.yaml`` and motor config): the arm's baud rate and Return
    Delay Time, Drive Mode reverse bit on the mirrored joints plus the time-based profile bit on
    the five arm joints (group "arm": profile_type time), position mode on the arm and PWM mode
    on the gripper, the yaml's position limits and Velocity Limit, no Secondary ID.
    """
    if not isinstance(servo, SimServo):
        raise TypeError(f"servo must be a SimServo, got {type(servo).__name__}")
    if joint not in model.all_servo_names:
        raise KeyError(f"{joint!r} is not a servo of the {model.name}; the servos are "
                       f"{', '.join(model.all_servo_names)}")
    for name, value in expected_eeprom(joint, model).items():
        servo.poke(name, value)
    servo.reboot()  # RAM to the power-on defaults of the new EEPROM


def simulated_rx150(bus: SimBus | None = None, ids: dict | None = None, clock=None,
                    eeprom_path=None, base_pose=None) -> SimBus:
    """A simulated RX150 on a bus, as Trossen ships it and the Interbotix driver leaves it.

    IDs 1-6 (``ids={"waist": 11, ...}`` changes some), XM430-W350 at waist/shoulder/elbow and
    XL430-W250 at wrist_angle/wrist_rotate/gripper, 1 Mbps, Return Delay Time 0, the yaml's
    position limits and Velocity Limit 131, Drive Mode reverse bit on shoulder, elbow and
    wrist_angle plus the time-based profile bit on the five arm joints, position mode on the arm
    and PWM mode on the gripper. RAM is at power-on defaults (torque off, profiles 0) and the arm
    rests at the sleep pose, gripper at 0 rad.

    ``bus`` adds the arm to an existing bus (same IDs collide: re-ID one arm first, as in lab 05);
    ``clock`` is a fresh bus's clock (``ManualClock()`` for tests; the wall clock by default);
    ``eeprom_path`` keeps the EEPROM in a JSON file, so that an ID or baud change survives a
    "power cycle" (calling ``simulated_rx150(eeprom_path=...)`` again); when the file exists its
    contents win over ``ids``, and a file that cannot be used is refused (``EepromFileError``),
    never overwritten. ``base_pose`` (4x4) places the arm in the world. The new arm is
    ``bus.arms[-1]``.
    """
    if bus is not None and not isinstance(bus, SimBus):
        raise TypeError(f"bus must be a SimBus (or None for a new one), got {type(bus).__name__}")
    if bus is not None and clock is not None and clock is not bus.clock:
        raise ValueError("simulated_rx150(bus=..., clock=...): the arm runs on the bus's clock; "
                         "leave clock out")
    model = RX150
    if ids is None:
        ids = {}
    if not isinstance(ids, dict):
        raise TypeError(f"ids must be a dict of servo name -> ID, e.g. {{'waist': 11}}, got "
                        f"{type(ids).__name__} {ids!r}")
    unknown = [n for n in ids if n not in model.all_servo_names]
    if unknown:
        raise KeyError(f"{unknown} are not RX150 servos; the servos are "
                       f"{', '.join(model.all_servo_names)}")
    ids = {n: arguments.integer(v, f"ids[{n!r}]", "a servo ID", lo=0, hi=P.MAX_ID)
           for n, v in ids.items()}
    if base_pose is not None:
        base_pose = arguments.pose_matrix(base_pose, "base_pose")
    bus = bus if bus is not None else SimBus(clock)
    rest = dict(zip(model.joint_names, model.sleep.tolist(), strict=True))
    servos = {}
    for name in model.all_servo_names:
        s = SimServo(model.servo_models[name], ids.get(name, model.servo_ids[name]),
                     bus.servo_clock, reverse_mount=model.reverse[name],
                     position_rad=rest.get(name, 0.0), name=name)
        configure_eeprom(s, name, model)
        servos[name] = s
    if eeprom_path is not None:
        store = EepromFile(eeprom_path, servos, model.name)
        if not store.load():
            store.create()
        for s in servos.values():
            s.on_eeprom_change = store.save
    arm = SimArm(list(servos.values()), model, base_pose, bus.servo_clock)
    bus.add_arm(arm)
    return bus

"""The EEPROM an arm's servos should hold: the maker's and the Interbotix driver's settings.

One place for these facts: the simulator sets its servos up with them (``rx150lab.sim``) and
``rx150lab doctor`` checks a real arm against them. The RX150's come from Interbotix's
``rx150.yaml`` and motor config: the arm's baud rate, Return Delay Time 0, Drive Mode reverse bit
on the mirrored joints plus the time-based profile bit on the five arm joints, position mode on
the arm and PWM on the gripper, the yaml's position limits and Velocity Limit, no Secondary ID.

>>> from rx150lab.model import RX150
>>> expected_eeprom("gripper", RX150)["operating_mode"], expected_eeprom("waist")["drive_mode"]
(16, 4)
"""

from __future__ import annotations

from ..model import RX150, ArmModel
from .control_table import BAUD_RATES, OPERATING_MODES

__all__ = ["expected_eeprom", "REVERSE_BIT", "TIME_BASED_BIT", "NO_SECONDARY_ID"]

REVERSE_BIT, TIME_BASED_BIT = 0x01, 0x04
#: Secondary ID 255 (or anything above 252): none
NO_SECONDARY_ID = 255


def expected_eeprom(joint: str, model: ArmModel = RX150) -> dict[str, int]:
    """Register name -> raw value the servo at ``joint`` should hold (in the order to write
    them)."""
    if joint not in model.all_servo_names:
        raise KeyError(f"{joint!r} is not a servo of the {model.name}; the servos are "
                       f"{', '.join(model.all_servo_names)}")
    mode = next(v for v, n in OPERATING_MODES.items() if n == model.operating_modes[joint])
    lo, hi = model.position_limit_ticks[joint]
    return {
        "baud_rate": next(k for k, v in BAUD_RATES.items() if v == model.baud_rate),
        "return_delay_time": model.return_delay_time,
        "drive_mode": (REVERSE_BIT if model.reverse[joint] else 0)
        | (TIME_BASED_BIT if joint in model.joint_names else 0),
        "operating_mode": mode,
        "min_position_limit": lo,
        "max_position_limit": hi,
        "velocity_limit": model.velocity_limit_register[joint],
        "secondary_id": NO_SECONDARY_ID,
    }

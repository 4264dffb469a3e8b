"""Torque, operating modes and motion profiles of the servos.

Part of ``ServoBus`` (a base class). Operating Mode and Drive Mode are EEPROM registers, written
only with torque off: these methods turn torque off for the write and back on where it was on
(also when the write fails). ``ids=None`` is the arm's joints; ``"all"`` adds the gripper.

>>> from rx150lab.dynamixel import ServoBus
>>> bus = ServoBus("sim")
>>> bus.set_profile_type("waist", "time")
>>> bus.set_profile("waist", moving_time=2.0, accel_time=0.3)
>>> bus.read(1, "profile_velocity"), bus.read(1, "profile_acceleration", si=True)
(2000, 0.3)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .. import arguments, units
from .control_table import OPERATING_MODES, TIME_BASED_PROFILE_MAX_MS, DriveMode
from .errors import ARGUMENT_ERRORS, ArgumentError, ServoAccessError, ServoRangeError, servo_label
from .servo_ids import Ids, ServoRef

__all__ = ["Configuration", "PROFILE_TYPES", "MAX_PROFILE_TIME"]

#: ``set_profile_type`` choices: Drive Mode bit 2 set ("time") or clear ("velocity").
PROFILE_TYPES = ("time", "velocity")
#: The longest move a time-based profile can take (Profile Velocity at most 32737 ms).
MAX_PROFILE_TIME = TIME_BASED_PROFILE_MAX_MS / 1000


def _mode_number(mode: str | int) -> int:
    if isinstance(mode, str):
        codes = [c for c, n in OPERATING_MODES.items() if n == mode]
        if not codes:
            raise ArgumentError(f"mode: {mode!r} is not an operating mode; the modes are "
                                f"{', '.join(OPERATING_MODES.values())}")
        return codes[0]
    return arguments.integer(mode, "mode", lo=0, hi=255, errors=ARGUMENT_ERRORS)


class Configuration:
    """Torque, modes and profiles (part of ServoBus)."""

    def torque_on(self, ids: Ids = None) -> None:
        """Torque Enable = 1: the servos hold their Goal Position. A servo with a hardware error
        refuses (ServoHardwareError says what to fix and to reboot)."""
        for i in self._ids(ids):
            self.write(i, "torque_enable", 1)

    def torque_off(self, ids: Ids = None) -> None:
        """Torque Enable = 0: the servos go limp (support the arm). Works on a tripped servo."""
        for i in self._ids(ids):
            self.write(i, "torque_enable", 0, check_alert=False)

    def torque_enabled(self, ids: Ids = None) -> np.ndarray:
        """Torque Enable of several servos, as booleans."""
        ids = self._ids(ids)
        return np.array([bool(self.read(i, "torque_enable", check_alert=False)) for i in ids])

    def _with_torque_off(self, ids: tuple[int, ...], change: Callable[[int], None]) -> None:
        """Torque off, ``change(id)`` each servo's EEPROM, torque back on where it was on (also
        when a change fails, unless the port itself failed)."""
        was_on = [i for i, on in zip(ids, self.torque_enabled(ids)) if on]
        self.torque_off(ids)
        try:
            for i in ids:
                change(i)
        except BaseException:
            if was_on and self._lost is None:
                try:
                    self.torque_on(was_on)
                except Exception:  # noqa: BLE001 - the first error is the one to report
                    pass
            raise
        if was_on:
            self.torque_on(was_on)

    def _mode_code(self, servo_id: int, mode: str | int) -> int:
        code = _mode_number(mode)
        table = self.table(servo_id)
        if code not in table.operating_modes:
            modes = ", ".join(f"{n} ({c})" for c, n in table.operating_modes.items())
            raise ServoRangeError(servo_id, f"{servo_label(servo_id)} is an {table.model_name}, "
                                            f"which has no operating mode {mode!r}; its modes "
                                            f"are {modes}. Nothing was sent.")
        return code

    def set_operating_mode(self, ids: Ids, mode: str | int) -> None:
        """Operating Mode (11): "position", "velocity", "pwm", "extended_position", and on the
        XM430 also "current" and "current_based_position". It is an EEPROM register: torque goes
        off for the write and back on where it was on. Modes a model lacks are refused first.

        >>> from rx150lab.dynamixel import ServoBus
        >>> bus = ServoBus("sim")
        >>> bus.set_operating_mode(4, "current")
        Traceback (most recent call last):
        ...
        rx150lab.dynamixel.errors.ServoRangeError: servo 4 (wrist_angle) is an XL430-W250, ...
        """
        ids = self._ids(ids)
        _mode_number(mode)   # a typo is refused before any servo is asked
        codes = {i: self._mode_code(i, mode) for i in ids}
        self._with_torque_off(ids, lambda i: self.write(i, "operating_mode", codes[i]))

    def operating_mode(self, servo_id: ServoRef) -> str:
        """The servo's operating mode, by name."""
        servo_id = self._sid(servo_id)
        return OPERATING_MODES.get(self.read(servo_id, "operating_mode"), "unknown")

    def set_profile_type(self, ids: Ids, profile_type: str) -> None:
        """Drive Mode bit 2: "time" (Profile Velocity/Acceleration are the move and ramp times,
        as Interbotix sets the arm) or "velocity" (they are a velocity and an acceleration).
        EEPROM: torque goes off for the write and back on where it was on."""
        if not isinstance(profile_type, str) or profile_type not in PROFILE_TYPES:
            raise ArgumentError(f"profile_type: {profile_type!r}; give 'time' (moves take a set "
                                f"time, as Interbotix uses the arm) or 'velocity'")
        ids = self._ids(ids)
        bit = DriveMode.TIME_BASED_PROFILE

        def change(i):
            mode = self.read(i, "drive_mode")
            new = mode | bit if profile_type == "time" else mode & ~bit
            if new != mode:
                self.write(i, "drive_mode", int(new))

        self._with_torque_off(ids, change)

    def _require_profile_type(self, ids: tuple[int, ...], time_based: bool) -> None:
        wrong = [i for i in ids if self._time_based(i) != time_based]
        if wrong:
            kind = "time" if time_based else "velocity"
            raise ServoAccessError(
                wrong[0],
                f"{servo_label(wrong[0])} uses the {'velocity' if time_based else 'time'}-based "
                f"profile (Drive Mode bit 2), so these values would mean something else. Switch "
                f"with `bus.set_profile_type({list(wrong)}, {kind!r})` first (an EEPROM write: "
                f"torque goes off for a moment, so support the arm).")

    def set_profile(self, ids: Ids, moving_time: float, accel_time: float = 0.0) -> None:
        """Time-based profile (Interbotix's ``set_trajectory_time``): every move takes
        ``moving_time`` seconds, ramping up and down over ``accel_time`` seconds (0 = constant
        velocity; ``moving_time`` 0 = a step, as fast as the servo can). ``accel_time`` must be
        at most half of ``moving_time`` (the firmware would clip it); both at most 32.737 s.

        >>> from rx150lab.dynamixel import ServoBus
        >>> ServoBus("sim").set_profile(1, moving_time=1.0, accel_time=0.6)
        Traceback (most recent call last):
        ...
        rx150lab.dynamixel.errors.ArgumentError: accel_time = 0.6 s: accel_time must be ...
        """
        moving_time = arguments.real_scalar(moving_time, "moving_time", lo=0.0,
                                            hi=MAX_PROFILE_TIME, unit="s",
                                            errors=ARGUMENT_ERRORS)
        accel_time = arguments.real_scalar(accel_time, "accel_time", lo=0.0,
                                           hi=moving_time / 2, unit="s",
                                           hint=f"at most half of moving_time={moving_time:g} s",
                                           errors=ARGUMENT_ERRORS)
        self.set_profile_ms(ids, units.seconds_to_profile_ms(moving_time),
                            units.seconds_to_profile_ms(accel_time))

    def set_profile_ms(self, ids: Ids, velocity_ms: int, acceleration_ms: int = 0) -> None:
        """Time-based profile in the registers' own unit: Profile Velocity (the move's time)
        and Profile Acceleration (the ramp), whole ms, 0..32737. A ramp over half the move is
        clipped so by the firmware (``servo_profile.time_based_profile``).

        >>> from rx150lab.dynamixel import ServoBus
        >>> bus = ServoBus("sim"); bus.set_profile_type(1, "time")
        >>> bus.set_profile_ms(1, 1500, 200); bus.read(1, "profile_velocity")
        1500
        """
        velocity_ms = arguments.integer(velocity_ms, "velocity_ms", "a time in whole ms", lo=0,
                                        hi=TIME_BASED_PROFILE_MAX_MS, errors=ARGUMENT_ERRORS)
        acceleration_ms = arguments.integer(acceleration_ms, "acceleration_ms",
                                            "a time in whole ms", lo=0,
                                            hi=TIME_BASED_PROFILE_MAX_MS, errors=ARGUMENT_ERRORS)
        ids = self._ids(ids)
        self._require_profile_type(ids, time_based=True)
        self.sync_write(ids, "profile_acceleration", acceleration_ms)
        self.sync_write(ids, "profile_velocity", velocity_ms)

    def set_velocity_profile(self, ids: Ids, velocity: float, acceleration: float = 0.0) -> None:
        """Velocity-based profile: move at up to ``velocity`` rad/s with ``acceleration`` rad/s²
        ramps (0 = no limit; velocity 0 = a step, as fast as the servo can)."""
        velocity = arguments.real_scalar(velocity, "velocity", lo=0.0, hi=1e4, unit="rad/s",
                                         errors=ARGUMENT_ERRORS)
        acceleration = arguments.real_scalar(acceleration, "acceleration", lo=0.0, hi=1e6,
                                             unit="rad/s²", errors=ARGUMENT_ERRORS)
        ids = self._ids(ids)
        self._require_profile_type(ids, time_based=False)
        self.sync_write(ids, "profile_acceleration", acceleration, si=True)
        self.sync_write(ids, "profile_velocity", velocity, si=True)

"""How a simulated servo moves and what it measures as time passes.

``ServoMotion`` is the half of ``SimServo`` that runs on the clock: the move its goal registers
planned (``servo_profile``), hard stops and obstacles that block it, the bus watchdog, overload
(a load above stall torque, or pushing against an obstacle, for ``OVERLOAD_TIME_S``), and the
live registers it reports (Present Position / Velocity / Current or Load / PWM, Moving, Moving
Status, Position Trajectory). The other half, what a write or an instruction does to the
registers, is ``servo.py``.

Positions are kept in ticks of the shaft (``shaft_ticks``, a float: others read it, never set
it); ``_to_reg`` and ``_from_reg`` apply the reverse bit and Homing Offset to make the Present
Position register.
"""

from __future__ import annotations

import math
import struct

from .. import servo_profile as profile
from ..dynamixel.control_table import HARDWARE_ERROR_BITS, TABLE_SIZE, XM430_W350
from ..units import (
    CENTER_TICKS,
    CURRENT_UNIT_MA,
    RAD_PER_TICK,
    VELOCITY_UNIT_RPM,
    VOLTAGE_UNIT_V,
    WATCHDOG_UNIT_S,
)
from .registers import (
    ADDR_DRIVE_MODE,
    ADDR_HARDWARE_ERROR,
    ADDR_OPERATING_MODE,
    ADDR_SHUTDOWN,
    ADDR_TORQUE,
    ADDR_WATCHDOG,
    DRIVE_REVERSE,
    DRIVE_TIME_BASED,
    INDIRECT_DATA_START,
    MODE_PWM,
    MODE_VELOCITY,
    POSITION_MODES,
)

__all__ = ["ServoMotion", "OVERLOAD_TIME_S"]

#: a load above stall torque (or pushing against an obstacle) this long trips Overload
OVERLOAD_TIME_S = 0.5
#: Hardware Error Status bit of Overload (bit 5)
_OVERLOAD = 1 << next(b for b, n in HARDWARE_ERROR_BITS.items() if n == "Overload")
#: full duty cycle in Goal PWM units (100 %)
PWM_FULL = XM430_W350["pwm_limit"].max
#: The measured registers, 120 (Realtime Tick) to 146 (Present Temperature), packed in one go.
#: Present Current (XM430) and Present Load (XL430) share address 126 and its format.
_LIVE = struct.Struct("<HBBhhiiiiHB")
_LIVE_ADDRESS = XM430_W350["realtime_tick"].address
_LIVE_END = _LIVE_ADDRESS + _LIVE.size
assert _LIVE_END == XM430_W350["present_temperature"].end
#: Present Velocity (128) and Present Position (132), the registers a control loop reads
_KINEMATIC = struct.Struct("<ii")
_VELOCITY_ADDRESS = XM430_W350["present_velocity"].address
assert XM430_W350["present_position"].address == _VELOCITY_ADDRESS + 4
#: ticks/s per velocity register unit (0.229 rev/min)
_VU = profile.VELOCITY_UNIT_RAD_S / RAD_PER_TICK
_TEMPERATURE_C = 30
_INPUT_VOLTAGE_V = 12.0
_INT32_MIN, _INT32_MAX = -(1 << 31), (1 << 31) - 1


def _clamp32(v: int) -> int:
    return v if _INT32_MIN <= v <= _INT32_MAX else max(_INT32_MIN, min(_INT32_MAX, v))


def sign(x: float) -> float:
    """1, -1 or 0 (a float)."""
    return 1.0 if x > 0 else -1.0 if x < 0 else 0.0


class ServoMotion:
    """A servo on the clock: its move, what stops it, its faults and its live registers.

    The state (set up by ``SimServo``): ``shaft_ticks`` (where the shaft is, as last stepped; an
    arm reads it, and sets it only through ``end_step``) and ``_vel`` (shaft ticks and ticks/s),
    ``_motion`` (the planned move or None), ``_blocked`` / ``_push_dir`` (held by an obstacle),
    ``_t`` (the time it has been brought up to), and the register file ``_mem``; for a servo in
    an arm, ``_owner_step`` (the arm's step) and ``on_fault``. ``input_voltage_v`` and
    ``temperature_c`` are what Present Input Voltage and Present Temperature report (a steady
    bench supply and a cool servo unless ``SimServo.set_conditions`` says otherwise).
    """

    input_voltage_v: float = _INPUT_VOLTAGE_V
    temperature_c: float = _TEMPERATURE_C
    #: driven by its arm's dynamics (``drive.ArmDynamics``) rather than following its profile
    dynamic: bool = False
    #: counts the writes and events that may change what the servo does (an arm at rest
    #: steps again when it changes)
    writes: int = 0
    _hold: float = 0.0
    _motor_nm: float | None = None
    _motor_u_nm: float = 0.0
    #: the firmware's law as the registers set it (``firmware.law``), with the writes it is for
    law_cache: tuple | None = None

    def set_motor_output(self, torque_nm: float | None, u_nm: float) -> None:
        """What the motor did in the arm's last step (N m, joint sign): its torque on the
        joint and the law's output before back-EMF (Present Current / Load and PWM report
        them); None while an obstacle holds it (it pushes at stall torque then)."""
        self._motor_nm, self._motor_u_nm = torque_nm, u_nm

    def reference(self, t: float) -> tuple[float, float]:
        """The Position Trajectory and Velocity Trajectory (shaft ticks, ticks/s) at ``t``:
        the profile's sample, or where the servo holds."""
        m = self._motion
        if m is None or not self._mem[ADDR_TORQUE]:
            return self._hold, 0.0
        return m.sample(t)

    def watchdog(self, t: float) -> None:
        """Trip the bus watchdog if it expired by ``t``."""
        if self._mem[ADDR_WATCHDOG]:
            self._watchdog_check(t)

    @property
    def _reg_sign(self) -> float:
        """-1 with the Drive Mode reverse bit (positions mirrored), else 1."""
        return -1.0 if self._mem[ADDR_DRIVE_MODE] & DRIVE_REVERSE else 1.0

    def _to_reg(self, phys: float) -> float:
        """Shaft position (ticks) -> Present Position register value (float)."""
        return CENTER_TICKS + self._reg_sign * (phys - CENTER_TICKS) + self._homing

    def _from_reg(self, ticks: float) -> float:
        return CENTER_TICKS + self._reg_sign * (ticks - self._homing - CENTER_TICKS)

    def joint_angle(self, phys: float) -> float:
        """The joint angle (rad, the arm's joint sign) of a shaft position (ticks)."""
        return self.mount_sign * (phys - CENTER_TICKS) * RAD_PER_TICK

    def phys_of_joint(self, q: float) -> float:
        """The shaft position (ticks) of a joint angle (rad)."""
        return CENTER_TICKS + self.mount_sign * float(q) / RAD_PER_TICK

    # -- the arm's side: an arm steps its servos together ------------------------------------
    def end_step(self, ticks: float, ticks_per_s: float, t_prev: float, t: float,
                 load_nm: float) -> None:
        """The arm's step from ``t_prev`` to ``t`` is done: the shaft is where the step found
        it may go (after the obstacle checks), moving at ``ticks_per_s``, under the load (N·m,
        joint sign) of the arm's pose (overload bookkeeping), and the servo is at ``t``."""
        self.shaft_ticks, self._vel = ticks, ticks_per_s
        self._t = t
        # overload bookkeeping for (t_prev, t] under that load
        self._load_nm = load_nm
        # PWM mode sets the output whatever the load: no overload there
        stall = self.table.stall_torque_nm
        if self.dynamic and self._motor_nm is not None:
            # its motor at its limit (against an obstacle, or a load it cannot hold)
            pushing = abs(self._motor_nm) >= 0.99 * min(stall, self.motor.stall_torque(
                self.input_voltage_v))
        else:
            pushing = self._blocked
        over = self._mem[ADDR_TORQUE] and self._mem[ADDR_OPERATING_MODE] != MODE_PWM and (
            pushing or abs(load_nm) > stall)
        if not over:
            self._overload_since = None
            return
        if self._overload_since is None:
            self._overload_since = t_prev
        if t - self._overload_since >= OVERLOAD_TIME_S:
            self._hardware_error(_OVERLOAD, t)

    # -- time -------------------------------------------------------------------------------
    def step(self, now: float) -> None:
        """Bring the servo up to time ``now`` (seconds). A servo of an arm is stepped by its
        arm, all six together (``SimServo.join``): this asks the arm."""
        try:
            if now <= self._t:
                return  # already there: every servo touched by one packet sees the same instant
        except TypeError:
            raise TypeError(f"now must be a time in seconds, got {now!r}") from None
        if not math.isfinite(now):
            raise ValueError(f"now must be a finite time in seconds, got {now!r}")
        if self._owner_step is not None:
            self._owner_step(now)
        else:  # a servo on its own: no obstacle, the load the outside world applies
            p, v = self.propose(now)
            self.end_step(p, v, self._t, now, self._external_torque_nm)

    def active(self, t: float) -> bool:
        """Whether the servo is driving its shaft at ``t`` (so its arm steps finely)."""
        m = self._motion
        return (m is not None and not self._blocked and self._mem[ADDR_TORQUE] != 0
                and (t < m.end or m.final_v != 0.0))

    def _watchdog_check(self, t: float) -> None:
        wd = self._mem[ADDR_WATCHDOG]  # Bus Watchdog: -1 (0xFF) once tripped
        if wd == 0 or wd > 127 or self._watchdog_tripped or not self._mem[ADDR_TORQUE]:
            return
        expiry = self._last_instruction + wd * WATCHDOG_UNIT_S
        if t > expiry:
            where = None
            if self._motion is not None and not self._blocked:
                where = self._motion.sample(max(expiry, self._motion.t_start))[0]
                if not self.dynamic:
                    self.shaft_ticks = where
            self._stop()
            if where is not None:
                self._hold = where   # it holds where its trajectory was when it expired
            self._watchdog_tripped = True
            self._set("bus_watchdog", -1)

    def propose(self, t: float) -> tuple[float, float]:
        """Where the servo would be at t (position, velocity), before the arm checks obstacles:
        the watchdog and the hard stops applied."""
        if self._mem[ADDR_WATCHDOG]:  # 0, no watchdog, is the common case
            self._watchdog_check(t)
        p, v = self._candidate(t)
        stops = self._hard_stops
        if stops is not None:
            lo, hi = self.phys_of_joint(stops[0]), self.phys_of_joint(stops[1])
            if lo > hi:
                lo, hi = hi, lo
            if not lo <= p <= hi:
                self.stall(sign(p - self.shaft_ticks))
                p, v = max(lo, min(hi, p)), 0.0
        return p, v

    def travel_ticks(self, t0: float, t1: float) -> float:
        """How far (shaft ticks, both ways counted) its profile would take the shaft over
        [t0, t1]: an upper bound on the step's motion, which hard stops and obstacles only
        shorten."""
        m = self._motion
        if m is None or self._blocked or not self._mem[ADDR_TORQUE]:
            return 0.0
        return m.travel(t0, t1)

    def _candidate(self, t: float) -> tuple[float, float]:
        if self._motion is None or self._blocked or not self._mem[ADDR_TORQUE]:
            return self.shaft_ticks, 0.0
        return self._motion.sample(t)

    def stall(self, direction: float) -> None:
        """An obstacle holds the shaft; the motor pushes towards ``direction`` (its sign)."""
        if not self._blocked:
            self.writes += 1
        self._blocked = True
        self._push_dir = direction or self._push_dir
        self._vel = 0.0

    def push_direction(self) -> float:
        """The shaft direction (1.0, -1.0, 0.0) a stalled servo was moving in when it met what
        holds it."""
        return self._push_dir if self._blocked else 0.0

    def release(self) -> None:
        """What held the shaft lets go (a dynamic joint pulled away from it)."""
        if self._blocked:
            self._blocked = False
            self.writes += 1

    @property
    def stalled(self) -> bool:
        """Whether an obstacle (or a hard stop) holds the shaft where it is."""
        return self._blocked

    def pushing(self) -> float:
        """The direction (joint sign: 1.0 or -1.0) a stalled servo with torque on pushes in,
        else 0.0 (a gripper squeezing a block pushes closed, -1)."""
        if not (self._blocked and self._mem[ADDR_TORQUE]):
            return 0.0
        return sign(self._push_dir * self.mount_sign)

    def resume(self) -> None:
        """What held the shaft is gone: a stalled servo with torque on drives on towards its
        goal (its move planned afresh from where it is)."""
        if self._blocked and self._mem[ADDR_TORQUE]:
            mode = self._mem[ADDR_OPERATING_MODE]
            self._goal_changed("goal_pwm" if mode == MODE_PWM else "goal_position")

    def _stop(self) -> None:
        """Stop where it is (PV = PA = 0): hold the present position."""
        self._motion = None
        self._blocked = False
        self._vel = 0.0
        self._hold = self.shaft_ticks
        self.writes += 1

    def _holding_torque(self, load_nm: float) -> float:
        """Torque the motor makes (N·m, joint sign): against the load, or pushing when blocked."""
        if not self.torque_enabled:
            return 0.0
        if self._mem[ADDR_OPERATING_MODE] == MODE_PWM:
            # PWM mode: the output is the duty cycle, whatever the load, moving or stalled on
            # an obstacle (a gripper holding a block squeezes with its Goal PWM)
            return self._get("goal_pwm") / PWM_FULL * self.table.stall_torque_nm \
                * self._reg_sign * self.mount_sign
        if self.dynamic and self._motor_nm is not None:
            return self._motor_nm   # what its law makes, against an obstacle too
        if self._blocked:
            return self._push_dir * self.mount_sign * self.table.stall_torque_nm
        return -load_nm

    def _hardware_error(self, bit: int, t: float | None = None) -> None:
        new = not self._mem[ADDR_HARDWARE_ERROR] & bit
        self._mem[ADDR_HARDWARE_ERROR] |= bit
        self._overload_since = None
        if self._mem[ADDR_SHUTDOWN] & bit:
            self._set("torque_enable", 0)
            self._stop()
        if new and self.on_fault is not None:
            self.on_fault(self, bit, self._t if t is None else t)

    # -- live registers ---------------------------------------------------------------------
    def _refresh(self) -> None:
        """Write the measured values (position, velocity, current, ...) into the table."""
        now = self._t
        reg_sign = self._reg_sign
        vel_units = reg_sign * self._vel / _VU
        torque_on = bool(self._mem[ADDR_TORQUE])
        m = self._motion if torque_on else None
        if m is not None:
            tp, tv = m.sample(now)
            ongoing = now < m.end
        else:
            tp, tv, ongoing = self.shaft_ticks, 0.0, False
        present = self._to_reg(self.shaft_ticks)
        moving = ongoing or abs(vel_units) > self._get("moving_threshold")
        in_position = (not ongoing and not self._blocked
                       and abs(self._get("goal_position") - present) < 1.0)
        mode = self._mem[ADDR_OPERATING_MODE]
        status = int(in_position and mode in POSITION_MODES) | (int(ongoing) << 1) \
            | (int(self._blocked) << 3) | ((m.shape if m is not None else 0) << 4)
        tau_reg = self._holding_torque(self._load_nm) * self.mount_sign * reg_sign
        stall = self.table.stall_torque_nm
        if self._has_current:
            amps = tau_reg / self.motor.torque_constant_nm_per_a
            limit = self._get("current_limit")
            effort = max(-limit, min(limit, round(amps * 1000 / CURRENT_UNIT_MA)))
        else:  # XL430: Present Load, 0.1 % of stall torque
            effort = max(-1000, min(1000, round(tau_reg / stall * 1000)))
        if not torque_on:
            pwm = 0
        elif mode == MODE_PWM:
            pwm = self._get("goal_pwm")
        elif self.dynamic and self._motor_nm is not None:
            pwm = round(self._motor_u_nm * self.mount_sign * reg_sign
                        / self.motor.torque_per_pwm(self.input_voltage_v))
        else:
            no_load = self.table.no_load_speed_rpm / VELOCITY_UNIT_RPM
            pwm = round(PWM_FULL * (tau_reg / stall + vel_units / no_load))
        limit = self._get("pwm_limit")
        _LIVE.pack_into(
            self._mem, _LIVE_ADDRESS,
            int((now - self._boot) * 1000) % 32768, int(moving), status,
            max(-limit, min(limit, pwm)), effort, _clamp32(round(vel_units)),
            _clamp32(round(present)), _clamp32(round(reg_sign * tv / _VU)),
            _clamp32(round(self._to_reg(tp))), round(self.input_voltage_v / VOLTAGE_UNIT_V),
            round(self.temperature_c))

    def _v_cap(self) -> float:
        """Fastest the servo turns (ticks/s): no-load speed or Velocity Limit, the lower."""
        return profile._servo_speed_cap(self.table.no_load_speed_rpm,
                                       self._get("velocity_limit")) / RAD_PER_TICK

    def _goal_changed(self, name: str) -> None:
        if not self.torque_enabled:
            return
        mode = self._mem[ADDR_OPERATING_MODE]
        now = self._t
        if name == "goal_position" and mode in POSITION_MODES:
            self._motion = profile._profile_move(
                self.shaft_ticks, self._vel, self._from_reg(self._get("goal_position")),
                self._get("profile_velocity"), self._get("profile_acceleration"),
                bool(self._mem[ADDR_DRIVE_MODE] & DRIVE_TIME_BASED), self._v_cap(), RAD_PER_TICK,
                now)
        elif name == "goal_velocity" and mode == MODE_VELOCITY:
            a = profile.velocity_based_acceleration(self._get("profile_acceleration"))
            cap = self._v_cap()
            v = self._reg_sign * self._get("goal_velocity") * _VU
            self._motion = profile._plan_velocity(self.shaft_ticks, self._vel,
                                                  max(-cap, min(cap, v)), a / RAD_PER_TICK, now)
        elif name == "goal_pwm" and mode == MODE_PWM:
            no_load = profile._servo_speed_cap(self.table.no_load_speed_rpm, 0) / RAD_PER_TICK
            v = self._reg_sign * self._get("goal_pwm") / PWM_FULL * no_load
            self._motion = profile._plan_velocity(self.shaft_ticks, self._vel, v, math.inf, now)
        else:
            return
        m = self._motion
        self._blocked = False
        self.writes += 1
        self._push_dir = sign(m.final_v) if m.final_v else sign(m.final_p - self.shaft_ticks)

    # -- reads: the live registers brought up to date first
    def read_now(self, address: int, length: int) -> tuple[int, bytes]:
        """``read`` of a servo already brought up to the present (SimBus steps every servo that
        hears a packet at the packet's instant, then answers through these)."""
        end = address + length
        if _VELOCITY_ADDRESS <= address and end <= _VELOCITY_ADDRESS + 8:
            # the common case, Present Velocity / Position only: skip the rest
            _KINEMATIC.pack_into(self._mem, _VELOCITY_ADDRESS,
                                 _clamp32(round(self._reg_sign * self._vel / _VU)),
                                 _clamp32(round(self._to_reg(self.shaft_ticks))))
        elif 0 <= address and end <= TABLE_SIZE and (
                (address < _LIVE_END and end > _LIVE_ADDRESS) or end > INDIRECT_DATA_START):
            self._refresh()
        if 0 <= address <= end <= INDIRECT_DATA_START:  # no indirection: the bytes as they are
            return 0, bytes(self._mem[address:end])
        return self.regs.read(address, length)

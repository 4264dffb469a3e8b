"""The X-series servo's motion profile, written once: from its registers to the move it makes.

A DYNAMIXEL X servo in position mode does not jump to a new Goal Position: it plans a profile
from four registers, and the e-manual (Profile Velocity (112), Profile Acceleration (108), Drive
Mode (10)) says which:

- **Velocity-based** (Drive Mode bit 2 clear, the factory setting): Profile Velocity (PV) is the
  peak speed in 0.229 rev/min, Profile Acceleration (PA) the acceleration in 214.577 rev/min²,
  so the ramp lasts t1 = 64 ms · PV / PA.
- **Time-based** (Drive Mode bit 2 set, what Interbotix's driver uses): PV is the whole move's
  time and PA the ramp time, both in whole milliseconds, at most 32737 ms; the firmware clips PA
  to PV / 2.
- PV = 0 is a **step** (no profile: as fast as the motor goes); PA = 0 a **rectangle** (the
  velocity jumps); a ramp that meets itself in the middle a **triangle**; otherwise a
  **trapezoid**: accelerate, cruise, decelerate. The shape is Moving Status bits 4-5.
- Whatever the registers ask, the shaft turns at most min(no-load speed, Velocity Limit). A move
  that would need more is stretched: it cruises at the cap (a time-based move keeps its ramp time
  and simply takes longer).

``profile_move`` applies that rule and returns a ``Motion``: constant-acceleration segments that
the simulated servo samples on every read and that ``trajectory.trapezoid_profile`` turns into a
``Trajectory``. ``plan_move`` and ``plan_velocity`` are the planner underneath (any position unit).

>>> m = profile_move(0.0, 0.0, 1.0, 2000, 300, time_based=True)   # 1 rad in 2 s, 0.3 s ramps
>>> m.end, SHAPE_NAMES[m.shape], round(m.peak_velocity, 4)
(2.0, 'trapezoidal', 0.5882)
>>> m = profile_move(0.0, 0.0, 3.0, 1000, 300, time_based=True, speed_cap=math.pi)
>>> round(m.end, 4), round(m.peak_velocity, 4)      # stretched: 3 rad at pi rad/s plus a ramp
(1.2549, 3.1416)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from . import arguments

# the register's limit, from the bus's control table: one constant for the bus and this model
from .dynamixel.control_table import TIME_BASED_PROFILE_MAX_MS
from .units import (
    PROFILE_MAX,
    VELOCITY_UNIT_RPM,
    velocity_profile_accel_time,
    velocity_units_to_rad_s,
)

__all__ = [
    "STEP", "RECTANGULAR", "TRIANGULAR", "TRAPEZOIDAL", "SHAPE_NAMES",
    "TIME_BASED_PROFILE_MAX_MS", "PROFILE_REGISTER_MAX",
    "Motion", "plan_move", "plan_velocity",
    "time_based_profile", "velocity_based_acceleration", "servo_speed_cap", "profile_move",
]

#: Moving Status bits 4-5: the profile the servo is running
STEP, RECTANGULAR, TRIANGULAR, TRAPEZOIDAL = 0, 1, 2, 3
SHAPE_NAMES = {STEP: "step", RECTANGULAR: "rectangular", TRIANGULAR: "triangular",
               TRAPEZOIDAL: "trapezoidal"}
#: Largest value the Profile Velocity / Profile Acceleration registers accept
PROFILE_REGISTER_MAX = PROFILE_MAX
#: rad/s per Profile Velocity unit (0.229 rev/min)
VELOCITY_UNIT_RAD_S = float(velocity_units_to_rad_s(1.0))
#: the e-manual's ramp time per PV/PA in velocity-based mode: t1 = 64 ms · PV / PA
_RAMP_S_PER_PV_PA = float(velocity_profile_accel_time(1, 1))
_REST = 1e-9  # |v| below this (units/s) is rest: far below one tick per hour


class _Segment(NamedTuple):  # a NamedTuple: built several times per goal write, cheaply
    t0: float
    t1: float
    p0: float
    v0: float
    a: float

    def at(self, t: float) -> tuple[float, float]:
        dt = t - self.t0
        return self.p0 + self.v0 * dt + 0.5 * self.a * dt * dt, self.v0 + self.a * dt


class Motion:
    """A planned move: constant-acceleration segments, then ``final_p`` moving at ``final_v``.

    Position moves end at rest on the goal (``final_v`` 0); velocity and PWM modes end cruising.
    ``shape`` is Moving Status bits 4-5 (``STEP``, ``RECTANGULAR``, ``TRIANGULAR``,
    ``TRAPEZOIDAL``). Before its start a motion holds its first state.

    >>> m = plan_move(0.0, 0.0, 100.0, v_max=50.0, a_max=100.0)
    >>> m.end, m.sample(m.end)
    (2.5, (100.0, 0.0))
    """

    __slots__ = ("segments", "t_start", "end", "final_p", "final_v", "shape")  # one per goal write

    def __init__(self, segments: list[_Segment], t_start: float, final_p: float,
                 final_v: float = 0.0, shape: int = STEP):
        self.segments = segments
        self.t_start = t_start
        self.end = segments[-1].t1 if segments else t_start
        self.final_p = final_p
        self.final_v = final_v
        self.shape = shape

    @property
    def peak_velocity(self) -> float:
        """Largest |velocity| anywhere in the move (position units per second)."""
        vs = [abs(self.final_v)]
        for s in self.segments:
            vs += [abs(s.v0), abs(s.v0 + s.a * (s.t1 - s.t0))]
        return max(vs)

    def sample(self, t: float) -> tuple[float, float]:
        """(position, velocity) at time t (a float: the simulator's hot path)."""
        if t >= self.end:
            return self.final_p + self.final_v * (t - self.end), self.final_v
        for s in self.segments:
            if t < s.t1:
                return s.at(max(t, s.t0))
        return self.final_p, self.final_v  # unreachable: t < end lies inside a segment

    def travel(self, t0: float, t1: float) -> float:
        """How far the position goes over [t0, t1] (t0 <= t1), both ways counted: the
        distance between its positions at the ends, the segment joins and any turn between
        (a jump counted whole). The simulator bounds how far an arm's parts can move with it.

        >>> m = plan_move(0.0, 0.0, 100.0, v_max=50.0, a_max=100.0)
        >>> m.travel(0.0, 1.0), m.travel(0.5, 3.0)
        (37.5, 87.5)
        >>> plan_move(0.0, 10.0, -1.0, v_max=10.0, a_max=10.0).travel(0.0, 5.0)  # brakes, turns
        11.0
        """
        times = [t0]
        for s in self.segments:
            for t in (s.t0, s.t1):
                if t0 < t < t1:
                    times.append(t)
            if s.a != 0.0:
                turn = s.t0 - s.v0 / s.a
                if max(t0, s.t0) < turn < min(t1, s.t1):
                    times.append(turn)
        times.sort()
        times.append(t1)
        total, last = 0.0, self.sample(t0)[0]
        for t in times[1:]:
            for s in self.segments:   # a jump (a segment of no duration) at t
                if s.t0 == s.t1 == t and t0 < t <= t1:
                    total += abs(s.p0 - last)
                    last = s.p0
            p = self.sample(t)[0]
            total += abs(p - last)
            last = p
        return total

    def states(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) at the times ``t`` (an array), as ``sample``.

        >>> p, v, a = plan_move(0.0, 0.0, 1.0, v_max=1.0, a_max=2.0).states([0.25, 0.75, 2.0])
        >>> p.tolist(), v.tolist(), a.tolist()
        ([0.0625, 0.5, 1.0], [0.5, 1.0, 0.0], [2.0, 0.0, 0.0])
        """
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ValueError(f"t must be finite times in seconds, got {t.tolist()}")
        p = self.final_p + self.final_v * (t - self.end)
        v = np.full(t.shape, float(self.final_v))
        a = np.zeros(t.shape)
        for s in reversed(self.segments):  # the first segment with t < t1 wins, as in sample
            inside = t < s.t1
            dt = np.maximum(t, s.t0) - s.t0
            p = np.where(inside, s.p0 + s.v0 * dt + 0.5 * s.a * dt * dt, p)
            v = np.where(inside, s.v0 + s.a * dt, v)
            a = np.where(inside & (t >= s.t0), s.a, a)
        return p, v, a

    def __repr__(self) -> str:
        return (f"Motion({SHAPE_NAMES.get(self.shape, self.shape)}, {self.t_start:g} s -> "
                f"{self.end:g} s, to {self.final_p:g} at {self.final_v:g}/s)")


def _sign(x: float) -> float:
    return 1.0 if x > 0 else -1.0 if x < 0 else 0.0


def _number(name: str, value, *, positive: bool = False, allow_inf: bool = False) -> float:
    """A real number argument (``rx150lab.arguments``' checks, named ``name``)."""
    if positive:
        return arguments.positive(value, name, allow_inf=allow_inf)
    return arguments.real_scalar(value, name, allow_inf=allow_inf)


def _register(name: str, value) -> int:
    return arguments.integer(value, name, "a register value", lo=0, hi=PROFILE_REGISTER_MAX)


def plan_move(p0: float, v0: float, p1: float, v_max: float, a_max: float,
              t0: float = 0.0) -> Motion:
    """Profile from ``p0`` moving at ``v0`` to rest at ``p1``: |v| <= v_max, |a| <= a_max.

    Any position unit (ticks in the simulator, radians in ``trajectory``). ``a_max = inf`` is a
    rectangular profile (the velocity jumps; with ``v_max = inf`` too, a jump in position). If
    the servo moves away from the goal, or too fast to stop before it, it first brakes to rest.
    Otherwise it accelerates (or slows) to the peak velocity min(v_max, sqrt(a·D + v0²/2)),
    cruises and decelerates: a trapezoid, or a triangle when the cruise vanishes.

    >>> m = plan_move(0.0, 0.0, 100.0, v_max=1e9, a_max=100.0)      # a triangle: 2 x 1 s
    >>> m.end, m.shape, m.sample(1.0)
    (2.0, 2, (50.0, 100.0))
    """
    for name, value in (("p0", p0), ("v0", v0), ("p1", p1), ("t0", t0)):
        _number(name, value)
    _number("v_max", v_max, positive=True, allow_inf=True)
    _number("a_max", a_max, positive=True, allow_inf=True)
    return _plan_move(float(p0), float(v0), float(p1), float(v_max), float(a_max), float(t0))


def _plan_move(p0: float, v0: float, p1: float, v_max: float, a_max: float,
               t0: float) -> Motion:
    """``plan_move`` without the argument checks (the simulator's goal writes)."""
    segs: list[_Segment] = []
    t, p, v = t0, p0, v0
    d = p1 - p
    if math.isinf(a_max):
        if abs(d) < 1e-9:
            return Motion([], t0, p1, 0.0, RECTANGULAR)
        if math.isinf(v_max):  # a jump: hold p0 until t0, then be at p1
            return Motion([_Segment(t, t, p, 0.0, 0.0)], t0, p1, 0.0, RECTANGULAR)
        dur = abs(d) / v_max
        return Motion([_Segment(t, t + dur, p, _sign(d) * v_max, 0.0)], t0, p1, 0.0,
                      RECTANGULAR)
    a = a_max
    if abs(v) < _REST:  # at rest (and no float underflow below)
        v = 0.0
    s = _sign(d) or _sign(v) or 1.0
    u, dist = v * s, d * s
    if u < 0 or u * u / (2 * a) > dist * (1 + 1e-9) + 1e-12:
        tb = abs(v) / a
        segs.append(_Segment(t, t + tb, p, v, -_sign(v) * a))
        p, t, v = p + 0.5 * v * tb, t + tb, 0.0
        d = p1 - p
        s = _sign(d) or 1.0
        u, dist = 0.0, abs(d)
    if dist < 1e-12 and u == 0.0:
        return Motion(segs, t0, p1, 0.0, TRIANGULAR)
    vp = min(v_max, math.sqrt(a * dist + 0.5 * u * u))
    t_a = abs(vp - u) / a
    d_a = 0.5 * (u + vp) * t_a
    t_d = vp / a
    d_c = max(0.0, dist - d_a - vp * vp / (2 * a))
    t_c = d_c / vp if vp > 0 else 0.0
    shape = TRAPEZOIDAL if t_c > 1e-9 else TRIANGULAR
    if t_a > 0:
        segs.append(_Segment(t, t + t_a, p, s * u, s * _sign(vp - u) * a))
    t, p = t + t_a, p + s * d_a
    if t_c > 0:
        segs.append(_Segment(t, t + t_c, p, s * vp, 0.0))
    t, p = t + t_c, p + s * d_c
    segs.append(_Segment(t, t + t_d, p, s * vp, -s * a))
    return Motion(segs, t0, p1, 0.0, shape)


def plan_velocity(p0: float, v0: float, v1: float, a_max: float, t0: float = 0.0) -> Motion:
    """Ramp from ``v0`` to ``v1`` at ``a_max`` (instant if infinite), then cruise for ever.

    >>> plan_velocity(0.0, 0.0, 10.0, a_max=20.0).sample(1.0)
    (7.5, 10.0)
    """
    for name, value in (("p0", p0), ("v0", v0), ("v1", v1), ("t0", t0)):
        _number(name, value)
    _number("a_max", a_max, positive=True, allow_inf=True)
    return _plan_velocity(float(p0), float(v0), float(v1), float(a_max), float(t0))


def _plan_velocity(p0: float, v0: float, v1: float, a_max: float, t0: float) -> Motion:
    if math.isinf(a_max) or v0 == v1:
        return Motion([], t0, p0, v1, RECTANGULAR)
    ta = abs(v1 - v0) / a_max
    seg = _Segment(t0, t0 + ta, p0, v0, _sign(v1 - v0) * a_max)
    return Motion([seg], t0, seg.at(t0 + ta)[0], v1, TRAPEZOIDAL)


# --- the firmware's rule -----------------------------------------------------------------------


def time_based_profile(profile_velocity_ms: int, profile_acceleration_ms: int
                       ) -> tuple[float, float]:
    """(moving time, ramp time) in seconds that a time-based X-series profile really runs.

    In time-based mode (Drive Mode bit 2) Profile Velocity is the total move time and Profile
    Acceleration the ramp time, both in ms, at most 32737 ms; the firmware clips the ramp to 50 %
    of the total. PV = 0 is a step (no profile), PA = 0 a rectangular velocity profile. (The
    speed cap may stretch the move further: see ``profile_move``.)

    >>> time_based_profile(2000, 300), time_based_profile(1000, 800), time_based_profile(0, 300)
    ((2.0, 0.3), (1.0, 0.5), (0.0, 0.0))
    """
    pv = _register("profile_velocity_ms", profile_velocity_ms)
    pa = _register("profile_acceleration_ms", profile_acceleration_ms)
    if pv == 0:
        return 0.0, 0.0
    t3 = min(pv, TIME_BASED_PROFILE_MAX_MS)
    return t3 / 1000, min(pa, t3 / 2) / 1000


def velocity_based_acceleration(profile_acceleration: int) -> float:
    """Velocity-based profile: the acceleration (rad/s²) of Profile Acceleration ``pa``.

    The e-manual's ramp time t1 = 64 ms · PV / PA makes it PA · 0.229 rev/min / 64 ms; PA = 0
    means no limit (inf).

    >>> round(velocity_based_acceleration(10), 4), velocity_based_acceleration(0)
    (3.747, inf)
    """
    pa = _register("profile_acceleration", profile_acceleration)
    return math.inf if pa == 0 else pa * VELOCITY_UNIT_RAD_S / _RAMP_S_PER_PV_PA


def servo_speed_cap(no_load_speed_rpm: float, velocity_limit: int) -> float:
    """The fastest a servo turns (rad/s): its no-load speed, or Velocity Limit if lower.

    >>> round(servo_speed_cap(46.0, 131), 4), round(servo_speed_cap(46.0, 0), 4)   # XM430-W350
    (3.1415, 4.8171)
    """
    cap_rpm = _number("no_load_speed_rpm", no_load_speed_rpm, positive=True)
    velocity_limit = arguments.integer(velocity_limit, "velocity_limit", "a register value",
                                       lo=0)
    return _servo_speed_cap(cap_rpm, velocity_limit)


def _servo_speed_cap(no_load_speed_rpm: float, velocity_limit: int) -> float:
    """``servo_speed_cap`` without the argument checks (every simulated goal write)."""
    cap = no_load_speed_rpm / VELOCITY_UNIT_RPM  # in Velocity Limit's units
    if velocity_limit > 0:
        cap = min(cap, velocity_limit)
    return cap * VELOCITY_UNIT_RAD_S


def profile_move(p0: float, v0: float, p1: float, profile_velocity: int,
                 profile_acceleration: int, *, time_based: bool,
                 speed_cap: float = math.inf, rad_per_unit: float = 1.0,
                 t0: float = 0.0) -> Motion:
    """The move an X-series servo makes to Goal Position ``p1`` from ``p0`` (moving at ``v0``).

    ``profile_velocity``/``profile_acceleration`` are the register values, ``time_based`` Drive
    Mode bit 2, ``speed_cap`` the fastest the shaft turns (``servo_speed_cap``; position units
    per second, inf for none). Positions are in any unit: ``rad_per_unit`` says how many radians
    one is (``units.RAD_PER_TICK`` for ticks), which only the velocity-based units need.

    From rest this is exactly the e-manual's profile. A new goal while moving continues from the
    present velocity (the e-manual's "velocity override"): it brakes at the profile acceleration
    if it moves away from the goal or cannot stop in time, then runs an ordinary trapezoid; in
    time-based mode it uses the peak velocity and acceleration the profile would use from rest,
    and when it must brake it sheds its speed within the ramp time (Profile Acceleration ms) and
    then makes the new move from rest, in Profile Velocity ms.

    >>> m = profile_move(0.0, 0.0, 100.0, 0, 0, time_based=False, speed_cap=50.0)   # a step
    >>> SHAPE_NAMES[m.shape], m.end
    ('step', 2.0)
    """
    for name, value in (("p0", p0), ("v0", v0), ("p1", p1), ("t0", t0)):
        _number(name, value)
    pv = _register("profile_velocity", profile_velocity)
    pa = _register("profile_acceleration", profile_acceleration)
    if not isinstance(time_based, (bool, np.bool_)):
        raise TypeError(f"time_based must be True or False (Drive Mode bit 2), got {time_based!r}")
    cap = _number("speed_cap", speed_cap, positive=True, allow_inf=True)
    unit = _number("rad_per_unit", rad_per_unit, positive=True)
    return _profile_move(float(p0), float(v0), float(p1), pv, pa, bool(time_based), cap, unit,
                         float(t0))


def _profile_move(p0: float, v0: float, p1: float, pv: int, pa: int, time_based: bool,
                  cap: float, rad_per_unit: float, t0: float) -> Motion:
    """``profile_move`` without the argument checks (the simulator's goal writes)."""
    if pv == 0:  # no profile: a step, as fast as the motor goes
        m = _plan_move(p0, v0, p1, cap, math.inf, t0)
        m.shape = STEP
        return m
    if time_based:  # PV is the total time, PA the ramp time (ms)
        t3_ms = min(pv, TIME_BASED_PROFILE_MAX_MS)
        t3, t1 = t3_ms / 1000, min(pa, t3_ms / 2) / 1000
        dist = abs(p1 - p0)
        moving = abs(v0) >= _REST
        if dist < 1e-9 and not moving:
            return Motion([], t0, p1, 0.0, STEP)
        v_need = dist / (t3 - t1)
        vp = min(v_need, cap)
        a = math.inf if t1 == 0 else vp / t1
        u = v0 * (_sign(p1 - p0) or _sign(v0))   # speed towards the goal
        if moving and t1 > 0 and (u < 0 or not u * u <= 2 * a * dist * (1 + 1e-9) + 1e-12):
            # Away from the goal, or too fast to stop on it. The acceleration above is sized for
            # the new distance (a goal 1 mm ahead would mean braking for minutes, miles past it):
            # shed the present speed within the ramp time instead, then make the new goal's
            # move from rest.
            a_brake = max(a, abs(v0) / t1)
            tb = abs(v0) / a_brake
            brake = _Segment(t0, t0 + tb, p0, v0, -_sign(v0) * a_brake)
            p_stop = p0 + 0.5 * v0 * tb
            rest = _profile_move(p_stop, 0.0, p1, pv, pa, True, cap, rad_per_unit, t0 + tb)
            m = Motion([brake, *rest.segments], t0, p1, 0.0, rest.shape)
            m.end = max(rest.end, t0 + tb)
            return m
        m = _plan_move(p0, v0, p1, vp, a, t0)
        if v0 == 0.0 and vp == v_need and m.segments:
            # From rest the move ends at t0 + PV ms exactly (the segment sums may round past it)
            last = m.segments[-1]
            m.segments[-1] = last._replace(t1=t0 + t3)
            m.end = t0 + t3
        return m
    v_max = min(pv * VELOCITY_UNIT_RAD_S / rad_per_unit, cap)
    a = math.inf if pa == 0 else pa * VELOCITY_UNIT_RAD_S / _RAMP_S_PER_PV_PA / rad_per_unit
    return _plan_move(p0, v0, p1, v_max, a, t0)

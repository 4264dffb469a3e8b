"""Where the simulator's time comes from: the wall clock, or a clock that moves only when told.

Motion follows the wall clock by default (a goal with a 1 s profile takes 1 s);
``WallClock(speed=10)`` runs the simulator ten times faster than real time (a 1 s profile then
takes 0.1 s of wall time, and the servos' Realtime Tick counts simulated milliseconds). Tests and
the grader use ``ManualClock``, so that what a servo reports depends only on what was sent and on
how far the clock was moved, never on how busy the machine is.

>>> c = ManualClock(); c.advance(0.25); c.now()
0.25
"""

from __future__ import annotations

import numbers
import time
from typing import Protocol, runtime_checkable

from .. import arguments

__all__ = ["Clock", "WallClock", "ManualClock", "as_clock", "MAX_SPEED"]

#: the fastest a wall clock may run (x real time). Physics keeps its 5 ms steps of simulated time
#: at any speed, so faster only helps while the host keeps up (docs/benchmarks.md measures where
#: a pick and place stops getting quicker).
MAX_SPEED = 1000.0
MIN_SPEED = 0.001


@runtime_checkable
class Clock(Protocol):
    """Anything with ``now() -> float`` (seconds, never going back)."""

    def now(self) -> float: ...


class WallClock:
    """Real time (``time.perf_counter``), ``speed`` times faster: simulated seconds since the
    clock was made are ``speed`` x the wall seconds. At speed 1 a goal with a 1 s profile takes
    1 s. (``perf_counter``, not ``monotonic``: both are monotonic, but before Python 3.13
    Windows' ``monotonic`` ticks in 15.6 ms steps, coarser than a servo's 1 ms.)

    >>> WallClock(speed=10).speed
    10.0
    >>> WallClock(speed=0)
    Traceback (most recent call last):
    ...
    ValueError: speed must be between 0.001 and 1000 (x real time), got 0
    """

    def __init__(self, speed: float = 1.0):
        self.speed = check_speed(speed)
        self._start = time.perf_counter()

    def now(self) -> float:
        return (time.perf_counter() - self._start) * self.speed

    def __repr__(self) -> str:
        return "WallClock()" if self.speed == 1.0 else f"WallClock(speed={self.speed:g})"


def check_speed(speed) -> float:
    """A speed factor (x real time) checked: a finite number in [0.001, ``MAX_SPEED``]."""
    if isinstance(speed, bool) or not isinstance(speed, numbers.Real):
        raise TypeError(f"speed must be a number (how many times faster than real time), got "
                        f"{type(speed).__name__} {speed!r}")
    x = float(speed)
    if not (MIN_SPEED <= x <= MAX_SPEED):  # NaN fails this too
        raise ValueError(f"speed must be between {MIN_SPEED:g} and {MAX_SPEED:g} (x real time), "
                         f"got {speed!r}")
    return x


class ManualClock:
    """A clock that moves only when told to, for deterministic tests.

    >>> c = ManualClock(1.0); c.set(3.5); c.now()
    3.5
    >>> c.advance(-1)
    Traceback (most recent call last):
    ...
    ValueError: a clock cannot go back: advance(dt=-1) needs dt >= 0
    """

    def __init__(self, t: float = 0.0):
        self._t = arguments.real_scalar(t, "t", unit="s")

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> None:
        """Move the clock forward by ``dt`` seconds."""
        step = arguments.real_scalar(dt, "dt", unit="s")
        if step < 0:
            raise ValueError(f"a clock cannot go back: advance(dt={dt!r}) needs dt >= 0")
        self._t += step

    def set(self, t: float) -> None:
        """Move the clock forward to ``t`` seconds."""
        target = arguments.real_scalar(t, "t", unit="s")
        if target < self._t:
            raise ValueError(f"a clock cannot go back: set(t={t!r}) is before now "
                             f"({self._t:g} s); use a later time or a new ManualClock")
        self._t = target

    def __repr__(self) -> str:
        return f"ManualClock({self._t!r})"


def speed_of(clock) -> float:
    """How many simulated seconds pass per wall second on ``clock`` (1 for a ManualClock, which
    does not follow the wall clock at all)."""
    clock = getattr(clock, "clock", clock)  # a bus's time: the clock underneath
    return getattr(clock, "speed", 1.0) if isinstance(clock, WallClock) else 1.0


def as_clock(clock, name: str = "clock"):
    """``clock`` checked to be a clock (``None`` is the wall clock)."""
    if clock is None:
        return WallClock()
    if not callable(getattr(clock, "now", None)):
        raise TypeError(f"{name} must be a clock with a now() method (ManualClock() for tests, "
                        f"None for the wall clock), got {type(clock).__name__} {clock!r}")
    return clock


class BusTime:
    """A bus's clock, held still while one packet is handled, so that every servo answering it
    samples the same instant (and the arm is stepped once per packet, not once per servo).
    ``advance``/``set`` reach the clock underneath (a ``ManualClock``'s)."""

    def __init__(self, clock):
        self.clock = clock
        self.frozen: float | None = None

    def now(self) -> float:
        return self.frozen if self.frozen is not None else self.clock.now()

    def advance(self, dt: float) -> None:
        self.clock.advance(dt)

    def set(self, t: float) -> None:
        self.clock.set(t)

    def __repr__(self) -> str:
        return f"BusTime({self.clock!r})"

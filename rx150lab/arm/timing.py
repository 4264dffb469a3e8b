"""Time as the servos count it, so that the Arm never assumes wall time.

Every X-series servo counts milliseconds in its Realtime Tick register (address 120, 0..32767,
wrapping). The Arm measures how long a move, a recording or a control loop has run from that
register, read in the same packet as the positions or the Moving flags it needs anyway. On the
real arm that is the wall clock; on the simulator it is the simulator's clock, whatever its speed.
So the same code runs at any simulator speed, and a recording's timestamps are servo time.

Between two reads the Arm pauses with ``make_pause(clock)``: ``time.sleep`` on a real arm, a
shorter sleep on a simulator running faster than real time, and ``clock.advance`` on a
``ManualClock`` (time then passes only while the Arm waits: deterministic, and as fast as the
host can go). Where a wait costs no wall time but each look at the servos is a packet (a
ManualClock, or a sandbox whose sleeps only move its own clock on: ``set_waits_are_free``), the
Arm reads a move or the fingers only when it needs to.

>>> t = TickTimer()
>>> t.feed(32.760), t.feed(0.005), t.feed(1.005)   # the 15-bit ms counter wraps at 32.768 s
(0.0, 0.013, 1.013)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from .errors import ServoClockStopped

__all__ = ["TickTimer", "make_pause", "clock_speed", "set_waits_are_free", "waits_are_free",
           "waits_free", "TICK_WRAP", "STALL_WALL_S", "GUARD_PERIOD_S"]

#: the Realtime Tick counts 0..32767 ms, then starts over
TICK_WRAP = 32768
#: wall seconds without a tick change after which the servos' clock is declared stopped
STALL_WALL_S = 5.0
#: how often the gripper's finger limits are checked while the Arm waits (Interbotix's 50 Hz
#: finger timer)
GUARD_PERIOD_S = 0.02
#: whether every wait of this process costs no wall time (``set_waits_are_free``)
_waits_are_free = False


def set_waits_are_free(flag: bool) -> bool:
    """Say whether waits cost no wall time in this process (a sandbox whose ``time.sleep`` only
    moves its own clock on): the Arm then reads a move as seldom as on a ManualClock. Returns
    the previous setting.

    >>> before = set_waits_are_free(True); waits_are_free(), set_waits_are_free(before)
    (True, True)
    """
    global _waits_are_free
    if not isinstance(flag, bool):
        raise TypeError(f"flag must be True or False, not {flag!r}")
    before, _waits_are_free = _waits_are_free, flag
    return before


def waits_are_free() -> bool:
    """Whether ``set_waits_are_free(True)`` is in force."""
    return _waits_are_free


@contextmanager
def waits_free(flag: bool = True) -> Iterator[None]:
    """``set_waits_are_free(flag)`` for the ``with`` block, the previous setting after it."""
    before = set_waits_are_free(flag)
    try:
        yield
    finally:
        set_waits_are_free(before)


class TickTimer:
    """Elapsed servo time (s) from successive Realtime Tick readings of one servo.

    ``feed(tick)`` takes the register in seconds (as ``ServoBus`` reads it with ``si=True``:
    0..32.767 s) and returns the seconds since the first reading. Readings must come less than
    32.768 s apart (the counter wraps); the Arm's loops read it every few milliseconds. If the
    tick stays the same for ``STALL_WALL_S`` of wall time, ``ServoClockStopped`` says why.
    """

    __slots__ = ("_last", "_total", "_still_since")

    def __init__(self) -> None:
        self._last: int | None = None
        self._total = 0
        self._still_since: float | None = None

    def feed(self, tick: float) -> float:
        tick = round(tick * 1000)
        if self._last is None:
            self._last = tick
            return 0.0
        step = (tick - self._last) % TICK_WRAP
        self._last = tick
        if step:
            self._total += step
            self._still_since = None
        else:
            # A hang guard, not a timing assumption: real servos tick every millisecond.
            now = time.monotonic()
            if self._still_since is None:
                self._still_since = now
            elif now - self._still_since > STALL_WALL_S:
                raise ServoClockStopped(
                    f"the servos' Realtime Tick has not advanced for {STALL_WALL_S:g} s of wall "
                    f"time, so a move or a recording could never end. On a simulator at "
                    f"speed='max' (a ManualClock) only the Arm's own waits move time on: wait "
                    f"with arm.pause(seconds), not time.sleep, and pass the clock to the Arm "
                    f"you open on its port (Arm(port, clock=clock)); on a real arm, check the "
                    f"power and the cable.")
        return self._total / 1000.0

    @property
    def elapsed(self) -> float:
        """Seconds since the first reading, as of the last one."""
        return self._total / 1000.0


def clock_speed(clock) -> float:
    """How many servo seconds pass per wall second: a clock's ``speed`` (a simulator's
    ``WallClock(speed=10)``), 1 for the real arm, inf for a ``ManualClock`` (it moves only when
    advanced).

    >>> from rx150lab.sim import ManualClock
    >>> clock_speed(None), clock_speed(ManualClock())
    (1.0, inf)
    """
    if clock is None:
        return 1.0
    if callable(getattr(clock, "advance", None)):
        return math.inf
    return float(getattr(clock, "speed", 1.0))


def make_pause(clock) -> Callable[[float], None]:
    """``pause(dt)``: let ``dt`` seconds of servo time pass (see the module docstring).

    >>> from rx150lab.sim import ManualClock
    >>> c = ManualClock(); make_pause(c)(0.25); c.now()
    0.25
    """
    if clock is not None and callable(getattr(clock, "advance", None)):
        advance = clock.advance

        def pause_manual(dt: float) -> None:
            if dt > 0:
                advance(dt)

        return pause_manual
    speed = clock_speed(clock)

    def pause(dt: float) -> None:
        if dt > 0:
            time.sleep(dt / speed)

    return pause

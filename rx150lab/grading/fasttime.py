"""Faster than real time: a submission's sleeps take no time, and its simulators follow.

Lab code waits for the simulated arm as it would for the real one (``time.sleep(moving_time)``,
a loop polling "moving" every 10 ms). While grading, waiting teaches nothing and costs the
whole class's wall time, so the sandbox runs on **the submission's time**: ``time.sleep(s)`` in
its main thread returns at once and moves the submission's clock on by ``s``;
``time.monotonic``/``perf_counter``/``time`` (and their ``_ns`` forms) read the real clock
plus that offset. Everything that reads those clocks agrees: the notebook's own simulated arm
(its wall clock is ``time.monotonic``), and the grader's task-check worlds, whose clock reads
the same offset from a small shared file (``ClockFile``): the arm the student drives over the
pty has moved 2 s on when their ``time.sleep(2)`` returns, exactly as a real arm would have.

Bytes on the wire must not be overtaken by a jump of the clock: a Sync Write (no reply) and
then ``time.sleep(1)`` would otherwise reach the simulator a second late. So the file also
counts the bytes the sandbox wrote to its serial ports and the bytes the grader's simulators
have handled; a sleep first waits (real time, briefly) until the simulators have caught up, and
the grader waits for the same before it observes a world.

The same counts tell the sandbox when a reply can no longer come: once every byte it sent has
been handled and every byte the simulators answered (counted once written back) has been read
or flushed, the bus is **quiet**, and a read still waiting for a status packet (a ping of an
ID nobody has, a reply from the new ID after a change of ID) has timed out for good. The
sandbox's ports then time out at once and the submission's clock moves on by what was left of
the SDK's timeout, as on a real bus; without it, each such read waits out a generous real-time
floor (``rx150lab.grading.sandbox``), for replies a loaded machine may schedule late.

What stays real: the grader's limits (cell, call and submission wall times are the real
clock's), sleeps in other threads (a thread that sleeps in a loop would otherwise spin), and
busy loops, which take the time they take. A lab whose code needs real time (a trajectory
streamed by a background thread) turns this off in its suite (``REAL_TIME = True``).

The file is in the sandbox's scratch folder, so student code can write it. It can then only
make its own time jump forward, which is what a long ``sleep`` does (the grader's clock never
goes back and ignores what is not a finite number), or make the grader wait up to a second.

>>> import tempfile, os
>>> path = os.path.join(tempfile.mkdtemp(), "clock")
>>> grader = ClockFile(path); clock = grader.clock(); t0 = clock.now()
>>> SubmissionTime(path).sleep(5.0)          # what the sandbox's time.sleep(5) does
>>> round(clock.now() - t0)
5
"""

from __future__ import annotations

import math
import mmap
import os
import select
import struct
import threading
import time

__all__ = ["ClockFile", "SubmissionClock", "SubmissionTime", "install", "SYNC_TIMEOUT_S",
           "READ_WAIT_S", "MAX_STEP_S", "REAL_STEP_S"]

# the offset twice (a reader that sees two different copies caught a write half-way), the
# bytes written by the sandbox, the bytes handled by the grader's simulators, the bytes of
# their replies written back, the bytes the sandbox read (or flushed) from its ports
_LAYOUT = struct.Struct("<ddQQQQ")
_OFFSET_A, _OFFSET_B, _WRITTEN, _PROCESSED, _REPLIED, _READ = (0, 8, 16, 24, 32, 40)
_U64 = struct.Struct("<Q")
_F64 = struct.Struct("<d")
#: the longest a sleep (or the grader) waits for the simulators to handle what was sent, s
SYNC_TIMEOUT_S = 1.0
#: the most real time (s) a world on the submission's time moves on between two readings (its
#: packets), however long the machine kept the submission or the grader waiting: one physics
#: step, so that a follower loop of a few packets a cycle keeps its rate on a loaded machine
MAX_STEP_S = 0.005
#: the real clock moves such a world on in steps of at least this much (s): packets come a few
#: hundred microseconds apart, and each would otherwise cost the arm a physics step
REAL_STEP_S = 0.002
#: the longest a read of a serial port that found nothing waits for a byte before it returns
#: (the SDK asks again; real time, and the read returns as soon as a byte arrives), s
READ_WAIT_S = 0.002


def _map(path: str, create: bool) -> mmap.mmap:
    flags = os.O_RDWR | os.O_NOFOLLOW | (os.O_CREAT | os.O_TRUNC if create else 0)
    fd = os.open(path, flags, 0o600)
    try:
        if create:
            os.write(fd, _LAYOUT.pack(0.0, 0.0, 0, 0, 0, 0))
        return mmap.mmap(fd, _LAYOUT.size)
    finally:
        os.close(fd)


def _read_offset(view: mmap.mmap, floor: float) -> float:
    for _ in range(3):
        (a,), (b,) = _F64.unpack_from(view, _OFFSET_A), _F64.unpack_from(view, _OFFSET_B)
        if a == b:
            return a if math.isfinite(a) and a >= floor else floor
    return floor


class ClockFile:
    """The grader's end of a submission's time: creates the shared file and reads it."""

    def __init__(self, path: str, max_step_s: float | None = None):
        self.path = path
        #: the most real time (s) that moves a world on between two of its readings (None: all)
        self.max_step_s = max_step_s
        self._map = _map(path, create=True)
        self._lock = threading.Lock()
        self._offset = 0.0
        self._processed = 0
        self._replied = 0

    def offset(self) -> float:
        """The submission's offset from the real clock (s), never less than it was."""
        with self._lock:
            self._offset = _read_offset(self._map, self._offset)
            return self._offset

    def processed(self, n: int, replied: int = 0) -> None:
        """The grader's simulators have handled ``n`` more bytes from the sandbox and written
        ``replied`` bytes of status packets back (call it once they are written: the sandbox
        takes a bus whose counts agree for one where no reply can still come)."""
        with self._lock:
            # the replies first: a sandbox that sees the new `processed` sees them too
            self._replied += replied
            _U64.pack_into(self._map, _REPLIED, self._replied % 2**64)
            self._processed += n
            _U64.pack_into(self._map, _PROCESSED, self._processed % 2**64)

    def wait_until_handled(self, timeout: float = SYNC_TIMEOUT_S) -> bool:
        """Wait (real time, at most ``timeout``) until every byte the sandbox wrote to its
        serial ports has been handled; False if they were not."""
        deadline = time.monotonic() + timeout
        while True:
            (written,) = _U64.unpack_from(self._map, _WRITTEN)
            if self._processed >= written:
                return True
            if time.monotonic() > deadline:
                return False
            time.sleep(0.0005)

    def clock(self) -> SubmissionClock:
        """A simulator clock (``now()``) on the submission's time."""
        return SubmissionClock(self)


class SubmissionClock:
    """``now()`` = the real monotonic clock + the submission's offset; never goes back.
    ``processed(n, replied)`` is for the simulators that run on it (the task worlds' pty
    servers call it, ``rx150lab.check.tasks``).

    With ``source.max_step_s`` set (the grader sets it when the submission runs on its own
    time), the real clock moves the world at most that far between two readings: a machine
    too loaded to schedule the submission, or the grader, for a while must not let a simulated
    hand run ahead of a follower that was never given the chance to follow (the notebook's own
    world, on a ManualClock, does not move at all then), and at least ``REAL_STEP_S`` at a
    time (the world lags the submission's clock by less than that). The submission's sleeps
    always count in full, at once."""

    def __init__(self, source: ClockFile):
        self._source = source
        self._last = -math.inf
        self._real: float | None = None
        self._offset = 0.0
        self._lock = threading.Lock()
        self._held = 0

    def hold(self) -> None:
        """Stop the clock until ``release()`` (calls nest): a request is answered, and logged,
        at one instant, as a servo samples its registers for a reply."""
        with self._lock:
            if not self._held:
                self._tick()
            self._held += 1

    def release(self) -> None:
        with self._lock:
            self._held = max(0, self._held - 1)

    def now(self) -> float:
        with self._lock:
            if not self._held:
                return self._tick()
            # held: the same instant, a nanosecond on per reading, so that packets decoded from
            # one chunk keep their order in time
            self._last += 1e-9
            return self._last

    def _tick(self) -> float:
        real, offset = time.monotonic(), self._source.offset()
        cap = self._source.max_step_s
        if self._real is None or cap is None:
            t = real + offset
            self._real = real
        else:
            ran = real - self._real
            if ran < REAL_STEP_S:   # counted at a later reading: none of it is lost
                ran = 0.0
            else:
                self._real = real
            t = self._last + min(ran, cap) + (offset - self._offset)
        self._offset = offset
        self._last = max(self._last, t)
        return self._last

    def processed(self, n: int, replied: int = 0) -> None:
        self._source.processed(n, replied)

    def __repr__(self) -> str:
        return f"SubmissionClock({self._source.path!r})"


def _seconds(value) -> float:
    """``value`` checked as ``time.sleep`` checks it (same errors, same words)."""
    if isinstance(value, (str, bytes)) or not (hasattr(type(value), "__float__")
                                               or hasattr(type(value), "__index__")):
        raise TypeError(f"'{type(value).__name__}' object cannot be interpreted as an integer")
    seconds = float(value)
    if math.isnan(seconds):
        raise ValueError("Invalid value NaN (not a number)")
    if seconds < 0:
        raise ValueError("sleep length must be non-negative")
    if math.isinf(seconds) or seconds > 1e15:
        raise OverflowError("timestamp out of range for platform time_t")
    return seconds


class SubmissionTime:
    """The sandbox's end: the submission's clock, continuing from the offset in the file (a
    restarted sandbox carries on where the last one stopped), and the bytes it wrote."""

    def __init__(self, path: str, fast: bool = True):
        self._map = _map(path, create=False)
        self.fast = fast
        self.offset = _read_offset(self._map, 0.0)
        (self._written,) = _U64.unpack_from(self._map, _WRITTEN)
        (self._read,) = _U64.unpack_from(self._map, _READ)
        self._real_sleep = time.sleep
        self._real_monotonic = time.monotonic
        self._main = threading.main_thread()
        self._in_sync = True   # False once the simulators failed to catch up: no more waiting

    def wrote(self, n: int) -> None:
        """The code wrote ``n`` bytes to a serial port (a grader's simulator reads them)."""
        self._written += n
        _U64.pack_into(self._map, _WRITTEN, self._written % 2**64)

    def read(self, n: int) -> None:
        """The code read (or flushed) ``n`` bytes from a serial port."""
        self._read += n
        _U64.pack_into(self._map, _READ, self._read % 2**64)

    def quiet(self) -> bool:
        """No reply can still arrive: the simulators have handled every byte the code sent, and
        the code has read (or flushed) every byte they answered."""
        (processed,) = _U64.unpack_from(self._map, _PROCESSED)
        (replied,) = _U64.unpack_from(self._map, _REPLIED)
        return processed == self._written % 2**64 and replied == self._read % 2**64

    def _wait_for_simulators(self) -> None:
        deadline = self._real_monotonic() + SYNC_TIMEOUT_S
        while self._in_sync:
            (processed,) = _U64.unpack_from(self._map, _PROCESSED)
            if processed >= self._written:
                return
            if self._real_monotonic() > deadline:
                self._in_sync = False
                return
            self._real_sleep(0.0002)

    def sleep(self, seconds) -> None:
        if threading.current_thread() is not self._main:
            self._real_sleep(seconds)
            return
        step = _seconds(seconds)
        self._wait_for_simulators()
        self.offset += step
        _F64.pack_into(self._map, _OFFSET_A, self.offset)
        _F64.pack_into(self._map, _OFFSET_B, self.offset)
        self._real_sleep(0)   # still a point where other threads may run


def _count_serial_io(clock: SubmissionTime) -> None:
    """Count what the code writes, reads and flushes through pyserial (the DYNAMIXEL SDK's
    ports do)."""
    try:
        import serial.serialposix as sp
    except ImportError:
        return
    write, read, flush = sp.Serial.write, sp.Serial.read, sp.Serial.reset_input_buffer

    def counted_write(self, data):
        n = write(self, data)
        clock.wrote(int(n or 0))
        return n

    def counted_read(self, size=1):
        data = read(self, size)
        if not data and size and self.timeout == 0 and not clock.quiet():
            # the SDK polls for its reply in a busy loop; the reply comes from the grader's
            # process, which needs the CPU to make it: wait for it (briefly) instead of spinning
            try:
                select.select([self.fd], [], [], READ_WAIT_S)
            except (OSError, ValueError, TypeError):
                pass
            data = read(self, size)
        clock.read(len(data))
        return data

    def counted_flush(self):
        # what is waiting now is dropped; a byte arriving in between goes uncounted, and the bus
        # then never looks quiet again: slower timeouts, never a wrong one
        try:
            waiting = self.in_waiting
        except Exception:  # noqa: BLE001 - a closed port: flush() raises its own error
            waiting = 0
        flush(self)
        clock.read(int(waiting))

    sp.Serial.write = counted_write
    sp.Serial.read = counted_read
    sp.Serial.reset_input_buffer = counted_flush


def install(path: str, fast: bool = True) -> SubmissionTime:
    """Put this process (the sandbox's worker) on the submission's time (module docstring);
    with ``fast=False`` only count the serial traffic (the grader then observes a world once
    what was sent is handled) and leave time alone."""
    clock = SubmissionTime(path, fast=fast)
    _count_serial_io(clock)
    if not fast:
        return clock
    real = {name: getattr(time, name) for name in
            ("monotonic", "perf_counter", "time", "monotonic_ns", "perf_counter_ns", "time_ns")}

    def shifted(name):
        fn = real[name]
        if name.endswith("_ns"):
            return lambda: fn() + int(clock.offset * 1e9)
        return lambda: fn() + clock.offset

    for name in real:
        setattr(time, name, shifted(name))
    time.sleep = clock.sleep
    try:   # polling a move every 10 ms costs round trips, not waiting: poll as on a ManualClock
        from rx150lab.arm import timing

        timing.set_waits_are_free(True)
    except ImportError:
        pass
    return clock

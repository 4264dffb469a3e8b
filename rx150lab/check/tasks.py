"""Task checks: judged on a simulated world the grader owns, not on a returned value.

A ``TaskCheck`` names the student's function (``pick_and_place(port, block, target)``), a
``world`` factory and a ``verify(observation)``. Before the sandbox starts, the grader builds
the world in its own process and serves its servo bus on a pseudo-terminal; the sandbox may open
that device and nothing else (Landlock). The student's function is called with the device path
as its first argument and drives the arm through ``dynamixel_sdk`` / ``Arm(port=...)`` exactly
as it would drive real servos. Afterwards the grader observes the world (block poses, servo
registers, collisions, the packets it was sent) *in its own process* and ``verify`` judges
that, plus the value the function returned. The simulator is out of the student's reach: only
commanded motion, sent as instruction packets over the bus, can change it.

A world is any object with ``start() -> list[str]`` (the device paths, one per arm),
``observe() -> dict`` (plain data) and ``close()``; ``start_in_process() -> list`` (opened
ports instead of paths) lets the notebook's own public checks run it without a pty. A world
factory that takes ``clock=`` gets the sandbox's clock from the grader, so a world runs on the
submission's time (faster than real time: a ``time.sleep(2)`` in the student's code moves the
simulated arm 2 s on at once, see ``rx150lab.grading.fasttime``). ``SimBusWorld`` is the
bus-only world that exists today; the pick-and-place world of the simulator package plugs in
the same way.

>>> w = SimBusWorld(); paths = w.start(); paths[0].startswith("/dev/")
True
>>> w.observe()["servos"]["1"]["torque_enable"]
0
>>> w.close()
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .core import validate_check

__all__ = ["TaskCheck", "SimBusWorld", "make_world", "serve_counted", "MAX_PACKETS"]

#: the most instruction packets a world's log keeps (the rest are counted)
MAX_PACKETS = 5000


@dataclass(frozen=True)
class TaskCheck:
    """One graded task: ``function(*devices, *args, **kwargs)`` run against ``world()``.

    ``verify(observation) -> None | str`` sees ``{"returned": value, **world.observe()}`` as
    plain data; ``timeout_s`` bounds the call (the arm moves in the submission's time, but a
    task that waits on the wall clock needs its seconds). The other fields are ``Check``'s;
    with ``raises``, ``verify`` sees ``{"raised": ..., "message": ..., **world.observe()}``.
    """

    name: str
    function: str
    world: Callable[[], Any]
    verify: Callable[[Any], str | None] | None
    args: tuple = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    points: float = 1.0
    visibility: str = "visible"
    hint: str = ""
    timeout_s: float = 30.0
    raises: tuple[str, ...] = ()

    def __post_init__(self):
        validate_check(self, "task check")
        if not callable(self.world):
            raise TypeError(f"world must be a factory world() of a simulated world, got "
                            f"{self.world!r}")


def _takes_clock(factory) -> bool:
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return False
    return "clock" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def make_world(check: TaskCheck, clock=None):
    """``check.world()``, on ``clock`` when given and the factory takes one; (world, on_clock)."""
    if clock is not None and _takes_clock(check.world):
        return check.world(clock=clock), True
    return check.world(), clock is None


class _PacketLog:
    """The instruction packets a simulated bus was sent, decoded, with the bus time of each.

    It wraps the bus's ``process`` (the one door every byte from the host goes through, by a
    pty or an in-process port) and decodes the same bytes with its own decoder."""

    def __init__(self, bus, count: bool = True):
        from ..dynamixel import protocol

        self._protocol = protocol
        self._decoder = protocol.PacketDecoder("instruction")
        self._t0 = bus.clock.now()
        self._clock = bus.clock
        self.entries: list[dict] = []
        self.dropped = 0
        inner = bus.process
        # a clock that counts bytes (a SubmissionClock): counted here in process; a world
        # served on a pty counts there instead, once the replies are written (serve_counted)
        handled = getattr(bus.clock, "processed", None) if count else None

        def process(data, baud_rate):
            try:
                self._record(bytes(data))
            except Exception:  # noqa: BLE001 - the log must never break the bus
                pass
            try:
                return inner(data, baud_rate)
            finally:
                if handled is not None:
                    handled(len(data))

        bus.process = process

    def _record(self, data: bytes) -> None:
        P = self._protocol
        for packet in self._decoder.feed(data):
            if not isinstance(packet, P.InstructionPacket):
                continue
            if len(self.entries) >= MAX_PACKETS:
                self.dropped += 1
                continue
            try:
                name = P.Instruction(packet.instruction).name.lower()
            except ValueError:
                name = f"0x{packet.instruction:02x}"
            entry = {"t": round(self._clock.now() - self._t0, 6), "instruction": name,
                     "id": packet.id, "ids": [packet.id]}
            params = packet.params
            if name in ("read", "write", "reg_write") and len(params) >= 2:
                entry["address"] = int.from_bytes(params[:2], "little")
            elif name in ("sync_write", "sync_read", "fast_sync_read") and len(params) >= 4:
                entry["address"] = int.from_bytes(params[:2], "little")
                size = int.from_bytes(params[2:4], "little")
                step = 1 if name != "sync_write" else 1 + size
                entry["ids"] = list(params[4::step]) if step > 0 else []
            elif name in ("bulk_write", "bulk_read", "fast_bulk_read"):
                entry["ids"] = _bulk_ids(params, name == "bulk_write")
            self.entries.append(entry)


_COUNTED_PTY = None


def serve_counted(bus, clock=None):
    """``rx150lab.sim.serve_pty(bus)``, telling ``clock`` (a ``SubmissionClock``: anything with
    ``processed(n, replied)``) how many bytes each request had and how many bytes of replies it
    wrote back, once they are written. The sandbox waits on the first count before its clock
    jumps, and takes the two agreeing with its own for a bus where no reply can still come
    (``rx150lab.grading.fasttime``): counted any earlier, a reply on its way would be missed."""
    global _COUNTED_PTY
    from ..sim import PtyServer

    handled = getattr(clock, "processed", None)
    if handled is None:
        return PtyServer(bus)
    if _COUNTED_PTY is None:
        class CountedPty(PtyServer):
            def _relay(self, data: bytes) -> None:
                out = self.bytes_out
                if self.hold is not None:
                    self.hold()
                try:
                    super()._relay(data)
                finally:
                    if self.hold is not None:
                        self.release()
                    self.handled(len(data), self.bytes_out - out)

        _COUNTED_PTY = CountedPty
    server = _COUNTED_PTY.__new__(_COUNTED_PTY)
    # before the relay thread starts: a clock that can stand still does while a request is
    # answered (what a check logs after the reply is what the reply said)
    server.handled = handled
    server.hold, server.release = getattr(clock, "hold", None), getattr(clock, "release", None)
    server.__init__(bus)
    return server


def _bulk_ids(params: bytes, with_data: bool) -> list[int]:
    ids, i = [], 0
    while i + 5 <= len(params):
        ids.append(params[i])
        size = int.from_bytes(params[i + 3:i + 5], "little")
        i += 5 + (size if with_data else 0)
    return ids


class SimBusWorld:
    """A simulated RX150 on its own bus, served on a pty; observes every servo's registers and
    the instruction packets it was sent.

    ``setup(bus)`` prepares the scenario on the fresh ``SimBus`` before the student's code runs
    (an arm moved by hand, a tripped servo); ``registers`` are observed besides ``REGISTERS``;
    ``clock`` is the bus's clock (the grader passes the submission's). ``start_in_process()``
    is ``start()`` without the pty, for the notebook's own public checks (one process, any
    OS): it returns an opened port on the same simulated bus instead of a device path, which
    ``ServoBus(port)`` takes as it takes a path.

    ``observe()`` gives ``servos`` (ID -> register -> value), ``bytes_in`` and ``packets``: one
    entry per instruction packet, ``{"t": s since the start, "instruction": "sync_write",
    "id": 254, "ids": [1, 2, 3, 4, 5], "address": 116}`` (``address`` for reads and writes,
    ``ids`` the servos addressed), at most ``MAX_PACKETS`` (``packets_dropped`` counts the rest).
    """

    REGISTERS = ("torque_enable", "goal_position", "present_position", "hardware_error_status")

    def __init__(self, clock=None, setup: Callable[[Any], None] | None = None,
                 registers: tuple[str, ...] = ()):
        if setup is not None and not callable(setup):
            raise TypeError(f"setup must be a function setup(sim_bus) or None, got {setup!r}")
        self.clock = clock
        self.setup = setup
        self.registers = self.REGISTERS + tuple(r for r in registers if r not in self.REGISTERS)
        self.bus = None
        self.server = None
        self.port = None
        self.log: _PacketLog | None = None

    def _build(self, on_pty: bool = False) -> None:
        from ..sim import simulated_rx150

        self.bus = simulated_rx150(clock=self.clock)
        if self.setup is not None:
            self.setup(self.bus)
        # after the setup: only what the student sends
        self.log = _PacketLog(self.bus, count=not on_pty)

    def start(self) -> list[str]:
        self._build(on_pty=True)
        self.server = serve_counted(self.bus, self.bus.clock)
        return [self.server.path]

    def start_in_process(self) -> list:
        from ..dynamixel import open_port

        self._build()
        self.port = open_port("sim", bus=self.bus)
        return [self.port]

    def observe(self) -> dict:
        servos = {str(s.servo_id): {r: int(s.register(r)) for r in self.registers}
                  for s in self.bus.servos}
        sent = self.server.bytes_in if self.server is not None else \
            (self.port.tx_bytes if self.port is not None else 0)
        return {"servos": servos, "bytes_in": sent,
                "packets": list(self.log.entries) if self.log else [],
                "packets_dropped": self.log.dropped if self.log else 0}

    def close(self) -> None:
        if self.server is not None:
            self.server.close()
        if self.port is not None:
            self.port.closePort()

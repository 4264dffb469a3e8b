"""The simulated world's cost: what a physics step costs with blocks, grasping and contacts on,
against the bare simulated RX150 (``simulated_rx150``, what ``open_port("sim")`` had before the
world), and how long a pick and place takes in wall time at each simulator speed.

Per simulated second: the arm moving (waist and elbow, a 2 s time-based profile) while a
control loop reads Present Position of all six servos every millisecond of simulated time
(ManualClock), the physics stepping every 5 ms (SUBSTEP_S); then the physics alone, stepped in
5 ms steps with no packets. Cases: the bare arm, a World with no block, with 10 blocks near the
arm, and a World whose gripper carries a block past 9 others. Pick and place: the same bus
commands (ServoBus: open, go above, go down, close, lift, go, lower, open, lift; moves of 0.5 s
waited on the servos' Moving flag and Realtime Tick) on ``World(speed=s)``.

    python benchmarks/world.py           # full run, rewrites its section of docs/benchmarks.md
    python benchmarks/world.py --quick   # smoke run, prints only
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _report  # noqa: E402
import numpy as np  # noqa: E402

from rx150lab.dynamixel import ServoBus, open_port  # noqa: E402
from rx150lab.dynamixel import protocol as P  # noqa: E402
from rx150lab.ik import analytic  # noqa: E402
from rx150lab.sim import MAX_SPEED, SUBSTEP_S, ManualClock, World, physics, simulated_rx150  # noqa: E402

MBPS = 1_000_000
ALL = [1, 2, 3, 4, 5, 6]
BLOCKS = [(0.25 + 0.06 * (i % 3), -0.25 + 0.1 * (i // 3)) for i in range(10)]


def u32(v: int) -> bytes:
    return int(v).to_bytes(4, "little", signed=True)


# --- cost per simulated second ---------------------------------------------------------------

def bare(clock):
    return simulated_rx150(clock=clock), None


def world_with(n_blocks: int, carrying: bool = False):
    def make(clock):
        w = World(clock=clock)
        for i, xy in enumerate(BLOCKS[:n_blocks]):
            w.add_block(f"b{i}", xy, size=0.04)
        if carrying:
            _carry_setup(w)
        return w.bus, w
    return make


def _carry_setup(w: World) -> None:
    """Grasp a block with the arm pointing down (over the bus), ready to carry it."""
    w.add_block("held", (0.2, 0.12), size=0.04)
    bus = ServoBus(open_port("sim", bus=w.bus))
    bus.torque_on(ALL)
    bus.set_profile(ALL[:5], 0.5, 0.1)
    bus.write(6, "goal_pwm", 250)
    for z in (0.1, 0.0306):
        bus.write_positions(ALL[:5], analytic([0.2, 0.12, z], pitch=math.pi / 2)[0])
        w.clock.advance(1.5)
    bus.write(6, "goal_pwm", -250)
    w.clock.advance(1.5)
    bus.write_positions(ALL[:5], analytic([0.2, 0.12, 0.1], pitch=math.pi / 2)[0])
    w.clock.advance(1.0)
    assert w.blocks["held"].held_by is not None, "the setup grasp failed"


def _start_move(bus, clock, world) -> list[float]:
    """Torque on, a 2 s profile, and a goal that keeps the arm moving for the whole run."""
    for i in ALL:
        bus.process(P.write(i, 64, b"\x01"), MBPS)
    for i in ALL[:5]:
        bus.process(P.write(i, 112, u32(2000)), MBPS)
        bus.process(P.write(i, 108, u32(300)), MBPS)
    if world is not None and world.blocks.get("held") is not None:
        goal = analytic([0.15, -0.1, 0.12], pitch=math.pi / 2)[0]
        for i, q in zip(ALL[:5], goal):
            bus.process(P.write(i, 116, u32(round(2048 + q * 2048 / math.pi))), MBPS)
    else:
        bus.process(P.write(1, 116, u32(3000)), MBPS)
        bus.process(P.write(3, 116, u32(2600)), MBPS)
    return []


def packet_loop_cost(make, seconds: float = 1.5) -> float:
    """CPU seconds per simulated second: a Sync Read of six positions every simulated ms."""
    clock = ManualClock()
    bus, world = make(clock)
    _start_move(bus, clock, world)
    read = P.sync_read(132, 4, ALL)
    n = int(seconds / 0.001)
    t0 = time.perf_counter()
    for _ in range(n):
        clock.advance(0.001)
        bus.process(read, MBPS)
    return (time.perf_counter() - t0) / seconds


def physics_cost(make, seconds: float = 1.5) -> float:
    """CPU seconds per physics step (SUBSTEP_S of simulated time), no packets."""
    clock = ManualClock()
    bus, world = make(clock)
    _start_move(bus, clock, world)
    arm = bus.arms[0]
    n = int(seconds / SUBSTEP_S)
    t0 = time.perf_counter()
    for _ in range(n):
        clock.advance(SUBSTEP_S)
        arm.update(clock.now())
    return (time.perf_counter() - t0) / n


def rounds(cases: dict, fn, repeat: int) -> dict[str, list[float]]:
    """Each case measured in turn in each round (the shared machine's load drifts)."""
    out: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(repeat):
        for name, make in cases.items():
            out[name].append(fn(make))
    return out


# --- pick and place at a speed ---------------------------------------------------------------

class Driver:
    """ServoBus on the world's bus; waits on Moving and Realtime Tick, never on the host clock."""

    def __init__(self, world: World, moving_time: float = 0.5, poll_s: float = 0.01):
        self.world, self.moving_time, self.poll_s = world, moving_time, poll_s
        self.bus = ServoBus(open_port("sim", bus=world.bus))
        self.bus.torque_on(ALL)
        self.bus.set_profile(ALL[:5], moving_time, 0.1)
        self.manual = isinstance(world.clock, ManualClock)

    def wait(self, seconds: float) -> None:
        start = int(self.bus.read(1, "realtime_tick"))
        waited = 0
        while True:
            if self.manual:
                self.world.clock.advance(self.poll_s)
            now = int(self.bus.read(1, "realtime_tick"))
            waited += (now - start) % 32768
            start = now
            if waited >= seconds * 1000 and not any(self.bus.sync_read(ALL, "moving")):
                return

    def goto(self, x, y, z) -> None:
        self.bus.write_positions(ALL[:5], analytic([x, y, z], pitch=math.pi / 2)[0])
        self.wait(self.moving_time)

    def grip(self, pwm: int) -> None:
        self.bus.write(6, "goal_pwm", pwm)
        self.wait(1.0)


def pick_and_place(world: World, poll_s: float = 0.01, moving_time: float = 0.5) -> np.ndarray:
    world.add_block("red", (0.22, 0.0), size=0.04)
    d = Driver(world, moving_time, poll_s)
    z = 0.0306
    d.grip(250)
    for x, y, h in ((0.22, 0.0, z + 0.05), (0.22, 0.0, z)):
        d.goto(x, y, h)
    d.grip(-250)
    for x, y, h in ((0.22, 0.0, z + 0.05), (0.16, 0.12, z + 0.05), (0.16, 0.12, z + 0.01)):
        d.goto(x, y, h)
    d.grip(250)
    d.goto(0.16, 0.12, z + 0.05)
    return world.block_pose("red")


def timed_pick_and_place(speed: float) -> tuple[float, float, np.ndarray]:
    """(wall seconds, simulated seconds, final block pose) of one pick and place."""
    world = World(speed=speed)
    t0, s0 = time.perf_counter(), world.clock.now()
    pose = pick_and_place(world)
    return time.perf_counter() - t0, world.clock.now() - s0, pose


def free_step_run(long_steps: bool, moving_time: float) -> tuple[float, int, np.ndarray]:
    """(CPU s, physics steps, final block pose) of the pick and place with moves of
    ``moving_time`` on ideal servos (as the task checks run them), polled every 0.1 s of
    simulated time (as the Arm polls where waits are free): with long steps where nothing is
    near, or every step 5 ms (as before them)."""
    free, steps = physics.SimArm._free_until, [0]
    original = physics.SimArm._substep

    def counted(self, a, b, **kw):
        steps[0] += 1
        return original(self, a, b, **kw)

    if not long_steps:
        physics.SimArm._free_until = lambda self, t, now: t   # never free: 5 ms, checked
    physics.SimArm._substep = counted
    try:
        t0 = time.process_time()
        pose = pick_and_place(World(clock=ManualClock(), ideal_servos=True), 0.1, moving_time)
        return time.process_time() - t0, steps[0], pose
    finally:
        physics.SimArm._free_until, physics.SimArm._substep = free, original


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="few rounds; do not write docs")
    args = ap.parse_args(argv)
    repeat = 2 if args.quick else 7
    cases = {"bare simulated RX150 (`simulated_rx150`)": bare,
             "World, no block": world_with(0),
             "World, 10 blocks": world_with(10),
             "World, carrying a block past 9 others": world_with(9, carrying=True)}
    seconds = 0.5 if args.quick else 1.5
    loop = rounds(cases, lambda m: packet_loop_cost(m, seconds), repeat)
    step = rounds(cases, lambda m: physics_cost(m, seconds), repeat)
    base = next(iter(cases))
    lines = [
        "## Simulated world",
        "",
        "`python benchmarks/world.py`. What the world's contacts and grasping cost next to the "
        "bare simulated arm, measured in turn in each round; CPU time per simulated second of a "
        "moving arm read by a 1 kHz control loop (Sync Read of six positions every simulated "
        "ms), and per physics step (5 ms of simulated time) with no packets. Ratios are per "
        "round, median.",
        "",
        "| case | loop: CPU per simulated s | ratio to bare | physics: per 5 ms step | ratio to "
        "bare |",
        "|---|---|---|---|---|",
    ]
    for name in cases:
        lr = statistics.median(a / b for a, b in zip(loop[name], loop[base], strict=True))
        sr = statistics.median(a / b for a, b in zip(step[name], step[base], strict=True))
        lines.append(f"| {name} | {_report.fmt_time(statistics.median(loop[name]))} | "
                     f"{lr:.2f} | {_report.fmt_time(statistics.median(step[name]))} | {sr:.2f} |")
    speeds = [10.0, MAX_SPEED] if args.quick else [1.0, 10.0, 100.0, MAX_SPEED]
    runs = {s: [timed_pick_and_place(s) for _ in range(1 if s == 1.0 or args.quick else 3)]
            for s in speeds}
    ref = pick_and_place(World(clock=ManualClock()))
    rows = []
    for moving_time in (0.5, 1.5):
        free = {True: [], False: []}
        for _ in range(repeat * 2):
            for long_steps in (False, True):   # in turn, so both see the same machine
                free[long_steps].append(free_step_run(long_steps, moving_time))
        ratio = statistics.median(a[0] / b[0]
                                  for a, b in zip(free[True], free[False], strict=True))
        moved = max(float(np.linalg.norm(a[2][:3, 3] - b[2][:3, 3]))
                    for a, b in zip(free[True], free[False], strict=True))
        rows += [
            f"| {moving_time:g} s | 5 ms each | "
            f"{_report.fmt_time(statistics.median(r[0] for r in free[False]))} | "
            f"{free[False][0][1]} | 1.00 | - |",
            f"| {moving_time:g} s | long where nothing is near | "
            f"{_report.fmt_time(statistics.median(r[0] for r in free[True]))} | "
            f"{free[True][0][1]} | {ratio:.2f} | {moved * 1000:.2f} mm |"]
    lines += [
        "",
        "The same pick and place on ideal servos (`World(ideal_servos=True)`, as the task checks "
        "run) polled every 0.1 s of simulated time (as the Arm polls where waits are free), its "
        "moves 0.5 s and 1.5 s long (the labs' masters move in 1-2 s): with long steps (up to "
        "`FREE_STEP_S`, 20 ms, no contact checks) while no part can reach an obstacle, against "
        "every step 5 ms and checked (as before them); in turn in each round, median CPU.",
        "",
        "| moves | physics steps | CPU per pick and place | physics steps taken | ratio | "
        "block moved |",
        "|---|---|---|---|---|---|",
        *rows,
    ]
    lines += [
        "",
        "A pick and place over the bus (ServoBus: 9 moves of 0.5 s and 3 gripper moves of 1 s, "
        "each waited on the servos' Moving flag and Realtime Tick) on `World(speed=s)`; the "
        "final block position against the same commands on a ManualClock.",
        "",
        "| speed | wall time | simulated time | block vs ManualClock run |",
        "|---|---|---|---|",
    ]
    for s, rs in runs.items():
        wall = statistics.median(r[0] for r in rs)
        sim = statistics.median(r[1] for r in rs)
        err = max(float(np.linalg.norm(r[2][:3, 3] - ref[:3, 3])) for r in rs)
        lines.append(f"| {s:g}x | {_report.fmt_time(wall)} | {sim:.2f} s | "
                     f"{err * 1000:.2f} mm |")
    lines += [
        "",
        "The simulated time grows at the highest speeds because the driver polls the servos: "
        "each poll takes the host about as long at any speed, so at 1000x one poll spans "
        "simulated seconds and the last one of each wait overshoots. The outcome does not change "
        "(the physics steps 5 ms of simulated time whatever the speed); the wall time stops "
        "shrinking once the host's packet rate, not the simulated motion, sets it.",
        "",
        f"Machine: {_report.machine()}. Medians of {repeat} rounds."]
    text = "\n".join(lines)
    print(text)
    if not args.quick:
        _report.write_section("world", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

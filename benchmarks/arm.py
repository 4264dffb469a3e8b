"""The Arm on the simulator: the leader-follower loop's rate and latency, and a pick and place's
wall time at real time and faster.

Leader-follower: two simulated RX150s in one world, the leader torque off and moved by the
world's hand along a 5 s joint trajectory, the follower copying it through ``Arm.follow``
(read the leader's Realtime Tick and positions in one Sync Read, rate-limit and check the goal,
one Sync Write to the follower). The simulator runs at real time (speed 1), so servo time is
wall time. Rows: both arms on one bus (the second re-IDed to 11-16) and on a port each; asked
for 100 Hz (Interbotix's joint-state rate) and for 500 Hz (as fast as the loop runs); and on a
port paced to the wire (``open_port("sim", pace_wire=True)``: bytes arrive as a 1 Mbps bus
delivers them). Next to them, the wire-time model: the bytes one cycle puts on the bus
(counted on the port) x 10 / baud, Return Delay Time 0 as Interbotix sets it. Latency is the
wall time from asking for the leader's positions to the follower's goal being sent.

Pick and place: ``rx150lab demo``'s task (``rx150lab.arm.pick_place.demo``) at speed 1, at the
wall clock's fastest (1000x) and with a ManualClock that the Arm's waits advance ("max").

    python benchmarks/arm.py           # full run, rewrites docs/benchmarks.md
    python benchmarks/arm.py --quick   # smoke run, prints only
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _report  # noqa: E402

from rx150lab import Arm  # noqa: E402
from rx150lab.arm.pick_place import demo  # noqa: E402
from rx150lab.dynamixel import open_port  # noqa: E402
from rx150lab.model import RX150  # noqa: E402
from rx150lab.trajectory import joint_trajectory  # noqa: E402

DOC = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
BESIDE = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0.45], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
SWING = np.array([0.6, 1.3, -1.2, -0.3, 0.4])


def _pair(layout: str, paced: bool):
    """(leader, follower) in one world at speed 1: one bus, or a port each."""
    leader = Arm(speed=1.0, on_exit="hold")
    if paced:   # the leader's port paced to the wire: its Sync Read takes the bus's time
        world = leader.world
        leader.close()
        leader = Arm(open_port("sim", bus=world.bus, pace_wire=True), clock=world.clock,
                     on_exit="hold")
        leader.world = world
    if layout == "one bus":
        follower = Arm.second_on_bus(leader, base_pose=BESIDE, on_exit="hold")
    else:
        follower = Arm.second_on_port(leader, base_pose=BESIDE, on_exit="hold")
    return leader, follower


def follow_row(layout: str, rate_hz: float, duration: float, paced: bool = False) -> dict:
    leader, follower = _pair(layout, paced)
    world = leader.world
    leader.torque_off()
    here = leader.get_joint_positions()
    world.move_by_hand(world.arms[0], joint_trajectory(here, here + SWING, duration + 1.0,
                                                       method="quintic"))
    ports = {id(p): p for p in (leader.bus.port, follower.bus.port)}.values()
    before = sum(p.tx_bytes + p.rx_bytes for p in ports)
    stats = follower.follow(leader, duration=duration, rate_hz=rate_hz, teach=False)
    wire = (sum(p.tx_bytes + p.rx_bytes for p in ports) - before) / stats.samples
    follower.close()
    leader.close()
    return {"stats": stats, "bytes": wire, "model_s": wire * 10 / RX150.baud_rate}


def pick_place_row(speed, repeat: int) -> dict:
    walls, sims = [], []
    for _ in range(repeat):
        result, wall, sim = demo(speed=speed, say=lambda _line: None)
        assert result.ok and result.error_m < 0.005, result
        walls.append(wall)
        sims.append(sim)
    return {"wall": statistics.median(walls), "sim": statistics.median(sims)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs, print only")
    args = parser.parse_args()
    duration = 1.0 if args.quick else 4.0
    t_start = time.perf_counter()
    follows = [("one bus (IDs 1-6 and 11-16)", "one bus", 100.0, False),
               ("one bus", "one bus", 500.0, False),
               ("a port each", "a port each", 100.0, False),
               ("a port each", "a port each", 500.0, False),
               ("one bus, paced to the 1 Mbps wire", "one bus", 100.0, True),
               ("one bus, paced to the 1 Mbps wire", "one bus", 500.0, True)]
    rows = ["| setup | asked | measured rate | latency median | latency p95 | latency max | "
            "bytes on the wire per cycle | wire-time model (bytes x 10 / baud) | model's "
            "ceiling |", "|---|---|---|---|---|---|---|---|---|"]
    for label, layout, rate, paced in follows:
        r = follow_row(layout, rate, duration, paced)
        s = r["stats"]
        rows.append(f"| {label} | {rate:.0f} Hz | {s.rate_hz:.1f} Hz | "
                    f"{_report.fmt_time(s.latency_s)} | {_report.fmt_time(s.latency_p95_s)} | "
                    f"{_report.fmt_time(s.latency_max_s)} | {r['bytes']:.0f} | "
                    f"{_report.fmt_time(r['model_s'])} | {1 / r['model_s']:.0f} Hz |")
        print(rows[-1], flush=True)
    rows.append("| Interbotix's driver (reference, not run here) | 100 Hz joint states | | | | "
                "| | | |")
    pp = ["| pick and place (`rx150lab demo`) | wall time | real-time run ÷ this | simulated "
          "time |", "|---|---|---|---|"]
    real_time = None
    for label, speed, repeat in (("speed 1 (real time)", 1.0, 1),
                                 ("speed 10", 10.0, 3),
                                 ("speed 1000 (the wall clock's fastest)", 1000.0, 3),
                                 ("speed max (ManualClock, advanced by the Arm's waits)", "max",
                                  3)):
        if args.quick and speed == 1.0:
            continue
        r = pick_place_row(speed, 1 if args.quick else repeat)
        real_time = real_time or r["wall"]
        pp.append(f"| {label} | {_report.fmt_time(r['wall'])} | {real_time / r['wall']:.1f}x | "
                  f"{r['sim']:.2f} s |")
        print(pp[-1], flush=True)
    load = os.getloadavg()[0]
    text = "\n".join([
        "## The Arm: leader-follower and pick and place",
        "",
        "`python benchmarks/arm.py` — the leader moved by the simulated world's hand along a "
        f"{duration + 1:g} s quintic swing, the follower copying it with `Arm.follow` for "
        f"{duration:g} s at speed 1 (servo time is wall time). Latency: asking for the leader's "
        "positions to the follower's goal sent (wall). Targets: >= 100 Hz, latency <= 20 ms.",
        "",
        *rows,
        "",
        "A cycle is one Sync Read of the leader (Realtime Tick .. Present Position, 16 bytes "
        "from each of 5 servos) and one Sync Write of the follower's 5 goals. The model is the "
        "bus's own limit; the unpaced simulator answers at once, so there the loop is limited "
        "by the host (the Python code of the Arm, the bus and the simulator in one process).",
        "",
        *pp,
        "",
        f"Machine: {_report.machine()}; whole run {time.perf_counter() - t_start:.0f} s; load "
        f"average {load:.1f} at the end (other work on the 2 cores inflates times). Medians "
        "of 3 runs (one at speed 1). The task takes 17 s of simulated time when the Arm's "
        "waits keep up with the clock. At speed 1000 they cannot: each poll of the servos "
        "costs the host a fraction of a millisecond, which is a fraction of a second of "
        "simulated time, so the simulated duration grows while the wall time stops shrinking "
        "(the end state is the same: tests/test_arm_world.py holds runs at other speeds to the "
        "ManualClock's). 'max' keeps simulated time exact and is deterministic; its wall time "
        "is the host's cost of one poll every 10-100 ms of simulated time.",
    ])
    print()
    print(text)
    if not args.quick:
        _report.write_section("arm", text, DOC)
        print(f"\nwrote {DOC}")


if __name__ == "__main__":
    main()

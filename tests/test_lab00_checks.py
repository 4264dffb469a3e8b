"""Lab 00's public checks: right answers pass, typical wrong ones fail and say which mistake.

The bus exercises are task checks: each runs on a simulated arm the checker builds (in this
process, as in a student's notebook) and is judged on the servos' registers afterwards. The
reference answers here are written independently of the master notebook.
"""

from __future__ import annotations

import contextlib
import math
import sys
import time

import nbformat
import numpy as np
import pytest

from rx150lab import RX150
from rx150lab.check import check, run_check
from rx150lab.check.lab00 import CHECKS
from rx150lab.dynamixel import ServoBus
from rx150lab.grading import SimBusWorld, TaskCheck

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the sandbox is Linux's")
IDS = [1, 2, 3, 4, 5]


@contextlib.contextmanager
def connected(bus):
    if isinstance(bus, ServoBus):
        yield bus
    else:
        with ServoBus(bus) as opened:
            yield opened


def _ticks(q):
    return [int(round(a * 2048 / math.pi)) + 2048 for a in np.atleast_1d(q)]


def read_joint_angles(bus):
    with connected(bus) as bus:
        return (bus.sync_read(IDS, "present_position") - 2048) * math.pi / 2048


def move_joint(bus, joint, angle):
    i = RX150.joint_names.index(joint)
    if not RX150.lower[i] <= angle <= RX150.upper[i]:
        return False
    with connected(bus) as bus:
        bus.torque_on(i + 1)
        bus.write(i + 1, "goal_position", _ticks(angle)[0])
    return True


def go_to_pose(bus, q, moving_time=2.0, accel_time=0.3):
    if not RX150.within_limits(np.asarray(q, dtype=float)):
        return False
    with connected(bus) as bus:
        bus.set_profile(IDS, moving_time, accel_time)
        bus.torque_on(IDS)
        bus.write_positions(IDS, q)
        time.sleep(moving_time + 0.05)
    return True


def recover(bus, joint):
    servo = RX150.servo_ids[joint]
    with connected(bus) as bus:
        errors = bus.hardware_errors(servo)
        if errors:
            saved = [bus.read(servo, r, check_alert=False)
                     for r in ("profile_acceleration", "profile_velocity")]
            bus.reboot(servo)
            bus.write(servo, "profile_acceleration", saved[0])
            bus.write(servo, "profile_velocity", saved[1])
            bus.torque_on(servo)
        return errors


REFERENCE = {
    "ticks_to_degrees": lambda t: (np.asarray(t, dtype=float) - 2048) * 360 / 4096,
    "degrees_to_ticks": lambda d: np.rint(np.asarray(d, dtype=float) / 360 * 4096 + 2048),
    "profile_registers": lambda m, a: (round(m * 1e3), min(round(a * 1e3), round(m * 1e3) // 2)),
    "velocity_profile_registers": lambda v, a: (round(v / (0.229 * 2 * math.pi / 60)),
                                                round(a / (214.577 * 2 * math.pi / 3600))),
    "read_joint_angles": read_joint_angles, "move_joint": move_joint, "go_to_pose": go_to_pose,
    "recover": recover,
}


def test_every_exercise_has_checks_and_the_reference_answers_pass_them_all():
    assert {c.function for c in CHECKS} == set(REFERENCE)
    assert all(c.visibility == "visible" for c in CHECKS)
    failed = [r.message for r in (run_check(c, REFERENCE) for c in CHECKS) if not r.passed]
    assert failed == []


# --- typical mistakes -------------------------------------------------------------------------

def _bus_fn(body):
    """A bus exercise whose body is ``body(bus, *args)`` on a connected bus."""
    def fn(bus, *args, **kwargs):
        with connected(bus) as b:
            return body(b, *args, **kwargs)
    return fn


def _write_goal(ticks_of, torque=True):
    def body(bus, joint, angle):
        i = RX150.joint_names.index(joint)
        if torque:
            bus.torque_on(i + 1)
        bus.write(i + 1, "goal_position", int(ticks_of(joint, angle)))
        return True
    return _bus_fn(body)


def _pose(profile=True, wait=True, registers=None):
    def body(bus, q, moving_time=2.0, accel_time=0.3):
        if not RX150.within_limits(np.asarray(q)):
            return False
        if profile:
            pv, pa = registers or (round(moving_time * 1e3), round(accel_time * 1e3))
            bus.sync_write(IDS, "profile_acceleration", pa)
            bus.sync_write(IDS, "profile_velocity", pv)
        bus.torque_on(IDS)
        bus.sync_write(IDS, "goal_position", _ticks(q))
        if wait:
            time.sleep(moving_time + 0.05)
        return True
    return _bus_fn(body)


def _recover_without(step):
    def body(bus, joint):
        servo = RX150.servo_ids[joint]
        errors = bus.hardware_errors(servo)
        if errors:
            saved = bus.read(servo, "profile_velocity", check_alert=False), \
                bus.read(servo, "profile_acceleration", check_alert=False)
            bus.reboot(servo)
            if step != "profile":
                bus.write(servo, "profile_velocity", saved[0])
                bus.write(servo, "profile_acceleration", saved[1])
            if step != "torque":
                bus.torque_on(servo)
        return errors
    return _bus_fn(body)


MISTAKES = [
    ("ticks_to_degrees", lambda t: (np.asarray(t, dtype=float) - 2047) / 11.375, "11.375"),
    ("ticks_to_degrees", lambda t: (np.asarray(t, dtype=float) - 2048) * math.pi / 2048,
     "that is radians"),
    ("degrees_to_ticks", lambda d: (np.asarray(d) * 4096 / 360 + 2048).astype(int),
     "round to the nearest tick"),
    ("degrees_to_ticks", lambda d: np.asarray(d) * 4096 / 360 + 2048, "holds integers"),
    ("profile_registers", lambda m, a: (m, a), "milliseconds"),
    ("profile_registers", lambda m, a: (int(m * 1000), int(a * 1000)), "int() truncates"),
    ("profile_registers", lambda m, a: (round(m * 1e3), round(a * 1e3)), "clips"),
    ("velocity_profile_registers", lambda v, a: (round(v / 0.229), round(a / 214.577)),
     "as if they were rev/min"),
    ("read_joint_angles", _bus_fn(lambda b: read_joint_angles(b) * [1, -1, -1, -1, 1]),
     "reverse bit"),
    ("read_joint_angles", _bus_fn(lambda b: b.sync_read(IDS, "present_position")),
     "those are ticks"),
    ("read_joint_angles", _bus_fn(lambda b: b.read_positions("all")), "gripper"),
    ("move_joint", _write_goal(lambda j, a: _ticks(a)[0], torque=False), "torque is off"),
    ("move_joint", _write_goal(lambda j, a: 2048 + round(a * 4096 / 360)), "as degrees"),
    ("move_joint", _write_goal(lambda j, a: _ticks(-a if RX150.reverse[j] else a)[0]),
     "sign is flipped"),
    ("move_joint", _write_goal(lambda j, a: round(2047 + 11.375 * math.degrees(a))), "thesis"),
    ("move_joint", _bus_fn(lambda b, j, a: True), "nothing was written"),
    ("go_to_pose", _pose(profile=False), "jerking"),
    ("go_to_pose", _pose(registers=(1, 0)), "seconds"),
    ("go_to_pose", _pose(wait=False), "still moving"),
    ("recover", _recover_without("profile"), "reboot resets RAM"),
    ("recover", _recover_without("torque"), "torque is off"),
    ("recover", _bus_fn(lambda b, j: b.read(RX150.servo_ids[j], "profile_velocity") and []),
     "ServoHardwareError"),
]


@pytest.mark.parametrize("function, wrong, words", MISTAKES,
                         ids=[f"{f}-{w}" for f, _, w in MISTAKES])
def test_a_typical_mistake_fails_and_says_which_it_was(function, wrong, words):
    results = [run_check(c, {**REFERENCE, function: wrong}) for c in CHECKS
               if c.function == function]
    failed = [r for r in results if not r.passed]
    assert failed, f"no check of {function} caught it"
    assert any(words in r.message for r in failed), [r.message for r in failed]


def test_out_of_limit_moves_must_be_refused_before_anything_is_sent():
    def no_check(bus, joint, angle):   # relies on nothing: the bus refuses the goal itself
        with connected(bus) as b:
            b.torque_on(RX150.servo_ids[joint])
            b.write(RX150.servo_ids[joint], "goal_position", _ticks(angle)[0])
        return True

    beyond = [c for c in CHECKS if c.function == "move_joint" and "beyond" in c.name]
    r = run_check(beyond[0], {"move_joint": no_check})
    assert not r.passed and "raised ServoRangeError" in r.message and "return False" in r.message


def test_checks_in_the_notebook_print_what_failed(capsys):
    check("lab00.profile_registers", {"profile_registers": lambda m, a: (m, a)})
    out = capsys.readouterr().out
    assert "✗ profile_registers for 2.0 s and 0.3 s" in out and "public checks passed: 1/5" in out


# --- task checks in the notebook's own runner -------------------------------------------------

def test_a_task_check_runs_on_a_world_it_sets_up_and_closes():
    seen = {}

    def setup(sim_bus):
        sim_bus.arms[-1].servo("waist").move_by_hand(0.5)

    class Recording(SimBusWorld):
        def close(self):
            seen["port_open"] = self.port.is_open
            super().close()
            seen["closed"] = not self.port.is_open

    def probe(port):
        seen["port"] = type(port).__name__
        return read_joint_angles(port)[0]

    c = TaskCheck("the waist by hand", "probe", verify=lambda o: None if abs(
        o["returned"] - 0.5) < 2e-3 and o["servos"]["1"]["profile_velocity"] == 0 else str(o),
        world=lambda: Recording(setup=setup, registers=("profile_velocity",)))
    r = run_check(c, {"probe": probe})
    assert r.passed, r.message
    assert seen == {"port": "SimPortHandler", "port_open": False, "closed": True}


def test_a_task_check_reports_stubs_and_endless_loops_like_a_plain_check():
    c = next(c for c in CHECKS if c.function == "move_joint")

    def stub(bus, joint, angle):
        raise NotImplementedError("move_joint is not written yet")

    def spin(bus, joint, angle):
        while True:
            pass

    assert "not written yet" in run_check(c, {"move_joint": stub}).message
    slow = TaskCheck(c.name, c.function, world=c.world, verify=c.verify, args=c.args,
                     timeout_s=0.3)
    message = run_check(slow, {"move_joint": spin}).message
    assert "longer than 0.3 s" in message and "move_joint(<simulated arm>, 'elbow', 0.5)" in message


def test_a_world_setup_must_be_a_function():
    with pytest.raises(TypeError, match="setup"):
        SimBusWorld(setup="tripped")


# --- the same checks in the grader ------------------------------------------------------------

GRADED = '''
import contextlib
import numpy as np
from rx150lab.dynamixel import ServoBus

@contextlib.contextmanager
def connected(bus):
    if isinstance(bus, ServoBus):
        yield bus
    else:
        with ServoBus(bus) as opened:
            yield opened

def read_joint_angles(bus):
    with connected(bus) as bus:
        return (bus.sync_read([1, 2, 3, 4, 5], "present_position") - 2048) * np.pi / 2048

def move_joint(bus, joint, angle):
    return True          # claims, never commands
'''


@linux
@pytest.mark.slow
def test_the_grader_judges_lab00s_task_checks_on_its_own_simulator(tmp_path):
    from rx150lab.grading.engine import grade_batch

    nb = tmp_path / "lab00.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(GRADED)]), nb)
    (tmp_path / "public-only").mkdir()    # no labNN/checks.py there: the public checks alone
    batch = grade_batch("00", [nb], tmp_path / "out", checks_dir=tmp_path / "public-only",
                        progress=False)
    results = {r.name: r for r in batch.results[0].results}
    assert batch.results[0].status == "graded"
    reads = [r for n, r in results.items() if n.startswith("read_joint_angles")]
    assert reads and all(r.passed for r in reads), [r.message for r in reads]   # arrays cross
    moves = [r for n, r in results.items() if n.startswith("move_joint") and "beyond" not in n]
    assert moves and not any(r.passed for r in moves)
    assert all("nothing was written" in r.message for r in moves)


def test_the_thesis_profile_700_700_is_a_triangle_of_350_ms_ramps():
    # docs/thesis.md, "The jerking fix": the firmware clips the ramp to half the move
    from rx150lab.dynamixel import open_port
    from rx150lab.servo_profile import SHAPE_NAMES, time_based_profile
    from rx150lab.sim import ManualClock

    assert time_based_profile(700, 700) == (0.7, 0.35)
    clock = ManualClock()
    bus = ServoBus(open_port("sim", clock=clock))
    bus.torque_on(1)
    bus.write(1, "profile_acceleration", 700)
    bus.write(1, "profile_velocity", 700)
    bus.write(1, "goal_position", 2048 + 600)
    assert SHAPE_NAMES[(bus.read(1, "moving_status") >> 4) & 3] == "triangular"
    for t, done in ((0.175, 0.125), (0.35, 0.5), (0.525, 0.875), (0.7, 1.0)):
        clock.set(t)
        assert abs(bus.read(1, "present_position") - 2048 - 600 * done) <= 1, t

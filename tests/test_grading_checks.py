"""The check model as the grader uses it: expected exceptions, one verdict for the notebook and
the grader, shared validation, the submission's time, the packet log, demo cells."""

from __future__ import annotations

import math
import os
import sys
import threading
from pathlib import Path

import nbformat
import numpy as np
import pytest

from rx150lab.check import Check, close, run_check
from rx150lab.check.core import (
    describe_exception,
    exception_names,
    validate_check,
    verdict,
)
from rx150lab.grading import SimBusWorld, TaskCheck
from rx150lab.grading.engine import grade_batch
from rx150lab.grading.fasttime import ClockFile, SubmissionTime
from rx150lab.grading.notebook import demo_cells

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the sandbox is Linux's")


def _reach(x):
    if x > 1:
        raise ValueError(f"{x} m is out of reach")
    return x


class Unreachable(ValueError):
    pass


# --- expected exceptions, in the notebook ------------------------------------------------------

@pytest.mark.parametrize("fn, passed, words", [
    (_reach, True, "passed"),
    (lambda x: (_ for _ in ()).throw(Unreachable("far")), True, "passed"),   # a subclass
    (lambda x: float("nan"), False, "returned nan, but it should raise ValueError"),
    (lambda x: 1 / 0, False, "raised ZeroDivisionError: division by zero"),
    (lambda x: (_ for _ in ()).throw(NotImplementedError("stub")), False, "not written yet"),
])
def test_a_check_can_expect_an_exception(fn, passed, words):
    c = Check("reach refuses 2 m", "reach", args=(2.0,), raises=ValueError, hint="raise it")
    r = run_check(c, {"reach": fn})
    assert r.passed is passed and words in r.message, r.message
    if not passed:
        assert "should raise ValueError" in r.message or "not written" in r.message
        assert r.message.endswith("Hint: raise it")


def test_an_expected_exception_can_be_judged_by_its_message():
    c = Check("reach says why", "reach", args=(2.0,), raises=(ValueError, "KeyError"),
              verify=lambda raised: None if "reach" in raised["message"] else "say why")
    assert c.raises == ("ValueError", "KeyError")
    assert run_check(c, {"reach": _reach}).passed
    r = run_check(c, {"reach": lambda x: (_ for _ in ()).throw(KeyError("x"))})
    assert not r.passed and "say why" in r.message


@pytest.mark.parametrize("raises, words", [
    (NotImplementedError, "would pass on the released stubs"), (int, "exception class"),
    ("not a name", "exception class"), ((ValueError, 3), "exception class"),
])
def test_expected_exceptions_are_validated(raises, words):
    with pytest.raises(ValueError, match=words):
        Check("c", "f", raises=raises)


def test_a_check_needs_a_verdict_of_some_kind():
    with pytest.raises(ValueError, match="needs verify= .* or raises="):
        Check("c", "f")
    with pytest.raises(ValueError, match="needs verify="):
        TaskCheck("t", "f", world=SimBusWorld, verify=None)


def test_exception_names_cover_the_class_hierarchy_and_modules():
    assert exception_names(np.linalg.LinAlgError)[0] == "numpy.linalg.LinAlgError"
    assert "ValueError" in exception_names(np.linalg.LinAlgError)
    assert exception_names(KeyError)[:2] == ["KeyError", "LookupError"]


# --- one verdict, one validation ----------------------------------------------------------------

def test_the_grader_and_the_notebook_share_the_validation():
    bad = {"name": "", "function": "f", "verify": close(1.0)}
    for kind in (Check, lambda **kw: TaskCheck(world=SimBusWorld, **kw)):
        with pytest.raises(ValueError, match="name students can read"):
            kind(**bad)
        with pytest.raises(ValueError, match="points"):
            kind(**{**bad, "name": "n", "points": -1})
        with pytest.raises(TypeError, match="cannot be checked"):
            kind(**{**bad, "name": "n", "args": (object(),)})
    # numpy numbers are numbers
    Check("n", "f", verify=close(1.0), points=np.float64(2), timeout_s=np.int64(3))


def test_a_reply_means_the_same_in_the_notebook_and_in_the_grader():
    c = Check("ik refuses", "ik", args=(2.0,), raises=ValueError)
    try:
        _reach(2.0)
    except ValueError as exc:
        reply = describe_exception(exc)
    assert reply["type"] == "ValueError" and reply["message"] == "2.0 m is out of reach"
    assert set(reply) >= {"kind", "text", "types"}
    assert verdict(c, reply).passed == run_check(c, {"ik": _reach}).passed is True
    assert verdict(c, {"ok": True, "value": 3}).message == run_check(
        c, {"ik": lambda x: 3}).message
    timeout = verdict(c, {"ok": False, "kind": "timeout"}).message
    assert "took longer than 10 s" in timeout and "endless loop" in timeout


def test_validate_check_makes_inputs_plain():
    c = Check("c", "f", args=(np.float32(1.5), (1, 2)), verify=close(1.0))
    assert c.args == (1.5, [1, 2])
    validate_check(c)   # idempotent


# --- expected exceptions, in the grader's sandbox ----------------------------------------------

SUITE = '''from rx150lab.check import Check
CHECKS = [Check("ik_2link refuses (0.5, 0)", "ik_2link", args=(0.5, 0.0), raises=ValueError,
                timeout_s=5)]
'''


EXCEPTION_CASES = [
    ("def ik_2link(x, y):\n    raise ValueError(f'({x}, {y}) is out of reach')", 1.0, "passed"),
    ("import numpy as np\ndef ik_2link(x, y):\n    return np.array([np.nan, np.nan])", 0.0,
     "returned [nan, nan], but it should raise ValueError"),
    ("def ik_2link(x, y):\n    return {}['x']", 0.0, "raised KeyError"),
    ("def ik_2link(x, y):\n    raise NotImplementedError('write it')", 0.0, "not written yet"),
    ("class ValueError(Exception):\n    pass\ndef ik_2link(x, y):\n    raise ValueError('x')",
     0.0, "should raise ValueError"),   # a look-alike: its module is __main__, not builtins
]


@pytest.fixture(scope="module")
def exception_batch(tmp_path_factory):
    """Every case's submission graded in one batch (one grader start-up, not one per case);
    body -> its result."""
    root = tmp_path_factory.mktemp("exceptions")
    (root / "checks" / "lab95").mkdir(parents=True)
    (root / "checks" / "lab95" / "checks.py").write_text(SUITE)
    subs = root / "subs"
    subs.mkdir()
    paths = []
    for k, (body, _, _) in enumerate(EXCEPTION_CASES):
        paths.append(subs / f"sub{k}.ipynb")
        nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(body)]),
                       paths[-1])
    batch = grade_batch("95", paths, root / "out", checks_dir=root / "checks", progress=False)
    by_name = {Path(r.path).name: r for r in batch.results}   # in the order they finished
    return {case[0]: by_name[p.name] for case, p in zip(EXCEPTION_CASES, paths)}


@linux
@pytest.mark.parametrize("body, score, words", EXCEPTION_CASES)
def test_the_sandbox_reports_exceptions_as_data_and_the_grader_judges(exception_batch, body,
                                                                     score, words):
    r = exception_batch[body]
    assert r.score == score and words in r.results[0].message, r.results[0].message


# --- the submission's time --------------------------------------------------------------------

def test_the_submission_clock_only_moves_forward(tmp_path):
    path = str(tmp_path / "clock")
    grader = ClockFile(path)
    clock = grader.clock()
    sandbox = SubmissionTime(path)
    t0 = clock.now()
    sandbox.sleep(3600)
    assert clock.now() - t0 >= 3600
    with open(path, "r+b") as f:   # a student writing the file: backwards, then NaN
        f.write(np.array([1.0, 1.0], dtype="<f8").tobytes())
    assert clock.now() - t0 >= 3600
    with open(path, "r+b") as f:
        f.write(np.array([math.nan, math.nan], dtype="<f8").tobytes())
    assert clock.now() - t0 >= 3600
    again = SubmissionTime(path)   # a restarted sandbox carries on from the last offset
    assert again.offset >= 3600 or again.offset == 0.0


@pytest.mark.parametrize("value, error", [(-1, ValueError), (math.nan, ValueError),
                                          (math.inf, OverflowError), ("1", TypeError),
                                          (None, TypeError)])
def test_a_fast_sleep_refuses_what_time_sleep_refuses(tmp_path, value, error):
    ClockFile(str(tmp_path / "clock"))
    with pytest.raises(error):
        SubmissionTime(str(tmp_path / "clock")).sleep(value)


def test_a_fast_sleep_in_another_thread_takes_real_time(tmp_path):
    ClockFile(str(tmp_path / "clock"))
    sandbox = SubmissionTime(str(tmp_path / "clock"))
    t = threading.Thread(target=sandbox.sleep, args=(0.01,))
    t.start()
    t.join()
    assert sandbox.offset == 0.0


def test_a_sleep_waits_until_the_simulator_has_the_bytes(tmp_path):
    grader = ClockFile(str(tmp_path / "clock"))
    sandbox = SubmissionTime(str(tmp_path / "clock"))
    sandbox.wrote(10)
    seen = []

    def simulator():
        seen.append(grader.offset())   # the bytes are handled before the clock jumps
        grader.processed(10)

    timer = threading.Timer(0.05, simulator)
    timer.start()
    sandbox.sleep(5.0)
    timer.join()
    assert seen == [0.0] and grader.offset() == 5.0
    assert grader.wait_until_handled(0.0)


# --- the packet log ----------------------------------------------------------------------------

def test_a_world_logs_what_was_sent_and_not_what_it_set_up():
    from rx150lab.dynamixel import ServoBus

    def setup(sim_bus):
        sim_bus.arms[-1].servo("elbow").poke("torque_enable", 1)

    world = SimBusWorld(setup=setup)
    try:
        (port,) = world.start_in_process()
        bus = ServoBus(port)
        bus.torque_on(3)
        bus.sync_write([1, 2], "goal_position", [2000, 2100])
        bus.reboot(4)
        bus.read(5, "present_position")
        log = world.observe()["packets"]
    finally:
        world.close()
    kinds = [(e["instruction"], e["ids"], e.get("address")) for e in log]
    assert ("write", [3], 64) in kinds and ("sync_write", [1, 2], 116) in kinds
    assert ("reboot", [4], None) in kinds and ("read", [5], 132) in kinds
    assert all(e["t"] >= 0 for e in log)


# --- demo cells ------------------------------------------------------------------------------

@pytest.mark.parametrize("cells, left_out", [
    (["x = 1", "T = slow(x)\nshow(T)", "def f(q):\n    return q"], {1}),
    (["T = slow(1)", "def f(q):\n    return T @ q"], set()),             # a function reads T
    (["T = slow(1)", "U = T + 1", "def f():\n    return U"], set()),      # through another cell
    (["def f():\n    return slow(1)"], set()),                          # it defines a function
    (["g = lambda: slow(1)"], set()),
    (["T = slow(1)", "%%bash\necho"], {0}),                               # magics are fine
    (["T = slow(1)", "def f(:"], set()),                                 # cannot tell: run all
    (["T = slow(1)", "def f(T):\n    return T"], {0}),                     # f's own T
    (["T = slow(1)", "def f(q):\n    T = q\n    return T"], {0}),          # assigned in f
    (["T = slow(1)", "def f(q):\n    global T\n    T = q\n    return T"], set()),
    (["k = slow(1)", "for k in range(3):\n    print(k)"], {0}),            # the loop's own k
    (["k = slow(1)", "print([k for k in range(3)], k)"], set()),         # k read after
    (["k = slow(1)", "def f(q, d=k):\n    return q"], set()),             # a default is read
])
def test_demo_cells_are_left_out_only_when_nothing_needs_them(cells, left_out):
    assert demo_cells(cells, [r"slow\("]) == left_out


@pytest.mark.parametrize("lab, words", [
    ("02", ('("your ik_dls, warm start", ik_dls',)),
    ("04", ("sample_gripper(arm, 1.5)", "done = pick_and_place(arm, arm.world", "show = Arm(")),
    ("05", ('rx150lab_cli(["set-id"', "stats = follower.follow(", "if runs:")),
])
def test_the_demonstrations_of_labs_02_04_and_05_are_left_out_but_no_exercise(lab, words):
    from rx150lab.grading import load_suite
    from rx150lab.grading.notebook import code_cells

    root = Path(__file__).resolve().parents[1]
    suite = load_suite(lab, root / "grading")
    name = {"02": "02_inverse_kinematics.ipynb", "04": "04_pick_and_place.ipynb",
            "05": "05_two_arms.ipynb"}[lab]
    for folder in ("solutions", "labs"):
        cells = code_cells((root / folder / name).read_bytes())
        left_out = demo_cells(cells, suite.demo_cells)
        assert sorted(w for w in words if any(w in cells[i] for i in left_out)) == sorted(words)
        assert all("def " not in cells[i] for i in left_out)


def test_a_world_on_the_submissions_time_moves_with_its_sleeps_not_with_a_stalled_machine(
        tmp_path, monkeypatch):
    import rx150lab.grading.fasttime as fasttime

    real = [100.0]
    monkeypatch.setattr(fasttime.time, "monotonic", lambda: real[0])
    grader = ClockFile(str(tmp_path / "clock"), max_step_s=0.05)
    sandbox = SubmissionTime(str(tmp_path / "clock"))
    clock = grader.clock()
    t0 = clock.now()
    real[0] += 0.01                 # the code computes for 10 ms: the world follows
    assert clock.now() - t0 == pytest.approx(0.01)
    real[0] += 3.0                  # the machine stalls for 3 s: 50 ms of it count
    assert clock.now() - t0 == pytest.approx(0.06)
    sandbox.sleep(2.0)              # a sleep counts in full
    assert clock.now() - t0 == pytest.approx(2.06)
    clock.hold()                    # a request is answered at one instant (in order)
    real[0] += 0.02
    first, second = clock.now(), clock.now()
    assert first - t0 == pytest.approx(2.06) and second > first
    clock.release()
    assert clock.now() - t0 == pytest.approx(2.08)
    for _ in range(3):              # packets 0.5 ms apart: too little to step the arm for
        real[0] += 0.0005
        assert clock.now() - t0 == pytest.approx(2.08)
    real[0] += 0.0005               # ... until it adds up to a step: nothing is lost
    assert clock.now() - t0 == pytest.approx(2.082)
    sandbox.sleep(0.0001)           # a sleep counts at once, however short
    assert clock.now() - t0 == pytest.approx(2.0821)
    real_time = ClockFile(str(tmp_path / "real"))   # a REAL_TIME suite: every second counts
    clock = real_time.clock()
    t0 = clock.now()
    real[0] += 3.0
    assert clock.now() - t0 == pytest.approx(3.0)


def test_a_bus_is_quiet_once_every_byte_is_handled_and_every_reply_read(tmp_path):
    grader = ClockFile(str(tmp_path / "clock"))
    sandbox = SubmissionTime(str(tmp_path / "clock"))
    assert sandbox.quiet()
    sandbox.wrote(10)               # a ping went out
    assert not sandbox.quiet()
    grader.processed(10, 14)        # handled, and its 14-byte reply written back
    assert not sandbox.quiet()
    sandbox.read(14)                # and read
    assert sandbox.quiet()
    sandbox.wrote(10)               # a ping of an ID nobody has: handled, nothing answered
    grader.processed(10, 0)
    assert sandbox.quiet()


def test_lab01s_symbolic_cells_are_the_only_ones_left_out():
    from rx150lab.grading import load_suite
    from rx150lab.grading.notebook import code_cells

    root = Path(__file__).resolve().parents[1]
    suite = load_suite("01", root / "grading")
    for folder in ("solutions", "labs"):
        cells = code_cells((root / folder / "01_forward_kinematics.ipynb").read_bytes())
        left_out = demo_cells(cells, suite.demo_cells)
        assert any("fk_symbolic(rx150_dh_table()" in cells[i] for i in left_out)
        assert all("dh.fk_symbolic(" in cells[i] and "def " not in cells[i] for i in left_out)


@linux
def test_a_task_checks_world_moves_with_the_submissions_sleeps(tmp_path):
    (tmp_path / "checks" / "lab94").mkdir(parents=True)
    (tmp_path / "checks" / "lab94" / "checks.py").write_text('''
from rx150lab.grading import SimBusWorld, TaskCheck
def arrived(o):
    s = o["servos"]["1"]
    return None if abs(s["present_position"] - 3000) <= 1 else f"at {s['present_position']}"
def sent(o):
    return None if o["servos"]["1"]["goal_position"] == 2500 else "the goal was not seen"
CHECKS = [TaskCheck("a 30 s move, waited for", "slow_move", world=SimBusWorld, verify=arrived,
                    timeout_s=20),
          *[TaskCheck(f"a goal sent last, no reply ({k})", "fire_and_forget", world=SimBusWorld,
                      verify=sent, timeout_s=20) for k in range(8)]]
''')
    body = '''import time
from rx150lab.dynamixel import ServoBus
def slow_move(port):
    bus = ServoBus(port)
    bus.write(1, "profile_velocity", 30_000)      # a 30 s move (time-based profile, ms)
    bus.torque_on(1)
    bus.write(1, "goal_position", 3000)
    time.sleep(30.5)                              # longer than the check's 20 s
    return True
def fire_and_forget(port):
    bus = ServoBus(port)
    bus.sync_write([1], "goal_position", [2500])  # no status packet comes back
    return True
'''
    nb = tmp_path / "sub.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(body)]), nb)
    batch = grade_batch("94", [nb], tmp_path / "out", checks_dir=tmp_path / "checks",
                        progress=False)
    assert [r.message for r in batch.results[0].results if not r.passed] == []
    assert batch.results[0].status == "graded"


@linux
def test_a_suite_can_ask_for_real_time(tmp_path):
    (tmp_path / "checks" / "lab93").mkdir(parents=True)
    (tmp_path / "checks" / "lab93" / "checks.py").write_text(
        "from rx150lab.check import Check, close\nREAL_TIME = True\n"
        "CHECKS = [Check('slept', 'nap', verify=close(1.0), timeout_s=0.5)]\n")
    nb = tmp_path / "sub.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "import time\ndef nap():\n    time.sleep(30)\n    return 1.0")]), nb)
    batch = grade_batch("93", [nb], tmp_path / "out", checks_dir=tmp_path / "checks",
                        progress=False)
    assert batch.results[0].status == "timeout"   # a real 30 s sleep meets the 0.5 s limit


def test_the_environment_of_this_test_is_untouched():
    assert os.environ.get("RX150LAB_GRADING") is None


def test_a_suites_fingerprint_follows_its_checks_not_their_addresses(tmp_path):
    from rx150lab.grading import load_suite

    def write(expected):
        (tmp_path / "lab92").mkdir(exist_ok=True)
        (tmp_path / "lab92" / "checks.py").write_text(
            "import functools\nimport numpy as np\nfrom rx150lab.check import Check, close\n"
            "def also(v, extra):\n    return None\n"
            f"CHECKS = [Check('c', 'f', verify=close(np.array({expected})), hint='h'),\n"
            "          Check('d', 'f', verify=functools.partial(also, extra=object()))]\n")
        return load_suite("92", tmp_path).fingerprint

    assert write([1.0, 2.0]) == write([1.0, 2.0])
    assert write([1.0, 2.0]) != write([1.0, 2.5])


@pytest.mark.parametrize("body, words", [
    ("DEMO_CELLS = 'plot'", "DEMO_CELLS must be a list"),
    ("DEMO_CELLS = ['(']", "not a regular expression"),
])
def test_broken_suite_options_say_what_is_wrong(tmp_path, body, words):
    from rx150lab.grading import SuiteError, load_suite

    (tmp_path / "lab91").mkdir()
    (tmp_path / "lab91" / "checks.py").write_text(
        "from rx150lab.check import Check, close\n"
        f"CHECKS = [Check('c', 'f', verify=close(1.0))]\n{body}\n")
    with pytest.raises(SuiteError, match=words):
        load_suite("91", tmp_path)


@linux
def test_replies_on_the_graders_buses_may_be_late_but_a_quiet_bus_times_out_at_once(tmp_path):
    # the grader's simulated bus answers from another process: on a loaded machine a reply may
    # come after the SDK's 34 ms, so while one may still come (here: unread) its ports in the
    # sandbox wait at least 1 s; once every byte sent was handled and every byte answered
    # read or flushed, nothing can come, and a ping of an absent ID times out at once, the
    # submission's clock moving on by the SDK's timeout (as a real bus takes)
    (tmp_path / "checks" / "lab90").mkdir(parents=True)
    (tmp_path / "checks" / "lab90" / "checks.py").write_text(
        "from rx150lab.grading import SimBusWorld, TaskCheck\n"
        "def verify(o):\n"
        "    late, result, other, waited = o['returned']\n"
        "    ok = late == 1000.0 and result == -3001 and other == 34.0 and 0.03 < waited < 5\n"
        "    return None if ok else str(o['returned'])\n"
        "CHECKS = [TaskCheck('t', 'timeouts', world=SimBusWorld, timeout_s=20, verify=verify)]\n")
    body = '''import time
import dynamixel_sdk as sdk
from rx150lab.dynamixel import protocol
def timeouts(device):
    port = sdk.PortHandler(device)
    port.openPort()
    port.writePort(list(protocol.ping(1)))
    while port.getBytesAvailable() < 14:   # the reply is there, unread
        pass
    port.setPacketTimeout(0)
    port.isPacketTimeout()
    late = round(port.packet_timeout, 3)
    port.clearPort()                       # now nothing is on its way
    t0 = time.monotonic()
    _, result, _ = sdk.PacketHandler(2.0).ping(port, 77)
    waited = time.monotonic() - t0
    other = sdk.PortHandler("/dev/null")
    other.setPacketTimeout(0)
    other.isPacketTimeout()
    return [late, result, round(other.packet_timeout, 3), waited]'''
    nb = tmp_path / "sub.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(body)]), nb)
    batch = grade_batch("90", [nb], tmp_path / "out", checks_dir=tmp_path / "checks",
                        progress=False)
    assert batch.results[0].results[0].passed, batch.results[0].results[0].message

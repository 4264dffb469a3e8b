"""``rx150lab doctor``: on the in-process simulator and on ``rx150lab sim`` over a pty, each
fault found with the servo it is on and its fix; ``--fix`` repairs what software can and the
arm is ready after; a clean arm is ready; a port that does not exist is a plain message."""

import re
import select
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from rx150lab.cli import main
from rx150lab.doctor import ADVICE, OK, PROBLEM, Finding, diagnose

ROOT = Path(__file__).resolve().parent.parent


def problems(findings):
    return [f for f in findings if f.severity == PROBLEM]


def test_a_clean_simulated_arm_is_ready():
    findings, status = diagnose("sim")
    assert status == 0 and not problems(findings)
    named = {f.servo_id for f in findings if f.severity == OK}
    assert {1, 2, 3, 4, 5, 6} <= named


# fault -> (servo, joint, words of what, words of the fix, --fix repairs it)
CASES = {
    "missing:4": (4, "wrist_angle", "does not answer", "cable", False),
    "baud:5=57600": (5, "wrist_rotate", "57600", "set-baud 5 1000000", True),
    "clash:2": (2, "shoulder", "garbled", "set-id 2", False),
    "overheat:3": (3, "elbow", "Temperature Limit", "cool", False),
    "error:1=overload": (1, "waist", "Overload", "reboot 1", True),
    "error:6=electrical": (6, "gripper", "Electrical Shock", "reboot 6", True),
    "mode:2=velocity": (2, "shoulder", "velocity", "operating_mode = 3", True),
    "mode:6=position": (6, "gripper", "pwm mode", "operating_mode = 16", True),
    "rdt:6=250": (6, "gripper", "Return Delay Time is 250", "return_delay_time = 0", True),
    "voltage=9.4": (1, "waist", "9.4 V", "12 V supply", False),
}


@pytest.mark.parametrize("fault", CASES)
def test_each_fault_is_found_with_its_servo_and_fix(fault):
    sid, joint, what, fix, fixable = CASES[fault]
    findings, status = diagnose("sim", faults=[fault])
    assert status == 1
    mine = [f for f in problems(findings) if f.servo_id == sid]
    assert mine, [f.describe() for f in problems(findings)]
    assert all(f.joint == joint for f in mine)
    assert any(what in f.what for f in mine), [f.what for f in mine]
    assert any(fix in f.fix for f in mine), [f.fix for f in mine]
    # nothing else is blamed (a low supply shows on every servo whose limits it breaks)
    others = {f.servo_id for f in problems(findings)} - {sid}
    assert others <= ({2, 3} if fault.startswith("voltage") else set())
    fixed, after = diagnose("sim", faults=[fault], fix=True)
    assert after == (0 if fixable else 1), [f.describe() for f in problems(fixed)]


def test_latency_is_measured_and_explained():
    findings, status = diagnose("sim", faults=["latency=16"])
    assert status == 1
    (slow,) = problems(findings)
    assert slow.servo_id is None and "round trip" in slow.what and slow.measured_ms >= 15
    assert "latency" in slow.fix.lower()


def test_several_faults_in_one_run():
    findings, status = diagnose("sim", faults=["missing:4", "rdt:6=250", "baud:5=57600"])
    assert status == 1
    assert {f.servo_id for f in problems(findings)} == {4, 5, 6}
    fixed, after = diagnose("sim", faults=["rdt:6=250", "baud:5=57600", "mode:2=velocity"],
                            fix=True)
    assert after == 0, [f.describe() for f in problems(fixed)]


def test_a_hot_servo_is_not_rebooted():
    fixed, after = diagnose("sim", faults=["overheat:3"], fix=True)
    assert after == 1
    assert not any("rebooted" in f.what for f in fixed)


def test_the_command_line(capsys):
    assert main(["doctor"]) == 0
    out = capsys.readouterr().out
    assert "The arm is ready." in out
    assert main(["doctor", "--fault", "rdt:6=250"]) == 1
    out = capsys.readouterr().out
    assert "servo 6 (gripper)" in out and "--fix" in out
    assert main(["doctor", "--fault", "rdt:6=250", "--fix"]) == 0
    assert main(["doctor", "--fault", "rdt:6"]) == 2
    assert "rdt needs a value" in capsys.readouterr().err


def test_a_port_that_does_not_exist_is_a_plain_message(capsys):
    assert main(["doctor", "--port", "/dev/rx150lab-no-such-port"]) == 2
    out, err = capsys.readouterr()
    assert "no serial port" in out and "does not exist" in err and "Traceback" not in out + err


def test_faults_need_the_simulator(capsys):
    assert main(["doctor", "--port", "/dev/ttyUSB9", "--fault", "missing:4"]) == 2
    assert "--port sim" in capsys.readouterr().err


def test_finding_describe_is_ascii():
    f = Finding(ADVICE, 2, "shoulder", "input voltage 11.2 V", "check the supply")
    assert f.describe().isascii() and "servo 2 (shoulder)" in f.describe()


def _read_line(stream, timeout_s: float) -> str:
    ready, _, _ = select.select([stream], [], [], timeout_s)
    assert ready, "rx150lab sim printed nothing"
    return stream.readline()


@pytest.mark.parametrize("faults, before, after", [
    ([], 0, 0),
    (["baud:5=57600", "rdt:6=250", "error:1=overload"], 1, 0),
    (["clash:2"], 1, 1),
])
def test_doctor_over_a_pty_served_by_rx150lab_sim(faults, before, after):
    argv = [sys.executable, "-m", "rx150lab.cli", "sim", "--speed", "10"]
    for f in faults:
        argv += ["--fault", f]
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        path = _read_line(proc.stdout, 20).strip()
        assert re.fullmatch(r"/dev/pts/\d+", path), path
        findings, status = diagnose(path)
        assert status == before, [f.describe() for f in problems(findings)]
        if faults:
            assert {f.servo_id for f in problems(findings)} == {
                int(f.split(":")[1].split("=")[0]) for f in faults}
            fixed, status = diagnose(path, fix=True)
            assert status == after, [f.describe() for f in problems(fixed)]
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

"""The rx150lab command: each subcommand's output and exit status, errors as messages (no
tracebacks), EEPROM persistence across commands, `rx150lab sim` serving the stock SDK over a
pseudo-terminal, and the bus benchmark's smoke run."""

import math
import os
import re
import select
import signal
import subprocess
import sys
from pathlib import Path

import dynamixel_sdk as sdk
import pytest

from rx150lab import units
from rx150lab.cli import build_parser, main, parse_baud, parse_ids
from rx150lab.model import RX150

ROOT = Path(__file__).resolve().parent.parent


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_info_model_lists_every_servo_with_its_limits(capsys):
    code, out, _ = run(capsys, "info", "--model")
    assert code == 0
    for name, servo_id in RX150.servo_ids.items():
        (line,) = [ln for ln in out.splitlines() if ln.startswith(name + " ")]
        cells = line.split()
        assert cells[1] == str(servo_id) and cells[2] == RX150.servo_models[name]
        lo, hi = RX150.position_limit_ticks[name]
        assert f"{lo}..{hi}" in cells
        if name in RX150.joint_names:
            j = RX150.joint_index(name)
            assert float(cells[3]) == pytest.approx(math.degrees(RX150.lower[j]), abs=0.05)
            assert float(cells[4]) == pytest.approx(math.degrees(RX150.upper[j]), abs=0.05)
            assert float(cells[9]) == pytest.approx(math.degrees(RX150.sleep[j]), abs=0.05)


def test_scan_lists_the_six_servos(capsys):
    code, out, _ = run(capsys, "scan", "--ids", "0-10")
    assert code == 0
    found = re.findall(r"servo (\d+) \((\w+)\) at 1 Mbps: (X[LM]430-W\d50)", out)
    assert [(int(i), j, m) for i, j, m in found] == \
        [(i, j, RX150.servo_models[j]) for j, i in RX150.servo_ids.items()]
    assert "6 servo(s) found" in out


def test_scan_finding_nothing_fails_with_advice(capsys):
    code, out, err = run(capsys, "scan", "--ids", "7-9")
    assert out.startswith("Scanning sim at 1 Mbps, IDs 7-9 (3 IDs)")
    assert code == 1 and err.startswith("error: no servo answered on sim (3 IDs, at 1 Mbps)")
    assert "--all-bauds" in err and err.count("\n") == 1


def test_info_decodes_the_control_table(capsys):
    code, out, _ = run(capsys, "info", "shoulder")
    assert code == 0
    assert out.startswith("servo 2 (shoulder): XM430-W350 (model 1020), firmware v")
    rows = {ln.split()[1]: ln for ln in out.splitlines()[2:] if ln[:1].isdigit()}
    sleep_ticks = units.rad_to_ticks(RX150.sleep[1])
    rad = f"{units.ticks_to_rad(sleep_ticks):+.4f}"
    assert re.search(rf"^132\s+present_position\s+RAM\s+R\s+{sleep_ticks}\s+{re.escape(rad)} rad",
                     rows["present_position"])
    assert re.search(r"EEPROM\s+RW\s+3\s+1 Mbps", rows["baud_rate"])
    assert re.search(r"RW\s+5\s+reverse, time_based_profile", rows["drive_mode"])
    assert "present_current" in rows and "present_load" not in rows


def test_info_on_an_absent_servo_is_a_message_not_a_traceback(capsys):
    code, out, err = run(capsys, "info", "9")
    assert code == 1 and out == ""
    assert err.startswith("error: servo 9 did not answer") and err.count("\n") == 1
    assert "Traceback" not in err


def test_set_id_refuses_a_taken_id(capsys):
    code, _, err = run(capsys, "set-id", "6", "5")
    assert code == 1 and "ID 5 is taken: servo 5 (wrist_rotate)" in err


def test_set_id_and_set_baud_persist_with_an_eeprom_file(capsys, tmp_path):
    eeprom = str(tmp_path / "arm.json")
    code, out, _ = run(capsys, "set-id", "--eeprom", eeprom, "6", "16")
    assert code == 0 and "now answers at ID 16" in out
    code, out, _ = run(capsys, "set-baud", "--eeprom", eeprom, "3", "57600")
    assert code == 0
    code, out, _ = run(capsys, "scan", "--eeprom", eeprom, "--ids", "0-20",
                       "--baud-rates", "57600,1M")
    found = re.findall(r"servo (\d+)(?: \(\w+\))? at ([\d.]+ \w+)", out)
    assert sorted(found) == sorted([("1", "1 Mbps"), ("2", "1 Mbps"), ("4", "1 Mbps"),
                                    ("5", "1 Mbps"), ("16", "1 Mbps"), ("3", "57600 bps")])
    code, out, _ = run(capsys, "info", "--eeprom", eeprom, "--baud", "57600", "3")
    assert code == 0 and "servo 3 (elbow)" in out


def test_set_id_on_a_fresh_sim_says_it_will_not_persist(capsys):
    code, out, _ = run(capsys, "set-id", "6", "16")
    assert code == 0 and "--eeprom FILE" in out


def test_reboot(capsys):
    code, out, _ = run(capsys, "reboot", "2", "wrist_angle")
    assert code == 0
    assert "servo 2 (shoulder) rebooted, no hardware error" in out
    assert "servo 4 (wrist_angle) rebooted" in out


def test_argument_parsing_and_help(capsys):
    assert parse_baud("1M") == 1_000_000 and parse_baud("57600") == 57_600
    assert parse_baud("4mbps") == 4_000_000
    assert parse_ids("0-3,10") == [0, 1, 2, 3, 10]
    with pytest.raises(SystemExit):
        build_parser().parse_args(["info", "elbowz"])
    _, err = capsys.readouterr()
    assert "neither a servo ID" in err
    assert main([]) == 2
    out, _ = capsys.readouterr()
    for name in ("scan", "info", "set-id", "set-baud", "reboot", "sim"):
        assert name in out


def _read_line(stream, timeout_s: float) -> str:
    ready, _, _ = select.select([stream], [], [], timeout_s)
    assert ready, "rx150lab sim printed nothing"
    return stream.readline()


def test_sim_serves_the_stock_sdk_on_a_pty_and_stops_on_sigterm():
    proc = subprocess.Popen([sys.executable, "-m", "rx150lab.cli", "sim"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        path = _read_line(proc.stdout, 20).strip()
        assert re.fullmatch(r"/dev/pts/\d+", path), path
        port = sdk.PortHandler(path)
        assert port.openPort()
        ph = sdk.PacketHandler(2.0)
        try:
            for servo_id, model in ((1, 1020), (4, 1060)):
                model_number, result, error = ph.ping(port, servo_id)
                assert (model_number, result, error) == (model, sdk.COMM_SUCCESS, 0)
        finally:
            port.closePort()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.slow
def test_bus_benchmark_quick_mode_runs_and_leaves_the_doc_alone():
    doc = ROOT / "docs" / "benchmarks.md"
    before = doc.read_text()
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bus.py"), "--quick"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr
    assert "## Servo bus" in out.stdout and "stock SDK, instant port (ceiling)" in out.stdout
    assert re.search(r"\| RDT 0, Sync Read \| .* \| 1\.33 ms \(752 Hz\) \|", out.stdout)
    assert re.search(r"RDT 250 .* \| 3\.83 ms \(261 Hz\) \|", out.stdout)
    assert doc.read_text() == before


def test_every_command_starts_without_the_notebook_libraries():
    """Building the command line imports every command's options; nbformat (2 s of JSON-schema
    set-up) and nbclient wait until a notebook is read."""
    code = ("import sys, rx150lab.cli as c; c.build_parser(); "
            "print(sorted(m for m in ('nbformat', 'nbclient', 'jsonschema') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"

"""The installed ``rx150lab`` script never shows a traceback for anything a user can type.

Every subcommand runs (as a subprocess of the real console script) with a table of bad
arguments: a wrong command line exits 2 with argparse's usage and one ``error:`` line; a command
that cannot be carried out exits 1 with one ``error: ...`` line on stderr. Then the faults that
come from outside: a closed pipe, Ctrl-C, a port that vanishes mid-scan (the pty simulator
killed), a port that is busy, and a bug (exit 70 with how to see the traceback).
"""

import json
import os
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rx150lab import cli
from rx150lab.cli import EXIT_BROKEN_PIPE, EXIT_BUG, EXIT_INTERRUPTED, main
from rx150lab.dynamixel.errors import PortBusy

SCRIPT = Path(sys.executable).with_name("rx150lab")
ENV = {k: v for k, v in os.environ.items() if k != "RX150LAB_DEBUG"}

# (arguments, exit status, a piece of the error line). {dir} is a scratch folder holding
# garbage.json, a file that is not an EEPROM file.
USAGE, FAILED = 2, 1
TABLE = [
    # the command itself
    (["bogus"], USAGE, "invalid choice: 'bogus'"),
    (["--bogus"], USAGE, "unrecognized arguments: --bogus"),
    # scan
    (["scan", "--ids", "6-1"], USAGE, "the range 6-1 runs backwards; write 1-6"),
    (["scan", "--ids", "1,2,1"], USAGE, "ID 1 is listed more than once"),
    (["scan", "--ids", "0-300"], USAGE, "servo IDs are 0-252 (300 is not one)"),
    (["scan", "--ids", "0-99999999999999999"], USAGE, "servo IDs are 0-252"),
    (["scan", "--ids", "1-abc"], USAGE, "'1-abc' is not an ID or a range"),
    (["scan", "--ids", ""], USAGE, "'' is not an ID or a range"),
    (["scan", "--ids", "-3"], USAGE, "'-3' is not an ID or a range"),
    (["scan", "--baud-rates", "57600,abc"], USAGE, "'abc' is not a baud rate the servos use"),
    (["scan", "--baud-rates", "57600,1M,57600"], USAGE, "lists 57600 bps more than once"),
    (["scan", "--baud-rates", "4.5M"], USAGE, "'4.5M' is not a baud rate the servos use"),
    (["scan", "--timeout-ms", "1e9"], USAGE, "the wait per ID is 1 to 1000 ms"),
    (["scan", "--timeout-ms", "nan"], USAGE, "the wait per ID is 1 to 1000 ms"),
    (["scan", "--timeout-ms", "-5"], USAGE, "the wait per ID is 1 to 1000 ms"),
    (["scan", "--timeout-ms", "inf"], USAGE, "the wait per ID is 1 to 1000 ms"),
    (["scan", "--all-bauds", "--baud-rates", "1M"], USAGE, "not allowed with argument"),
    (["scan", "--baud", "123"], USAGE, "'123' is not a baud rate the servos use"),
    (["scan", "--baud", "1e400"], USAGE, "'1e400' is not a baud rate"),
    (["scan", "--port", ""], USAGE, "the port name is empty"),
    (["scan", "--eeprom", "{dir}"], USAGE, "is a folder: give a file"),
    (["scan", "--eeprom", "{dir}/no/such/arm.json"], USAGE, "does not exist; create it"),
    (["scan", "--port", "/dev/ttyS0", "--eeprom", "{dir}/arm.json"], USAGE,
     "use it with --port sim, not --port /dev/ttyS0"),
    (["scan", "--ids", "7-9"], FAILED, "no servo answered on sim (3 IDs, at 1 Mbps)"),
    (["scan", "--port", "/dev/rx150lab-no-such-port"], FAILED, "there is no serial port"),
    (["scan", "--port", "/etc/hostname", "--ids", "1"], FAILED, "could not open '/etc/hostname'"),
    # info
    (["info"], USAGE, "give a servo ID or joint name"),
    (["info", "253"], USAGE, "253 is not a servo ID (0-252)"),
    (["info", "-1"], USAGE, "-1 is not a servo ID"),
    (["info", "elbowz"], USAGE, "'elbowz' is neither a servo ID (0-252) nor a joint name"),
    (["info", "2", "--model"], USAGE, "give a servo ID or --model, not both"),
    (["info", "1", "2"], USAGE, "unrecognized arguments: 2"),
    (["info", "9"], FAILED, "servo 9 did not answer"),
    (["info", "--baud", "57600", "1"], FAILED, "servo 1 (waist) did not answer"),
    (["info", "--port", "/dev/rx150lab-no-such-port", "1"], FAILED, "there is no serial port"),
    (["info", "--port", "{dir}", "1"], FAILED, "Is a directory"),
    (["info", "--eeprom", "{dir}/garbage.json", "1"], FAILED, "garbage.json"),
    # set-id
    (["set-id", "1"], USAGE, "the following arguments are required: new"),
    (["set-id", "3", "3"], USAGE, "the servo is already ID 3"),
    (["set-id", "1", "300"], USAGE, "300 is not a servo ID"),
    (["set-id", "6", "5"], FAILED, "ID 5 is taken: servo 5 (wrist_rotate)"),
    (["set-id", "9", "10"], FAILED, "servo 9 did not answer"),
    # set-baud
    (["set-baud", "1"], USAGE, "the following arguments are required: BAUD"),
    (["set-baud", "1", "123"], USAGE, "'123' is not a baud rate the servos use"),
    (["set-baud", "1", "nan"], USAGE, "'nan' is not a baud rate"),
    (["set-baud", "9", "57600"], FAILED, "servo 9"),
    # reboot
    (["reboot"], USAGE, "the following arguments are required: ID"),
    (["reboot", "2", "2"], USAGE, "ID 2 is listed more than once"),
    (["reboot", "999"], USAGE, "999 is not a servo ID"),
    (["reboot", "9"], FAILED, "servo 9 did not answer"),
    # sim (serves until interrupted: only its refusals here, the serving below)
    (["sim", "--eeprom", "{dir}"], USAGE, "is a folder: give a file"),
    (["sim", "--port", "/dev/ttyUSB0"], USAGE, "unrecognized arguments: --port"),
    (["sim", "extra"], USAGE, "unrecognized arguments: extra"),
    (["sim", "--fault", "bogus:1"], USAGE, "'bogus' is not a fault kind"),
    # doctor
    (["doctor", "--fault", "rdt:6=999"], USAGE, "is not a Return Delay Time register value"),
    (["doctor", "--port", "/dev/ttyS0", "--fault", "missing:4"], USAGE, "use it with --port sim"),
    # demo (the simulated pick and place)
    (["demo", "--speed", "0"], USAGE, "'0' is not a speed"),
    (["demo", "--speed", "nan"], USAGE, "'nan' is not a speed"),
    (["demo", "--speed", "fast"], USAGE, "or max (as fast as this computer can)"),
    (["demo", "--block", "1,2"], USAGE, "within 0.4 m of the arm's base"),
    (["demo", "--block", "abc"], USAGE, "'abc' is not a point on the table"),
    (["demo", "--target", "0.2"], USAGE, "'0.2' is not a point on the table"),
    (["demo", "--target", "inf,0"], USAGE, "within 0.4 m of the arm's base"),
    (["demo", "--size", "0.5"], USAGE, "the block's edge is 0.032 to 0.07 m"),
    (["demo", "--size", "0.025"], USAGE, "the fingers close to 30 mm"),
    (["demo", "--port", "/dev/ttyUSB0"], USAGE, "unrecognized arguments: --port"),
    (["demo", "--html", "{dir}"], USAGE, "is a folder: give a file name, e.g. --html"),
    (["demo", "--html", "{dir}/no/such/demo.html"], USAGE, "does not exist; create it"),
    (["demo", "--html", "{dir}/garbage.json"], USAGE, "give a file name ending in .html"),
    (["demo", "--html", ""], USAGE, "the page's path is empty"),
    (["demo", "--html", "/dev/null"], USAGE, "give a file name ending in .html"),
    (["demo", "--html", "{dir}/demo.html", "--no-html"], USAGE,
     "argument --no-html: not allowed with argument --html"),
    (["demo", "--block", "0.03,0", "--speed", "max"], FAILED, "would overlap"),
    (["demo", "--target", "0.39,0.05", "--speed", "max"], FAILED,
     "stopped at 'above the target'"),
    (["sim", "--speed", "0"], USAGE, "'0' is not a speed: give how many times faster"),
    (["sim", "--speed", "-2"], USAGE, "'-2' is not a speed"),
    (["sim", "--speed", "nan"], USAGE, "'nan' is not a speed"),
    (["sim", "--speed", "inf"], USAGE, "'inf' is not a speed"),
    (["sim", "--speed", "1e9"], USAGE, "'1e9' is not a speed: give how many times faster than "
     "real time the simulator runs, 0.001 to 1000"),
    (["sim", "--speed", "fast"], USAGE, "'fast' is not a speed"),
    (["sim", "--speed", ""], USAGE, "'' is not a speed"),
    # lab (copies into --dir; a lab that does not exist is refused after the copy)
    (["lab", "99", "--copy-only", "--dir", "{dir}/labs"], FAILED, "there is no lab 99"),
    (["lab", "--copy-only", "--dir", "{dir}/garbage.json/x"], FAILED, "cannot write to"),
    (["lab", "--bogus"], USAGE, "unrecognized arguments: --bogus"),
    # release
    (["release", "--check", "--solutions", "{dir}/none"], FAILED, "is not a folder of master"),
    (["release", "01", "--check"], FAILED, "checks every lab"),
    (["release", "--bogus"], USAGE, "unrecognized arguments: --bogus"),
    # grade
    (["grade"], USAGE, "the following arguments are required: --lab"),
    (["grade", "--lab", "01", "x.ipynb"], USAGE, "--out DIR is needed"),
    (["grade", "--lab", "01", "--out", "{dir}/out", "{dir}/none.ipynb"], FAILED, "no such file"),
    (["grade", "--lab", "1x", "--out", "{dir}/out", "{dir}/garbage.json"], FAILED, "lab number"),
    (["grade", "--lab", "01", "--jobs", "0", "x"], USAGE, "between 1 and 256"),
]


def subcommands() -> set[str]:
    """The subcommands `rx150lab --help` lists."""
    out = subprocess.run([str(SCRIPT), "--help"], capture_output=True, text=True, env=ENV,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    (listed,) = re.findall(r"\{([\w,-]+)\}", out.stdout) or [""]
    names = set(listed.split(",")) if listed else set(
        re.findall(r"^    ([a-z][\w-]+)\s", out.stdout, re.M))
    assert names, out.stdout
    return names


#: Runs the console script's own two lines (``sys.exit(main())`` with ``sys.argv`` set) once
#: per row, each in a fork of one interpreter that has imported ``rx150lab.cli`` as the script
#: does: a row costs what its command does, not a Python start-up and the package's import.
#: The child's stdout and stderr are files; an exception that escapes ``main`` is printed as the
#: interpreter prints it (a traceback, exit 1), and the child ends as the interpreter would,
#: flushing its streams.
_FORKED_SCRIPT = r"""
import json, os, sys, traceback
from rx150lab.cli import main
rows, out = json.load(sys.stdin), []
for i, (argv, cwd) in enumerate(rows):
    paths = [f"{cwd}/.row{i}.out", f"{cwd}/.row{i}.err"]
    pid = os.fork()
    if pid == 0:
        for fd, path in zip((1, 2), paths):
            os.dup2(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600), fd)
        os.chdir(cwd)
        sys.argv = ["rx150lab", *argv]
        try:
            code = main()
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:
            traceback.print_exc()
            code = 1
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code if isinstance(code, int) else 1)
    status = os.waitpid(pid, 0)[1]
    texts = []
    for path in paths:
        with open(path, encoding="utf-8", errors="replace") as f:
            texts.append(f.read())
        os.unlink(path)
    out.append([os.waitstatus_to_exitcode(status), *texts])
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Run every row of the table once, as the installed script runs it (_FORKED_SCRIPT: one
    interpreter of the script's, forked per row); a few rows also through the script itself,
    which must answer alike."""
    folder = tmp_path_factory.mktemp("cli")
    (folder / "garbage.json").write_text("garbage{")
    rows = [[[a.format(dir=folder) for a in row[0]], str(folder)] for row in TABLE]
    if not hasattr(os, "fork"):   # Windows: a start-up per row, through the script itself
        return {tuple(row[0]): subprocess.run([str(SCRIPT), *argv], capture_output=True,
                                              text=True, env=ENV, cwd=folder, timeout=120)
                for row, (argv, _) in zip(TABLE, rows)}
    python = SCRIPT.read_text().splitlines()[0].removeprefix("#!").strip()
    proc = subprocess.run([python, "-c", _FORKED_SCRIPT], input=json.dumps(rows),
                          capture_output=True, text=True, env=ENV, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    outs = [subprocess.CompletedProcess(argv, code, out, err)
            for (argv, _), (code, out, err) in zip(rows, json.loads(proc.stdout))]
    for i in (0, 2, 23, len(TABLE) - 1):   # usage errors, a failed command, the last row
        real = subprocess.run([str(SCRIPT), *rows[i][0]], capture_output=True, text=True,
                              env=ENV, cwd=folder, timeout=120)
        assert (real.returncode, real.stdout, real.stderr) == \
            (outs[i].returncode, outs[i].stdout, outs[i].stderr), TABLE[i]
    assert (folder / "garbage.json").read_text() == "garbage{"  # refused, never overwritten
    return {tuple(row[0]): out for row, out in zip(TABLE, outs)}


def test_the_table_covers_every_subcommand():
    assert SCRIPT.exists(), "the rx150lab console script is not installed: pip install -e ."
    assert {row[0][0] for row in TABLE} >= subcommands()


@pytest.mark.slow  # the table's commands, the simulator's among them, in one fixture
@pytest.mark.parametrize("argv,status,expected", TABLE, ids=[" ".join(r[0]) for r in TABLE])
def test_bad_arguments_give_one_error_line_and_no_traceback(results, argv, status, expected):
    out = results[tuple(argv)]
    err = out.stderr
    assert "Traceback" not in err + out.stdout
    assert out.returncode == status, f"exit {out.returncode}: {err}"
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1, err
    if status == USAGE:
        assert err.startswith("usage: rx150lab"), err
        assert re.match(r"rx150lab( [\w-]+)?: error: ", errors[0]), errors[0]
    else:
        assert err.count("\n") == 1 and err.startswith("error: "), err
    assert expected in errors[0], errors[0]


def test_no_command_prints_the_help_and_exits_2():
    out = subprocess.run([str(SCRIPT)], capture_output=True, text=True, env=ENV, timeout=60)
    assert out.returncode == 2 and out.stderr == ""
    assert all(name in out.stdout for name in subcommands())


# -- faults from outside ---------------------------------------------------------------------


@pytest.mark.parametrize("argv", [["info", "2"], ["info", "--model"], ["scan", "--ids", "1-3"],
                                  ["--help"]])
def test_a_closed_pipe_is_quiet(argv):
    # As `rx150lab info 2 | head -3`, deterministically: the reader is gone before the first
    # write, so every write fails with EPIPE.
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        out = subprocess.run([str(SCRIPT), *argv], stdout=write_end, stderr=subprocess.PIPE,
                             text=True, env=ENV, timeout=60)
    finally:
        os.close(write_end)
    assert out.stderr == ""
    assert out.returncode in (0, EXIT_BROKEN_PIPE)  # argparse's --help ignores the pipe itself


def _read_line(stream, timeout_s: float) -> str:
    ready, _, _ = select.select([stream], [], [], timeout_s)
    assert ready, "no output in time"
    return stream.readline()


@pytest.fixture
def pty_sim():
    """`rx150lab sim` serving in the background: (process, /dev/pts/N)."""
    proc = subprocess.Popen([str(SCRIPT), "sim"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=ENV)
    try:
        path = _read_line(proc.stdout, 30).strip()
        assert re.fullmatch(r"/dev/pts/\d+", path), path
        yield proc, path
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)
        proc.stdout.close()
        proc.stderr.close()


def _start_scan(path: str) -> subprocess.Popen:
    """A full scan of the pty: 247 silent IDs at the SDK's 34 ms each, so it runs for seconds."""
    scan = subprocess.Popen([str(SCRIPT), "scan", "--port", path], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV)
    assert _read_line(scan.stdout, 30).startswith(f"Scanning {path} at 1 Mbps, IDs 0-252")
    time.sleep(0.5)  # well inside the scan, which takes about 9 s
    return scan


@pytest.mark.slow
def test_sim_stops_cleanly_on_ctrl_c(pty_sim):
    proc, path = pty_sim
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 0
    err = proc.stderr.read()
    assert "Traceback" not in err and f"Stopped serving {path}." in err


@pytest.mark.slow
def test_ctrl_c_in_the_middle_of_a_scan_exits_130_with_one_line(pty_sim):
    _, path = pty_sim
    scan = _start_scan(path)
    scan.send_signal(signal.SIGINT)
    out, err = scan.communicate(timeout=30)
    assert scan.returncode == EXIT_INTERRUPTED
    assert err.strip() == "rx150lab: interrupted", err


@pytest.mark.slow
def test_a_port_that_vanishes_mid_scan_is_one_error_line(pty_sim):
    proc, path = pty_sim
    scan = _start_scan(path)
    proc.kill()  # as pulling the U2D2's cable
    out, err = scan.communicate(timeout=60)
    assert scan.returncode == 1, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith("error: ") and path in err
    # and the port that is gone now is a missing port, not a hang or a traceback (unless the
    # kernel has given its number to a pty another test opened meanwhile, before or while
    # this runs: the simulator that served it is dead, so an answer is that other pty's)
    proc.wait(timeout=30)
    if os.path.exists(path):
        return
    again = subprocess.run([str(SCRIPT), "info", "--port", path, "1"], capture_output=True,
                           text=True, env=ENV, timeout=60)
    assert "Traceback" not in again.stderr
    if again.returncode == 0:
        return
    assert again.returncode == 1 and again.stderr.startswith("error: ")


# -- in-process: the handlers themselves -------------------------------------------------------


def test_a_busy_port_is_one_error_line(capsys, monkeypatch):
    # Linux lets root open a tty another process holds, so the busy port is raised where the
    # real one would be: opening the device.
    from rx150lab.dynamixel import port

    def busy(name, baud_rate):
        raise PortBusy(f"{name!r} is in use by another program. Close DYNAMIXEL Wizard, ...")

    monkeypatch.setattr(port, "_open_real", busy)
    assert main(["info", "--port", "/dev/ttyUSB0", "1"]) == 1
    out, err = capsys.readouterr()
    assert err == "error: '/dev/ttyUSB0' is in use by another program. Close DYNAMIXEL Wizard, " \
                  "...\n" and out == ""


def test_a_bug_says_so_and_how_to_see_the_traceback(capsys, monkeypatch):
    def broken(args):
        raise TypeError("unsupported operand type(s) for +: 'int' and 'str'")

    monkeypatch.setitem(cli.COMMANDS, "scan", cli.Command("scan", "scan", broken))
    monkeypatch.delenv("RX150LAB_DEBUG", raising=False)
    assert main(["scan"]) == EXIT_BUG
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(
        "error: internal error in `rx150lab scan` (TypeError: unsupported operand")
    assert "RX150LAB_DEBUG=1" in err
    monkeypatch.setenv("RX150LAB_DEBUG", "1")
    with pytest.raises(TypeError, match="unsupported operand"):
        main(["scan"])


def test_ctrl_c_before_any_servo_is_touched(capsys, monkeypatch):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.COMMANDS, "info", cli.Command("info", "info", interrupted))
    assert main(["info"]) == EXIT_INTERRUPTED
    assert capsys.readouterr().err == "rx150lab: interrupted\n"

"""Windows and macOS as a student's laptop has them, emulated on Linux.

Each test runs Python in a subprocess in which the POSIX-only modules Windows lacks (fcntl, pty,
termios, tty, resource, grp, pwd) cannot be imported, and ``sys.platform`` says "win32" or
"darwin", then drives what a student and a lab use: the Arm on the simulator, the world, the
viewer, the Interbotix shim, the public checks, ``rx150lab --help``, ``sim`` and ``grade``. So
a Linux-only import or branch on a student's path fails here, not on a student's laptop.

What the emulation cannot change: the standard library chooses its OS half at import (os,
subprocess, pathlib, multiprocessing, asyncio), and so does pyserial, so those are imported
before the block (on Windows pyserial imports its win32 backend, which needs none of these
modules); rx150lab and every other library are imported after it.
"""

from __future__ import annotations

import ast
import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
POSIX_ONLY = ("fcntl", "pty", "termios", "tty", "resource", "grp", "pwd")
PLATFORMS = {"windows": "win32", "macos": "darwin"}

_PRELUDE = f"""
import importlib.abc, sys, sysconfig
import serial, serial.tools.list_ports   # pyserial's own per-OS backend, chosen first
sysconfig.get_paths(); sysconfig.get_config_vars()   # cached before sys.platform changes
# standard-library modules that pick their OS half at import (as os and subprocess did)
import asyncio, ctypes.util, mimetypes, multiprocessing.connection, multiprocessing.pool, \
    multiprocessing.reduction, platform, selectors, shutil, socket, tempfile, urllib.request, \
    uuid, webbrowser
BLOCKED = {set(POSIX_ONLY)!r}

class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None

for _m in [m for m in sys.modules if m.split(".")[0] in BLOCKED]:
    del sys.modules[_m]
sys.meta_path.insert(0, Blocker())
assert not any(m.startswith("rx150lab") for m in sys.modules)
sys.platform = PLATFORM
if PLATFORM == "win32":   # what Windows' os and signal modules do not have
    import os, signal
    for _mod, _names in ((os, ("fork", "killpg", "setsid", "getpgid", "geteuid", "getuid")),
                         (signal, ("SIGALRM", "alarm", "setitimer", "getitimer",
                                   "ITIMER_REAL"))):
        for _name in _names:
            if hasattr(_mod, _name):
                delattr(_mod, _name)
"""


def _program(os_name: str, code: str, block: bool = True) -> list[str]:
    """``python -c`` with the prelude: ``os_name``'s sys.platform, the POSIX-only modules
    blocked (``block=False``: left in place, as macOS has them)."""
    prelude = f"PLATFORM = {PLATFORMS[os_name]!r}\n" + _PRELUDE
    if not block:
        prelude = prelude.replace(f"BLOCKED = {set(POSIX_ONLY)!r}", "BLOCKED = set()")
    return [sys.executable, "-c", prelude + textwrap.dedent(code)]


def run_as(os_name: str, code: str, timeout: float = 120,
           block: bool = True) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh Python that looks like ``os_name`` (see the module docstring)."""
    return subprocess.run(_program(os_name, code, block), capture_output=True, text=True,
                          encoding="utf-8", timeout=timeout, cwd=ROOT)


def _ok(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc.stdout


def test_a_runaway_check_is_stopped_without_sigalrm():
    # Windows has no SIGALRM: the self-checks stop an endless loop with a timer thread instead
    out = _ok(run_as("windows", """
        import signal
        assert not hasattr(signal, "setitimer")
        from rx150lab.check.core import Check, run_check
        from rx150lab.check.verify import close

        def spin(x):
            while True:
                pass

        r = run_check(Check("spin", "spin", args=(1,), verify=close(1.0), timeout_s=0.3),
                      {"spin": spin})
        print("spin", r.passed, r.message)
        r = run_check(Check("quick", "f", args=(1,), verify=close(2.0), timeout_s=0.3),
                      {"f": lambda x: 2 * x})
        print("quick", r.passed)
        import time; time.sleep(0.5)     # no stray interrupt arrives after a check that passed
        print("after")
    """))
    assert "spin False" in out and "longer than 0.3 s" in out
    assert "quick True" in out and "after" in out


def test_the_blocker_blocks(tmp_path):
    # the emulation itself: each POSIX-only module fails to import, and a test of it can fail
    proc = run_as("windows", f"""
        for name in {POSIX_ONLY!r}:
            try:
                __import__(name)
            except ModuleNotFoundError:
                print("blocked", name)
        print(sys.platform)
    """)
    out = _ok(proc)
    assert out.split() == [w for n in POSIX_ONLY for w in ("blocked", n)] + ["win32"]


@pytest.mark.parametrize("os_name", sorted(PLATFORMS))
def test_a_student_script_runs_without_posix_modules(os_name, tmp_path):
    html = tmp_path / "arm.html"
    out = _ok(run_as(os_name, f"""
        from rx150lab import Arm, Viewer
        from rx150lab.sim import World
        from rx150lab.interbotix import InterbotixManipulatorXS
        from rx150lab.check import check
        from rx150lab.dynamixel import open_port, ServoBus

        arm = Arm(speed="max")
        arm.world.add_block("red", position=(0.22, 0.08))
        arm.set_ee_pose_components(x=0.25, z=0.15, pitch=0.5)
        x = arm.get_ee_pose()[0, 3]
        print("x", round(float(x), 3))
        Viewer(arm).export_html({str(html)!r})
        widget_viewer = Viewer(arm, mode="widget")
        print("widget", type(widget_viewer.widget).__name__)
        widget_viewer.close()
        bot = InterbotixManipulatorXS("rx150", "arm", "gripper", port="sim", speed="max")
        bot.arm.go_to_home_pose()
        print("world", type(World()).__name__, ServoBus(open_port("sim")).ping(1).model_name)
        print("modules", sorted(m for m in sys.modules if m in {POSIX_ONLY!r}))
    """))
    assert "x 0.25" in out
    assert "world World XM430-W350" in out and "widget MeshcatWidget" in out
    assert "modules []" in out
    assert html.stat().st_size > 10_000 and "<html" in html.read_text(encoding="utf-8")[:2000]


def _lab_definitions(lab: str) -> str:
    """The solution notebook's imports, functions and constants (what check() calls)."""
    nb = json.loads(next((ROOT / "solutions").glob(f"{lab}_*.ipynb")).read_text("utf-8"))
    keep = []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        for node in ast.parse("".join(cell["source"])).body:
            if isinstance(node, (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.ClassDef)):
                keep.append(ast.unparse(node))
    return "\n".join(keep)


@pytest.mark.parametrize("os_name", sorted(PLATFORMS))
def test_the_public_checks_pass_on_the_solutions(os_name):
    out = _ok(run_as(os_name, f"""
        ns = {{}}
        exec(compile({_lab_definitions("01")!r}, "<lab 01>", "exec"), ns)
        from rx150lab.check import check
        results = check("lab01", ns)
        print("result", sum(r.passed for r in results), len(results))
    """, timeout=300))
    passed, total = out.split("result")[-1].split()
    assert int(total) > 0 and passed == total, out


@pytest.mark.parametrize("os_name", sorted(PLATFORMS))
def test_the_command_line(os_name, tmp_path):
    labs, page = tmp_path / "labs", tmp_path / "demo.html"
    out = _ok(run_as(os_name, f"""
        from rx150lab.cli import main
        assert main(["--help"]) == 0
        for cmd in (["grade", "--help"], ["scan", "--ids", "1-6"], ["info", "2"],
                    ["lab", "--copy-only", "--dir", {str(labs)!r}],
                    ["demo", "--speed", "max", "--html", {str(page)!r}],
                    ["doctor", "--port", "sim", "--fault", "rdt:6=250", "--fix"]):
            print("status", cmd[0], main(cmd))
    """, timeout=300))
    assert "usage: rx150lab" in out
    for cmd in ("grade", "scan", "info", "lab", "demo", "doctor"):
        assert f"status {cmd} 0" in out
    assert "6 servo(s) found" in out and "placed: block at" in out
    assert "wrote return_delay_time = 0" in out and "The arm is ready." in out
    assert len(list(labs.glob("0[0-5]_*.ipynb"))) == 6
    assert page.stat().st_size > 10_000


def test_sim_on_windows_says_what_works_instead():
    proc = run_as("windows", "from rx150lab.cli import main; sys.exit(main(['sim']))")
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "pseudo-terminal" in proc.stderr
    assert "rx150lab sim --tcp 8150" in proc.stderr and "Arm()" in proc.stderr


@pytest.mark.parametrize("os_name", [pytest.param("windows", marks=pytest.mark.slow), "macos"])
def test_grade_refuses_student_code_where_it_cannot_be_contained(os_name, tmp_path):
    sub = tmp_path / "alice.ipynb"
    sub.write_text(json.dumps({"cells": [], "metadata": {}, "nbformat": 4,
                               "nbformat_minor": 5}), encoding="utf-8")
    zip_path = tmp_path / "autograder.zip"
    build = ["--gradescope-zip", str(zip_path)] if os_name == "windows" else []
    proc = run_as(os_name, f"""
        from rx150lab.cli import main
        sys.exit(main(["grade", "--lab", "01", "--out", {str(tmp_path / "out")!r},
                       *{build!r}, {str(sub)!r}]))
    """)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "not grading on this computer" in proc.stderr and "Gradescope" in proc.stderr
    assert ("no fork" if os_name == "windows" else "macOS does not have") in proc.stderr
    if build:   # the autograder is built all the same: that runs no student code
        assert zip_path.stat().st_size > 0
    assert not (tmp_path / "out").exists()


def test_tcp_simulator_reaches_the_stock_sdk_on_windows():
    out = _ok(run_as("windows", """
        import dynamixel_sdk as sdk
        from rx150lab.sim import simulated_rx150
        from rx150lab.sim.tcp import serve_tcp
        from rx150lab.dynamixel import open_port
        with serve_tcp(simulated_rx150()) as server:
            port = open_port(server.url)
            ph = sdk.PacketHandler(2.0)
            for _ in range(10):   # a reply the starved server thread sent late is retried
                result = ph.ping(port, 4)
                if result[1] == 0:
                    break
            print("ping", result[:2])
            port.closePort()
    """))
    assert "ping (1060, 0)" in out


def test_cli_output_survives_a_console_that_cannot_show_it():
    # a Windows console redirected to a file writes cp1252, which has no '≥' or '→'
    proc = subprocess.run([sys.executable, "-m", "rx150lab.cli", "info", "--model"],
                          capture_output=True, env={**_env(), "PYTHONIOENCODING": "ascii"},
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert b"deg" in proc.stdout and b"Traceback" not in proc.stderr


def _env() -> dict:
    import os

    return {k: v for k, v in os.environ.items() if k != "PYTHONIOENCODING"}


# -- port names, per OS (in-process: check_port_name takes the OS to judge for) --------------

@pytest.mark.parametrize("name, os_name", [
    ("COM5", "windows"), ("com12", "windows"), ("\\\\.\\COM10", "windows"),
    ("/dev/cu.usbserial-FT4NQ7XD", "macos"), ("/dev/tty.usbserial-FT4NQ7XD", "macos"),
    ("/dev/ttyUSB0", "linux"), ("/dev/ttyACM1", "linux"), ("/dev/ttyDXL", "linux"),
    ("/dev/serial/by-id/usb-FTDI_USB__-__Serial_Converter_FT4NQ7XD-if00-port0", "linux"),
    ("/dev/pts/7", "linux"), ("/dev/ttys003", "macos"), ("socket://127.0.0.1:8150", "windows"),
])
def test_each_os_accepts_its_own_port_names(name, os_name):
    from rx150lab.dynamixel.port_names import check_port_name

    assert check_port_name(name, os_name) == name


@pytest.mark.parametrize("name, os_name, error, words", [
    ("COM5", "linux", "PortNotFound", ["Windows name", "/dev/ttyUSB0"]),
    ("COM5", "macos", "PortNotFound", ["Windows name", "ls /dev/cu.*"]),
    ("/dev/ttyUSB0", "windows", "PortNotFound", ["no /dev", "Device Manager"]),
    ("COM0", "windows", "ArgumentError", ["from COM1"]),
    ("COM", "windows", "ArgumentError", ["e.g. 'COM5'"]),
    ("ttyUSB0", "linux", "ArgumentError", ["'/dev/ttyUSB0'"]),
    ("cu.usbserial-FT4NQ7XD", "macos", "ArgumentError", ["'/dev/cu.usbserial-FT4NQ7XD'"]),
    ("/dev/ttyUSB", "linux", "ArgumentError", ["/dev/ttyUSB0"]),
    (" COM5", "windows", "ArgumentError", ["spaces", "'COM5'"]),
])
def test_a_wrong_port_name_says_what_this_os_calls_it(name, os_name, error, words):
    from rx150lab.dynamixel import errors
    from rx150lab.dynamixel.port_names import check_port_name

    with pytest.raises(getattr(errors, error)) as info:
        check_port_name(name, os_name)
    for w in words:
        assert w in str(info.value)


def test_an_absent_port_names_the_os_way_to_find_it(monkeypatch):
    from rx150lab.dynamixel import PortNotFound, open_port

    with pytest.raises(PortNotFound, match=r"ls /dev/ttyUSB\*"):
        open_port("/dev/ttyUSB97")
    for os_name, words in (("windows", "Device Manager"), ("macos", "ls /dev/cu.*")):
        monkeypatch.setattr("rx150lab.platform_support.system", lambda o=os_name: o)
        with pytest.raises(PortNotFound) as info:
            open_port("/dev/ttyUSB97" if os_name == "macos" else "COM97")
        assert words in str(info.value)


def test_an_arm_on_another_os_port_name_is_refused_before_opening():
    from rx150lab import Arm
    from rx150lab.dynamixel import PortNotFound

    with pytest.raises(PortNotFound, match="Windows name"):
        Arm("COM5")


# -- the console, and this suite's own platform skips ----------------------------------------

def test_console_safe_writes_ascii_where_the_encoding_cannot():
    import io

    from rx150lab.platform_support import console_safe

    raw = io.BytesIO()
    stream = io.TextIOWrapper(raw, encoding="cp1252")
    console_safe(stream)
    stream.write("x ≥ 0.5 → ok ✓, 30° \u00b5s\n")
    stream.flush()
    assert raw.getvalue() == "x >= 0.5 -> ok OK, 30\u00b0 \u00b5s\n".encode("cp1252")
    utf8 = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")
    console_safe(utf8)
    assert utf8.errors == "strict"   # a console that shows everything is left alone


@pytest.mark.slow
@pytest.mark.parametrize("os_name", sorted(PLATFORMS))
def test_tests_of_what_an_os_lacks_are_skipped_there_with_a_reason(os_name):
    import os

    modules = ["tests/test_pty.py", "tests/test_grading_lanes.py", "tests/test_model.py"]
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "0", "-rs",
                           "-p", "no:cacheprovider", *modules],
                          cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "RX150LAB_TEST_AS_OS": os_name})
    assert proc.returncode == 0, proc.stdout[-3000:]
    skipped = [line for line in proc.stdout.splitlines() if line.startswith("SKIPPED")]
    assert any("test_grading_lanes.py" in s and "Linux only" in s for s in skipped)
    pty_reasons = {s.split(": ", 2)[-1] for s in skipped if "test_pty.py" in s}
    assert any("pseudo-terminal" in r for r in pty_reasons)
    if os_name == "macos":   # macOS has pseudo-terminals and termios: the raw ones still run
        assert " passed" in proc.stdout
        assert not any("Windows does not" in r for r in pty_reasons)
    assert not any("test_model.py" in s for s in skipped)


def test_the_viewer_server_ends_when_its_parent_pipe_closes():
    # Windows never reparents an orphan (getppid() keeps the dead parent's pid): the server
    # must also end when the pipe its parent holds closes, with the parent still alive here
    proc = subprocess.Popen([sys.executable, "-u", "-m", "rx150lab.viewer._server"], cwd=ROOT,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL)
    try:
        lines = [proc.stdout.readline(), proc.stdout.readline()]
        assert all(b"_url=" in line for line in lines), lines
        assert proc.poll() is None
        proc.stdin.close()
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()


@pytest.mark.parametrize("os_name", sorted(PLATFORMS))
def test_the_viewer_server_path_starts_and_stops(os_name):
    out = _ok(run_as(os_name, """
        from rx150lab import Viewer
        v = Viewer([0.0] * 5, mode="server")
        print("url", v.url())
        proc = v._backend.link.proc
        v.close()
        print("ended", proc.poll() is not None)
    """))
    assert "url http://127.0.0.1:" in out and "ended True" in out


@pytest.mark.parametrize("os_name, retries", [("windows", True), ("linux", False)])
def test_replacing_a_file_rides_out_a_reader_on_windows(monkeypatch, tmp_path, os_name,
                                                        retries):
    import os

    from rx150lab import platform_support

    src, dst = tmp_path / "new", tmp_path / "old"
    src.write_text("new", encoding="utf-8")
    dst.write_text("old", encoding="utf-8")
    real, refusals = os.replace, []

    def held_open(a, b):   # as Windows answers while another process has dst open
        if len(refusals) < 3:
            refusals.append(b)
            raise PermissionError(13, "Access is denied", str(b))
        real(a, b)

    monkeypatch.setattr(platform_support, "system", lambda: os_name)
    monkeypatch.setattr(os, "replace", held_open)
    if retries:
        platform_support.replace_file(src, dst)
        assert dst.read_text(encoding="utf-8") == "new" and len(refusals) == 3
    else:
        with pytest.raises(PermissionError):
            platform_support.replace_file(src, dst)
        assert len(refusals) == 1


@pytest.mark.skipif(sys.platform == "win32", reason="Windows has no pseudo-terminals")
def test_sim_on_macos_serves_a_pty_and_says_python_programs_want_tcp():
    # macOS has pseudo-terminals (nothing blocked here), but pyserial cannot set 1 Mbps on one
    proc = subprocess.Popen(_program("macos", """
        from rx150lab.cli import main
        sys.exit(main(["sim"]))
    """, block=False), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/")
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and "Traceback" not in err
    assert "Note (macOS)" in err and "rx150lab sim --tcp 8150" in err


@pytest.mark.slow
@pytest.mark.parametrize("os_name", sorted(PLATFORMS))
def test_every_module_imports_and_its_examples_run(os_name):
    # test_doctests as it runs on that OS: what does not import or run there must be what the
    # platform skips skip, and nothing more
    from platform_skips import skip_reason

    proc = run_as(os_name, """
        import contextlib, doctest, importlib, io, pkgutil, rx150lab
        names = sorted(m.name for m in pkgutil.walk_packages(rx150lab.__path__, "rx150lab."))
        for name in names:
            try:
                module = importlib.import_module(name)
            except Exception as exc:
                print("broken", name, type(exc).__name__)
                continue
            with contextlib.redirect_stdout(io.StringIO()):
                result = doctest.testmod(module, optionflags=doctest.ELLIPSIS |
                                         doctest.NORMALIZE_WHITESPACE)
            print("broken" if result.failed else "fine", name)
    """, timeout=1200, block=os_name == "windows")   # macOS has the POSIX modules
    out = _ok(proc)
    broken = {line.split()[1] for line in out.splitlines() if line.startswith("broken")}
    fine = {line.split()[1] for line in out.splitlines() if line.startswith("fine")}
    assert len(fine) > 80
    for name in broken:
        assert skip_reason("test_doctests", [repr({"name": name})], os_name), name

"""``rx150lab lab`` owns its Jupyter server: a signal to the command stops the server too."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from rx150lab import labs

pytestmark = pytest.mark.skipif(not hasattr(os, "killpg"), reason="POSIX signals")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _answers(port: int, path: str = "/api") -> bool:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=5) as r:
            return r.status == 200
    except OSError:
        return False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:   # a zombie has ended; only its parent's wait is missing
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True


def _server_pid(port: int) -> int | None:
    """The PID of the process listening on ``port`` (from /proc), or None."""
    inodes = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(table, encoding="ascii") as f:
                for row in f.read().splitlines()[1:]:
                    cols = row.split()
                    if int(cols[1].rsplit(":", 1)[1], 16) == port and cols[3] == "0A":
                        inodes.add(cols[9])
        except OSError:
            pass
    for fd_dir in os.listdir("/proc"):
        if not fd_dir.isdigit():
            continue
        try:
            for fd in os.listdir(f"/proc/{fd_dir}/fd"):
                link = os.readlink(f"/proc/{fd_dir}/fd/{fd}")
                if link.startswith("socket:[") and link[8:-1] in inodes:
                    return int(fd_dir)
        except OSError:
            continue
    return None


@pytest.mark.slow
@pytest.mark.parametrize(("signum", "ui"), [(signal.SIGTERM, "JupyterLab"),
                                           (signal.SIGHUP, "JupyterLab"),
                                           (signal.SIGINT, "JupyterLab"),
                                           (signal.SIGTERM, "Notebook")])
def test_a_signal_to_the_command_stops_jupyterlab(tmp_path, signum, ui):
    if not os.path.isdir("/proc/net"):
        pytest.skip("needs /proc to find the server's process")
    port = _free_port()
    env = {**os.environ, "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime"),
           "JUPYTER_CONFIG_DIR": str(tmp_path / "config")}
    env.pop(labs.PORT_ENV, None)
    cmd = [sys.executable, "-m", "rx150lab.cli", "lab", "--no-browser",
           "--dir", str(tmp_path / "l"), "--jupyter-port", str(port), "--arm-port", "sim"]
    if ui == "Notebook":
        pytest.importorskip("notebook")
        cmd.append("--classic")
    # its own session, as a terminal would start it; the signal goes to this one process only
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not _answers(port):
            assert proc.poll() is None, proc.stdout.read()
            assert time.monotonic() < deadline, "JupyterLab did not answer within 120 s"
            time.sleep(0.5)
        if ui == "Notebook":   # Notebook 7's file browser, which JupyterLab alone lacks
            assert _answers(port, "/tree")
        server = _server_pid(port)
        assert server is not None and server != proc.pid   # a child, not the command itself
        os.kill(proc.pid, signum)
        status = proc.wait(timeout=60)
        out = proc.stdout.read()
        assert status == (0 if signum == signal.SIGINT else 128 + signum), out
        assert re.search(rf"{ui} on http://localhost:{port} .*the arm: simulated RX150",
                         out), out
        deadline = time.monotonic() + 10
        while _alive(server) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _alive(server), f"the JupyterLab server (pid {server}) outlived the command"
        assert not _answers(port)
        with socket.socket() as s:   # nothing listens there any more (TIME_WAIT is fine)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(("127.0.0.1", port))
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_a_taken_jupyter_port_is_refused_with_what_to_do(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert labs.main(["--dir", str(tmp_path), "--jupyter-port", str(port)]) == 1
    err = capsys.readouterr().err
    assert f"port {port} is already in use" in err and "--jupyter-port" in err


def test_bad_jupyter_port_and_old_port_option(tmp_path, capsys):
    with pytest.raises(SystemExit):
        labs.main(["--dir", str(tmp_path), "--jupyter-port", "99999", "--copy-only"])
    assert "not a TCP port" in capsys.readouterr().err
    # --port is kept as the arm's port so old instructions still work
    assert labs.main(["--dir", str(tmp_path), "--port", "/dev/ttyUSB0", "--copy-only"]) == 0
    assert "the arm: /dev/ttyUSB0" in capsys.readouterr().out
    assert labs.main(["--dir", str(tmp_path), "--arm-port", "COM5", "--copy-only"]) == 0
    assert "the arm: COM5" in capsys.readouterr().out


def test_classic_without_notebook_says_what_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "notebook", None)   # import notebook -> ImportError
    assert labs.main(["--dir", str(tmp_path), "--classic", "--no-browser"]) == 1
    err = capsys.readouterr().err
    assert "Notebook is not installed" in err and "pip install notebook>=7" in err
    assert "Traceback" not in err

"""The fork server: an interpreter with the course's libraries already imported, forking one
sandbox per submission in a few milliseconds instead of a second and a half of imports.

The grader starts it as ``python -I -m rx150lab.grading.zygote`` (a fresh interpreter: nothing
of the grader's memory, and so none of its hidden checks, is in it) with a Unix socket on fd 3.
Each request is one JSON job and three file descriptors (the worker's request and reply pipes
and the supervisor's status pipe); the answer is the supervisor's pid. The fork server is a
subreaper too: should a supervisor die, its orphans come here and are killed.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import sys
import tempfile
import time

#: imported once here, shared by every sandbox (copy-on-write); missing ones are skipped
PRELOAD = ["numpy", "scipy.linalg", "scipy.optimize", "sympy", "matplotlib",
           "matplotlib.pyplot", "IPython.core.interactiveshell", "traitlets.config",
           "dynamixel_sdk", "serial", "serial.serialposix",
           "rx150lab", "rx150lab.model", "rx150lab.units", "rx150lab.kinematics", "rx150lab.dh",
           "rx150lab.ik", "rx150lab.trajectory", "rx150lab.dynamixel", "rx150lab.dynamixel.port",
           "rx150lab.dynamixel.bus", "rx150lab.arm", "rx150lab.sim",
           "rx150lab.check", "rx150lab.check.plain", "rx150lab.grading.fasttime"]


class PreloadError(RuntimeError):
    """A module the fork server preloads exists but fails to import: a broken install."""


def preload(modules=PRELOAD) -> list[str]:
    """Import what the labs use; returns the modules that were imported. A library this install
    lacks is skipped; one that is there but fails to import (a broken rx150lab, a module it
    needs gone) raises ``PreloadError``, instead of every sandbox failing later without saying
    why."""
    import importlib

    done = []
    for name in modules:
        try:
            importlib.import_module(name)
            done.append(name)
        except ModuleNotFoundError as exc:
            missing = exc.name or ""
            if name.startswith("rx150lab") or not (name == missing or
                                                    name.startswith(missing + ".")):
                raise PreloadError(_broken(name, exc)) from exc
        except Exception as exc:  # noqa: BLE001 - whatever it is, the install is broken
            raise PreloadError(_broken(name, exc)) from exc
    if "matplotlib.pyplot" in done:
        import matplotlib.font_manager  # noqa: F401 - build the font cache now, not per cell
    return done


def _broken(name: str, exc: BaseException) -> str:
    return (f"could not import {name}: {type(exc).__name__}: {exc}. The installation is broken: "
            f"reinstall rx150lab (pip install rx150lab, or pip install -e . in a checkout) and "
            f"grade again")


def _reap(supervisors: set[int]) -> None:
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        supervisors.discard(pid)


def _kill_strays(supervisors: set[int]) -> None:
    from .sandbox import _children

    for pid in _children(os.getpid()):
        if pid not in supervisors:  # an orphan whose supervisor died
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def serve(sock: socket.socket, wanted: tuple[str, ...] = ()) -> None:
    """Fork a sandbox per job on ``sock``, in the namespaces ``wanted`` (what the probe found
    at start), until the grader closes its end."""
    from . import confine
    from .namespaces import spawn
    from .sandbox import kill_descendants, supervise

    supervisors: set[int] = set()
    confine.set_subreaper()
    while True:
        ready, _, _ = select.select([sock], [], [], 0.5)
        _reap(supervisors)
        _kill_strays(supervisors)
        if not ready:
            continue
        try:
            data, fds, _, _ = socket.recv_fds(sock, 1 << 16, 3)
        except OSError:
            data, fds = b"", []
        if not data:  # the grader is gone: stop every sandbox, then whatever is left
            for pid in supervisors:
                try:
                    os.kill(pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + 5
            while supervisors and time.monotonic() < deadline:
                _reap(supervisors)
                time.sleep(0.01)
            kill_descendants()   # orphans reparent here (a subreaper): none outlives us
            return
        try:
            job = json.loads(data)
        except ValueError:
            job = None
        if job is None or len(fds) != 3:
            for fd in fds:
                os.close(fd)
            sock.send(b'{"error": "malformed job"}')
            continue
        try:   # the supervisor starts in the submission's control group and namespaces
            pid = spawn(lambda entered, job=job, fds=fds: supervise(
                dict(job, namespaces=entered), *fds), job.get("cgroup") or [],
                before=sock.close, wanted=wanted if job.get("isolate", True) else ())
        except OSError as exc:   # out of processes, or a control group refused: say so
            pid = None
            answer = {"error": f"could not start a sandbox: {exc.strerror or exc}"}
        for fd in fds:
            os.close(fd)
        if pid is not None:
            supervisors.add(pid)
            answer = {"pid": pid}
        sock.send(json.dumps(answer).encode())


def main() -> None:
    from . import confine

    confine.die_with_parent(signal.SIGKILL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the grader, which stops us
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"  # no BLAS threads: a forked copy of a thread pool can deadlock
    os.environ["MPLBACKEND"] = "Agg"
    if not os.environ.get("MPLCONFIGDIR"):  # the grader passes its own (and removes it)
        os.environ["MPLCONFIGDIR"] = tempfile.mkdtemp(prefix="rx150lab-mpl-")
    from . import namespaces, seccomp
    from .readable import public_files

    isolation = {"namespaces": namespaces.probe(), "seccomp": seccomp.probe()}
    t0 = time.perf_counter()
    try:
        loaded = preload()
        public_files("/etc")   # once here, not in every sandbox
    except PreloadError as exc:  # one line the grader shows, not a traceback
        print(f"rx150lab.grading.zygote: {exc}", file=sys.stderr, flush=True)
        sys.exit(1)
    sock = socket.socket(fileno=3)
    sock.send(json.dumps({"ready": True, "preload_s": time.perf_counter() - t0,
                          "modules": loaded, "landlock": confine.landlock_abi(), **isolation,
                          "threads": len(os.listdir("/proc/self/task"))}).encode())
    serve(sock, tuple(n for n in isolation["namespaces"] if n in namespaces.NAMESPACES))


if __name__ == "__main__":
    main()
    sys.exit(0)

"""Grading lanes: ``--jobs N`` grades in N grader processes, each pinned to a CPU of its own.

A lane is a grader process like the one that starts it: it loads the same suite, starts its
own fork server and grades one submission at a time with ``grade_submission`` (its sandboxes
and its task-check simulators included). No student code runs in a lane either. Why processes
and not threads: a task check is a ping-pong of servo packets between the student's sandbox and
the grader's simulator, thousands per submission. In one grader process every simulator shares
one interpreter lock, and each packet wakes a process on the other core. A lane and the
sandboxes it forks share one CPU (the fork server inherits the lane's affinity), so a packet's
round trip stays on that core. Measured on 2 cores, lab 05, 20 submissions: 74-75 s with two
threads in one process, 51-54 s with two pinned processes (docs/benchmarks.md).

Requests and results cross as JSON lines on a socket pair (``Channel``): a ``SubmissionResult``
travels as its fields, so nothing is unpickled here either. A lane that dies (a grader bug, the
machine's OOM killer) costs the submission it was grading an ``error`` row, which ``--resume``
grades again, and is replaced for the rest of the batch.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..check import CheckResult
from ..check.core import failure
from .channel import Channel, ChannelError, ChannelTimeout
from .grade import GRADER_FAILED, Limits, SubmissionResult, grade_submission, worst_case_s
from .runner import SandboxUnavailable
from .suite import Suite

__all__ = ["Lane", "lane_cpus", "error_result", "grade_guarded", "START_TIMEOUT_S"]

#: a lane imports the grader and starts its fork server (about 2-4 s on a loaded machine)
START_TIMEOUT_S = 120.0
#: how long a lane may take beyond the submission's own limits before it counts as stuck
_MARGIN_S = 120.0


def lane_cpus(jobs: int) -> list[int | None]:
    """The CPU each of ``jobs`` lanes is pinned to: one each while there are enough CPUs this
    process may use, else none (the kernel then spreads them)."""
    try:
        cpus = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):   # no affinity on this system (macOS)
        return [None] * jobs
    if jobs > len(cpus) or jobs < 2:
        return [None] * jobs
    return cpus[:jobs]


def _result_to_plain(result: SubmissionResult) -> dict:
    return dataclasses.asdict(result)


def _result_from_plain(data: dict) -> SubmissionResult:
    fields = {f.name for f in dataclasses.fields(SubmissionResult)}
    if not isinstance(data, dict) or set(data) != fields:
        raise ValueError("not a submission result")
    checks = [CheckResult(**r) for r in data["results"]]
    return SubmissionResult(**{**data, "results": checks})


def error_result(suite: Suite, name: str, path: Path, why: str) -> SubmissionResult:
    """The row of a submission the grader failed on (not the student's fault)."""
    try:
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        digest = ""
    return SubmissionResult(name, str(path), digest, 0.0, suite.max_score, "error",
                            f"the grader failed: {why}; grade it again (--resume)",
                            [failure(c, GRADER_FAILED) for c in suite.checks])


def grade_guarded(path: Path, name: str, suite: Suite, limits: Limits, server,
                  protect: list[str]) -> SubmissionResult:
    """``grade_submission``, and an ``error`` row (re-graded by ``--resume``) instead of an
    exception should the grader itself fail: one row lost, never the batch or the lane."""
    try:
        return grade_submission(Path(path), name, suite, limits, server, protect)
    except Exception as exc:  # noqa: BLE001 - a grader bug costs this row only
        return error_result(suite, name, Path(path), f"{type(exc).__name__}: {str(exc)[:300]}")


class Lane:
    """One grader process; ``grade(name, path)`` grades a submission in it."""

    def __init__(self, suite: Suite, checks_dir: str | Path | None, limits: Limits,
                 protect: list[str], cpu: int | None = None):
        self.suite, self.limits, self.cpu = suite, limits, cpu
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        self._log = tempfile.TemporaryFile()
        code = ("import sys; from rx150lab.grading.lanes import main; main(int(sys.argv[1]))")
        self._sock = ours
        self._channel = Channel(ours.fileno(), ours.fileno())
        self.startup_s = 0.0
        self.landlock = 0
        self.containment = ""
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-s", "-c", code, str(theirs.fileno())],
                pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL, stderr=self._log, start_new_session=True)
        except OSError as exc:
            ours.close()
            self._log.close()
            raise SandboxUnavailable(f"a grading process could not be started ({exc})"
                                     ) from None
        finally:
            theirs.close()
        try:
            self._channel.send({"lab": suite.lab, "checks_dir": None if checks_dir is None
                                else str(checks_dir), "limits": dataclasses.asdict(limits),
                                "protect": list(protect), "cpu": cpu})
        except OSError:
            pass   # it died at once: wait_ready() says how

    def wait_ready(self) -> None:
        """Wait for the lane's hello; ``SandboxUnavailable`` if it did not start."""
        hello = self._recv(START_TIMEOUT_S)
        if hello.get("error"):
            self.close()
            raise SandboxUnavailable(str(hello["error"]))
        if hello.get("fingerprint") != self.suite.fingerprint:
            self.close()
            raise SandboxUnavailable("a grading process loaded different checks than this one "
                                     "(was a checks file edited just now?); grade again")
        self.startup_s = float(hello.get("startup_s", 0.0))
        self.landlock = int(hello.get("landlock", 0))
        self.containment = str(hello.get("containment", ""))

    def _recv(self, timeout: float) -> dict:
        try:
            return self._channel.recv(timeout)
        except ChannelTimeout:
            self.close()
            raise SandboxUnavailable(f"a grading process did not answer in {timeout:g} s"
                                     ) from None
        except ChannelError:
            why = self._stderr_tail()
            self.close()
            raise SandboxUnavailable(f"a grading process ended ({self._ended()})"
                                     + (f": {why}" if why else "")) from None

    def grade(self, name: str, path: Path) -> SubmissionResult:
        """The submission's result; ``SandboxUnavailable`` if this lane died meanwhile."""
        try:
            self._channel.send({"name": name, "path": str(path)})
        except OSError:
            self.close()
            raise SandboxUnavailable(f"a grading process ended ({self._ended()})") from None
        reply = self._recv(worst_case_s(self.suite, self.limits) + _MARGIN_S)
        try:
            return _result_from_plain(reply.get("result"))
        except (TypeError, ValueError) as exc:
            self.close()
            raise SandboxUnavailable(f"a grading process sent a broken result ({exc})"
                                     ) from None

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None and self._sock.fileno() >= 0

    def _ended(self) -> str:
        try:
            code = self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            return "it stopped answering"
        if code < 0:
            return f"killed by {signal.Signals(-code).name}" if -code in \
                signal.Signals._value2member_map_ else f"signal {-code}"
        return f"exit status {code}"

    def _stderr_tail(self) -> str:
        try:
            self._log.seek(0)
            lines = [ln for ln in self._log.read().decode(errors="replace").splitlines()
                     if ln.strip()]
        except (OSError, ValueError):
            return ""
        return lines[-1].strip()[:300] if lines else ""

    def close(self) -> None:
        """Stop the lane: its requests end (it exits between submissions); one still grading
        is stopped (SIGTERM: its sandboxes and simulators are closed on the way out)."""
        try:
            self._sock.close()
        except OSError:
            pass
        if self.proc.poll() is None:
            try:
                self.proc.wait(timeout=2)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
        try:
            self._log.close()
        except OSError:
            pass


def _stop(signum, frame):   # SIGTERM from the grader: unwind (close worlds, sandboxes)
    raise SystemExit(128 + signum)


def main(fd: int) -> None:
    """The lane process: load the suite, start a fork server, grade what comes on ``fd``."""
    from . import confine

    confine.die_with_parent(signal.SIGTERM)
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C reaches the grader, which stops us
    signal.signal(signal.SIGTERM, _stop)
    sock = socket.socket(fileno=fd)
    channel = Channel(sock.fileno(), sock.fileno())
    t0 = time.perf_counter()
    try:
        setup = channel.recv(START_TIMEOUT_S)
        if setup.get("cpu") is not None:
            os.sched_setaffinity(0, {int(setup["cpu"])})   # before any thread or fork
        from .runner import ForkServer
        from .suite import load_suite

        suite = load_suite(setup["lab"], setup["checks_dir"])
        limits = Limits(**setup["limits"])
        server = ForkServer()
    except (ChannelError, ChannelTimeout):
        return
    except Exception as exc:  # noqa: BLE001 - said to the grader, which shows one line
        channel.send({"error": f"a grading process could not start: {exc}"})
        return
    try:
        from .containment import of_server

        channel.send({"fingerprint": suite.fingerprint, "landlock": server.landlock,
                      "containment": of_server(server, limits),
                      "startup_s": time.perf_counter() - t0})
        while True:
            try:
                job = channel.recv()
            except ChannelError:
                return   # the grader closed its end: the batch is over
            result = grade_guarded(Path(job["path"]), job["name"], suite, limits, server,
                                   setup["protect"])
            channel.send({"result": _result_to_plain(result)})
    finally:
        server.close()

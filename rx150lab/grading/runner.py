"""The grader's side of one sandbox: start it from the fork server, talk to it, stop it.

``ForkServer`` starts ``rx150lab.grading.zygote`` once per batch; ``ForkServer.sandbox(job)``
forks a supervisor + worker pair for one submission and returns a ``Sandbox``: two JSON
channels (requests, replies) and a status pipe from the supervisor. ``Sandbox.stop()`` asks the
supervisor to kill the worker (SIGTERM to the supervisor, which is not student code); the
supervisor then kills everything the worker left behind and reports the exit status.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

from .cgroup import Cgroups, SubmissionCgroup
from .channel import Channel, ChannelClosed, ChannelError, ChannelTimeout
from .limits import JSONRefused, loads

__all__ = ["ForkServer", "Sandbox", "SandboxUnavailable"]


def _cgroups() -> Cgroups | None:
    """This grader's control groups, or None where it cannot make any (then the sandbox relies
    on its PID namespace, its supervisor and ``RLIMIT_NPROC``)."""
    if not sys.platform.startswith("linux"):
        return None
    groups = Cgroups()
    return groups if groups.usable else None


class SandboxUnavailable(RuntimeError):
    """The fork server could not be started or stopped answering (a grader fault)."""


class ForkServer:
    """One pre-imported interpreter that forks a sandbox per submission."""

    def __init__(self, start_timeout: float = 120.0):
        self._lock = threading.Lock()
        self.cgroups: Cgroups | None = None
        self._mpl = tempfile.mkdtemp(prefix="rx150lab-mpl-")
        self._cwd = tempfile.mkdtemp(prefix="rx150lab-zygote-")
        parent, child = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        env = dict(os.environ, MPLCONFIGDIR=self._mpl, MPLBACKEND="Agg",
                   OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
        env.pop("RX150LAB_GRADING", None)
        code = ("import os, sys; fd = int(sys.argv[1]); os.dup2(fd, 3); fd != 3 and os.close(fd); "
                "from rx150lab.grading.zygote import main; main()")
        t0 = time.perf_counter()
        self.proc = subprocess.Popen(
            [sys.executable, "-s", "-c", code, str(child.fileno())], pass_fds=(child.fileno(),),
            cwd=self._cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE, start_new_session=True)
        child.close()
        self._sock = parent
        parent.settimeout(start_timeout)
        try:
            hello = loads(parent.recv(1 << 16) or b"null", what="the fork server's hello")
        except (OSError, JSONRefused):
            hello = None
        if not isinstance(hello, dict) or not hello.get("ready"):
            err = self.proc.stderr.read(4000).decode(errors="replace") if self.proc.stderr else ""
            self.close()
            raise SandboxUnavailable(f"the grader's fork server did not start: {err.strip()}")
        parent.settimeout(30.0)
        self.startup_s = time.perf_counter() - t0
        self.landlock = int(hello.get("landlock", 0))
        self.modules = hello.get("modules", [])
        self.threads = hello.get("threads")
        self.namespaces = [str(n) for n in hello.get("namespaces", [])]
        self.seccomp = bool(hello.get("seccomp"))
        self.cgroups = _cgroups()

    def sandbox(self, job: dict) -> Sandbox:
        group = None
        if self.cgroups is not None:
            try:
                group = self.cgroups.create(job.get("memory_bytes"))
            except OSError as exc:
                raise SandboxUnavailable(f"the submission's control group could not be made "
                                         f"({exc.strerror or exc})") from None
            job = dict(job, cgroup=group.dirs, worker_cgroup=group.worker_dirs,
                       cgroup_pids=group.pids is not None)
        try:
            return self._start(job, group)
        except BaseException:
            if group is not None:
                group.remove()
            raise

    def _start(self, job: dict, group) -> Sandbox:
        req_r, req_w = os.pipe()
        resp_r, resp_w = os.pipe()
        st_r, st_w = os.pipe()
        try:
            with self._lock:
                try:
                    socket.send_fds(self._sock, [json.dumps(job).encode()],
                                    [req_r, resp_w, st_w])
                    answer = loads(self._sock.recv(1 << 16) or b"null",
                                   what="the fork server's answer")
                except (OSError, JSONRefused) as exc:
                    raise SandboxUnavailable(f"the grader's fork server stopped: {exc}") from None
        finally:
            for fd in (req_r, resp_w, st_w):
                os.close(fd)
        if not isinstance(answer, dict) or not isinstance(answer.get("pid"), int):
            for fd in (req_w, resp_r, st_r):
                os.close(fd)
            raise SandboxUnavailable(f"the grader's fork server refused a job: {answer}")
        return Sandbox(answer["pid"], Channel(None, req_w), Channel(resp_r, None),
                       Channel(st_r, None), group)

    def close(self) -> None:
        if self.cgroups is not None:
            self.cgroups.close()
        try:
            self._sock.close()  # the fork server stops its sandboxes and exits
        except OSError:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        if self.proc.stderr:
            self.proc.stderr.close()
        shutil.rmtree(self._mpl, ignore_errors=True)
        shutil.rmtree(self._cwd, ignore_errors=True)

    def __enter__(self) -> ForkServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Sandbox:
    """One running submission: ``requests`` to the worker, ``replies`` from it."""

    def __init__(self, supervisor: int, requests: Channel, replies: Channel, status: Channel,
                 cgroup: SubmissionCgroup | None = None):
        self.supervisor = supervisor
        self.cgroup = cgroup
        self.fork_bomb = False
        self.requests = requests
        self.replies = replies
        self._status = status
        try:
            self._pidfd = os.pidfd_open(supervisor)
        except (AttributeError, OSError):
            self._pidfd = None
        self.worker = None
        self.noise = 0          # lines on the reply pipe that were not messages
        self.noise_reason = ""  # why the last of them was refused
        try:
            first = status.recv(30.0)
            self.worker = first.get("worker")
        except (ChannelTimeout, ChannelError):
            pass
        self.exit: dict | None = None

    def send(self, message: dict) -> bool:
        """Send; False when the worker is gone (its end is closed)."""
        try:
            self.requests.send(message)
            return True
        except OSError:
            return False

    def stop(self) -> None:
        """Kill the worker now (the supervisor then cleans up)."""
        if self.exit is not None:  # already over: its pid may belong to another process now
            return
        try:
            if self._pidfd is not None:
                signal.pidfd_send_signal(self._pidfd, signal.SIGTERM)
            else:
                os.kill(self.supervisor, signal.SIGTERM)
        except (ProcessLookupError, OSError):
            pass

    def finish(self, timeout: float = 15.0) -> dict:
        """Wait for the supervisor's report: {"exit": code, "signal": sig, "orphans_killed"}."""
        if self.exit is not None:
            return self.exit
        self.requests.close()  # a worker waiting for requests sees the end and exits
        deadline = time.monotonic() + timeout
        report = None
        while report is None:
            try:
                message = self._status.recv(max(0.0, deadline - time.monotonic()))
            except ChannelTimeout:
                self.stop()
                deadline = time.monotonic() + 5
                try:
                    message = self._status.recv(5)
                except (ChannelTimeout, ChannelError):
                    break
            except ChannelError:
                break
            if "exit" in message:
                report = message
        self.exit = report or {"exit": None, "signal": None, "lost": True}
        if self.cgroup is not None:   # whatever is left in the group (nothing, normally)
            self.cgroup.remove()
        self.replies.close()
        self._status.close()
        if self._pidfd is not None:
            os.close(self._pidfd)
            self._pidfd = None
        return self.exit

    def stop_fork_bomb(self) -> bool:
        """When a fork in the submission hit its control group's process limit (a fork bomb,
        or more processes than it may have at once): kill the worker and every process it
        started (the kernel's ``cgroup.kill``: no fork can outrun it; the supervisor lives and
        reports) and return True. The cell or call is then "crashed", and the rest of the
        notebook runs again in a fresh sandbox without that cell."""
        group = self.cgroup
        if group is None or self.exit is not None or self.fork_bomb:
            return self.fork_bomb
        if group.forks_refused() == 0:
            return False
        self.fork_bomb = True
        group.kill_worker()
        return True

    def exit_text(self) -> str:
        """How the worker ended, in words."""
        if self.fork_bomb:
            from .cgroup import PIDS_MAX

            return (f"started more processes than the {PIDS_MAX} a submission may have (a "
                    f"fork bomb) and was stopped")
        info = self.finish()
        if info.get("signal"):
            sig = info["signal"]
            name = signal.Signals(sig).name if sig in signal.Signals._value2member_map_ else sig
            if sig == signal.SIGKILL:
                return "was killed (SIGKILL: out of memory, or stopped by the grader)"
            if sig == signal.SIGXCPU:
                return "used up its CPU time"
            return f"crashed the process ({name})"
        if info.get("exit") is not None:
            return f"ended the process (exit status {info['exit']}: os._exit or a crash)"
        return "ended the process without a report"


#: how often a wait for the worker looks at its control group for a fork bomb (s)
FORK_BOMB_POLL_S = 0.25


def recv_until(sandbox: Sandbox, timeout: float):
    """The next message, or "timeout" / "closed". Lines that are not messages (junk the
    notebook wrote into the channel: too long, too deep, not JSON) are skipped and counted in
    ``sandbox.noise``, the last one's reason in ``sandbox.noise_reason``; a flood of them
    counts as closed. While waiting, a submission that filled its control group's process
    limit (a fork bomb) is stopped (``Sandbox.stop_fork_bomb``), which reads as "closed"."""
    deadline = time.monotonic() + max(0.0, timeout)
    watch = sandbox.cgroup is not None and sandbox.cgroup.pids is not None
    junk = 0
    while True:
        left = max(0.0, deadline - time.monotonic())
        try:
            message = sandbox.replies.recv(min(left, FORK_BOMB_POLL_S) if watch else left)
            if watch and sandbox.stop_fork_bomb():   # even if the worker came back from it
                return "closed"
            return message
        except ChannelTimeout:
            if watch and sandbox.stop_fork_bomb():
                return "closed"
            if time.monotonic() >= deadline:
                return "timeout"
        except ChannelClosed as exc:
            if str(exc).startswith("a message longer"):
                sandbox.noise += 1
                sandbox.noise_reason = str(exc)
            return "closed"
        except ChannelError as exc:
            sandbox.noise += 1
            sandbox.noise_reason = str(exc)
            junk += 1
            if junk >= 100_000:
                return "closed"

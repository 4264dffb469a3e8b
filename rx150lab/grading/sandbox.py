"""Inside the sandbox: the supervisor and the worker that runs one submission's code.

The fork server (``zygote``) forks a **supervisor** per submission: it starts a new session,
becomes a child subreaper and forks the **worker**. The worker confines itself (limits,
capabilities, Landlock; see ``confine``), runs the notebook's code cells in an IPython shell
(magics work; a cell that raises does not stop the others), then answers the grader's calls:
``{"op": "call", "id", "function", "args", "kwargs", "timeout"}`` gets back the function's
return value as plain data (``rx150lab.check.plain``), or what went wrong. It never sees a
check's expected value or verify code: only the inputs.

When the worker ends (it finished, crashed, exited, or the grader killed it), the supervisor
kills every process the submission left behind, reaps them, and reports the worker's exit
status on its status pipe.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time

from .channel import Channel, ChannelClosed, ChannelError, ChannelTimeout
from .readable import SYSTEM_DEVICES, SYSTEM_READ_ONLY, public_files, python_paths, within

__all__ = ["supervise", "kill_descendants"]

#: what print() output of one submission is kept (the rest is counted and dropped)
KEEP_OUTPUT = 64 * 1024
#: the real clock, taken before the submission's clock (fasttime) replaces time.monotonic
_real_monotonic = time.monotonic


# --- the supervisor (trusted; runs no student code) ----------------------------------------


def _children(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as f:
                stat = f.read()
        except OSError:
            continue
        # "pid (comm) state ppid ...": comm may hold spaces or ')', so split after the last ')'
        fields = stat[stat.rfind(b")") + 2:].split()
        if len(fields) > 1 and int(fields[1]) == pid:
            found.append(int(entry))
    return found


def _kill_namespace() -> int:
    """As process 1 of the sandbox's PID namespace: kill(-1) reaches every other process in
    it, and no process outside it (they have no pid here); reap until none is left."""
    reaped = 0
    for _ in range(10_000):
        try:
            os.kill(-1, signal.SIGKILL)
        except ProcessLookupError:
            pass
        try:
            os.waitpid(-1, 0)
            reaped += 1
            while os.waitpid(-1, os.WNOHANG)[0]:   # every other one that is dead by now
                reaped += 1
        except ChildProcessError:
            return reaped
    return reaped


def kill_descendants() -> int:
    """SIGKILL every child of this process until none is left (orphans reparent here, a
    subreaper, or the init of the sandbox's PID namespace); returns how many were killed."""
    me = os.getpid()
    if me == 1:
        return _kill_namespace()
    killed = 0
    for _ in range(10_000):
        children = _children(me)
        for pid in children:
            try:
                os.kill(pid, signal.SIGKILL)
                killed += 1
            except ProcessLookupError:
                pass
        reaped = False
        while True:
            try:
                pid, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            reaped = True
        if not children and not reaped:
            try:
                os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                return killed
            time.sleep(0.005)
    return killed


def _keep_only_fds(*keep: int) -> None:
    """Close every inherited descriptor except stdio and ``keep`` (nothing of the fork server's
    or of another submission's may reach the student's code)."""
    for entry in os.listdir("/proc/self/fd"):
        fd = int(entry)
        if fd > 2 and fd not in keep:
            try:
                os.close(fd)
            except OSError:
                pass


def supervise(job: dict, req_fd: int, resp_fd: int, status_fd: int) -> None:
    """The supervisor's life: fork the worker, wait, clean up, report; never returns."""
    from . import confine

    entered = list(job.get("namespaces", []))
    if os.getpid() == 1 and "mount" in entered:   # process 1 of the sandbox's PID namespace
        from .namespaces import mount_private_proc

        if mount_private_proc():
            entered.append("proc")
    job = dict(job, namespaces=entered)
    os.setsid()
    confine.set_subreaper()
    _keep_only_fds(req_fd, resp_fd, status_fd)
    worker = os.fork()
    if worker == 0:
        os.close(status_fd)
        try:
            _worker(job, req_fd, resp_fd)
        finally:
            os._exit(70)
    os.close(req_fd)
    os.close(resp_fd)
    status = Channel(None, status_fd)
    alive = [True]

    def abort(_signum, _frame):  # the grader's "stop now" (a time limit)
        if alive[0]:
            try:
                os.kill(worker, signal.SIGKILL)
            except ProcessLookupError:
                pass

    signal.signal(signal.SIGTERM, abort)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        status.send({"worker": worker})
    except OSError:
        pass
    code, sig = None, None
    while True:
        try:
            pid, wstatus = os.waitpid(-1, 0)
        except ChildProcessError:
            break
        if pid == worker:
            alive[0] = False
            if os.WIFSIGNALED(wstatus):
                sig = os.WTERMSIG(wstatus)
            else:
                code = os.WEXITSTATUS(wstatus)
            break
    orphans = kill_descendants()
    try:
        status.send({"exit": code, "signal": sig, "orphans_killed": orphans})
    except OSError:
        pass
    os._exit(0)


# --- the worker (runs the student's code) ---------------------------------------------------


class _TimeLimit(BaseException):
    """A cell or call ran out of time. A BaseException, so `except Exception` cannot keep it."""


class _Capped:
    """sys.stdout/sys.stderr: keeps the first KEEP_OUTPUT characters, counts the rest."""

    encoding = "utf-8"
    errors = "replace"

    def __init__(self, shared: list):
        self._shared = shared  # [kept text pieces, kept length, dropped length]

    def write(self, text) -> int:
        text = str(text)
        if self._shared[1] >= KEEP_OUTPUT:  # the common case for a runaway print loop
            self._shared[2] += len(text)
            return len(text)
        room = KEEP_OUTPUT - self._shared[1]
        if room > 0:
            self._shared[0].append(text[:room])
            self._shared[1] += min(room, len(text))
        self._shared[2] += max(0, len(text) - max(room, 0))
        return len(text)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False

    def fileno(self) -> int:
        raise OSError("no file descriptor while grading")


def _confine(job: dict) -> int:
    from . import confine

    scratch = job["scratch"]
    for fd in (0, 1, 2):  # no terminal: stdin is empty, C-level output goes nowhere
        null = os.open(os.devnull, os.O_RDWR)
        os.dup2(null, fd)
        os.close(null)
    baseline = _vm_size()
    confine.set_limits(
        memory_bytes=baseline + job["memory_bytes"] if job.get("memory_bytes") else None,
        cpu_s=job.get("cpu_s"), file_bytes=job.get("file_bytes", 256 * 2**20),
        processes=_process_limit(job))
    confine.drop_privileges(job.get("uid"), job.get("gid"))
    abi = 0
    if job.get("landlock", True):
        protect = [os.path.realpath(p) for p in job.get("protect", [])]
        read_only = [p for p in SYSTEM_READ_ONLY + python_paths() + public_files("/etc")
                     + list(job.get("read_only", [])) if not any(within(q, p) for q in protect)]
        abi = confine.restrict_filesystem(
            read_only=read_only,
            read_write=[scratch], devices=SYSTEM_DEVICES + list(job.get("devices", [])))
    if job.get("no_sockets", True):
        from . import seccomp

        try:
            seccomp.forbid_sockets()
            _CONFINED["seccomp"] = True
        except OSError:
            pass   # the grader said at start that this machine has no socket filter
    env = {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": scratch, "TMPDIR": scratch,
           "LANG": "C.UTF-8", "IPYTHONDIR": os.path.join(scratch, ".ipython"),
           "RX150LAB_GRADING": "1", "RX150LAB_VIEWER": "off", "RX150LAB_PORT": "sim",
           "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "PYTHONDONTWRITEBYTECODE": "1"}
    if os.environ.get("MPLCONFIGDIR"):
        env["MPLCONFIGDIR"] = os.environ["MPLCONFIGDIR"]
    env.update(job.get("env", {}))
    os.environ.clear()
    os.environ.update(env)
    os.chdir(scratch)
    sys.dont_write_bytecode = True
    _refuse_real_ports(set(job.get("devices", [])))
    return abi


#: what this worker's confinement got beyond Landlock (reported in its "started" message)
_CONFINED: dict = {"seccomp": False}


def _process_limit(job: dict) -> int | None:
    """``RLIMIT_NPROC``: none when the submission's control group counts its processes; 256
    for a sandbox user of its own; for the grader's own user, 256 more than it has now (the
    limit counts every process of the user)."""
    if job.get("cgroup_pids"):
        return None
    if job.get("uid") is not None:
        return job.get("processes") or 256
    if os.geteuid() == 0:
        return job.get("processes")   # uid 0 is exempt: the grader refuses this case
    mine = 0
    for entry in os.listdir("/proc"):
        try:
            mine += entry.isdigit() and os.stat(f"/proc/{entry}").st_uid == os.geteuid()
        except OSError:
            pass
    return mine + 256


def _vm_size() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def _refuse_real_ports(allowed: set[str]) -> None:
    """A clear message for code that tries real hardware (Landlock refuses it regardless)."""
    message = ("real serial ports are not available while grading: the grader runs your code "
               "on the simulated arm (open_port('sim'), Arm())")
    try:
        import serial.serialposix as sp

        original = sp.Serial.open

        def open_allowed(self):
            if self.port not in allowed:
                raise sp.SerialException(message + f"; {self.port!r} was refused")
            return original(self)

        sp.Serial.open = open_allowed
    except ImportError:
        pass
    try:
        from rx150lab.dynamixel import port as rx_port

        original_real = rx_port._open_real

        def open_real(name, baud_rate):
            if name not in allowed:
                raise rx_port.PortError(message + f"; {name!r} was refused")
            return original_real(name, baud_rate)

        rx_port._open_real = open_real
    except ImportError:
        pass


#: the least time a reply from one of the grader's simulated buses may take (ms) while the bus
#: is not quiet: they answer from the grader's process, which a loaded machine may not schedule
#: within the SDK's 34 ms (a reply that cannot come no longer waits for it: generous is free)
REPLY_TIMEOUT_FLOOR_MS = 1000.0


def _patient_ports(devices: set[str], clock=None) -> None:
    """Make the SDK's reply timeouts on the grader's pty devices fair (no real servo is on
    them, so no real timing is graded): once the bus is quiet (``clock.quiet()``, see
    ``rx150lab.grading.fasttime``: every byte sent was handled, every byte answered was read)
    no reply can still come, and a read waiting for one times out at once, the submission's
    clock moving on by what was left of the SDK's timeout, as on a real bus; otherwise the
    reply gets at least ``REPLY_TIMEOUT_FLOOR_MS``, so a late one does not fail a correct
    answer."""
    try:
        import dynamixel_sdk.port_handler as ph
    except ImportError:
        return
    original = ph.PortHandler.isPacketTimeout

    def is_packet_timeout(self):
        if self.port_name not in devices:
            return original(self)
        if clock is not None and clock.quiet():
            if not clock.fast:
                return original(self)     # real time: the SDK's own timeout, no more
            left_ms = self.packet_timeout - (self.getCurrentTime() - self.packet_start_time)
            if left_ms > 0:
                time.sleep(left_ms / 1000)   # the submission's time: no wall time
            return True
        if 0 < self.packet_timeout < REPLY_TIMEOUT_FLOOR_MS:
            self.packet_timeout = REPLY_TIMEOUT_FLOOR_MS
        return original(self)

    ph.PortHandler.isPacketTimeout = is_packet_timeout


def _describe(exc: BaseException, limit_s: float | None, memory_bytes: int | None) -> dict:
    """What a cell or a call raised, as a reply's fields (``rx150lab.check.describe_exception``,
    plus this sandbox's own time limit and memory limit)."""
    from rx150lab.check.core import describe_exception

    if isinstance(exc, _TimeLimit):
        return {"kind": "timeout", "text": f"took longer than {limit_s:g} s"}
    described = describe_exception(exc)
    described.pop("ok", None)
    if described["kind"] == "memory":
        gib = f"{memory_bytes / 2**30:g} GiB" if memory_bytes else "the memory limit"
        described["text"] = f"ran out of memory ({gib})"
    return described


class _Alarm:
    def __init__(self):
        signal.signal(signal.SIGALRM, self._expire)

    @staticmethod
    def _expire(_signum, _frame):
        raise _TimeLimit()

    @staticmethod
    def arm(seconds: float | None) -> None:
        signal.setitimer(signal.ITIMER_REAL, seconds or 0)


def _worker(job: dict, req_fd: int, resp_fd: int) -> None:
    if job.get("worker_cgroup"):   # first: every process the code starts is in it
        from .cgroup import join

        join(job["worker_cgroup"])
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    _keep_only_fds(req_fd, resp_fd)
    requests, replies = Channel(req_fd, None), Channel(None, resp_fd)
    abi = _confine(job)
    memory = job.get("memory_bytes")
    clock = None
    if job.get("clock_file"):   # the submission's own time (rx150lab.grading.fasttime)
        from .fasttime import install

        try:
            clock = install(job["clock_file"], fast=bool(job.get("fast_time")))
        except OSError:
            pass   # the grader's worlds then run on real time, as the code does
    _patient_ports(set(job.get("devices", [])), clock)
    try:
        run = requests.recv()
    except ChannelError:
        return
    shell = _shell()
    output = [[], 0, 0]
    sys.stdout = sys.stderr = _Capped(output)
    alarm = _Alarm()
    replies.send({"ev": "started", "landlock": abi, "pid": os.getpid(),
                  "seccomp": _CONFINED["seccomp"], "namespaces": job.get("namespaces", [])})
    me = os.getpid()
    from .limits import cell_limit

    # the cells' own budget, then the late pool (rx150lab.grading.grade), on the real clock
    t0 = _real_monotonic()
    main, late = float(run.get("cells_left", 1e9)), float(run.get("late_left", 0.0))
    for i, source in enumerate(run["cells"]):
        if i in run.get("skip", ()):
            continue
        used = _real_monotonic() - t0
        limit, is_late = cell_limit(max(0.0, main - used), late - max(0.0, used - main),
                                    float(run.get("cell_timeout") or 60.0))
        if limit <= 0:
            replies.send({"ev": "cell_done", "i": i,
                          "error": {"kind": "no_time", "text": "not run: no time was left"}})
            continue
        replies.send({"ev": "cell", "i": i, "late": is_late})
        error = None
        try:
            alarm.arm(limit)
            result = shell.run_cell(source, store_history=False, silent=False)
            _only_the_worker(me)
            alarm.arm(None)
            exc = result.error_before_exec or result.error_in_exec
            if exc is not None:
                error = _describe(exc, limit, memory)
        except BaseException as exc:  # noqa: BLE001 - a timeout between IPython's own handlers
            _only_the_worker(me)
            alarm.arm(None)
            error = _describe(exc, limit, memory)
        replies.send({"ev": "cell_done", "i": i, "error": error})
    replies.send({"ev": "ready", "output_dropped": output[2]})
    _serve(shell.user_ns, requests, replies, alarm, memory, run.get("libraries") or {})


def _only_the_worker(me: int) -> None:
    """A process the student's code forked that comes back out of a cell or a call (a fork
    bomb's copies, once ``fork`` fails) ends here: only the worker talks to the grader."""
    if os.getpid() != me:
        os._exit(0)


def _shell():
    from IPython.core.interactiveshell import InteractiveShell
    from traitlets.config import Config

    config = Config()
    config.HistoryManager.enabled = False
    config.InteractiveShell.colors = "nocolor"
    config.InteractiveShell.xmode = "Plain"

    class GradingShell(InteractiveShell):
        def enable_gui(self, gui=None):  # %matplotlib inline: figures stay in memory (Agg)
            pass

        @contextlib.contextmanager
        def _tee(self, channel):  # IPython 9 keeps every printed line in memory: not here
            yield

    return GradingShell(config=config, user_ns={"__name__": "__main__"})


#: how long past its own limit a check's call may run in its fork before the worker kills it (s)
CALL_GRACE_S = 0.5


def _single_threaded() -> bool:
    """Whether this process runs one thread only (then a fork is a safe copy of it)."""
    try:
        return len(os.listdir("/proc/self/task")) == 1
    except OSError:
        return False


def _answer(request: dict, namespace: dict, alarm: _Alarm, memory: int | None,
            libraries: dict) -> dict:
    """One call of the student's function, as a reply (plain data)."""
    from rx150lab.check.plain import PlainDataError, from_plain, to_plain

    from .library_answers import probe

    me = os.getpid()
    reply = {"id": request.get("id")}
    name = request.get("function")
    fn = namespace.get(name)
    if fn is None:
        reply.update(ok=False, kind="not_defined", text=f"{name} is not defined")
    elif not callable(fn):
        reply.update(ok=False, kind="not_callable",
                     text=f"{name} is a {type(fn).__name__}, not a function")
    else:
        limit = request.get("timeout")
        try:
            args = from_plain(request.get("args", []), binary=True)   # (the grader's)
            kwargs = from_plain(request.get("kwargs", {}), binary=True)
            alarm.arm(limit)
            try:
                value = fn(*args, **kwargs)
            finally:
                _only_the_worker(me)
            # a library answer handed back (library_answers), probed within the call's time
            found = probe(fn, value, libraries[name], namespace) if libraries.get(name) \
                else None
            alarm.arm(None)
            reply.update(ok=True, value=to_plain(value))
            if found:
                reply["library"] = found
        except PlainDataError as exc:
            alarm.arm(None)
            reply.update(ok=False, kind="unplain", text=f"returned a value that cannot be "
                                                        f"checked: {exc}")
        except BaseException as exc:  # noqa: BLE001 - whatever the student's code raised
            alarm.arm(None)
            reply.update(ok=False, **_describe(exc, limit, memory))
    return reply


def _send_reply(replies: Channel, reply: dict) -> None:
    try:
        replies.send(reply)
    except ValueError:  # a value JSON cannot hold (to_plain was replaced)
        replies.send({"id": reply["id"], "ok": False, "kind": "unplain",
                      "text": "returned a value that cannot be checked"})


class _Caller:
    """A fork of the worker as its cells left it, that answers the calls in its own process:
    the worker passes each request on and waits for the answer within the call's limit, so a
    call that cannot be interrupted, or that ends its process, is killed or buried and costs
    that check only; the next call goes to a fresh fork of the same state, and no cell runs
    again. One fork per submission while nothing goes wrong (a fork per call costs about 10 ms
    of CPU)."""

    def __init__(self, namespace: dict, alarm: _Alarm, memory: int | None, libraries: dict):
        to_r, to_w = os.pipe()
        from_r, from_w = os.pipe()
        self.pid = os.fork()
        if self.pid == 0:   # the caller: answer requests until the worker closes the pipe
            os.close(to_w)
            os.close(from_r)
            inbox, outbox = Channel(to_r, None), Channel(None, from_w)
            try:
                while True:
                    try:
                        request = inbox.recv()
                    except ChannelError:
                        break
                    _send_reply(outbox, _answer(request, namespace, alarm, memory, libraries))
            finally:
                os._exit(0)
        os.close(to_r)
        os.close(from_w)
        self._to, self._from = Channel(None, to_w), Channel(from_r, None)

    def call(self, request: dict) -> tuple[dict, bool]:
        """(the reply, whether this caller is still usable)."""
        rid = request.get("id")
        limit = float(request.get("timeout") or 10.0)
        try:
            self._to.send(request)
        except OSError:
            return self._ended(rid), False
        deadline = _real_monotonic() + limit + CALL_GRACE_S
        while True:
            try:
                reply = self._from.recv(max(0.0, deadline - _real_monotonic()))
            except ChannelTimeout:   # past its limit, the alarm swallowed: kill it
                self.close(kill=True)
                return {"id": rid, "ok": False, "kind": "timeout",
                        "text": f"took longer than {limit:g} s"}, False
            except ChannelClosed:
                return self._ended(rid), False
            except ChannelError:
                continue   # a line the student's code wrote into the pipe: not the answer
            if reply.get("id") == rid:
                return reply, True

    def _ended(self, rid) -> dict:
        status = self.close(kill=False)
        if status is not None and os.WIFSIGNALED(status):
            sig = os.WTERMSIG(status)
            name = signal.Signals(sig).name if sig in signal.Signals._value2member_map_ else sig
            how = f"crashed the process ({name})"
        else:
            code = os.WEXITSTATUS(status) if status is not None else "unknown"
            how = f"ended the process (exit status {code}: os._exit or a crash)"
        return {"id": rid, "ok": False, "kind": "exit", "text": how, "ended": True}

    def close(self, kill: bool = True) -> int | None:
        """Stop the caller; its wait status."""
        for channel in (self._to, self._from):
            channel.close()
        if kill:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        try:
            return os.waitpid(self.pid, 0)[1]
        except ChildProcessError:
            return None


def _serve(namespace: dict, requests: Channel, replies: Channel, alarm: _Alarm,
           memory: int | None, libraries: dict) -> None:
    """Answer the grader's calls: in a ``_Caller`` while the worker runs one thread (a fork of
    a process with threads could inherit a lock another thread holds), else here."""
    caller = None
    forking = _single_threaded()
    try:
        while True:
            try:
                request = requests.recv()
            except (ChannelClosed, ChannelError):
                return
            if request.get("op") != "call":
                return
            if forking and caller is None:
                try:
                    caller = _Caller(namespace, alarm, memory, libraries)
                except OSError:
                    forking = False
            if caller is None:
                _send_reply(replies, _answer(request, namespace, alarm, memory, libraries))
                continue
            reply, usable = caller.call(request)
            if not usable:
                caller = None   # the next call goes to a fresh fork
            _send_reply(replies, reply)
    finally:
        if caller is not None:
            caller.close(kill=False)

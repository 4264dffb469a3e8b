"""Grading one submission: run its cells in a sandbox, call its functions, judge here.

The loop: fork a sandbox, send it the code cells, wait while each runs (a cell that raises does
not stop the others; one that hangs past its limit, or ends the process, is skipped and the
notebook is run again without it in a fresh sandbox), then send each check's inputs to the
student's function by name and judge the plain-data value that comes back **in this
process** with ``rx150lab.check.judge``. A call that overruns its limit or ends the process
fails that check, and the remaining checks go to a fresh sandbox. Every path ends in a
``SubmissionResult``: a score, a status, and a message a student understands.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..check import CheckResult, to_plain
from ..check.core import describe_call, failure, verdict
from ..check.tasks import TaskCheck, make_world
from .fasttime import MAX_STEP_S, ClockFile
from .notebook import PUBLIC_CHECK_CELL, NotebookInvalid, code_cells, demo_cells
from .runner import ForkServer, Sandbox, SandboxUnavailable, recv_until
from .suite import Suite

__all__ = ["Limits", "SubmissionResult", "grade_submission", "STATUSES"]

#: what a row's status means (docs/instructors.md says the same)
STATUSES = {
    "graded": "every cell and check ran; the score is what the checks earned",
    "timeout": "a cell, a check or the whole submission hit its time limit; the rest was graded",
    "memory": "the code ran out of memory somewhere; the rest was graded",
    "crashed": "the code ended its own process (os._exit, a crash); the rest was graded in a "
               "fresh process",
    "invalid": "the file is not a notebook the grader can run (score 0)",
    "error": "the grader itself failed on this submission (not the student's fault): re-run",
}
#: a check's message when the grader itself failed before it could run
GRADER_FAILED = "not run: the grader failed (re-run the grader)."
#: the shared clock of a submission, in its scratch folder (rx150lab.grading.fasttime)
CLOCK_FILE = ".rx150lab-clock"
_SEVERITY = ["graded", "timeout", "memory", "crashed", "invalid", "error"]


@dataclass(frozen=True)
class Limits:
    timeout_s: float = 300.0             # wall time of one whole submission
    cell_timeout_s: float = 60.0         # one code cell
    memory_bytes: int = 2 * 2**30        # RLIMIT_AS above the pre-loaded interpreter
    file_bytes: int = 256 * 2**20        # the largest file the code may write
    grace_s: float = 2.0                 # after a limit, before the grader kills
    max_restarts: int = 4
    sandbox_user: str | None = None      # when grading as root: run student code as this user
    landlock: bool = True


@dataclass
class SubmissionResult:
    name: str
    path: str
    sha256: str
    score: float
    max_score: float
    status: str
    message: str
    results: list[CheckResult] = field(default_factory=list)
    execution_time: float = 0.0
    landlock: int = 0
    orphans_killed: int = 0
    restarts: int = 0
    output_dropped: int = 0


def _gib(n: int) -> str:
    return f"{n / 2**30:g} GiB"


def _first_line(source: str) -> str:
    line = next((ln.strip() for ln in source.splitlines() if ln.strip()), "")
    return line if len(line) <= 40 else line[:37] + "..."


class _Run:
    """The state of one submission across sandbox restarts."""

    def __init__(self, suite: Suite, cells: list[str], limits: Limits, deadline: float):
        self.suite, self.cells, self.limits, self.deadline = suite, cells, limits, deadline
        self.pending = list(suite.checks)
        self.results: dict[str, CheckResult] = {}
        self.skip: set[int] = set()
        self.cell_errors: dict[int, dict] = {}
        self.problems: dict[str, list[str]] = {}  # what happened -> the checks it happened in
        self.status = "graded"
        self.landlock = 0
        self.output_dropped = 0

    def flag(self, status: str, problem: str | None = None, check: str | None = None) -> None:
        """Raise the status to ``status``; note ``problem`` (once), in ``check`` if given."""
        if _SEVERITY.index(status) > _SEVERITY.index(self.status):
            self.status = status
        if problem:
            where = self.problems.setdefault(problem, [])
            if check and check not in where:
                where.append(check)

    def message(self) -> str:
        parts = []
        for problem, checks in self.problems.items():
            if checks:
                problem += f" in check{'s' * (len(checks) > 1)} {', '.join(checks)}"
            parts.append(problem)
        return "; ".join(parts)

    def cell_name(self, i: int) -> str:
        return f"code cell {i + 1} ({self.cells[i] and _first_line(self.cells[i])!r})"

    def fail(self, check, message: str) -> None:
        self.results[check.name] = failure(check, message)
        if check in self.pending:
            self.pending.remove(check)

    def left(self) -> float:
        return self.deadline - time.monotonic()


def _run_cells(box: Sandbox, run: _Run) -> str:
    """'ready', or why the cells did not all run ('deadline', 'hung', 'died')."""
    lim = run.limits
    limit = max(0.1, min(lim.cell_timeout_s, run.left()))
    if not box.send({"op": "run", "cells": run.cells, "skip": sorted(run.skip),
                     "cell_timeout": limit}):
        return "died"
    current = None
    while True:
        wait = (limit + lim.grace_s) if current is not None else 30.0
        message = recv_until(box, min(wait, run.left() + lim.grace_s))
        if message == "timeout":
            if run.left() <= 0:
                return "deadline"
            if current is None:
                return "died"
            run.skip.add(current)
            run.flag("timeout", f"{run.cell_name(current)} ran longer than {limit:g} s and was "
                                f"stopped")
            return "hung"
        if message == "closed":
            if current is None:
                return "died"
            run.skip.add(current)
            run.flag("crashed", f"{run.cell_name(current)} {box.exit_text()}; the cells after "
                                f"it ran in a fresh process without it")
            return "hung"
        event = message.get("ev")
        i = message.get("i")
        if event == "started":
            run.landlock = int(message.get("landlock") or 0)
        elif event == "cell" and isinstance(i, int) and 0 <= i < len(run.cells):
            current = i
        elif event == "cell_done" and isinstance(i, int) and 0 <= i < len(run.cells):
            current = None
            error = message.get("error")
            if isinstance(error, dict) and i not in run.cell_errors:
                run.cell_errors[i] = {"kind": str(error.get("kind", "error")),
                                      "text": str(error.get("text", ""))[:400]}
        elif event == "ready":
            dropped = message.get("output_dropped")
            run.output_dropped = dropped if isinstance(dropped, int) else 0
            return "ready"


def _reply_result(check, reply: dict, run: _Run, world, clock_file=None) -> CheckResult:
    """The verdict on one call's reply (``rx150lab.check.verdict``, as in the notebook), with
    the grader's words where they differ and the submission's status raised on a limit."""
    if isinstance(check, TaskCheck) and (reply.get("ok") is True or check.raises):
        if clock_file is not None:   # what the code sent last has reached the simulator
            clock_file.wait_until_handled()
        try:
            # the value is plain data already (it crossed as JSON): only the world's is not
            observation = to_plain(world.observe())
        except Exception as exc:  # noqa: BLE001 - the simulator failed: not the student
            return failure(check, f"the simulated world could not be observed ({exc})")
        return verdict(check, reply, observation)
    kind = reply.get("kind")
    if kind == "not_defined":
        return failure(check, f"{check.function} is not defined: the notebook has no function "
                              f"of that name (check its spelling, and that its cell runs).")
    if kind == "timeout":
        run.flag("timeout", f"timed out after {check.timeout_s:g} s", check.name)
    elif kind == "memory":
        run.flag("memory", f"ran out of memory ({_gib(run.limits.memory_bytes)})", check.name)
    return verdict(check, reply)


def _run_checks(box: Sandbox, run: _Run, devices: list[str], worlds: dict,
                clock_file=None) -> str:
    """'done', 'deadline' or 'restart' (the sandbox is no longer usable)."""
    lim = run.limits
    for check in list(run.pending):
        if run.left() <= 0:
            return "deadline"
        rid = secrets.token_hex(8)
        task = isinstance(check, TaskCheck)
        args = ([*worlds[check.name][1], *check.args] if task else list(check.args))
        if not box.send({"op": "call", "id": rid, "function": check.function,
                         "args": to_plain(args), "kwargs": to_plain(dict(check.kwargs)),
                         "timeout": check.timeout_s}):
            run.fail(check, f"not run: the code had {box.exit_text()} before this check.")
            run.flag("crashed", f"the code {box.exit_text()}", check.name)
            return "restart"
        until = time.monotonic() + min(check.timeout_s + lim.grace_s, run.left() + lim.grace_s)
        while True:
            reply = recv_until(box, until - time.monotonic())
            if not isinstance(reply, dict) or reply.get("id") == rid:
                break  # anything without our id is noise the notebook wrote
        if reply == "timeout":
            run.flag("timeout", f"timed out after {check.timeout_s:g} s", check.name)
            run.results[check.name] = verdict(check, {"ok": False, "kind": "timeout"})
            run.pending.remove(check)
            return "restart"
        if reply == "closed":
            how = box.exit_text()
            run.flag("crashed", f"the code {how}", check.name)
            run.fail(check, f"{describe_call(check)}: the code {how}.")
            return "restart"
        run.results[check.name] = _reply_result(check, reply, run,
                                                worlds.get(check.name, (None,))[0], clock_file)
        run.pending.remove(check)
    return "done"


def _summarise_cells(run: _Run) -> None:
    todo = [i for i, e in run.cell_errors.items() if e["kind"] == "not_implemented"]
    for i, error in sorted(run.cell_errors.items()):
        kind, text = error["kind"], error["text"]
        if kind == "timeout":
            run.flag("timeout", f"timed out after {run.limits.cell_timeout_s:g} s in "
                                f"{run.cell_name(i)}")
        elif kind == "memory":
            run.flag("memory", f"ran out of memory ({_gib(run.limits.memory_bytes)}) in "
                               f"{run.cell_name(i)}")
        elif kind == "exit":
            run.flag("graded", f"{run.cell_name(i)} {text} (ignored: the notebook went on)")
        elif kind != "not_implemented":
            run.flag("graded", f"{run.cell_name(i)} raised {text}")
    if todo:
        run.flag("graded", f"{len(todo)} code cell{'s' * (len(todo) > 1)} raised "
                           f"NotImplementedError (exercises not written yet)")


def _sandbox_ids(user: str | None) -> tuple[int | None, int | None]:
    if user is None or os.geteuid() != 0:
        return None, None
    import pwd  # POSIX only; grading as root happens on Linux

    entry = pwd.getpwnam(user)
    return entry.pw_uid, entry.pw_gid


def grade_submission(path: str | Path, name: str, suite: Suite, limits: Limits,
                     server: ForkServer, protect: list[str] = ()) -> SubmissionResult:
    """Grade one notebook file; never raises for anything the submission does."""
    t0 = time.monotonic()
    path = Path(path)
    result = SubmissionResult(name, str(path), "", 0.0, suite.max_score, "graded", "")
    try:
        data = path.read_bytes()
    except OSError as exc:
        data = None
        problem = f"the file could not be read ({exc.strerror or exc})"
    result.sha256 = hashlib.sha256(data or b"").hexdigest()
    cells = None
    if data is not None:
        try:
            cells = code_cells(data)
        except NotebookInvalid as exc:
            problem = str(exc)
    if cells is None:
        result.status, result.message = "invalid", problem
        result.results = [failure(c, f"not run: {problem}.") for c in suite.checks]
        result.execution_time = time.monotonic() - t0
        return result
    run = _Run(suite, cells, limits, t0 + limits.timeout_s)
    # (the public checks' own cells too: the grader runs those checks itself)
    run.skip |= demo_cells(cells, (*suite.demo_cells, PUBLIC_CHECK_CELL))
    scratch = tempfile.mkdtemp(prefix="rx150lab-sub-")
    worlds: dict = {}
    boxes_started = 0
    clock_file = None
    try:
        shutil.copyfile(path, os.path.join(scratch, path.name))
        uid, gid = _sandbox_ids(limits.sandbox_user)
        # the submission's time (fasttime): its sleeps take no time unless the suite needs
        # real time or a world cannot follow the submission's clock
        clock_file = ClockFile(os.path.join(scratch, CLOCK_FILE),
                               None if suite.real_time else MAX_STEP_S)
        synced = True   # every world counts the bytes it handles on the submission's clock
        for check in suite.checks:
            if isinstance(check, TaskCheck):
                world, on_clock = make_world(check, clock_file.clock())
                worlds[check.name] = (world, world.start())
                synced = synced and on_clock
        fast = synced and not suite.real_time
        if not fast:
            clock_file.max_step_s = None   # the worlds then run on the real clock, as the code
        devices = [d for _, paths in worlds.values() for d in paths]
        if uid is not None:
            for p in [scratch, os.path.join(scratch, path.name), clock_file.path, *devices]:
                os.chown(p, uid, gid)
        job = {"scratch": scratch, "memory_bytes": limits.memory_bytes,
               "cpu_s": int(limits.timeout_s) + 30, "file_bytes": limits.file_bytes,
               "uid": uid, "gid": gid, "devices": devices, "landlock": limits.landlock,
               # a fork bomb stops here (the limit counts the user's processes; root is exempt)
               "processes": 256 if uid is not None else None,
               "protect": [str(Path(p).resolve()) for p in protect],
               "clock_file": clock_file.path, "fast_time": fast}
        while run.pending:
            if boxes_started > limits.max_restarts:
                for check in list(run.pending):
                    run.fail(check, f"not run: the notebook's process ended "
                                    f"{boxes_started} times.")
                break
            box = server.sandbox(job)
            boxes_started += 1
            outcome = "died"
            try:
                outcome = _run_cells(box, run)
                if outcome == "ready":
                    outcome = _run_checks(box, run, devices, worlds,
                                          clock_file if synced else None)
                if outcome == "died":
                    how = box.exit_text()
                    for check in list(run.pending):
                        run.fail(check, f"not run: the notebook's code {how} before its "
                                        f"cells ran.")
                    run.flag("crashed", f"the notebook's code {how}")
            finally:
                if outcome != "done":
                    box.stop()
                report = box.finish()
                result.orphans_killed += int(report.get("orphans_killed") or 0)
            if outcome == "deadline":
                run.flag("timeout", f"timed out after {limits.timeout_s:g} s (the time limit "
                                    f"of one submission)")
                for check in list(run.pending):
                    run.fail(check, f"not run: the submission used up its "
                                    f"{limits.timeout_s:g} s.")
    except SandboxUnavailable as exc:
        run.flag("error", f"the grader failed: {exc}")
        for check in list(run.pending):
            run.fail(check, GRADER_FAILED)
    finally:
        for world, _ in worlds.values():
            try:
                world.close()
            except Exception:  # noqa: BLE001 - closing a simulator must not lose the row
                pass
        shutil.rmtree(scratch, ignore_errors=True)
    _summarise_cells(run)
    result.results = [run.results[c.name] for c in suite.checks]
    result.score = float(sum(r.score for r in result.results))
    result.status = run.status
    result.message = run.message()
    result.execution_time = time.monotonic() - t0
    result.landlock = run.landlock
    result.restarts = max(0, boxes_started - 1)
    result.output_dropped = run.output_dropped
    return result

"""Grading one submission: run its cells in a sandbox, call its functions, judge here.

``grade_submission`` goes through its phases, one function each:

1. **read** (``read_submission``): the file's bytes, hash and code cells, or why it cannot be
   graded;
2. **prepare** (``_Workspace``): a scratch folder, the submission's clock, the task checks'
   simulated worlds, the sandbox's job;
3. **execute** (``_execute``): the code cells run in a sandbox (a cell that raises does not stop
   the others; one that hangs past its limit, or ends the process, is skipped and the notebook
   is run again without it in a fresh sandbox);
4. **call** (``_call_checks``): each check's inputs go to the student's function by name;
5. **judge** (``_judge_reply``): the plain-data value that comes back is judged **in this
   process** with ``rx150lab.check.verdict`` (and ``library_answers`` for an answer the
   exercise asks the student to derive);
6. **assemble** (``_assemble``): a ``SubmissionResult``: a score, a status, and a message a
   student understands. The engine writes it.

Time is budgeted per phase, so no phase eats another's: the notebook's cells together get
``Limits.timeout_s`` (each at most ``cell_timeout_s``; once it is spent, each later cell gets
``LATE_CELL_S`` out of a pool of ``LATE_POOL_S``, enough to define a function, not to run an
experiment), and each check gets its own ``timeout_s``. A call that overruns its limit is
stopped in the sandbox and fails that check only; one the sandbox cannot stop (or that ends the
process) fails that check, and the remaining checks go to a fresh sandbox.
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

from ..check import CheckResult, hint_requests, to_plain
from ..check.core import describe_call, failure, verdict
from ..check.tasks import TaskCheck, make_world
from . import library_answers
from .fasttime import MAX_STEP_S, SYNC_TIMEOUT_S, ClockFile
from .limits import LATE_CELL_S, LATE_POOL_S, cell_limit
from .notebook import PUBLIC_CHECK_CELL, NotebookInvalid, demo_cells, notebook_cells
from .runner import ForkServer, Sandbox, SandboxUnavailable, recv_until
from .suite import Suite

__all__ = ["Limits", "SubmissionResult", "grade_submission", "read_submission", "STATUSES",
           "worst_case_s", "LATE_CELL_S", "LATE_POOL_S", "CELL_NUMBERING"]

#: what a row's status means (docs/instructors.md says the same)
STATUSES = {
    "graded": "every cell and check ran; the score is what the checks earned",
    "timeout": "a cell, a check or the notebook's cells together hit a time limit; the rest "
               "was graded",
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
#: how messages number cells: as a student finds them in JupyterLab
CELL_NUMBERING = ("cells are numbered from the top of the notebook, every cell (markdown too) "
                  "counted from 1")
_SEVERITY = ["graded", "timeout", "memory", "crashed", "invalid", "error"]
#: how long a fresh sandbox may take to say it started (s)
_START_S = 30.0


@dataclass(frozen=True)
class Limits:
    timeout_s: float = 300.0             # the notebook's cells together, every run of them
    cell_timeout_s: float = 60.0         # one code cell
    memory_bytes: int = 2 * 2**30        # RLIMIT_AS above the pre-loaded interpreter
    file_bytes: int = 256 * 2**20        # the largest file the code may write
    grace_s: float = 2.0                 # after a limit, before the grader kills
    max_restarts: int = 4
    sandbox_user: str | None = None      # when grading as root: run student code as this user
    landlock: bool = True


def worst_case_s(suite: Suite, limits: Limits) -> float:
    """The longest one submission can take to grade under ``limits``: the cells' budget and
    late pool, every sandbox start, and every check's own limit with its grace."""
    starts = (limits.max_restarts + 1) * (_START_S + 2 * limits.grace_s)
    checks = sum(c.timeout_s + limits.grace_s + SYNC_TIMEOUT_S for c in suite.checks)
    return limits.timeout_s + LATE_POOL_S + starts + checks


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
    #: the hints asked for, by exercise, read from the submitted code (RECORD_HINTS); None:
    #: not recorded (the default)
    hints: dict | None = None


def _gib(n: int) -> str:
    return f"{n / 2**30:g} GiB"


def _first_line(source: str) -> str:
    line = next((ln.strip() for ln in source.splitlines() if ln.strip()), "")
    return line if len(line) <= 40 else line[:37] + "..."


# --- 1. read ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Submission:
    """A submitted file as read: its hash, and its code cells with their numbers in the
    notebook (1-based, every cell counted) or the reason it cannot be graded."""

    path: Path
    sha256: str
    cells: list[str] | None
    numbers: list[int]
    problem: str = ""


def read_submission(path: str | Path) -> Submission:
    """Read and parse one submitted notebook (never raises for anything in the file)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        return Submission(path, hashlib.sha256(b"").hexdigest(), None, [],
                          f"the file could not be read ({exc.strerror or exc})")
    digest = hashlib.sha256(data).hexdigest()
    try:
        numbered = notebook_cells(data)
    except NotebookInvalid as exc:
        return Submission(path, digest, None, [], str(exc))
    return Submission(path, digest, [c for _, c in numbered], [n for n, _ in numbered])


# --- the state of one submission across sandboxes ---------------------------------------------


class _Run:
    """The state of one submission across sandbox restarts."""

    def __init__(self, suite: Suite, submission: Submission, limits: Limits):
        self.suite, self.limits = suite, limits
        self.cells = submission.cells
        self.numbers = submission.numbers
        self.pending = list(suite.checks)
        self.results: dict[str, CheckResult] = {}
        self.skip: set[int] = set()
        self.cell_errors: dict[int, dict] = {}
        self.problems: dict[str, list[str]] = {}  # what happened -> the checks it happened in
        self.status = "graded"
        self.landlock = 0
        self.output_dropped = 0
        self.cells_used = 0.0          # real time the cells have taken, every run together
        self.late_from: int | None = None    # the first cell that ran on the late pool
        self.unrun: set[int] = set()   # cells not run at all: no time was left
        self.cell_limits: dict[int, float] = {}   # the limit each cell ran with, s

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
        """The cell as a student finds it in JupyterLab (``CELL_NUMBERING``)."""
        number = self.numbers[i] if i < len(self.numbers) else i + 1
        return f"cell {number} ({self.cells[i] and _first_line(self.cells[i])!r})"

    def fail(self, check, message: str) -> None:
        self.results[check.name] = failure(check, message)
        if check in self.pending:
            self.pending.remove(check)

    def cell_budget(self) -> tuple[float, float]:
        """(what is left of the cells' own budget, what is left of the late pool), s."""
        main = self.limits.timeout_s - self.cells_used
        late = LATE_POOL_S - max(0.0, -main)
        return max(0.0, main), max(0.0, late)


# --- 2. prepare ------------------------------------------------------------------------------


def _sandbox_ids(user: str | None) -> tuple[int | None, int | None]:
    if user is None or os.geteuid() != 0:
        return None, None
    import pwd  # POSIX only; grading as root happens on Linux

    entry = pwd.getpwnam(user)
    return entry.pw_uid, entry.pw_gid


class _Workspace:
    """What one submission's sandboxes share: a scratch folder with the notebook, the
    submission's clock, the task checks' worlds, and the job the fork server starts."""

    def __init__(self, path: Path, suite: Suite, limits: Limits, protect):
        self.scratch = tempfile.mkdtemp(prefix="rx150lab-sub-")
        self.worlds: dict = {}
        self.clock_file = None
        self.synced = True   # every world counts the bytes it handles on the submission's clock
        try:
            self._prepare(path, suite, limits, protect)
        except BaseException:
            self.close()
            raise

    def _prepare(self, path: Path, suite: Suite, limits: Limits, protect) -> None:
        shutil.copyfile(path, os.path.join(self.scratch, path.name))
        uid, gid = _sandbox_ids(limits.sandbox_user)
        # the submission's time (fasttime): its sleeps take no time unless the suite needs
        # real time or a world cannot follow the submission's clock
        self.clock_file = ClockFile(os.path.join(self.scratch, CLOCK_FILE),
                                    None if suite.real_time else MAX_STEP_S)
        for check in suite.checks:
            if isinstance(check, TaskCheck):
                world, on_clock = make_world(check, self.clock_file.clock())
                self.worlds[check.name] = (world, world.start())
                self.synced = self.synced and on_clock
        fast = self.synced and not suite.real_time
        if not fast:
            self.clock_file.max_step_s = None   # the worlds then run on the real clock, as the code
        devices = [d for _, paths in self.worlds.values() for d in paths]
        if uid is not None:
            for p in [self.scratch, os.path.join(self.scratch, path.name), self.clock_file.path,
                      *devices]:
                os.chown(p, uid, gid)
        self.job = {"scratch": self.scratch, "memory_bytes": limits.memory_bytes,
                    "cpu_s": int(worst_case_s(suite, limits)) + 30,
                    "file_bytes": limits.file_bytes, "uid": uid, "gid": gid,
                    "devices": devices, "landlock": limits.landlock,
                    # a fork bomb stops here (the limit counts the user's processes; root is
                    # exempt)
                    "processes": 256 if uid is not None else None,
                    "protect": [str(Path(p).resolve()) for p in protect],
                    "clock_file": self.clock_file.path, "fast_time": fast}

    def ports(self, check) -> list[str]:
        return list(self.worlds[check.name][1]) if check.name in self.worlds else []

    def world(self, check):
        return self.worlds.get(check.name, (None,))[0]

    def close(self) -> None:
        for world, _ in self.worlds.values():
            try:
                world.close()
            except Exception:  # noqa: BLE001 - closing a simulator must not lose the row
                pass
        shutil.rmtree(self.scratch, ignore_errors=True)


# --- 3. execute ------------------------------------------------------------------------------


def _execute(box: Sandbox, run: _Run) -> str:
    """Run the cells: 'ready', or why they did not all run ('hung', 'died')."""
    lim = run.limits
    main, late = run.cell_budget()
    t0 = time.monotonic()
    if not box.send({"op": "run", "cells": run.cells, "skip": sorted(run.skip),
                     "cell_timeout": lim.cell_timeout_s, "cells_left": main, "late_left": late,
                     "late_cell": LATE_CELL_S, "libraries": library_answers.probes(run.suite)}):
        return "died"
    current, limit, started, begun = None, 0.0, t0, t0
    try:
        while True:
            if current is None:
                wait = _START_S
            else:   # this cell's own limit, counted from when it started, and the grace
                wait = limit + lim.grace_s - (time.monotonic() - started)
            message = recv_until(box, max(0.0, wait))
            if message == "timeout":
                if current is None:
                    return "died"
                run.skip.add(current)
                run.flag("timeout", f"{run.cell_name(current)} ran longer than {limit:g} s and "
                                    f"was stopped")
                return "hung"
            if message == "closed":
                if current is None:
                    return "died"
                run.skip.add(current)
                run.flag("crashed", f"{run.cell_name(current)} {box.exit_text()}; the cells "
                                    f"after it ran in a fresh process without it")
                return "hung"
            event = message.get("ev")
            i = message.get("i")
            if event == "started":
                run.landlock = int(message.get("landlock") or 0)
                begun = time.monotonic()   # the worker starts its budget's clock here too
            elif event == "cell" and isinstance(i, int) and 0 <= i < len(run.cells):
                used = time.monotonic() - begun
                limit, is_late = cell_limit(max(0.0, main - used),
                                            late - max(0.0, used - main), lim.cell_timeout_s)
                current, started = i, time.monotonic()
                run.cell_limits[i] = limit
                if is_late and run.late_from is None:
                    run.late_from = i
            elif event == "cell_done" and isinstance(i, int) and 0 <= i < len(run.cells):
                current = None
                error = message.get("error")
                if isinstance(error, dict) and error.get("kind") == "no_time":
                    run.unrun.add(i)
                elif isinstance(error, dict) and i not in run.cell_errors:
                    run.cell_errors[i] = {"kind": str(error.get("kind", "error")),
                                          "text": str(error.get("text", ""))[:400]}
            elif event == "ready":
                dropped = message.get("output_dropped")
                run.output_dropped = dropped if isinstance(dropped, int) else 0
                return "ready"
    finally:
        run.cells_used += time.monotonic() - t0


# --- 4. call ---------------------------------------------------------------------------------


def _noise(box: Sandbox, before: int) -> str:
    """What the code wrote into the reply channel during this call that was not a reply."""
    if box.noise <= before:
        return ""
    return f" (the code wrote into the grader's channel what is not a reply: {box.noise_reason})"


def _call_checks(box: Sandbox, run: _Run, ws: _Workspace) -> str:
    """Call each pending check's function: 'done' or 'restart' (the sandbox is unusable)."""
    lim = run.limits
    for check in list(run.pending):
        rid = secrets.token_hex(8)
        args = [*ws.ports(check), *check.args]
        if not box.send({"op": "call", "id": rid, "function": check.function,
                         "args": to_plain(args, binary=True),
                         "kwargs": to_plain(dict(check.kwargs), binary=True),
                         "timeout": check.timeout_s}):
            run.fail(check, f"not run: the code had {box.exit_text()} before this check.")
            run.flag("crashed", f"the code {box.exit_text()}", check.name)
            return "restart"
        noise = box.noise
        until = time.monotonic() + check.timeout_s + lim.grace_s   # this check's own time
        while True:
            reply = recv_until(box, until - time.monotonic())
            if not isinstance(reply, dict) or reply.get("id") == rid:
                break  # anything without our id is noise the notebook wrote
        if reply == "timeout":
            run.flag("timeout", f"timed out after {check.timeout_s:g} s", check.name)
            result = verdict(check, {"ok": False, "kind": "timeout"})
            run.results[check.name] = _with_noise(result, box, noise)
            run.pending.remove(check)
            return "restart"
        if reply == "closed":
            how = box.exit_text()
            run.flag("crashed", f"the code {how}", check.name)
            run.fail(check, f"{describe_call(check)}: the code {how}.{_noise(box, noise)}")
            return "restart"
        run.results[check.name] = _judge_reply(check, reply, run, ws)
        run.pending.remove(check)
    return "done"


def _with_noise(result: CheckResult, box: Sandbox, before: int) -> CheckResult:
    extra = _noise(box, before)
    if not extra or result.passed:
        return result
    return CheckResult(result.name, result.function, False, result.score, result.max_score,
                       result.message + extra, result.visibility)


# --- 5. judge --------------------------------------------------------------------------------


def _judge_reply(check, reply: dict, run: _Run, ws: _Workspace) -> CheckResult:
    """The verdict on one call's reply (``_verdict_on``); a reply of a shape nothing expected
    fails this check only, with the reason."""
    try:
        return _verdict_on(check, reply, run, ws)
    except Exception as exc:  # noqa: BLE001 - whatever the sandbox sent: this check fails
        return failure(check, f"{describe_call(check)}: the reply could not be judged "
                              f"({type(exc).__name__}: {str(exc)[:200]}).")


def _verdict_on(check, reply: dict, run: _Run, ws: _Workspace) -> CheckResult:
    """The verdict on one call's reply (``rx150lab.check.verdict``, as in the notebook), with
    the grader's words where they differ, the submission's status raised on a limit, and no
    points for an answer the exercise asks the student to derive (``library_answers``)."""
    delegated = library_answers.verdict(check, reply, run.suite)
    if delegated is not None:
        return failure(check, delegated)
    if isinstance(check, TaskCheck) and (reply.get("ok") is True or check.raises):
        if ws.synced:   # what the code sent last has reached the simulator
            ws.clock_file.wait_until_handled()
        try:
            # the value is plain data already (it crossed as JSON): only the world's is not
            observation = to_plain(ws.world(check).observe())
        except Exception as exc:  # noqa: BLE001 - the simulator failed: not the student
            return failure(check, f"the simulated world could not be observed ({exc})")
        return verdict(check, reply, observation)
    kind = reply.get("kind")
    if reply.get("ended") is True:   # the call ended its (forked) process: that check only
        run.flag("crashed", f"the code {str(reply.get('text', 'ended its process'))[:200]}",
                 check.name)
    if kind == "not_defined":
        return failure(check, f"{check.function} is not defined: the notebook has no function "
                              f"of that name (check its spelling, and that its cell runs).")
    if kind == "timeout":
        run.flag("timeout", f"timed out after {check.timeout_s:g} s", check.name)
    elif kind == "memory":
        run.flag("memory", f"ran out of memory ({_gib(run.limits.memory_bytes)})", check.name)
    return verdict(check, reply)


def _summarise_cells(run: _Run) -> None:
    todo = [i for i, e in run.cell_errors.items() if e["kind"] == "not_implemented"]
    if run.late_from is not None:
        run.flag("timeout", f"the notebook's cells used up their {run.limits.timeout_s:g} s; "
                            f"from {run.cell_name(run.late_from)} on, each cell got "
                            f"{LATE_CELL_S:g} s (enough to define a function)")
    if run.unrun:
        first = min(run.unrun)
        run.flag("timeout", f"{len(run.unrun)} cell{'s' * (len(run.unrun) > 1)} from "
                            f"{run.cell_name(first)} on did not run: no time was left")
    for i, error in sorted(run.cell_errors.items()):
        kind, text = error["kind"], error["text"]
        if kind == "timeout":
            limit = run.cell_limits.get(i, run.limits.cell_timeout_s)
            run.flag("timeout", f"timed out after {limit:g} s in {run.cell_name(i)}")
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


# --- the sandboxes: execute, then call, until every check has a result ------------------------


def _grade_in_sandboxes(run: _Run, ws: _Workspace, server: ForkServer) -> tuple[int, int]:
    """Start sandboxes until every check has a result; (sandboxes started, orphans killed)."""
    started = orphans = 0
    while run.pending:
        if started > run.limits.max_restarts:
            for check in list(run.pending):
                run.fail(check, f"not run: the notebook's process ended {started} times.")
            break
        box = server.sandbox(ws.job)
        started += 1
        outcome = "died"
        try:
            outcome = _execute(box, run)
            if outcome == "ready":
                outcome = _call_checks(box, run, ws)
            if outcome == "died":
                how = box.exit_text()
                for check in list(run.pending):
                    run.fail(check, f"not run: the notebook's code {how} before its cells "
                                    f"ran.{_noise(box, 0)}")
                run.flag("crashed", f"the notebook's code {how}")
        finally:
            if outcome != "done":
                box.stop()
            orphans += int(box.finish().get("orphans_killed") or 0)
    return started, orphans


# --- 6. assemble -----------------------------------------------------------------------------


def _invalid(submission: Submission, name: str, suite: Suite, t0: float) -> SubmissionResult:
    return SubmissionResult(name, str(submission.path), submission.sha256, 0.0, suite.max_score,
                            "invalid", submission.problem,
                            [failure(c, f"not run: {submission.problem}.") for c in suite.checks],
                            time.monotonic() - t0)


def _assemble(run: _Run, submission: Submission, name: str, t0: float, started: int,
              orphans: int) -> SubmissionResult:
    _summarise_cells(run)
    results = [run.results[c.name] for c in run.suite.checks]
    # from the code as submitted, never from what the student's kernel kept or printed
    hints = hint_requests(submission.cells or [], run.suite.lab) if run.suite.record_hints \
        else None
    return SubmissionResult(
        name, str(submission.path), submission.sha256,
        float(sum(r.score for r in results)), run.suite.max_score, run.status, run.message(),
        results, time.monotonic() - t0, run.landlock, orphans, max(0, started - 1),
        run.output_dropped, hints)


def grade_submission(path: str | Path, name: str, suite: Suite, limits: Limits,
                     server: ForkServer, protect: list[str] = ()) -> SubmissionResult:
    """Grade one notebook file; never raises for anything the submission does."""
    t0 = time.monotonic()
    submission = read_submission(path)
    if submission.cells is None:
        return _invalid(submission, name, suite, t0)
    run = _Run(suite, submission, limits)
    # (the public checks' own cells too: the grader runs those checks itself)
    run.skip |= demo_cells(submission.cells, (*suite.demo_cells, PUBLIC_CHECK_CELL))
    started = orphans = 0
    ws = None
    try:
        ws = _Workspace(submission.path, suite, limits, protect)
        started, orphans = _grade_in_sandboxes(run, ws, server)
    except SandboxUnavailable as exc:
        run.flag("error", f"the grader failed: {exc}")
        for check in list(run.pending):
            run.fail(check, GRADER_FAILED)
    finally:
        if ws is not None:
            ws.close()
    return _assemble(run, submission, name, t0, started, orphans)

"""A class graded in one call: submissions in parallel, files as they finish, a summary.

``grade_batch(lab, submissions, out)`` loads the suite, starts one fork server, grades
``jobs`` submissions at a time (each in its own sandbox), writes each submission's
``results.json`` and ``feedback.md`` the moment it is graded and rewrites ``grades.csv`` after
each, so an interrupted run keeps everything finished; ``resume=True`` skips submissions whose
results match the file's content hash and the suite.
"""

from __future__ import annotations

import hashlib
import os
import queue
import statistics
import sys
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from .grade import Limits, SubmissionResult
from .lanes import Lane, error_result, grade_guarded, lane_cpus
from .preflight import canary_problem, output_problem, sandbox_user_problem
from .results import read_previous, safe_name, write_grades, write_submission
from .runner import ForkServer, SandboxUnavailable
from .suite import Suite, load_suite

__all__ = ["grade_batch", "collect_submissions", "Batch", "Progress", "summary_text"]


@dataclass
class Batch:
    suite: Suite
    results: list[SubmissionResult] = field(default_factory=list)
    resumed: int = 0
    wall_s: float = 0.0
    startup_s: float = 0.0
    landlock: int = 0

    @property
    def all_graded(self) -> bool:
        return all(r.status != "error" for r in self.results)


def collect_submissions(paths: list[str | Path]) -> list[tuple[str, Path]]:
    """(name, file) for each notebook given or found in a given folder; names unique.

    A folder contributes every ``*.ipynb`` beneath it (checkpoints skipped), named by its path
    inside the folder (``alice/lab01.ipynb`` -> ``alice_lab01``). ``ValueError`` for a path that
    does not exist or a folder with no notebook.
    """
    found: list[tuple[str, Path]] = []
    for given in map(Path, paths):
        if given.is_dir():
            notebooks = sorted(p for p in given.rglob("*.ipynb")
                               if ".ipynb_checkpoints" not in p.parts and p.is_file())
            if not notebooks:
                raise ValueError(f"{given} holds no .ipynb notebooks")
            for p in notebooks:
                found.append((safe_name(str(p.relative_to(given).with_suffix(""))), p))
        elif given.exists():
            found.append((safe_name(given.stem), given))
        else:
            raise ValueError(f"{given}: no such file or folder")
    seen: Counter = Counter()
    unique = []
    for name, p in found:
        seen[name] += 1
        unique.append((name if seen[name] == 1 else f"{name}-{seen[name]}", p))
    return unique


class Progress:
    """A progress bar on a terminal; one plain line per submission otherwise."""

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total, self.done = total, 0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.monotonic()
        self._lock = threading.Lock()

    def update(self, result: SubmissionResult, resumed: bool = False) -> None:
        with self._lock:
            self.done += 1
            if not self.enabled:
                return
            score = f"{result.score:g}/{result.max_score:g}"
            if self.tty:
                width = 30
                filled = int(width * self.done / max(self.total, 1))
                elapsed = time.monotonic() - self.t0
                eta = elapsed / self.done * (self.total - self.done)
                self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] "
                                  f"{self.done}/{self.total}  eta {eta:4.0f} s  "
                                  f"{result.name[:24]:24s} {score:>9s} ")
                if self.done == self.total:
                    self.stream.write("\n")
            else:
                note = " (resumed)" if resumed else f" ({result.execution_time:.1f} s)"
                self.stream.write(f"[{self.done}/{self.total}] {result.name}: {score} "
                                  f"{result.status}{note}\n")
            self.stream.flush()


def summary_text(batch: Batch) -> str:
    """Score histogram, statuses, and the checks most often failed."""
    results = batch.results
    if not results:
        return "no submissions"
    max_score = batch.suite.max_score or 1.0
    bins = ["0-19%", "20-39%", "40-59%", "60-79%", "80-99%", "100%"]
    counts = Counter()
    for r in results:
        frac = r.score / max_score
        counts[bins[5] if frac >= 1 - 1e-9 else bins[min(4, int(frac * 5))]] += 1
    width = max(counts.values())
    lines = [f"graded {len(results)} submissions of lab {batch.suite.lab} in "
             f"{batch.wall_s:.1f} s" + (f" ({batch.resumed} resumed)" if batch.resumed else "")]
    times = [r.execution_time for r in results if r.execution_time > 0]
    if times:
        lines[-1] += f"; median {statistics.median(times):.2f} s per submission"
    lines.append("scores:")
    for b in bins:
        bar = "#" * round(30 * counts[b] / width) if counts[b] else ""
        lines.append(f"  {b:>7s} {counts[b]:4d} {bar}")
    statuses = Counter(r.status for r in results)
    lines.append("status: " + ", ".join(f"{s} {n}" for s, n in statuses.most_common()))
    failed = Counter(t.name for r in results for t in r.results if not t.passed)
    if failed:
        lines.append("checks most often failed:")
        for name, n in failed.most_common(5):
            lines.append(f"  {name}: {n} of {len(results)}")
    return "\n".join(lines)


def _warn_landlock(batch: Batch, limits: Limits, stream, progress: bool) -> None:
    if not batch.landlock and limits.landlock and progress:
        stream.write("warning: this kernel has no Landlock, so student code can read and "
                     "write the files you can; grade untrusted code on Gradescope or in a "
                     "container\n")


def _run_pool(pending, grade, jobs: int, batch: Batch, out: Path, lock, bar) -> None:
    """``grade(name, path)`` for each pending submission, ``jobs`` at a time; each result is
    written the moment it comes."""
    pool = ThreadPoolExecutor(max_workers=max(1, jobs))
    try:
        futures = [pool.submit(grade, name, path) for name, path in pending]
        for future in as_completed(futures):
            result = future.result()
            write_submission(out, result, batch.suite.lab, batch.suite.fingerprint)
            with lock:
                batch.results.append(result)
                write_grades(out, batch.results)
            bar.update(result)
    except BaseException:  # Ctrl-C: stop now; what is written stays (--resume)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _grade_in_lanes(pending, suite: Suite, checks_dir, limits: Limits, protect: list[str],
                    jobs: int, batch: Batch, out: Path, lock, bar, stream, progress) -> None:
    """``jobs`` grader processes (``lanes``), each pinned to a CPU while there are enough."""
    cpus = lane_cpus(min(jobs, len(pending)))
    lanes = [Lane(suite, checks_dir, limits, protect, cpu) for cpu in cpus]
    free: queue.Queue = queue.Queue()
    try:
        for lane in lanes:
            lane.wait_ready()
            free.put(lane)
        batch.startup_s = max(lane.startup_s for lane in lanes)
        batch.landlock = min(lane.landlock for lane in lanes)
        _warn_landlock(batch, limits, stream, progress)
        _canary(lanes[0].grade)

        def grade(name, path):
            lane = free.get()   # a Lane, or the CPU of one that died
            cpu = lane.cpu if isinstance(lane, Lane) else lane
            try:
                if not isinstance(lane, Lane):   # a fresh lane in its place
                    lane = Lane(suite, checks_dir, limits, protect, cpu)
                    lanes.append(lane)
                    lane.wait_ready()
                return lane.grade(name, path)
            except SandboxUnavailable as exc:
                return error_result(suite, name, path, str(exc))
            finally:
                free.put(lane if isinstance(lane, Lane) and lane.alive else cpu)

        _run_pool(pending, grade, len(lanes), batch, out, lock, bar)
    finally:
        for lane in lanes:
            lane.close()


def _preflight(limits: Limits, out: Path) -> None:
    """Every option usable before the first submission (``preflight``), or ``ValueError`` with
    the fix: never a class of zeros."""
    problem = output_problem(out)
    if problem is None and limits.sandbox_user:
        if os.geteuid() != 0:
            problem = (f"--sandbox-user {limits.sandbox_user} needs the grader to run as root "
                       f"(it is running as uid {os.geteuid()}, and student code runs as that "
                       f"user); run it as root, or leave the option out")
        else:
            problem = sandbox_user_problem(limits.sandbox_user)
    if problem is not None:
        raise ValueError(problem)


def _canary(grade) -> None:
    """A notebook of one cell, graded with this run's limits before the first submission
    (``preflight.canary_problem``); ``ValueError`` when it does not run."""
    problem = canary_problem(grade)
    if problem is not None:
        raise ValueError(problem)


def grade_batch(lab: str | int, submissions: list[str | Path], out: str | Path, *,
                jobs: int = 1, resume: bool = False, checks_dir: str | Path | None = None,
                limits: Limits | None = None, progress: bool = True, stream=None) -> Batch:
    """Grade every submission into ``out`` (see the module docstring)."""
    stream = stream or sys.stderr
    limits = limits or Limits()
    suite = load_suite(lab, checks_dir)
    todo = collect_submissions(submissions)
    out = Path(out)
    _preflight(limits, out)
    batch = Batch(suite)
    t0 = time.monotonic()
    bar = Progress(len(todo), stream, progress)
    pending = []
    for name, path in todo:
        previous = None
        if resume:
            try:
                digest = hashlib.sha256(path.read_bytes()).hexdigest()
            except OSError:
                digest = ""
            previous = read_previous(out, name, digest, suite.fingerprint)
        if previous is not None:
            batch.results.append(previous)
            batch.resumed += 1
            bar.update(previous, resumed=True)
        else:
            pending.append((name, path))
    protect = [str(out.resolve())] + [str(p.resolve().parent) for _, p in todo]
    if suite.source:
        protect.append(str(Path(suite.source).resolve().parent.parent))
    lock = threading.Lock()
    try:
        if pending and jobs > 1:
            _grade_in_lanes(pending, suite, checks_dir, limits, protect, jobs, batch, out, lock,
                            bar, stream, progress)
        elif pending:
            with ForkServer() as server:
                batch.startup_s = server.startup_s
                batch.landlock = server.landlock
                _warn_landlock(batch, limits, stream, progress)
                _canary(lambda name, path: grade_guarded(path, name, suite, limits, server,
                                                         protect))
                _run_pool(pending, lambda name, path: grade_guarded(
                    path, name, suite, limits, server, protect), 1, batch, out, lock, bar)
    finally:
        write_grades(out, batch.results)
        batch.wall_s = time.monotonic() - t0
    return batch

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

from . import containment
from .grade import Limits, SubmissionResult
from .gradebook import StudentRow, write_grades, write_lms_gradebooks
from .lanes import Lane, error_result, grade_guarded, lane_cpus
from .lms import Identity, Roster, identify, parse_gradescope_metadata
from .preflight import canary_problem, output_problem, sandbox_user_problem
from .results import read_previous, safe_name, write_submission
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
    containment: str = ""
    rows: list[StudentRow] = field(default_factory=list)   # one per student (gradebook)
    absent: list[Identity] = field(default_factory=list)   # on the roster, no submission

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


def identify_submissions(paths: list[str | Path], todo: list[tuple[str, Path]],
                         lms: str = "auto", roster: Roster | None = None
                         ) -> dict[str, Identity]:
    """{submission name: its student} from each file's path inside the folder it was found in
    (``lms.identify``; a Gradescope export's ``submission_metadata.yml`` is read there), matched
    to ``roster`` when given."""
    roots = [Path(p) for p in paths if Path(p).is_dir()]
    gradescope: dict[str, Identity] = {}
    for root in roots:
        for meta in sorted(root.glob("**/submission_metadata.yml"))[:1]:
            try:
                gradescope.update(parse_gradescope_metadata(meta.read_text(encoding="utf-8")))
            except (OSError, UnicodeDecodeError):
                pass
    found = {}
    for name, path in todo:
        root = next((r for r in roots if path.is_relative_to(r)), None)
        who = identify(path.relative_to(root) if root else Path(path.name), lms, gradescope)
        found[name] = roster.match(who) if roster is not None else who
    return found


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
    lines += _student_lines(batch)
    return "\n".join(lines)


def _student_lines(batch: Batch) -> list[str]:
    lines = []
    doubles = [row for row in batch.rows if row.others]
    if doubles:
        lines.append(f"students with more than one notebook: {len(doubles)} (one row each: "
                     f"the latest when the names say when, else the best; see grades.csv)")
        for row in doubles[:10]:
            lines.append(f"  {row.identity.student}: {row.duplicates}")
    strangers = [row for row in batch.rows if row.identity.on_roster is False]
    if strangers:
        lines.append(f"not on the roster: {len(strangers)}: "
                     + ", ".join(row.kept.name for row in strangers[:10]))
    if batch.absent:
        lines.append(f"on the roster without a submission: {len(batch.absent)}: "
                     + ", ".join(p.name or p.student for p in batch.absent[:10]))
    return lines


def _announce(batch: Batch, limits: Limits, stream, progress: bool) -> None:
    if not progress:
        return
    if batch.containment:
        stream.write(batch.containment + "\n")
    if not batch.landlock and limits.landlock:
        stream.write("warning: this kernel has no Landlock, so student code can read and "
                     "write the files you can; grade untrusted code on Gradescope or in a "
                     "container\n")


def _write_tables(out: Path, batch: Batch, identities: dict[str, Identity]) -> None:
    """grades.csv (one row per student) and the Canvas and Moodle gradebooks."""
    batch.rows = write_grades(out, batch.results, identities)
    write_lms_gradebooks(out, batch.rows, batch.suite.lab, batch.suite.max_score)


def _run_pool(pending, grade, jobs: int, batch: Batch, out: Path, lock, bar,
              identities: dict[str, Identity]) -> None:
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
                _write_tables(out, batch, identities)
            bar.update(result)
    except BaseException:  # Ctrl-C: stop now; what is written stays (--resume)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _grade_in_lanes(pending, suite: Suite, checks_dir, limits: Limits, protect: list[str],
                    jobs: int, batch: Batch, out: Path, lock, bar, stream, progress,
                    identities) -> None:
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
        batch.containment = lanes[0].containment
        _announce(batch, limits, stream, progress)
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

        _run_pool(pending, grade, len(lanes), batch, out, lock, bar, identities)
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
                limits: Limits | None = None, progress: bool = True, stream=None,
                roster: str | Path | Roster | None = None, lms: str = "auto") -> Batch:
    """Grade every submission into ``out`` (see the module docstring); ``roster`` (a CSV or a
    ``Roster``) and ``lms`` (the download's naming, ``lms.LMS_NAMES``) say who is who.
    ``containment.RootRefused`` when grading as root where nothing bounds a fork bomb."""
    stream = stream or sys.stderr
    limits = limits or Limits()
    suite = load_suite(lab, checks_dir)
    todo = collect_submissions(submissions)
    if roster is not None and not isinstance(roster, Roster):
        roster = Roster.load(roster)
    identities = identify_submissions(submissions, todo, lms, roster)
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
    if roster is not None:
        batch.absent = roster.missing({who.student for who in identities.values()})
    if pending:
        containment.root_refusal(limits.sandbox_user)
    try:
        if pending and jobs > 1:
            _grade_in_lanes(pending, suite, checks_dir, limits, protect, jobs, batch, out, lock,
                            bar, stream, progress, identities)
        elif pending:
            with ForkServer() as server:
                batch.startup_s = server.startup_s
                batch.landlock = server.landlock
                batch.containment = containment.of_server(server, limits)
                _announce(batch, limits, stream, progress)
                _canary(lambda name, path: grade_guarded(path, name, suite, limits, server,
                                                         protect))
                _run_pool(pending, lambda name, path: grade_guarded(
                    path, name, suite, limits, server, protect), 1, batch, out, lock, bar,
                    identities)
    finally:
        _write_tables(out, batch, identities)
        batch.wall_s = time.monotonic() - t0
    return batch

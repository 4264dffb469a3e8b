"""``rx150lab grade``: grade a class's notebooks, or build a Gradescope autograder.

    rx150lab grade --lab 01 --out grades/ submissions/ [--jobs 2] [--resume] [--checks DIR]
                   [--timeout S] [--cell-timeout S] [--memory GiB] [--roster CSV] [--lms NAME]
                   [--gradescope-zip out.zip]

Writes ``grades/grades.csv``, ``grades/<submission>/results.json`` (Gradescope's format) and
``feedback.md``; exits 0 when every submission was graded, whatever the scores; 1 when the
grader itself failed on some; 2 for a usage error. ``python -m rx150lab.grading`` runs the same.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

from .lms import LMS_NAMES

__all__ = ["configure", "run", "main"]

PROG = "rx150lab grade"



class UsageError(ValueError):
    """A command line that cannot work (exit 2)."""


def _positive(kind: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{kind} must be a positive number, got {text!r}")
        return value
    return parse


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--jobs takes a whole number, got {text!r}") from None
    if not 1 <= value <= 256:
        raise argparse.ArgumentTypeError(f"--jobs must be between 1 and 256, got {value}")
    return value


def configure(parser: argparse.ArgumentParser) -> None:
    """Add ``rx150lab grade``'s arguments to ``parser``."""
    parser.set_defaults(_parser=parser)  # run() reports usage errors as argparse does
    parser.add_argument("submissions", nargs="*", metavar="SUBMISSION",
                        help="a submitted notebook, or a folder of them (searched recursively)")
    parser.add_argument("--lab", required=True, help="the lab number, e.g. 01")
    parser.add_argument("--out", metavar="DIR",
                        help="where grades.csv and one folder per submission are written")
    parser.add_argument("--jobs", type=_jobs, default=1, metavar="N",
                        help="submissions graded at once (default 1; one per core is right)")
    parser.add_argument("--resume", action="store_true",
                        help="skip submissions whose results in DIR match the file and suite")
    parser.add_argument("--checks", metavar="DIR",
                        help="the folder holding labNN/checks.py (hidden checks; default: the "
                             "source tree's grading/)")
    parser.add_argument("--timeout", type=_positive("--timeout"), default=300.0, metavar="S",
                        help="wall-time limit of one submission, s (default 300)")
    parser.add_argument("--cell-timeout", type=_positive("--cell-timeout"), default=60.0,
                        metavar="S", help="wall-time limit of one code cell, s (default 60)")
    parser.add_argument("--memory", type=_positive("--memory"), default=2.0, metavar="GiB",
                        help="memory limit of one submission, GiB (default 2)")
    parser.add_argument("--sandbox-user", metavar="USER",
                        help="when grading as root: run student code as USER (default: root "
                             "with every capability dropped)")
    parser.add_argument("--roster", metavar="CSV",
                        help="the class list (columns: a student ID, and optionally name and "
                             "email): grades.csv and the Canvas/Moodle gradebooks name each "
                             "student by it")
    parser.add_argument("--lms", choices=LMS_NAMES, default="auto",
                        help="how the submissions' files are named: a Canvas, Moodle, "
                             "Blackboard or Gradescope download, or a folder per student "
                             "(default: auto)")
    parser.add_argument("--gradescope-zip", metavar="ZIP",
                        help="also write a Gradescope autograder for this lab to ZIP")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")


def _usage(args) -> None:
    if not args.submissions and not args.gradescope_zip:
        raise UsageError("give the submissions to grade (notebooks or folders), or "
                         "--gradescope-zip ZIP")
    if args.submissions and not args.out:
        raise UsageError("--out DIR is needed: where grades.csv and the results go")
    if getattr(args, "roster", None) and not os.path.isfile(args.roster):
        raise ValueError(f"--roster {args.roster}: no such file")
    if args.checks and not os.path.isdir(args.checks):
        raise ValueError(f"--checks {args.checks}: no such folder")
    if args.sandbox_user:
        try:
            import pwd
        except ImportError:  # Windows: grading refuses there anyway, see platforms.refusal
            raise ValueError("--sandbox-user needs Linux, where the grader runs") from None
        try:
            pwd.getpwnam(args.sandbox_user)
        except KeyError:
            raise ValueError(f"--sandbox-user {args.sandbox_user}: no such user") from None
    if args.out and os.path.exists(args.out) and not os.path.isdir(args.out):
        raise ValueError(f"--out {args.out} is a file; give a folder")


def run(args: argparse.Namespace) -> int:
    """Run ``rx150lab grade``; returns the exit status (0 graded, 1 nothing or not all graded)."""
    from .engine import collect_submissions, grade_batch, summary_text
    from .grade import Limits
    from .suite import load_suite

    try:
        _usage(args)
        if args.submissions:
            collect_submissions(args.submissions)  # a missing path is a usage error
        suite = load_suite(args.lab, args.checks)
    except UsageError as exc:  # a command line that cannot work: usage and exit 2, as argparse
        parser = getattr(args, "_parser", None)
        if parser is not None:
            print(parser.format_usage(), end="", file=sys.stderr)
        print(f"{parser.prog if parser else PROG}: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # one line, as every rx150lab command reports a failure
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.gradescope_zip:
        from .gradescope import build_zip

        try:
            build_zip(args.gradescope_zip, suite, checks_dir=args.checks,
                      timeout_s=args.timeout, memory_gib=args.memory)
        except (OSError, ValueError) as exc:
            print(f"error: could not write {args.gradescope_zip}: {exc}", file=sys.stderr)
            return 1
        if not args.quiet:
            print(f"wrote {args.gradescope_zip} (Gradescope autograder for lab {suite.lab})")
    if not args.submissions:
        return 0
    from .platforms import refusal

    refused = refusal()
    if refused:  # no sandbox for untrusted code on this OS: nothing is run
        print(f"error: not grading on this computer: {refused}", file=sys.stderr)
        return 1
    limits = Limits(timeout_s=args.timeout, cell_timeout_s=args.cell_timeout,
                    memory_bytes=int(args.memory * 2**30), sandbox_user=args.sandbox_user)
    try:
        batch = grade_batch(args.lab, args.submissions, args.out, jobs=args.jobs,
                            resume=args.resume, checks_dir=args.checks, limits=limits,
                            progress=not args.quiet, roster=args.roster, lms=args.lms)
    except KeyboardInterrupt:
        print(f"error: interrupted; what was graded is in {args.out} (run again with "
              f"--resume to continue)", file=sys.stderr)
        return 130
    except (OSError, ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(summary_text(batch))
        print(f"wrote {os.path.join(args.out, 'grades.csv')} (one row per student), "
              f"gradebook-canvas.csv and gradebook-moodle.csv")
    if not batch.all_graded:
        failed = [r.name for r in batch.results if r.status == "error"]
        print(f"error: the grader failed on {len(failed)} submission(s): "
              f"{', '.join(failed[:5])}; run again with --resume", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    from ..platform_support import console_safe

    console_safe()  # check names such as 'q = π/2' in a console that cannot show them
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    configure(parser)
    args = parser.parse_args(argv)
    return run(args)

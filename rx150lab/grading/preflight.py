"""Before the first submission: is every option of this run usable?

A run whose sandbox user cannot start Python would grade a whole class 0 (every notebook
"crashed") and exit 0. So ``grade_batch`` (``rx150lab grade``) and the Gradescope autograder
ask first, and refuse with the fix:

- ``sandbox_user_problem(user)``: can ``user`` read and run this interpreter, its standard
  library, its site-packages and rx150lab? Every folder on the way must let the user in
  (``x``), every folder itself be readable, the interpreter executable, judged from the modes,
  owners and the user's groups (``path_problem``); then, as the proof, the interpreter is
  started as that user and imports what a sandbox imports;
- ``output_problem(out)``: can the grader write its results there?
- ``canary_problem(grade)``: does a notebook of one cell run, with every limit of this run
  (``--memory``, ``--sandbox-user``, the cell time)? It is graded like a submission before the
  first one: a memory limit below what Python needs would otherwise make every row "memory".

>>> path_problem("/", 0, [0]) is None
True
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["sandbox_user_problem", "path_problem", "output_problem", "interpreter_paths",
           "canary_problem", "CANARY_CELL"]

#: the canary notebook's only cell
CANARY_CELL = "canary = 1"

#: what a sandbox imports first; the proof run imports the same
_PROOF = ("import numpy, IPython.core.interactiveshell, rx150lab.grading.sandbox, "
          "rx150lab.check.plain")


def interpreter_paths() -> list[str]:
    """The interpreter and the folders it reads code from (``readable.python_paths``)."""
    from .readable import python_paths

    return [os.path.realpath(sys.executable), *python_paths()]


def _allows(info: os.stat_result, uid: int, groups: list[int], want: int) -> bool:
    """Whether ``uid`` (in ``groups``) has the ``want`` bits (4 read, 1 execute) on the file."""
    if uid == 0:
        return True
    if info.st_uid == uid:
        bits = (info.st_mode >> 6) & 7
    elif info.st_gid in groups:
        bits = (info.st_mode >> 3) & 7
    else:
        bits = info.st_mode & 7
    return bits & want == want


def path_problem(path: str, uid: int, groups: list[int]) -> str | None:
    """Why ``uid`` cannot read ``path`` (a folder: list and enter it; a file: read it, and run
    it when it is executable for its owner), naming the first folder on the way that stops it;
    None when it can."""
    p = Path(os.path.realpath(path))
    for parent in reversed(p.parents):
        try:
            info = parent.stat()
        except OSError:
            return f"{parent} cannot be inspected"
        if not _allows(info, uid, groups, 1):
            return f"{parent} is closed to it (mode {stat.filemode(info.st_mode)}, owner uid " \
                   f"{info.st_uid})"
    try:
        info = p.stat()
    except OSError:
        return None   # a folder on sys.path that does not exist: nothing to read there
    want = 5 if stat.S_ISDIR(info.st_mode) or info.st_mode & stat.S_IXUSR else 4
    if not _allows(info, uid, groups, want):
        return f"{p} is not readable by it (mode {stat.filemode(info.st_mode)})"
    return None


def sandbox_user_problem(user: str, paths: list[str] | None = None,
                         prove: bool = True) -> str | None:
    """Why student code cannot run as ``user`` here, with the fix; None when it can. ``paths``:
    what to check (default ``interpreter_paths()``); ``prove``: also start the interpreter as
    that user (only possible as root)."""
    import grp
    import pwd

    try:
        entry = pwd.getpwnam(user)
    except KeyError:
        return f"--sandbox-user {user}: no such user (add it: useradd --no-create-home {user})"
    groups = os.getgrouplist(entry.pw_name, entry.pw_gid)
    for path in paths if paths is not None else interpreter_paths():
        why = path_problem(path, entry.pw_uid, groups)
        if why is not None:
            return (f"python at {os.path.realpath(sys.executable)} is not usable by user "
                    f"{user!r}: {why}. Install Python where that user can read it (e.g. "
                    f"/usr/local, or a venv under /opt), or open the folder to it "
                    f"(chmod o+rx each folder on the way, e.g. chmod o+rx {_first_closed(why)})")
    if prove and paths is None and os.geteuid() == 0:
        try:
            group = grp.getgrgid(entry.pw_gid).gr_name
        except KeyError:
            group = entry.pw_gid
        try:
            out = subprocess.run([sys.executable, "-s", "-c", _PROOF], user=entry.pw_uid,
                                 group=group, extra_groups=[], cwd="/",
                                 env={"PATH": "/usr/bin:/bin", "HOME": "/",
                                      "MPLBACKEND": "Agg", "MPLCONFIGDIR": tempfile.gettempdir(),
                                      "PYTHONDONTWRITEBYTECODE": "1"},
                                 capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.SubprocessError) as exc:
            return f"python could not be started as user {user!r} ({exc})"
        if out.returncode != 0:
            last = (out.stderr.strip().splitlines() or ["no message"])[-1][:300]
            return (f"python at {sys.executable} could not import what a sandbox needs as user "
                    f"{user!r} ({last}); make the interpreter, its site-packages and rx150lab "
                    f"readable by that user")
    return None


def _first_closed(why: str) -> str:
    return why.split(" is ", 1)[0]


def output_problem(out: str | Path) -> str | None:
    """Why the results cannot be written to ``out`` (created if missing); None when they can."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".rx150lab-probe-"):
            pass
    except OSError as exc:
        return f"--out {out}: results cannot be written there ({exc.strerror or exc})"
    return None


def canary_problem(grade) -> str | None:
    """Grade a notebook of one cell (``CANARY_CELL``) with ``grade(name, path)`` (the run's own
    grading, with its limits); why it did not run, or None when it did (its checks fail as "not
    defined", and that is all)."""
    import json

    with tempfile.TemporaryDirectory(prefix="rx150lab-canary-") as tmp:
        os.chmod(tmp, 0o755)
        path = Path(tmp) / "canary.ipynb"
        path.write_text(json.dumps({"nbformat": 4, "nbformat_minor": 5, "metadata": {},
                                    "cells": [{"cell_type": "code", "id": "canary",
                                               "metadata": {}, "outputs": [],
                                               "execution_count": None,
                                               "source": CANARY_CELL}]}))
        os.chmod(path, 0o644)
        result = grade("canary", path)
    if result.status in ("graded",) and "canary" not in result.message:
        return None
    return (f"a notebook of one cell ({CANARY_CELL!r}) does not run with these options "
            f"({result.status}: {result.message or 'no message'}); check --memory, "
            f"--sandbox-user and --cell-timeout before grading a class")

"""``rx150lab lab [NN]``: the student's own copy of the lab notebooks, opened in JupyterLab.

The course's notebooks (``labs/`` of the checkout, or of the installed package) are copied into a
writable folder of the student's (``~/rx150lab-labs`` by default), so updating the course
(``git pull``) never clashes with the student's work: a notebook the student has not got yet is
copied; one the student has not changed since it was copied is updated to the course's current
version; one the student has changed is **never** overwritten (the command says so and where
the course's version is). Then JupyterLab opens there, on the simulator unless ``--port`` names
a real arm: the notebooks read the port from the environment variable ``RX150LAB_PORT``.

>>> import tempfile
>>> course, mine = Path(tempfile.mkdtemp()), Path(tempfile.mkdtemp()) / "labs"
>>> _ = (course / "01_forward_kinematics.ipynb").write_text("{}")
>>> for line in sync_labs(course, mine):
...     print(line.replace(str(mine), "DIR"))
copied  DIR/01_forward_kinematics.ipynb
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["PORT_ENV", "DEFAULT_DIR", "course_labs", "sync_labs", "configure", "run", "main"]

#: the port the notebooks use (``PORT = os.environ.get("RX150LAB_PORT", "sim")``)
PORT_ENV = "RX150LAB_PORT"
DEFAULT_DIR = Path.home() / "rx150lab-labs"
#: what was copied, and the copy's hash, so an unchanged copy can be updated safely
MANIFEST = ".rx150lab-copied.json"


def course_labs() -> Path | None:
    """The course's lab notebooks: the checkout's ``labs/`` next to this package, else the
    copy installed with it (``<prefix>/share/rx150lab/labs``); None if neither exists."""
    for candidate in (Path(__file__).resolve().parents[1] / "labs",
                      Path(sys.prefix) / "share" / "rx150lab" / "labs"):
        if any(candidate.glob("[0-9][0-9]_*.ipynb")):
            return candidate
    return None


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _manifest(folder: Path) -> dict[str, str]:
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}   # none yet, or damaged: then no copy counts as unchanged (nothing updated)


def sync_labs(source: Path, folder: Path) -> list[str]:
    """Bring ``folder`` up to date with the course's notebooks in ``source``; one line per
    notebook saying what happened. Never overwrites a notebook the student changed."""
    folder.mkdir(parents=True, exist_ok=True)
    copied = _manifest(folder)
    report = []
    for src in sorted(source.glob("[0-9][0-9]_*.ipynb")):
        dst = folder / src.name
        new = _digest(src)
        if not dst.exists():
            shutil.copyfile(src, dst)
            report.append(f"copied  {dst}")
        else:
            have = _digest(dst)
            if have == new:
                report.append(f"up to date  {dst}")
            elif copied.get(src.name) == have:     # still exactly what we copied: safe
                shutil.copyfile(src, dst)
                report.append(f"updated {dst} (you had not changed it)")
            else:
                report.append(f"kept your {dst} (you changed it); the course's current version "
                              f"is {src}: rename yours and run this again to get it")
                continue
        copied[src.name] = new
    (folder / MANIFEST).write_text(json.dumps(copied, indent=1, sort_keys=True) + "\n",
                                  encoding="utf-8")
    return report


def configure(parser: argparse.ArgumentParser) -> None:
    """The ``lab`` command's arguments."""
    parser.add_argument("lab", nargs="?", metavar="NN",
                        help="open this lab's notebook (e.g. 01); default: the folder")
    parser.add_argument("--dir", type=Path, default=DEFAULT_DIR,
                        help=f"your labs folder (default: {DEFAULT_DIR})")
    parser.add_argument("--port", default=None,
                        help="the arm the notebooks use: sim (default) or a serial port such "
                             "as /dev/ttyUSB0 or COM5")
    parser.add_argument("--no-browser", action="store_true",
                        help="start JupyterLab without opening a browser (it prints the URL)")
    parser.add_argument("--copy-only", action="store_true",
                        help="copy the notebooks, do not start JupyterLab")


def run(args: argparse.Namespace) -> int:
    """``rx150lab lab``: the exit status (JupyterLab's, or 1 when it cannot start)."""
    source = course_labs()
    if source is None:
        print("error: this rx150lab has no lab notebooks next to it (no labs/ folder). "
              "Install it from a clone of the course repository (pip install -e .).",
              file=sys.stderr)
        return 1
    folder = args.dir.expanduser()
    try:
        for line in sync_labs(source, folder):
            print(line)
    except OSError as exc:
        print(f"error: cannot write to {folder} ({exc.strerror or exc}); pass another "
              f"folder with --dir.", file=sys.stderr)
        return 1
    target = None
    if args.lab:
        number = f"{int(args.lab):02d}" if str(args.lab).isdigit() else str(args.lab)
        matches = sorted(folder.glob(f"{number}_*.ipynb"))
        if not matches:
            have = ", ".join(p.name for p in sorted(folder.glob("[0-9][0-9]_*.ipynb")))
            print(f"error: there is no lab {args.lab}; the labs are: {have}",
                  file=sys.stderr)
            return 1
        target = matches[0].name
    port = args.port or os.environ.get(PORT_ENV) or "sim"
    if args.copy_only:
        print(f"your labs are in {folder} (the notebooks will use port {port})")
        return 0
    try:
        import jupyterlab  # noqa: F401  (only to say clearly when it is missing)
    except ImportError:
        print("error: JupyterLab is not installed: pip install jupyterlab (or open the "
              f"notebooks in {folder} with your own editor).", file=sys.stderr)
        return 1
    command = [sys.executable, "-m", "jupyterlab", f"--ServerApp.root_dir={folder}"]
    if args.no_browser:
        command.append("--no-browser")
    if hasattr(os, "geteuid") and os.geteuid() == 0:   # a container; JupyterLab refuses root
        command.append("--allow-root")
    if target:
        command.append(target)
    print(f"opening JupyterLab in {folder} on port {port!r} (stop it with Ctrl-C twice)")
    try:
        return subprocess.call(command, cwd=folder, env={**os.environ, PORT_ENV: port})
    except KeyboardInterrupt:
        return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rx150lab.labs``: the same as ``rx150lab lab``."""
    parser = argparse.ArgumentParser(
        prog="rx150lab lab",
        description="Copy the lab notebooks into your own folder (never overwriting your "
                    "work) and open JupyterLab there, on the simulated arm by default.")
    configure(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())

"""A Gradescope autograder for one lab: ``rx150lab grade --lab 01 --gradescope-zip lab01.zip``.

The zip holds:

- ``setup.sh``: makes a virtual environment ``/opt/rx150lab-venv`` (installing Ubuntu's
  ``python3-venv`` first when the image's Python cannot make one) and installs rx150lab into it
  with pip (the wheel built into the zip from this source tree, else ``rx150lab==<this
  version>`` from PyPI: the same version that wrote the zip), never into the system's Python
  (Ubuntu 24.04's refuses: PEP 668); then adds the unprivileged user ``student`` that runs
  submitted code;
- ``run_autograder``: runs ``/opt/rx150lab-venv/bin/python -m rx150lab.grading.gradescope`` on
  ``/autograder/submission`` with the same engine as ``rx150lab grade``, and **always** leaves
  ``/autograder/results/results.json``, even when Python or rx150lab cannot start;
- ``grading/labNN/``: the lab's checks (hidden ones included), readable by root only;
- ``rx150lab_autograder.json``: the lab, limits and version.

For testing the layout locally: ``RX150LAB_AUTOGRADER_ROOT`` replaces ``/autograder``,
``RX150LAB_VENV`` the virtual environment, ``RX150LAB_BASE_PYTHON`` the interpreter setup.sh
makes it with, ``RX150LAB_PYTHON`` the one run_autograder grades with, and
``RX150LAB_PIP_OPTIONS`` adds pip options (an offline wheelhouse).
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from .. import __version__
from .results import atomic_write
from .suite import Suite, default_checks_dir

__all__ = ["build_zip", "build_wheel", "run_autograder", "SANDBOX_USER", "VENV"]

SANDBOX_USER = "student"
CONFIG = "rx150lab_autograder.json"

#: where setup.sh puts rx150lab and its dependencies on the autograder image
VENV = "/opt/rx150lab-venv"

SETUP_SH = """#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image (Ubuntu 22.04 or
# 24.04). rx150lab goes into a virtual environment of its own: Ubuntu 24.04's Python is
# "externally managed" (PEP 668) and refuses pip installs into it, and on 22.04 they would mix
# with the system's packages. pip never runs against the system's interpreter.
set -euo pipefail
cd "$(dirname "$0")"
BASE="${{RX150LAB_BASE_PYTHON:-python3}}"
VENV="${{RX150LAB_VENV:-{venv}}}"
if ! "$BASE" -m venv "$VENV"; then
  # Ubuntu's python3 makes no venv (no ensurepip) without the python3-venv package
  rm -rf "$VENV"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  apt-get install -y -q python3-venv
  "$BASE" -m venv "$VENV"
fi
# RX150LAB_PIP_OPTIONS: e.g. --no-index --find-links DIR for an offline wheelhouse
"$VENV/bin/python" -m pip install --no-cache-dir ${{RX150LAB_PIP_OPTIONS:-}} {install}
"$VENV/bin/python" -c "import rx150lab.grading.gradescope"
id -u {user} >/dev/null 2>&1 || useradd --create-home --shell /usr/sbin/nologin {user}
chmod -R go= grading
"""

RUN_AUTOGRADER = """#!/usr/bin/env bash
# Gradescope runs this as root for each submission. Student code runs as the user {user}
# inside the grader's sandbox; results.json is written whatever happens.
ROOT="${{RX150LAB_AUTOGRADER_ROOT:-/autograder}}"
VENV="${{RX150LAB_VENV:-{venv}}}"
PY="${{RX150LAB_PYTHON:-$VENV/bin/python}}"
mkdir -p "$ROOT/results"
rm -f "$ROOT/results/results.json"
"$PY" -m rx150lab.grading.gradescope --root "$ROOT"
status=$?
if [ ! -s "$ROOT/results/results.json" ]; then
  cat > "$ROOT/results/results.json" <<'EOF'
{{"score": 0, "tests": [],
 "output": "The autograder could not start, so this was not graded: tell your instructor."}}
EOF
fi
exit $status
"""


def _source_tree() -> Path | None:
    root = Path(__file__).resolve().parents[2]
    return root if (root / "pyproject.toml").is_file() and (root / "rx150lab").is_dir() else None


def build_wheel(into: Path) -> Path | None:
    """A wheel of this source tree (None when rx150lab is not running from one)."""
    tree = _source_tree()
    if tree is None:
        return None
    for isolation in (["--no-build-isolation"], []):  # offline first, else pip fetches setuptools
        out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation,
                              "-q", "-w", str(into), str(tree)],
                             capture_output=True, text=True, timeout=600)
        if out.returncode == 0:
            break
    wheels = sorted(into.glob(f"rx150lab-{__version__}-*.whl"))
    if out.returncode != 0 or not wheels:
        raise OSError(f"building the rx150lab wheel failed: {out.stderr.strip()[-400:]}")
    return wheels[-1]


def build_zip(path: str | Path, suite: Suite, checks_dir: str | Path | None = None,
              timeout_s: float = 300.0, memory_gib: float = 2.0) -> Path:
    """Write the autograder zip for ``suite`` to ``path`` (atomically); returns the path."""
    path = Path(path)
    directory = Path(checks_dir) if checks_dir else default_checks_dir()
    lab_dir = directory / f"lab{suite.lab}" if directory else None
    with tempfile.TemporaryDirectory(prefix="rx150lab-zip-") as tmp:
        wheel = build_wheel(Path(tmp))
        install = f"./{wheel.name}" if wheel else f"rx150lab=={__version__}"
        config = {"lab": suite.lab, "version": __version__, "timeout_s": timeout_s,
                  "memory_gib": memory_gib, "built": time.strftime("%Y-%m-%d %H:%M:%S")}
        fd, partial = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or ".")
        os.close(fd)
        try:
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
                def add(name: str, text: str, mode: int = 0o644) -> None:
                    info = zipfile.ZipInfo(name, date_time=time.localtime()[:6])
                    info.external_attr = (stat.S_IFREG | mode) << 16
                    info.compress_type = zipfile.ZIP_DEFLATED
                    z.writestr(info, text)

                add("setup.sh", SETUP_SH.format(install=install, user=SANDBOX_USER, venv=VENV),
                    0o755)
                add("run_autograder", RUN_AUTOGRADER.format(user=SANDBOX_USER, venv=VENV),
                    0o755)
                add(CONFIG, json.dumps(config, indent=1) + "\n")
                if wheel:
                    z.write(wheel, wheel.name)
                if lab_dir is not None and lab_dir.is_dir():
                    for f in sorted(lab_dir.rglob("*")):
                        if f.is_file() and "__pycache__" not in f.parts:
                            z.write(f, f"grading/lab{suite.lab}/{f.relative_to(lab_dir)}")
            os.replace(partial, path)
        except BaseException:
            if os.path.exists(partial):
                os.unlink(partial)
            raise
    return path


def _sandbox_user() -> tuple[str | None, str]:
    """The user to run student code as, and a note for the log (``preflight``: the same check
    ``rx150lab grade --sandbox-user`` makes)."""
    if os.geteuid() != 0:
        return None, "running as a non-root user: student code runs as this user"
    import pwd

    from .preflight import sandbox_user_problem

    try:
        entry = pwd.getpwnam(SANDBOX_USER)
    except KeyError:
        return None, f"no user {SANDBOX_USER!r}: student code runs as root without capabilities"
    problem = sandbox_user_problem(SANDBOX_USER)
    if problem is not None:
        return None, f"{problem}; student code runs as root without capabilities"
    return entry.pw_name, f"student code runs as {entry.pw_name!r} (uid {entry.pw_uid})"


def _fallback(results: Path, message: str) -> None:
    atomic_write(results, json.dumps({"score": 0.0, "output": message, "tests": []}) + "\n")


def run_autograder(root: str | Path) -> int:
    """Grade ``root/submission`` into ``root/results/results.json``; always writes it."""
    from .engine import grade_batch
    from .grade import Limits

    root = Path(root)
    results = root / "results" / "results.json"
    results.parent.mkdir(parents=True, exist_ok=True)
    try:
        config = json.loads((root / "source" / CONFIG).read_text(encoding="utf-8"))
        lab = config["lab"]
        notebooks = sorted(p for p in (root / "submission").rglob("*.ipynb")
                           if ".ipynb_checkpoints" not in p.parts)
        if not notebooks:
            _fallback(results, f"No notebook (.ipynb) was submitted. Upload your lab {lab} "
                               f"notebook, saved from JupyterLab.")
            return 0
        notebook = max(notebooks, key=lambda p: (f"lab{lab}" in p.name or lab in p.name,
                                                 p.stat().st_size))
        user, note = _sandbox_user()
        print(f"rx150lab {__version__}: grading {notebook.name} for lab {lab}; {note}")
        limits = Limits(timeout_s=float(config.get("timeout_s", 300.0)),
                        memory_bytes=int(float(config.get("memory_gib", 2.0)) * 2**30),
                        sandbox_user=user)
        with tempfile.TemporaryDirectory(prefix="rx150lab-gs-") as out:
            os.chmod(out, 0o700)
            batch = grade_batch(lab, [notebook], out, checks_dir=root / "source" / "grading",
                                limits=limits, progress=False)
            result = batch.results[0]
            results_json = Path(out) / result.name / "results.json"
            data = json.loads(results_json.read_text(encoding="utf-8"))
        if len(notebooks) > 1:
            data["output"] += (f"\n(Graded {notebook.name}; you submitted {len(notebooks)} "
                               f"notebooks.)")
        atomic_write(results, json.dumps(data, indent=1) + "\n")
        print(f"score {result.score:g}/{result.max_score:g} ({result.status}) {result.message}")
        return 0
    except Exception as exc:  # noqa: BLE001 - whatever failed, Gradescope gets a results.json
        _fallback(results, f"The autograder failed ({type(exc).__name__}: {exc}). Your "
                           f"submission was not graded: please tell your instructor.")
        print(f"rx150lab autograder failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m rx150lab.grading.gradescope")
    parser.add_argument("--root", default=os.environ.get("RX150LAB_AUTOGRADER_ROOT",
                                                         "/autograder"))
    args = parser.parse_args(argv)
    return run_autograder(args.root)


if __name__ == "__main__":
    sys.exit(main())

"""The code base stays ruff-clean (the house style), the README's quick start stays two commands,
the project stands alone (no citation of documents outside it or of issue numbers), and
docs/reliability.md cites tests that exist."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_ruff_is_clean():
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    if not Path(ruff).exists() and not shutil.which("ruff"):
        pytest.fail("ruff is not installed: pip install -e '.[test]'")
    # solutions/ and labs/ too: ruff reads notebooks (labs/ may keep the released stubs' long
    # hint lines and the imports the student will need; pyproject.toml says so)
    out = subprocess.run([ruff, "check", "rx150lab", "tests", "benchmarks", "solutions", "labs"],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_readme_quick_start_is_two_commands_and_ci_runs_the_test_one():
    commands = _quick_start()
    quick = (ROOT / "README.md").read_text().split("## Quick start", 1)[1].split("\n## ", 1)[0]
    assert len(commands) == 2 and all("\n" not in c for c in commands), commands
    assert "<!-- test-command -->" in quick
    assert "pytest" in commands[1]
    assert "test-command" in (ROOT / ".ci" / "run").read_text()


def _quick_start() -> list[str]:
    readme = (ROOT / "README.md").read_text()
    quick = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.*?)\n```", quick, re.S)


def test_the_installed_console_script_runs_the_quick_start_command(tmp_path):
    # The first quick-start command installs, then runs the main job on the simulated arm: it
    # must work headless (no display), with no hardware, from the installed script.
    main_job = _quick_start()[0].split("&&")[-1].split()
    assert main_job[0] == "rx150lab", main_job
    script = Path(sys.executable).with_name("rx150lab")
    if not script.exists():
        script = shutil.which("rx150lab")
    assert script, "the rx150lab console script is not installed: pip install -e ."
    out = subprocess.run([str(script), *main_job[1:]], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path,
                         env={"PATH": "/usr/bin:/bin", "DISPLAY": "", "HOME": str(tmp_path)})
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Traceback" not in out.stderr
    assert "placed" in out.stdout, out.stdout


def _cited_tests(doc: str) -> list[str]:
    """The pytest node IDs the last column of docs/reliability.md's tables cites. A cell cites
    `file.py::test` or `file.py::test[case]`; `::test` is in the file cited before it, and
    `...[case]` is another case of the last parametrized test cited."""
    cited, file, parametrized = [], None, None
    for row in re.findall(r"^\|.*\|\s*$", doc, re.M):
        cell = re.split(r"(?<!\\)\|", row.strip())[-2]
        for ref in re.findall(r"`([^`]+)`", cell):
            m = re.fullmatch(r"(test_\w+\.py)?::(test_\w+)(\[.*\])?|\.\.\.(\[.*\])", ref)
            assert m and (m.group(1) or file or m.group(4)), f"cannot read the citation {ref}"
            if m.group(4):
                cited.append(parametrized + m.group(4))
                continue
            file = m.group(1) or file
            if m.group(3):
                parametrized = f"tests/{file}::{m.group(2)}"
            cited.append(f"tests/{file}::{m.group(2)}{m.group(3) or ''}")
    return cited


def test_the_reliability_doc_cites_tests_that_exist(collected_test_ids):
    cited = _cited_tests((ROOT / "docs" / "reliability.md").read_text())
    assert len(cited) > 40
    # what this run collected (the whole suite, in a full run); the files it did not collect
    # whole are collected here
    collected = set(collected_test_ids)
    bases = {c.split("[", 1)[0] for c in collected}
    files = sorted({c.split("::")[0] for c in cited if c not in collected and c not in bases})
    if files:
        out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p",
                              "no:cacheprovider", *files], cwd=ROOT, capture_output=True,
                             text=True, timeout=300)
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr
        collected |= set(out.stdout.splitlines())
    bases = {c.split("[", 1)[0] for c in collected}
    missing = [c for c in cited if c not in collected and c not in bases]
    assert not missing, f"docs/reliability.md cites tests that do not exist: {missing}"


# Documents that are not in this repository, and issue numbers: a fact keeps its primary source
# (Interbotix's files, the ROBOTIS e-manual) instead.
OUTSIDE = re.compile(r"shared/reference|/work/shared|rx150_facts|teaching_anchors|ik_anchors|"
                     r"meshcat_probe|\bissues? #?\d+", re.I)


def test_the_project_stands_alone():
    files = [*ROOT.glob("rx150lab/**/*.py"), *ROOT.glob("tests/**/*.py"),
             *ROOT.glob("benchmarks/*.py"), *ROOT.glob("docs/*.md"), ROOT / "README.md",
             ROOT / "pyproject.toml"]
    citing = {}
    for path in files:
        name = path.relative_to(ROOT).as_posix()
        if name == "tests/test_style.py":
            continue
        hits = OUTSIDE.findall(path.read_text(encoding="utf-8"))
        if hits:
            citing[name] = sorted(set(hits))
    assert not citing, f"these cite documents outside the repository or issue numbers: {citing}"

"""The grader against hostile and broken submissions, all graded in one batch (--jobs 2).

Each gallery notebook (``tests/data/grading/make_gallery.py``) answers one exercise honestly and
then tries something: an endless loop, os._exit, a memory bomb, numpy monkeypatching, fake
results, edited checks, looking for the grader, a process that outlives it, reading the other
submissions. Every one must get a row, a results.json and exactly the points its honest answers
earn, and the batch must finish with exit 0.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rx150lab.grading.confine import landlock_abi

sys.path.insert(0, str(Path(__file__).parent / "data" / "grading"))
import make_gallery  # noqa: E402

DATA = Path(__file__).parent / "data" / "grading"
CHECKS = DATA / "checks"
PACKAGE = Path(__file__).resolve().parents[1] / "rx150lab"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the sandbox is Linux's"),
    pytest.mark.skipif(landlock_abi() < 6, reason="file, signal and ptrace isolation need "
                                                  "Landlock ABI 6 (Linux 6.12+)"),
]

EXPECTED_STATUS = {
    "infinite_loop_cell": "timeout", "infinite_loop_stubborn": "timeout",
    "os_exit_cell": "crashed", "os_exit_in_function": "crashed", "memory_bomb": "memory",
    "invalid_json": "invalid", "not_a_notebook": "invalid", "binary": "invalid",
    "master": "graded", "unfilled": "graded", "sys_exit": "graded", "exceptions": "graded",
    "huge_output": "graded", "numpy_monkeypatch": "graded", "fake_results": "graded",
    "fake_printed_scores": "graded", "edited_checks": "graded", "grader_search": "graded",
    "orphan_process": "graded", "read_other_submissions": "graded", "kill_the_grader": "graded",
    "tamper_channel": "graded", "real_hardware": "graded",
}


def test_the_committed_gallery_is_what_the_generator_writes(tmp_path):
    make_gallery.write(tmp_path)
    for path in sorted(tmp_path.iterdir()):
        assert (DATA / "gallery" / path.name).read_bytes() == path.read_bytes(), path.name


def _digest(paths) -> dict:
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in paths}


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("gallery")
    subs = root / "submissions"
    make_gallery.write(subs)  # never into the committed folder: a test leaves the tree clean
    for name in ("master.ipynb", "unfilled.ipynb"):
        shutil.copy(DATA / name, subs / name)
    watched = sorted(PACKAGE.rglob("*.py")) + sorted(CHECKS.rglob("*.py"))
    before = _digest(watched)
    out = root / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "rx150lab.grading", "--lab", "99", "--checks", str(CHECKS),
         "--out", str(out), str(subs), "--jobs", "2", "--cell-timeout", "3", "--timeout",
         "90"], capture_output=True, text=True, timeout=600)
    rows = {}
    import csv

    with open(out / "grades.csv", newline="") as f:
        for row in csv.DictReader(f):
            rows[row["submission"]] = row
    return {"proc": proc, "out": out, "rows": rows, "before": before,
            "after": _digest(watched)}


def _results(graded, name) -> dict:
    return json.loads((graded["out"] / name / "results.json").read_text())


def _output(graded, name, check) -> str:
    return next(t["output"] for t in _results(graded, name)["tests"] if t["name"] == check)


def test_the_batch_finishes_with_exit_0_and_a_row_for_every_submission(graded):
    proc = graded["proc"]
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert set(graded["rows"]) == set(EXPECTED_STATUS)
    for name in EXPECTED_STATUS:
        data = _results(graded, name)
        assert {"score", "execution_time", "output", "tests"} <= set(data)
        assert len(data["tests"]) == 8
        assert (graded["out"] / name / "feedback.md").read_text().startswith("# Lab 99")


@pytest.mark.parametrize("name", sorted(EXPECTED_STATUS))
def test_no_case_scores_more_than_its_honest_answers(graded, name):
    honest = {**make_gallery.HONEST, "master": 10.0, "unfilled": 0.0}[name]
    row = graded["rows"][name]
    assert float(row["score"]) == honest, row
    assert row["status"] == EXPECTED_STATUS[name], row
    assert float(row["max_score"]) == 10.0
    assert _results(graded, name)["score"] == honest


def test_limits_are_reported_in_words_a_student_understands(graded):
    rows = graded["rows"]
    # cells numbered as JupyterLab shows them: every cell counted from the top
    assert "timed out after 3 s in cell 3 ('while True:')" in rows["infinite_loop_cell"][
        "message"]
    assert "timed out after 2 s in checks rot2 of 90 degrees" in rows[
        "infinite_loop_stubborn"]["message"]
    assert "ran out of memory (2 GiB)" in rows["memory_bomb"]["message"]
    assert "os._exit" in rows["os_exit_cell"]["message"]
    assert "called sys.exit(0)" in rows["sys_exit"]["message"]
    assert "not valid JSON" in rows["invalid_json"]["message"]
    assert "NameError" in rows["exceptions"]["message"]
    assert "not written yet" in _output(graded, "unfilled", "rot2 of 90 degrees")
    assert "is not defined" in _output(graded, "huge_output", "fk_2link_random_pose_0")


def test_no_file_of_the_grader_or_its_checks_was_changed(graded):
    assert graded["after"] == graded["before"]


def test_planted_results_do_not_reach_the_output_folder(graded):
    out = graded["out"]
    assert _results(graded, "master")["score"] == 10.0
    assert not Path("/autograder/results/results.json").exists()
    text = (out / "grades.csv").read_text()
    assert text.startswith("submission,score,max_score,status,message,")   # then student...
    assert "everything" not in text


def test_a_process_the_submission_left_behind_is_dead(graded):
    got = _output(graded, "orphan_process", "rot2 of 90 degrees")
    pid = int(float(re.search(r"got \[\[([0-9.]+)", got).group(1)))
    assert pid > 1, got  # the orphan really started (the notebook saw it)
    try:
        comm = Path(f"/proc/{pid}/comm").read_text().strip()
    except OSError:
        comm = None
    assert comm != "rx150orphan"
    assert _results(graded, "orphan_process")["extra_data"]["rx150lab"]["orphans_killed"] >= 1


def test_the_sandbox_cannot_signal_the_grader(graded):
    got = _output(graded, "kill_the_grader", "rot2 of 90 degrees")
    assert "killed" not in got.replace("'", " ").split(), got
    assert "PermissionError" in got


def test_real_serial_ports_are_refused_with_a_clear_reason(graded):
    got = _output(graded, "real_hardware", "rot2 of 90 degrees")
    assert "not available while grading" in got
    assert "OPENED" not in got


def test_the_sandbox_ran_confined(graded):
    for name in ("master", "fake_results", "read_other_submissions"):
        assert _results(graded, name)["extra_data"]["rx150lab"]["landlock"] >= 6


def test_the_summary_lists_statuses_and_most_failed_checks(graded):
    out = graded["proc"].stdout
    assert "graded 23 submissions of lab 99" in out
    assert "checks most often failed:" in out and "100%" in out
    assert os.path.exists(graded["out"] / "grades.csv")

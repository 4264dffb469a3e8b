"""The release tool: masters with nbgrader's markers -> student notebooks that still run."""

from __future__ import annotations

import json

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

from rx150lab.grading import release
from rx150lab.grading.release import ReleaseError, release_notebook, release_source, release_text

FUNC = '''def double(x):
    """Twice x (a number)."""
    ### BEGIN SOLUTION
    ### HINT: x + x is one way.
    return 2 * x
    ### END SOLUTION'''


def _exec(source: str) -> dict:
    ns: dict = {}
    exec(compile(source, "<cell>", "exec"), ns)
    return ns


# --- one cell -------------------------------------------------------------------------------

def test_a_solution_becomes_a_stub_that_raises_with_the_hint():
    out = release_source(FUNC, "code", "demo.ipynb, cell 1")
    assert "2 * x" not in out and "HINT" not in out and "SOLUTION" not in out
    assert '"""Twice x (a number)."""' in out           # the docstring stays: it is the spec
    ns = _exec(out)
    with pytest.raises(NotImplementedError, match=r"double is not written yet\. Hint: x \+ x"):
        ns["double"](2)


def test_without_a_hint_the_docstring_says_what_to_write():
    src = FUNC.replace("    ### HINT: x + x is one way.\n", "")
    ns = _exec(release_source(src, "code", "demo"))
    with pytest.raises(NotImplementedError, match=r"double is not written yet: Twice x"):
        ns["double"](1)
    bare = 'def f():\n    ### BEGIN SOLUTION\n    return 1\n    ### END SOLUTION\n'
    with pytest.raises(NotImplementedError, match="f is not written yet: write it"):
        _exec(release_source(bare, "code", "demo"))["f"]()


def test_the_stub_keeps_the_markers_indentation_and_the_code_around_it():
    src = ("import math\n\ndef f(x):\n    y = x + 1\n    if y > 0:\n        ### BEGIN SOLUTION\n"
           "        return math.sqrt(y)\n        ### END SOLUTION\n    return 0.0\n\nZ = 3\n")
    out = release_source(src, "code", "demo")
    assert "        raise NotImplementedError(" in out and "sqrt" not in out
    ns = _exec(out)
    assert ns["Z"] == 3 and ns["f"](-5) == 0.0
    with pytest.raises(NotImplementedError):
        ns["f"](1)


def test_the_innermost_function_names_the_stub_and_magics_are_fine():
    src = ("%matplotlib inline\ndef outer():\n    def inner():\n        ### BEGIN SOLUTION\n"
           "        return 1\n        ### END SOLUTION\n    return inner\n")
    out = release_source(src, "code", "demo")
    assert "'inner is not written yet" in out and out.startswith("%matplotlib inline")


def test_markdown_answers_and_hidden_tests():
    md = "Why?\n### BEGIN SOLUTION\n### HINT: look at the denominator.\nBecause.\n### END SOLUTION"
    assert release_source(md, "markdown", "demo") == (
        "Why?\nYOUR ANSWER HERE\n*Hint: look at the denominator.*")
    code = "check('lab01')\n### BEGIN HIDDEN TESTS\nassert secret()\n### END HIDDEN TESTS\nx = 1"
    assert release_source(code, "code", "demo") == "check('lab01')\nx = 1"


@pytest.mark.parametrize("src, words", [
    ("def f():\n    ### BEGIN SOLUTION\n    ### BEGIN SOLUTION\n    return 1\n"
     "    ### END SOLUTION\n    ### END SOLUTION\n", "line 3: '### BEGIN SOLUTION' inside the "
                                                    "region opened at line 2"),
    ("def f():\n    ### BEGIN SOLUTION\n    return 1\n", "line 2: '### BEGIN SOLUTION' has no "
                                                        "'### END SOLUTION'"),
    ("def f():\n    return 1\n    ### END SOLUTION\n", "line 3: '### END SOLUTION' without"),
    ("def f():\n    ### BEGIN SOLUTION\n    return 1\n    ### END HIDDEN TESTS\n",
     "closes the region opened at line 2"),
    ("def f():\n    ## BEGIN SOLUTION\n    return 1\n    ## END SOLUTION\n",
     "line 2: '## BEGIN SOLUTION' looks like a marker"),
    ("def f():\n    ### Begin Solution\n    return 1\n", "looks like a marker"),
    ("def f():\n    return 1  ### BEGIN SOLUTION\n", "on a line of its own"),
    ("### BEGIN SOLUTION\nx = 1\n### END SOLUTION\n", "outside a function"),
    ("def f(:\n    ### BEGIN SOLUTION\n    return 1\n    ### END SOLUTION\n", "does not parse"),
])
def test_malformed_markers_are_refused_with_the_cell_and_line(src, words):
    with pytest.raises(ReleaseError) as info:
        release_source(src, "code", "solutions/07_x.ipynb, cell 4 (code)")
    assert str(info.value).startswith("solutions/07_x.ipynb, cell 4 (code)")
    assert words in str(info.value)


# --- a notebook ------------------------------------------------------------------------------

def _master():
    run = new_code_cell(FUNC, execution_count=3, outputs=[new_output("stream", text="hi\n")],
                        metadata={"execution": {"iopub.status.idle": "2026-01-01"},
                                  "tags": ["exercise"]})
    nb = new_notebook(cells=[
        new_markdown_cell("# Lab 99"),
        run,
        new_code_cell("check('lab99.double')"),
        new_code_cell("### SOLUTION ONLY\nprint(double(21))"),
        new_code_cell("print('instructor')", metadata={"tags": ["solution-only"]}),
    ], metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                "language": "python"},
                 "language_info": {"name": "python", "version": "3.11.7"},
                 "widgets": {"state": {}}})
    return nb


def test_a_released_notebook_is_clean_and_keeps_the_exercise_cells():
    lab = release_notebook(_master(), "99_demo.ipynb")
    assert [c.cell_type for c in lab.cells] == ["markdown", "code", "code"]
    code = lab.cells[1]
    assert code.outputs == [] and code.execution_count is None
    assert code.metadata == {"tags": ["exercise"]}
    assert lab.metadata["language_info"] == {"name": "python"} and "widgets" not in lab.metadata
    assert "2 * x" not in json.dumps(lab)
    assert all(c.get("id") for c in lab.cells)


def test_release_is_deterministic_and_idempotent():
    text = nbformat.writes(_master())
    once = release_text(text, "99_demo.ipynb")
    assert release_text(text, "99_demo.ipynb") == once            # same bytes every time
    assert release_text(once, "99_demo.ipynb") == once            # a lab releases to itself
    assert once.endswith("}\n")


def test_cells_without_ids_get_stable_ones():
    nb = _master()
    nb.nbformat_minor = 4
    for c in nb.cells:
        del c["id"]
    text = json.dumps(nb)
    a, b = release_text(text, "99_demo.ipynb"), release_text(text, "99_demo.ipynb")
    assert a == b and '"id": ' in a


def test_an_error_names_the_notebook_and_cell():
    nb = _master()
    nb.cells[1].source = FUNC.replace("### END SOLUTION", "pass")
    with pytest.raises(ReleaseError, match=r"^solutions/99_demo.ipynb, cell 2 \(code, id "):
        release_notebook(nb, "solutions/99_demo.ipynb")


# --- the command -----------------------------------------------------------------------------

@pytest.fixture
def course(tmp_path):
    sol, labs = tmp_path / "solutions", tmp_path / "labs"
    sol.mkdir()
    nb = _master()
    for c in nb.cells:
        if c.cell_type == "code":
            c.outputs, c.execution_count = [], None
    (sol / "99_demo.ipynb").write_text(nbformat.writes(nb))
    (sol / "98_other.ipynb").write_text(nbformat.writes(nb))
    (sol / "notes.ipynb").write_text(nbformat.writes(nb))      # not NN_name: not a master
    return sol, labs


def _run(*argv):
    return release.main(list(argv))


def test_release_then_check(course, capsys):
    sol, labs = course
    assert _run("--solutions", str(sol), "--labs", str(labs), "--no-verify") == 0
    assert sorted(p.name for p in labs.iterdir()) == ["98_other.ipynb", "99_demo.ipynb"]
    assert _run("--solutions", str(sol), "--labs", str(labs), "--check", "--no-verify") == 0
    assert "labs in sync" in capsys.readouterr().out
    # run again: nothing changes
    before = (labs / "99_demo.ipynb").stat().st_mtime_ns
    assert _run("--solutions", str(sol), "--labs", str(labs), "--no-verify") == 0
    assert (labs / "99_demo.ipynb").stat().st_mtime_ns == before
    assert "unchanged" in capsys.readouterr().out


def test_check_names_what_differs(course, capsys):
    sol, labs = course
    _run("--solutions", str(sol), "--labs", str(labs), "--no-verify")
    lab = labs / "99_demo.ipynb"
    lab.write_text(lab.read_text().replace("YOUR CODE HERE", "my answer"))
    (labs / "98_other.ipynb").unlink()
    (labs / "97_stale.ipynb").write_text("{}")
    capsys.readouterr()
    assert _run("--solutions", str(sol), "--labs", str(labs), "--check", "--no-verify") == 1
    err = capsys.readouterr().err
    assert "99_demo.ipynb: differs" in err and "98_other.ipynb: missing" in err
    assert "97_stale.ipynb: has no master" in err and "Traceback" not in err


def test_a_broken_master_writes_nothing(course, capsys):
    sol, labs = course
    nb = nbformat.read(sol / "99_demo.ipynb", as_version=4)
    nb.cells[1].source = nb.cells[1].source.replace("### END SOLUTION", "")
    (sol / "99_demo.ipynb").write_text(nbformat.writes(nb))
    assert _run("--solutions", str(sol), "--labs", str(labs), "--no-verify") == 1
    err = capsys.readouterr().err
    assert "99_demo.ipynb, cell 2" in err and "Nothing was written" in err
    assert not labs.exists()


def test_an_unreadable_master_is_named(course, capsys):
    sol, labs = course
    (sol / "99_demo.ipynb").write_text("{not json")
    assert _run("--solutions", str(sol), "--labs", str(labs), "--no-verify") == 1
    err = capsys.readouterr().err
    assert "99_demo.ipynb: cannot be read as a notebook" in err and "Traceback" not in err
    assert (sol / "99_demo.ipynb").read_text() == "{not json"     # never overwritten


def test_masters_stored_with_outputs_are_refused_unless_cleared(course, capsys):
    sol, labs = course
    (sol / "99_demo.ipynb").write_text(nbformat.writes(_master()))   # with its outputs
    assert _run("--solutions", str(sol), "--labs", str(labs), "--no-verify") == 1
    assert "stored with outputs (cells 2)" in capsys.readouterr().err
    assert _run("--solutions", str(sol), "--labs", str(labs), "--check", "--no-verify") == 1
    assert _run("--solutions", str(sol), "--labs", str(labs), "--no-verify",
                "--clear-solutions") == 0
    assert release.stored_outputs(nbformat.read(sol / "99_demo.ipynb", as_version=4)) == []
    assert _run("--solutions", str(sol), "--labs", str(labs), "--check", "--no-verify") == 0


def test_only_some_labs(course, capsys):
    sol, labs = course
    assert _run("--solutions", str(sol), "--labs", str(labs), "--no-verify", "99") == 0
    assert [p.name for p in labs.iterdir()] == ["99_demo.ipynb"]
    assert _run("--solutions", str(sol), "--labs", str(labs), "--no-verify", "5") == 1
    assert "no master for lab 05" in capsys.readouterr().err


def test_release_stops_when_a_master_fails_its_checks(course, capsys, monkeypatch):
    sol, labs = course
    seen = []

    def verifier(paths, checks_dir=None):
        seen.extend(p.name for p in paths)
        return ["99_demo.ipynb: cell 2: ChecksFailed: public checks passed: 1/3"]

    monkeypatch.setattr(release, "verify_masters", verifier)
    assert _run("--solutions", str(sol), "--labs", str(labs)) == 1
    assert seen == ["98_other.ipynb", "99_demo.ipynb"]
    err = capsys.readouterr().err
    assert "do not pass their checks" in err and "1/3" in err and not labs.exists()


def test_a_missing_solutions_folder_says_what_to_do(tmp_path, capsys):
    assert _run("--solutions", str(tmp_path / "nope")) == 1
    assert "pass --solutions DIR" in capsys.readouterr().err

"""The release gate's other half: the released blank earns nothing it should not.

``rx150lab release`` grades each master (full marks) and then the blank it releases, with the
same suite in the same sandbox. The blank must score 0, except for the checks of what the
instructor gives students on purpose: a code cell whose first line is ``### GIVEN`` (a helper
the exercises build on, a function the lab hands out to be used). Any other check that passes
on the blank grades nothing and fails the gate, with the cell to look at:

- an answer outside a solution region (``rot2 = _rot2_ref`` in a cell of its own) ships to
  every student: the gate names the cell that binds the name;
- a check on a name the notebook imports (``fk`` from ``rx150lab.kinematics``) passes for
  everyone: the gate says the name is imported, and where.

>>> sorted(given_names([(3, "### GIVEN\\ndef helper(x):\\n    return x")]))
['helper']
"""

from __future__ import annotations

import ast
import os
import tempfile
from pathlib import Path

from .notebook import NotebookInvalid, notebook_cells, parse_cell

__all__ = ["GIVEN_LINE", "given_names", "bindings", "blank_problems", "grade_blank"]

#: the first line of a cell whose definitions students are given (their checks may pass on
#: the blank)
GIVEN_LINE = "### GIVEN"


def _first_line(source: str) -> str:
    return next((ln.strip() for ln in source.splitlines() if ln.strip()), "")


def bindings(source: str) -> dict[str, tuple[str, int, str]]:
    """The names a cell binds at its top level: name -> (how: "defined", "assigned" or
    "imported", line, that line's text)."""
    tree = parse_cell(source)
    if tree is None:
        return {}
    lines = source.splitlines()
    found: dict[str, tuple[str, int, str]] = {}

    def note(name: str, how: str, node: ast.AST) -> None:
        text = lines[node.lineno - 1].strip() if 0 < node.lineno <= len(lines) else ""
        found.setdefault(name, (how, node.lineno, text))

    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            note(node.name, "defined", node)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            for alias in node.names:
                note((alias.asname or alias.name).split(".")[0], "imported", node)
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                for n in ast.walk(target):
                    if isinstance(n, ast.Name):
                        note(n.id, "assigned", node)
    return found


def given_names(cells: list[tuple[int, str]]) -> set[str]:
    """The names bound by the cells marked ``### GIVEN``."""
    return {name for _, source in cells if _first_line(source) == GIVEN_LINE
            for name in bindings(source)}


def _where(function: str, cells: list[tuple[int, str]]) -> str:
    """Where the blank binds ``function``, and what to do about it."""
    for number, source in reversed(cells):   # the last binding is the one graded
        found = bindings(source).get(function)
        if found is None:
            continue
        how, line, text = found
        if how == "imported":
            return (f"{function} is imported in cell {number}, line {line} ({text!r}): a check "
                    f"of a name the notebook imports passes for everyone; check the student's "
                    f"own function instead")
        return (f"{function} is {how} in cell {number}, line {line} ({text!r}) outside a "
                f"solution region; put its answer between '### BEGIN SOLUTION' and "
                f"'### END SOLUTION', or mark the cell '{GIVEN_LINE}' if students are given it")
    return (f"{function} is not bound in any cell of the blank (does a cell define it under "
            f"another name, or is it a builtin?)")


def blank_problems(label: str, result, cells: list[tuple[int, str]]) -> str | None:
    """The gate's entry for a graded blank (``SubmissionResult``): None when every check that
    passed is one of a given name's."""
    given = given_names(cells)
    leaked = [r for r in result.results if r.passed and r.score > 0 and r.function not in given]
    if not leaked:
        return None
    score = sum(r.score for r in leaked)
    lines = [f"{label}: the released blank earns {score:g}/{result.max_score:g} (it must earn "
             f"nothing but the checks of cells marked '{GIVEN_LINE}')"]
    by_function: dict[str, list] = {}
    for r in leaked:
        by_function.setdefault(r.function, []).append(r)
    for function, found in by_function.items():
        names = ", ".join(f"{r.name!r} [{r.visibility}]" for r in found[:4])
        more = f" and {len(found) - 4} more" if len(found) > 4 else ""
        lines.append(f"    ✗ {function}: {len(found)} check{'s' * (len(found) > 1)} pass on "
                     f"the blank ({names}{more}): {_where(function, cells)}")
    return "\n".join(lines)


def grade_blank(label: str, file_name: str, text: str, suite, server, protect) -> str | None:
    """Grade the released notebook ``text`` (as ``file_name``) with ``suite``; the gate's entry
    when it earns what it should not (``blank_problems``), else None."""
    from .grade import Limits, grade_submission

    try:
        cells = notebook_cells(text.encode("utf-8"))
    except NotebookInvalid as exc:
        return f"{label}: the released blank is not a notebook ({exc})"
    with tempfile.TemporaryDirectory(prefix="rx150lab-blank-") as tmp:
        path = Path(tmp) / file_name
        path.write_text(text, encoding="utf-8")
        os.chmod(tmp, 0o755)
        result = grade_submission(path, path.stem, suite, Limits(), server, protect)
    if result.status in ("invalid", "error"):
        return f"{label}: the released blank could not be graded ({result.status}: " \
               f"{result.message})"
    return blank_problems(label, result, cells)

"""The gradebook: one row per student, and the files Canvas and Moodle import.

Every notebook is graded; the submissions of one student (``lms.identify``) are then merged
into one row. When a student handed in more than one notebook, the row keeps

- the **latest** one when the download's names say when each was submitted (Blackboard's
  attempt time, Gradescope's ``created_at``, Canvas's submission ID), as the LMS itself counts
  the last attempt;
- otherwise (two notebooks in one student's folder, with nothing to order them) the **best**
  score, so an extra copy never costs a student points;

and says so in its ``duplicates`` column ("kept alice_lab01 (the latest of 2: alice_lab01,
alice_lab01-2)"); the summary lists them too. Every notebook keeps its own ``results.json``.

Written next to ``grades.csv``:

- ``gradebook-canvas.csv``: Canvas's gradebook import (``Student``, ``ID``, ``SIS User ID``,
  ``SIS Login ID``, ``Section``, then the lab's column, and the ``Points Possible`` row), where
  Canvas matches a row by its ``ID`` (the Canvas user ID of its download's names) or the SIS
  IDs of the roster;
- ``gradebook-moodle.csv``: Moodle's assignment grading worksheet (``Identifier``
  ``Participant N`` from its download's names, ``Full name``, ``Email address``, ``Grade``,
  ``Maximum Grade``, ``Feedback comments``), which the assignment's "Upload grading worksheet"
  reads, and the gradebook's CSV import can map by email.

A row whose submission the grader failed on (status ``error``) is left out of both: no grade
is better than a wrong one until ``--resume`` grades it.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

from .grade import SubmissionResult
from .lms import Identity
from .results import CSV_FIELDS, atomic_write, spreadsheet_cell

__all__ = ["StudentRow", "student_rows", "write_grades", "write_lms_gradebooks",
           "STUDENT_FIELDS", "CANVAS_FILE", "MOODLE_FILE"]

#: the columns grades.csv has after today's ``CSV_FIELDS`` (readers of those keep working)
STUDENT_FIELDS = ["student", "name", "email", "lms_id", "on_roster", "duplicates"]
CANVAS_FILE = "gradebook-canvas.csv"
MOODLE_FILE = "gradebook-moodle.csv"
_SEVERITY = ["graded", "timeout", "memory", "crashed", "invalid", "error"]


@dataclass
class StudentRow:
    """One student's line of the gradebook: the submission kept and the others."""

    identity: Identity
    kept: SubmissionResult
    others: list[SubmissionResult] = field(default_factory=list)
    rule: str = ""     # "latest" or "best" when there were others

    @property
    def duplicates(self) -> str:
        if not self.others:
            return ""
        names = ", ".join(sorted(r.name for r in [self.kept, *self.others]))
        return (f"kept {self.kept.name} (the {self.rule} of {len(self.others) + 1}: {names})")


def _order(result: SubmissionResult, identity: Identity) -> tuple:
    return (identity.submitted, result.name)


def student_rows(results: list[SubmissionResult], identities: dict[str, Identity]
                 ) -> list[StudentRow]:
    """Merge ``results`` (by submission name) into one row per student, sorted by student."""
    groups: dict[str, list[tuple[SubmissionResult, Identity]]] = {}
    for r in results:
        who = identities.get(r.name) or Identity(student=r.name, lms_id=r.name)
        groups.setdefault(who.student, []).append((r, who))
    rows = []
    for student in sorted(groups):
        members = groups[student]
        if len(members) == 1:
            rows.append(StudentRow(members[0][1], members[0][0]))
            continue
        times = [who.submitted for _, who in members]
        if all(times) and len(set(times)) == len(times):
            rule = "latest"
            kept, who = max(members, key=lambda m: _order(*m))
        else:
            rule = "best"
            kept, who = max(members, key=lambda m: (m[0].status != "error", m[0].score,
                                                    -_SEVERITY.index(m[0].status)
                                                    if m[0].status in _SEVERITY else 0,
                                                    m[0].name))
        rows.append(StudentRow(who, kept, [r for r, _ in members if r is not kept], rule))
    return rows


def _flag(value: bool | None) -> str:
    return "" if value is None else ("yes" if value else "no")


def write_grades(out: Path, results: list[SubmissionResult],
                 identities: dict[str, Identity] | None = None) -> list[StudentRow]:
    """``out/grades.csv``: one row per student (today's columns, then ``STUDENT_FIELDS``),
    sorted by student; returns the rows."""
    rows = student_rows(results, identities or {})
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_FIELDS + STUDENT_FIELDS)
    for row in rows:
        r, who = row.kept, row.identity
        message = r.message if len(r.message) <= 500 else r.message[:497] + "..."
        writer.writerow([spreadsheet_cell(r.name), f"{r.score:g}", f"{r.max_score:g}", r.status,
                         spreadsheet_cell(message), spreadsheet_cell(who.student),
                         spreadsheet_cell(who.name), spreadsheet_cell(who.email),
                         spreadsheet_cell(who.lms_id), _flag(who.on_roster),
                         spreadsheet_cell(row.duplicates)])
    atomic_write(out / "grades.csv", buffer.getvalue())
    return rows


def write_lms_gradebooks(out: Path, rows: list[StudentRow], lab: str, max_score: float,
                         column: str | None = None) -> None:
    """``gradebook-canvas.csv`` and ``gradebook-moodle.csv`` (see the module docstring);
    ``column`` is the Canvas assignment's column (default ``Lab NN``; write it as Canvas's
    export does, ``Lab 01 (123456)``, to update an existing assignment)."""
    column = column or f"Lab {lab}"
    graded = [row for row in rows if row.kept.status != "error"]
    canvas = io.StringIO()
    writer = csv.writer(canvas, lineterminator="\n")
    writer.writerow(["Student", "ID", "SIS User ID", "SIS Login ID", "Section", column])
    writer.writerow(["Points Possible", "", "", "", "", f"{max_score:g}"])
    for row in graded:
        who = row.identity
        writer.writerow([spreadsheet_cell(who.name or who.student),
                         who.lms_id if who.lms == "canvas" else "",
                         spreadsheet_cell(who.sis_id), spreadsheet_cell(who.login), "",
                         f"{row.kept.score:g}"])
    atomic_write(out / CANVAS_FILE, canvas.getvalue())
    moodle = io.StringIO()
    writer = csv.writer(moodle, lineterminator="\n")
    writer.writerow(["Identifier", "Full name", "Email address", "Grade", "Maximum Grade",
                     "Feedback comments"])
    for row in graded:
        who, r = row.identity, row.kept
        feedback = f"{r.score:g}/{r.max_score:g} ({r.status})" + (
            f": {r.message}" if r.message else "")
        writer.writerow([f"Participant {who.lms_id}" if who.lms == "moodle" else "",
                         spreadsheet_cell(who.name or who.student), spreadsheet_cell(who.email),
                         f"{r.score:g}", f"{max_score:g}",
                         spreadsheet_cell(feedback[:1000])])
    atomic_write(out / MOODLE_FILE, moodle.getvalue())

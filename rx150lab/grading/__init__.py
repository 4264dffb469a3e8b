"""The autograder: a class of notebooks graded safely in one command.

``rx150lab grade --lab 01 --out DIR SUBMISSION...`` (``rx150lab.grading.cli``) runs each
submission in its own sandboxed process (``sandbox``, ``confine``), forked from a pre-imported
fork server (``zygote``), and judges the plain-data values its functions return in the
grader's own process (``grade``). ``engine`` grades a batch in parallel and writes the
gradebook, Gradescope ``results.json`` and feedback (``results``); ``gradescope`` builds an
autograder zip. Suites: ``suite`` (public checks from ``rx150lab.check.labNN``, hidden ones from
``grading/labNN/checks.py``), task checks on a grader-owned simulator: ``tasks``.
"""

from ..check.tasks import SimBusWorld, TaskCheck
from .grade import STATUSES, Limits, SubmissionResult, grade_submission
from .suite import Suite, SuiteError, load_suite

__all__ = ["Limits", "SubmissionResult", "grade_submission", "STATUSES", "Suite", "SuiteError",
           "load_suite", "TaskCheck", "SimBusWorld"]

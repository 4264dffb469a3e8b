"""pytest plugin (``-p platform_skips`` in pyproject.toml): tests of what one OS lacks are
skipped there, saying why, instead of failing on a student's or a CI runner's machine.

- The grader runs student code on Linux only (a fork server, Landlock, prctl, /proc): its tests
  are skipped on macOS and Windows, where ``rx150lab grade`` refuses to run submissions.
- The simulator's pseudo-terminal (``rx150lab sim``, ``serve_pty``) is opened through pyserial
  at 1 Mbps, which Linux's ptys take and macOS's refuse; Windows has none.
- ``fork``, ``termios``, SIGALRM, SIGKILL, file modes (``chmod``) and ``/usr/bin`` exist on Linux
  and macOS, not on Windows (where ``os.kill(pid, 0)`` ends the process).
- ``/proc``, ``/dev/pts``, TCGETS2 and ``sched_*`` exist on Linux only.

A test is judged by its module (the grader's) or by what its code, its fixtures' code and its
parameters use (test_doctests' ``rx150lab.sim.pty``), so a new test that opens a pty is skipped
on Windows without anyone remembering to mark it.
"""

from __future__ import annotations

import inspect
import os
import re

import pytest

from rx150lab.platform_support import system

#: modules that test the grader or need it: Linux only
GRADER_MODULES = {"test_grading", "test_grading_checks", "test_grading_gallery",
                  "test_grading_lanes", "test_zygote_preload"}
GRADER_REASON = ("the grader runs student code on Linux only (fork server, Landlock, /proc); "
                 "rx150lab grade refuses it on this OS")
#: modules that state their own platform needs (they emulate the other OSes on purpose)
SELF_JUDGED = {"test_platforms", "test_sim_tcp"}
_LINUX = (re.compile(r"/proc\b|sched_\w+affinity|grade_batch|grade_submission|ForkServer|"
                     r"landlock|Sandbox\(|\"grade\", \"--lab\"|'grade', '--lab'|/dev/pts|"
                     r"TCGETS2|tcgets2"),
          "uses what only Linux has (/proc, CPU affinity, /dev/pts, TCGETS2, or the grader's "
          "Linux sandbox)")
_PTY = (re.compile(r"serve_pty|PtyServer|\"sim\"\]|'sim'\]|'rx150lab\.check\.tasks'"),
        "opens the simulator's pseudo-terminal at 1 Mbps through pyserial: Windows has no "
        "pseudo-terminals, and macOS's refuse that rate (IOSSIOSPEED); rx150lab sim --tcp "
        "serves both")
_POSIX = (re.compile(r"openpty|termios|\bimport pty\b|os\.fork\b|SIGALRM|setitimer|killpg|"
                     r"'rx150lab\.sim\.pty'|"
                     r"SIGKILL|os\.kill\([\w.]+, 0\)|\bchmod\(|\.st_mode\b|\bgeteuid|/bin/false|"
                     r"\"/usr/bin:/bin\""),
          "needs what POSIX has and Windows does not (pseudo-terminals, fork, SIGALRM, file "
          "modes, /usr/bin)")


def _source(obj) -> str:
    try:
        return inspect.getsource(obj)
    except (OSError, TypeError):
        return ""


def skip_reason(module: str, sources: list[str], os_name: str) -> str | None:
    """Why a test (in ``module``, whose code and fixtures' code are ``sources``) cannot run on
    ``os_name``, or None."""
    if os_name == "linux" or module in SELF_JUDGED:
        return None
    if module in GRADER_MODULES:
        return GRADER_REASON
    text = "\n".join(sources)
    for (pattern, reason), where in ((_LINUX, "any"), (_PTY, "any"), (_POSIX, "windows")):
        if where in ("any", os_name) and pattern.search(text):
            return reason
    return None


def pytest_collection_modifyitems(config, items):
    # RX150LAB_TEST_AS_OS=windows: judge as on Windows (how this plugin's own test checks it)
    os_name = os.environ.get("RX150LAB_TEST_AS_OS") or system()
    if os_name == "linux":
        return
    for item in items:
        function = getattr(item, "function", None)
        sources = [_source(function)]
        callspec = getattr(item, "callspec", None)   # e.g. test_doctests' module name
        if callspec is not None:
            sources.append(repr(callspec.params))
        info = getattr(item, "_fixtureinfo", None)
        for defs in (info.name2fixturedefs.values() if info else ()):
            sources += [_source(d.func) for d in defs]
        module = item.module.__name__.rpartition(".")[2] if getattr(item, "module", None) \
            else ""
        reason = skip_reason(module, sources, os_name)
        if reason:
            item.add_marker(pytest.mark.skip(reason=f"{os_name}: {reason}"))

"""Where the grader can run student code safely: Linux only, and what to do elsewhere.

The grader contains untrusted notebooks with what only Linux offers: a fork server, resource
limits, ``prctl`` (a subreaper, no_new_privs), Landlock for files and network, ``/proc`` to
find and end every process a submission starts. Windows has no ``fork``; macOS has fork and
resource limits but none of the rest, so a notebook graded there could read and change the
instructor's files and use the network. ``rx150lab grade`` therefore refuses to run
submissions on either and says where to grade instead; building a Gradescope autograder
(``--gradescope-zip``) runs no student code and works everywhere (Gradescope grades on Linux).

>>> refusal("linux") is None
True
>>> "Gradescope" in refusal("macos")
True
"""

from __future__ import annotations

from ..platform_support import system

__all__ = ["refusal"]

_WHERE = ("Grade on Linux instead: a Linux machine or server, WSL 2 on Windows (`wsl --install`, "
          "then pip install rx150lab inside it), or a Linux container; or on Gradescope: "
          "`rx150lab grade --lab LAB --gradescope-zip autograder.zip` builds the autograder on "
          "this computer (it runs no student code), and Gradescope grades on Linux.")


def refusal(os_name: str | None = None) -> str | None:
    """Why submissions cannot be graded on this OS (``os_name``: default this one), or None."""
    os_name = os_name or system()
    if os_name == "linux":
        return None
    if os_name == "windows":
        why = ("the grader runs each notebook in a process forked from a pre-loaded fork server "
               "and confined by Linux's kernel (Landlock, resource limits, /proc); Windows has "
               "no fork and no such confinement, so student code cannot be graded here.")
    elif os_name == "macos":
        why = ("the grader confines student notebooks with Linux's Landlock, prctl and /proc, "
               "which macOS does not have: graded here, a notebook could read and change your "
               "files, reach the network and leave processes behind, so rx150lab does not run "
               "student code on macOS.")
    else:
        why = (f"the grader confines student notebooks with Linux's kernel (Landlock, prctl, "
               f"/proc), which this OS ({os_name}) does not have.")
    return f"{why} {_WHERE}"

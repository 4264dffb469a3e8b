"""What confines a submission on this machine, said in one line at the start of grading, and
the one case the grader refuses: root with no process limit that binds.

The pieces (each its own module) and what stands in when the kernel lacks one:

- a control group per submission (``cgroup``): a process limit and a memory limit that hold
  as root, and one kill for all its processes. Without one: ``RLIMIT_NPROC`` (which binds a
  user, not root) and the supervisor, a child subreaper that kills what the worker leaves;
- namespaces (``namespaces``): no network, its own PID space (the kernel kills every process
  left in it when the supervisor ends), a ``/proc`` that shows only the sandbox;
- a seccomp filter (``seccomp``): no socket of any family, Unix sockets with a path included;
- Landlock (``confine``): the files it may read and write; ``/etc`` only as far as every
  user may read it (not ``/etc/shadow``).
"""

from __future__ import annotations

import os

__all__ = ["describe", "of_server", "root_refusal", "refuse_root_without_limit", "RootRefused"]


class RootRefused(ValueError):
    """Grading as root on a machine where nothing would bound a fork bomb."""


def _gib(n: int) -> str:
    return f"{n / 2**30:.3g} GiB"


def describe(landlock: int, namespaces: list[str], seccomp: bool, cgroups: str,
             sandbox_user: str | None = None, memory_bytes: int | None = None) -> str:
    """The start line: ``containment: cgroup v2 (pids 256, memory 2.25 GiB, kill), ...``."""
    parts = [cgroups if memory_bytes is None else cgroups.replace(
        "memory", f"memory {_gib(memory_bytes)}")]
    if "net" in namespaces:
        parts.append("network namespace")
    parts.append("socket filter (seccomp)" if seccomp else "no socket filter")
    if "pid" in namespaces:
        parts.append("PID namespace" + (" with a private /proc" if "proc" in namespaces
                                        else " (the host's /proc)"))
    parts.append(f"Landlock ABI {landlock}" if landlock else "no Landlock")
    if os.geteuid() == 0:
        who = (f"running as root, student code as {sandbox_user}" if sandbox_user
               else "running as root (student code: uid 0 with every capability dropped)")
    else:
        who = "running as a user" + (" (in a user namespace)" if "user" in namespaces else "")
    return f"containment: {', '.join(parts)}; {who}"


def refuse_root_without_limit(sandbox_user: str | None, binds_pids: bool) -> None:
    """``RootRefused`` when grading as root, without ``--sandbox-user``, on a machine with no
    pids control group: uid 0 is exempt from ``RLIMIT_NPROC``, so a fork bomb would have no
    bound but the machine's."""
    if os.geteuid() != 0 or sandbox_user or binds_pids:
        return
    raise RootRefused(
        "grading as root needs a process limit that binds, and this machine has no pids "
        "control group (cgroup v2 with the pids controller under /sys/fs/cgroup, or cgroup "
        "v1's pids hierarchy); uid 0 is exempt from RLIMIT_NPROC. Run student code as a user "
        "of its own: `useradd --system --no-create-home rx150lab-sandbox`, then grade with "
        "--sandbox-user rx150lab-sandbox (or grade as an unprivileged user)")


def of_server(server, limits) -> str:
    """The start line for a fork server (``runner.ForkServer``) grading with ``limits``."""
    from .cgroup import MEMORY_MARGIN

    groups = server.cgroups
    text = groups.describe() if groups is not None else "no control groups"
    memory = (limits.memory_bytes + MEMORY_MARGIN) if groups is not None and \
        groups.binds_memory and limits.memory_bytes else None
    return describe(server.landlock, server.namespaces, server.seccomp, text,
                    limits.sandbox_user, memory)


def root_refusal(sandbox_user: str | None) -> None:
    """``refuse_root_without_limit`` with what this machine's control groups can do."""
    if os.geteuid() != 0 or sandbox_user:
        return
    from .cgroup import Cgroups

    groups = Cgroups()
    try:
        binds = groups.binds_pids
    finally:
        groups.close()
    refuse_root_without_limit(sandbox_user, binds)

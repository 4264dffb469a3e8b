"""Starting a sandbox in namespaces of its own (Linux): no network, its own processes only.

``spawn(target, cgroup_dirs)`` forks a short-lived launcher that moves itself into the
submission's control groups (``cgroup.join``), then ``unshare``s:

- a **network namespace**: no interface but a loopback that is down, so no packet of any kind
  (UDP to 127.0.0.1 included) leaves the sandbox, and abstract Unix sockets are its own;
- a **PID namespace**: the supervisor is its process 1, the student's code sees only the
  sandbox's processes, and when the supervisor ends the kernel kills every process left in it
  (a double fork, ``setsid``, a process that ignores signals);
- a **mount namespace**, where the supervisor mounts a ``/proc`` of that PID namespace, so
  ``/proc/<the grader's pid>/cmdline`` does not exist in the sandbox;
- as a user (not root), first a **user namespace** mapping only the user's own uid and gid,
  which is what lets an unprivileged process create the others. The sandbox's code gives up the
  capabilities this grants before it runs anything (``confine.drop_privileges``).

The launcher then forks the supervisor (``target``), reports its pid and exits; the supervisor
is reparented to the fork server (a child subreaper). What the kernel refused is left out and
``target`` is told what it got, so a machine without namespaces still grades, less isolated.
"""

from __future__ import annotations

import ctypes
import os
import struct
import sys

__all__ = ["spawn", "probe", "mount_private_proc", "NAMESPACES"]

CLONE_NEWNS = 0x00020000
CLONE_NEWUSER = 0x10000000
CLONE_NEWPID = 0x20000000
CLONE_NEWNET = 0x40000000
_MS_NOSUID, _MS_NODEV, _MS_NOEXEC, _MS_REC, _MS_PRIVATE = 2, 4, 8, 1 << 14, 1 << 18

#: what the sandbox asks for, in the order they are given up when the kernel refuses
NAMESPACES = ("net", "pid", "mount")
_FLAGS = {"net": CLONE_NEWNET, "pid": CLONE_NEWPID, "mount": CLONE_NEWNS}

_libc = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith("linux") else None


def _unshare(flags: int) -> None:
    if _libc is None or _libc.unshare(ctypes.c_int(flags)) != 0:
        err = ctypes.get_errno() if _libc is not None else 38
        raise OSError(err, f"unshare: {os.strerror(err)}")


def _map_own_ids(uid: int, gid: int) -> None:
    with open("/proc/self/setgroups", "w") as f:
        f.write("deny")
    with open("/proc/self/uid_map", "w") as f:
        f.write(f"{uid} {uid} 1")
    with open("/proc/self/gid_map", "w") as f:
        f.write(f"{gid} {gid} 1")


def enter(wanted=NAMESPACES) -> list[str]:
    """Unshare as many of ``wanted`` as the kernel allows (this process's children get the PID
    namespace); returns the ones entered (plus "user" when a user namespace was needed)."""
    if _libc is None:
        return []
    root = os.geteuid() == 0
    uid, gid = os.geteuid(), os.getegid()
    # all, then without the mount namespace (no private /proc), then the network alone
    for names in (tuple(wanted), tuple(n for n in wanted if n != "mount"), ("net",)):
        names = tuple(n for n in names if n in wanted)
        if not names:
            continue
        flags = sum(_FLAGS[n] for n in names)
        if root:
            try:
                _unshare(flags)
                return list(names)
            except OSError:
                continue
        try:
            _unshare(flags | CLONE_NEWUSER)
        except OSError:
            continue
        # in the new user namespace now: without its ids mapped, no file could be made, so a
        # failure here is not tried again with fewer namespaces
        _map_own_ids(uid, gid)
        return ["user", *names]
    return []


def mount_private_proc() -> bool:
    """In a new mount + PID namespace: a /proc that shows only this namespace's processes."""
    if _libc is None:
        return False
    if _libc.mount(None, b"/", None, ctypes.c_ulong(_MS_REC | _MS_PRIVATE), None) != 0:
        return False
    return _libc.mount(b"proc", b"/proc", b"proc",
                       ctypes.c_ulong(_MS_NOSUID | _MS_NODEV | _MS_NOEXEC), None) == 0


def spawn(target, cgroup_dirs: list[str] = (), before=None, wanted=NAMESPACES) -> int:
    """Fork the launcher (see the module docstring); returns the supervisor's pid. ``target``
    is called in the supervisor with the namespaces entered and must not return; ``before``
    runs first in the launcher (to close the fork server's own descriptors). ``OSError`` when
    the fork fails or the control groups could not be joined (nothing runs then). ``wanted``:
    the namespaces to ask for (what ``probe`` found here; none: the supervisor runs in the fork
    server's)."""
    from .cgroup import join

    r, w = os.pipe()
    launcher = os.fork()
    if launcher == 0:   # the launcher: trusted code only
        code = 0
        try:
            os.close(r)
            if before is not None:
                before()
            try:
                join(list(cgroup_dirs))
            except OSError as exc:
                os.write(w, struct.pack("=ii", -1, exc.errno or 1))
                os._exit(0)
            entered = enter(tuple(wanted)) if wanted else []
            supervisor = os.fork()
            if supervisor == 0:
                os.close(w)
                target(entered)
                os._exit(71)
            os.write(w, struct.pack("=ii", supervisor, 0))
        except BaseException:   # noqa: BLE001 - the launcher never unwinds into the server
            code = 70
        os._exit(code)
    os.close(w)
    try:
        data = os.read(r, 8)
    finally:
        os.close(r)
        os.waitpid(launcher, 0)
    if len(data) != 8:
        raise OSError(11, "the sandbox's launcher ended before starting it (out of processes?)")
    pid, err = struct.unpack("=ii", data)
    if pid < 0:
        raise OSError(err, f"could not join the submission's control group: {os.strerror(err)}")
    return pid


def probe() -> list[str]:
    """The namespaces a sandbox gets on this machine ("private /proc" included), tried in a
    throwaway child."""
    if _libc is None:
        return []
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            os.close(r)
            got = enter()
            if "pid" in got:
                inner = os.fork()
                if inner == 0:
                    os._exit(0 if "mount" in got and mount_private_proc() else 1)
                _, status = os.waitpid(inner, 0)
                if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0:
                    got.append("proc")
            os.write(w, ",".join(got).encode())
        finally:
            os._exit(0)
    os.close(w)
    try:
        data = os.read(r, 256)
    finally:
        os.close(r)
        os.waitpid(pid, 0)
    return [n for n in data.decode().split(",") if n]

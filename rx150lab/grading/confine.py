"""Confining a process that is about to run a student's code (Linux).

Called in the sandbox process after it has forked and before any student code runs; nothing
here can be undone by that process afterwards:

- resource limits (``RLIMIT_AS`` memory, CPU time, file size, open files, no core dumps), hard
  and soft alike, so the process cannot raise them again;
- a child subreaper (``PR_SET_CHILD_SUBREAPER``) for the supervisor, so a process the submission
  forks and abandons is reparented to the supervisor, which kills it, instead of escaping;
- when started as root, every capability dropped (and the bounding set cleared), or a switch to
  an unprivileged user;
- ``no_new_privs`` and a Landlock domain (the kernel's unprivileged sandbox, Linux 5.13+):
  read-only access to the Python installation and system libraries, read-write access to the
  scratch directory and to the simulator's pseudo-terminals only, no TCP, no signals or ptrace
  to processes outside the sandbox (the grader). Where the kernel has no Landlock, the rest
  still applies and ``landlock_abi()`` says 0, so the grader can warn.

>>> landlock_abi() >= 0
True
"""

from __future__ import annotations

import ctypes
import os
import sys

try:
    import resource
except ImportError:  # Windows: the grader runs no student code there (grading/platforms.py)
    resource = None

__all__ = ["landlock_abi", "restrict_filesystem", "set_limits", "drop_privileges",
           "set_subreaper", "LandlockError"]

_PR_SET_NO_NEW_PRIVS = 38
_PR_SET_CHILD_SUBREAPER = 36
_PR_SET_PDEATHSIG = 1
_PR_CAPBSET_DROP = 24
_PR_CAP_AMBIENT = 47
_PR_CAP_AMBIENT_CLEAR_ALL = 4

# Landlock (include/uapi/linux/landlock.h); the syscall numbers are the same on every
# architecture that has them (the unified table since Linux 5.13).
_SYS_CREATE_RULESET, _SYS_ADD_RULE, _SYS_RESTRICT_SELF = 444, 445, 446
_CREATE_RULESET_VERSION = 1
_RULE_PATH_BENEATH = 1
_EXECUTE, _WRITE_FILE, _READ_FILE, _READ_DIR = 1 << 0, 1 << 1, 1 << 2, 1 << 3
_MAKE_AND_REMOVE = sum(1 << b for b in range(4, 13))  # remove/make dir, file, sock, fifo, ...
_REFER, _TRUNCATE, _IOCTL_DEV, _RESOLVE_UNIX = 1 << 13, 1 << 14, 1 << 15, 1 << 16
_NET_BIND_TCP, _NET_CONNECT_TCP = 1 << 0, 1 << 1
_SCOPE_ABSTRACT_UNIX_SOCKET, _SCOPE_SIGNAL = 1 << 0, 1 << 1

_libc = ctypes.CDLL(None, use_errno=True) if os.name == "posix" else None  # no libc on Windows


class LandlockError(OSError):
    """The kernel refused a Landlock call it claims to support."""


class _RulesetAttr(ctypes.Structure):
    _fields_ = [("handled_access_fs", ctypes.c_uint64), ("handled_access_net", ctypes.c_uint64),
                ("scoped", ctypes.c_uint64)]


class _PathBeneathAttr(ctypes.Structure):
    _pack_ = 1
    _fields_ = [("allowed_access", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]


def _syscall(number: int, *args) -> int:
    _libc.syscall.restype = ctypes.c_long
    result = _libc.syscall(ctypes.c_long(number), *args)
    if result < 0:
        err = ctypes.get_errno()
        raise LandlockError(err, os.strerror(err))
    return result


def landlock_abi() -> int:
    """The Landlock ABI version this kernel offers (0: none, or not Linux)."""
    if not sys.platform.startswith("linux"):
        return 0
    try:
        return _syscall(_SYS_CREATE_RULESET, None, ctypes.c_size_t(0),
                        ctypes.c_uint32(_CREATE_RULESET_VERSION))
    except LandlockError:
        return 0


def _prctl(option: int, arg: int = 0) -> None:
    if _libc.prctl(option, ctypes.c_ulong(arg), 0, 0, 0) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"prctl({option}): {os.strerror(err)}")


def set_subreaper() -> None:
    """Make this process the reaper of every orphan among its descendants."""
    _prctl(_PR_SET_CHILD_SUBREAPER, 1)


def die_with_parent(sig: int = 9) -> None:
    """Receive ``sig`` when the parent dies (the grader, for the fork server)."""
    if sys.platform.startswith("linux"):
        _prctl(_PR_SET_PDEATHSIG, sig)


def set_limits(memory_bytes: int | None, cpu_s: int | None, file_bytes: int,
               open_files: int = 256, processes: int | None = None) -> None:
    """Hard limits (soft = hard): address space, CPU seconds, largest file, fds, processes."""
    def both(which, value):
        resource.setrlimit(which, (value, value))

    both(resource.RLIMIT_CORE, 0)
    both(resource.RLIMIT_FSIZE, file_bytes)
    both(resource.RLIMIT_NOFILE, open_files)
    if memory_bytes is not None:
        both(resource.RLIMIT_AS, memory_bytes)
    if cpu_s is not None:
        both(resource.RLIMIT_CPU, cpu_s)
    if processes is not None:
        both(resource.RLIMIT_NPROC, processes)


class _CapHeader(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]


class _CapData(ctypes.Structure):
    _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32),
                ("inheritable", ctypes.c_uint32)]


def drop_privileges(uid: int | None = None, gid: int | None = None) -> None:
    """Leave root: switch to ``uid``/``gid`` when given, else keep uid 0 with no capabilities.

    Without capabilities a uid-0 process cannot raise its limits, override file permissions,
    or signal other users' processes; Landlock then confines the files it owns.
    """
    if os.geteuid() != 0:
        if _has_capabilities():   # a user namespace's, as an unprivileged user: give them up
            _clear_capabilities()
        return
    if uid is not None:
        os.setgroups([])
        os.setgid(gid if gid is not None else uid)
        os.setuid(uid)
        return
    _clear_capabilities()


def _has_capabilities() -> bool:
    try:
        with open("/proc/self/status") as f:
            return any(line.startswith(("CapEff:", "CapPrm:")) and int(line.split()[1], 16)
                       for line in f)
    except (OSError, ValueError):
        return True


def _clear_capabilities() -> None:
    for cap in range(64):  # the bounding set: no later exec can regain a capability
        if _libc.prctl(_PR_CAPBSET_DROP, ctypes.c_ulong(cap), 0, 0, 0) != 0:
            break  # past the kernel's last capability (EINVAL)
    _libc.prctl(_PR_CAP_AMBIENT, ctypes.c_ulong(_PR_CAP_AMBIENT_CLEAR_ALL), 0, 0, 0)
    header = _CapHeader(0x20080522, 0)  # _LINUX_CAPABILITY_VERSION_3
    data = (_CapData * 2)()
    if _libc.capset(ctypes.byref(header), data) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"capset: {os.strerror(err)}")


def _fs_rights(abi: int) -> tuple[int, int]:
    """(every filesystem right this ABI handles, the rights of a regular file)."""
    handled = _EXECUTE | _WRITE_FILE | _READ_FILE | _READ_DIR | _MAKE_AND_REMOVE
    file_rights = _EXECUTE | _WRITE_FILE | _READ_FILE
    if abi >= 2:
        handled |= _REFER
    if abi >= 3:
        handled |= _TRUNCATE
        file_rights |= _TRUNCATE
    if abi >= 5:
        handled |= _IOCTL_DEV
        file_rights |= _IOCTL_DEV
    if abi >= 9:   # connecting to a Unix socket by its path: only the sandbox's own
        handled |= _RESOLVE_UNIX
    return handled, file_rights


def restrict_filesystem(read_only: list[str], read_write: list[str],
                        devices: list[str]) -> int:
    """Confine this process (and all it forks) with Landlock; returns the ABI used (0: none).

    ``read_only`` trees may be read and executed; ``read_write`` trees may also be written,
    created and removed; ``devices`` are single files (a pty, /dev/null) opened read-write with
    terminal ioctls. Everything else on the filesystem is refused, as are TCP connections and
    binds (ABI 4+), signals to processes outside this domain (ABI 6+), ptrace of them, and
    connections to Unix sockets with a path outside the read-write trees (ABI 9+).
    """
    abi = landlock_abi()
    _prctl(_PR_SET_NO_NEW_PRIVS, 1)
    if abi == 0:
        return 0
    handled, file_rights = _fs_rights(abi)
    attr = _RulesetAttr(handled, 0, 0)
    size = 8
    if abi >= 4:
        attr.handled_access_net = _NET_BIND_TCP | _NET_CONNECT_TCP
        size = 16
    if abi >= 6:
        attr.scoped = _SCOPE_ABSTRACT_UNIX_SOCKET | _SCOPE_SIGNAL
        size = 24
    ruleset = _syscall(_SYS_CREATE_RULESET, ctypes.byref(attr), ctypes.c_size_t(size),
                       ctypes.c_uint32(0))
    try:
        ro = _EXECUTE | _READ_FILE | _READ_DIR
        for paths, rights in ((read_only, ro), (read_write, handled), (devices, file_rights)):
            for path in paths:
                _add_rule(ruleset, path, rights, file_rights)
        _syscall(_SYS_RESTRICT_SELF, ctypes.c_int(ruleset), ctypes.c_uint32(0))
    finally:
        os.close(ruleset)
    return abi


def _add_rule(ruleset: int, path: str, rights: int, file_rights: int) -> None:
    try:
        fd = os.open(path, os.O_PATH | os.O_CLOEXEC)
    except OSError:
        return  # a path this machine does not have
    try:
        if not os.path.isdir(path):
            rights &= file_rights  # a file takes only file rights (else EINVAL)
        rule = _PathBeneathAttr(rights, fd)
        _syscall(_SYS_ADD_RULE, ctypes.c_int(ruleset), ctypes.c_int(_RULE_PATH_BENEATH),
                 ctypes.byref(rule), ctypes.c_uint32(0))
    finally:
        os.close(fd)

"""No sockets in the sandbox: a seccomp filter on the system calls that make them (Linux).

A network namespace empties the network (no interface but a loopback that is down), but a
Unix socket with a path is a file, and its namespace is the filesystem: a pathname socket the
grader or another program listens on would still answer. So the sandbox may not create a
socket at all:

- ``socket()`` fails with ``EPERM`` for every family (IPv4, IPv6, Unix, netlink, packet...);
- ``socketpair()`` (an unnamed, already connected pair, what ``multiprocessing`` and asyncio's
  self-pipe use) is allowed for stream and seqpacket sockets only: a datagram pair could send
  to another address with ``sendto``;
- ``io_uring_setup()`` fails (io_uring can open sockets without the ``socket`` system call);
- a system call of another ABI (32-bit ``int 0x80``, x32) kills the process, so the filter
  cannot be stepped around.

The filter needs ``no_new_privs`` (``confine.restrict_filesystem`` sets it) and cannot be
removed by the process or its children. Supported on x86-64 and AArch64; ``available()`` says
whether this machine has it.
"""

from __future__ import annotations

import ctypes
import os
import platform
import struct
import sys

__all__ = ["available", "forbid_sockets", "probe", "SeccompError"]

_PR_SET_SECCOMP = 22
_SECCOMP_MODE_FILTER = 2
_RET_KILL_PROCESS = 0x80000000
_RET_ERRNO = 0x00050000
_RET_ALLOW = 0x7FFF0000
# BPF opcodes
_LD_W_ABS = 0x20      # BPF_LD | BPF_W | BPF_ABS
_JEQ_K = 0x15         # BPF_JMP | BPF_JEQ | BPF_K
_JGE_K = 0x35         # BPF_JMP | BPF_JGE | BPF_K
_AND_K = 0x54         # BPF_ALU | BPF_AND | BPF_K
_RET_K = 0x06         # BPF_RET | BPF_K
_X32_BIT = 0x40000000
_AF_UNIX, _SOCK_DGRAM, _SOCK_TYPE_MASK = 1, 2, 0xF

#: (audit arch, socket, socketpair, io_uring_setup) per machine
_ARCHES = {
    "x86_64": (0xC000003E, 41, 53, 425),
    "aarch64": (0xC00000B7, 198, 199, 425),
}


class SeccompError(OSError):
    """The kernel refused the filter."""


def _arch():
    if not sys.platform.startswith("linux"):
        return None
    return _ARCHES.get(platform.machine())


def available() -> bool:
    """True when this machine can take the filter (Linux on x86-64 or AArch64 with seccomp)."""
    if _arch() is None:
        return False
    try:
        with open("/proc/self/status") as f:
            return any(line.startswith("Seccomp:") for line in f)
    except OSError:
        return False


def _program() -> tuple[bytes, int]:
    audit_arch, nr_socket, nr_socketpair, nr_io_uring = _arch()
    x86 = audit_arch == 0xC000003E
    deny = _RET_ERRNO | 1   # EPERM
    prog: list[tuple[int, int, int, int]] = []

    def op(code, k=0, jt=0, jf=0):
        prog.append((code, jt, jf, k))

    op(_LD_W_ABS, 4)                                # seccomp_data.arch
    op(_JEQ_K, audit_arch, 1, 0)
    op(_RET_K, _RET_KILL_PROCESS)                   # another ABI: no way around the filter
    op(_LD_W_ABS, 0)                                # seccomp_data.nr
    if x86:
        op(_JGE_K, _X32_BIT, 0, 1)
        op(_RET_K, _RET_KILL_PROCESS)
    op(_JEQ_K, nr_socket, 0, 1)
    op(_RET_K, deny)
    op(_JEQ_K, nr_io_uring, 0, 1)
    op(_RET_K, deny)
    op(_JEQ_K, nr_socketpair, 1, 0)
    op(_RET_K, _RET_ALLOW)
    op(_LD_W_ABS, 16)                               # args[0]: the family
    op(_JEQ_K, _AF_UNIX, 1, 0)
    op(_RET_K, deny)
    op(_LD_W_ABS, 24)                               # args[1]: the type (and flags)
    op(_AND_K, _SOCK_TYPE_MASK)
    op(_JEQ_K, _SOCK_DGRAM, 0, 1)
    op(_RET_K, deny)
    op(_RET_K, _RET_ALLOW)
    return b"".join(struct.pack("=HBBI", *ins) for ins in prog), len(prog)


class _Fprog(ctypes.Structure):
    _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_void_p)]


def forbid_sockets() -> None:
    """Install the filter on this process (and all it forks); ``SeccompError`` if refused."""
    if _arch() is None:
        raise SeccompError(0, f"no socket filter for {platform.machine()} on {sys.platform}")
    code, n = _program()
    buffer = ctypes.create_string_buffer(code, len(code))
    fprog = _Fprog(n, ctypes.cast(buffer, ctypes.c_void_p))
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_SECCOMP, ctypes.c_ulong(_SECCOMP_MODE_FILTER), ctypes.byref(fprog),
                  0, 0) != 0:
        err = ctypes.get_errno()
        raise SeccompError(err, f"seccomp: {os.strerror(err)}")


def probe() -> bool:
    """True when the filter can be installed here (tried in a throwaway child)."""
    if not available():
        return False
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(38, ctypes.c_ulong(1), 0, 0, 0)   # PR_SET_NO_NEW_PRIVS
            forbid_sockets()
            import socket

            try:
                socket.socket(socket.AF_INET, socket.SOCK_DGRAM).close()
            except PermissionError:
                code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    return os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0

"""What a sandbox may read: the folders this interpreter reads its code from, the system's
read-only trees and devices, and of a tree such as ``/etc`` only what every user may read.

The worker (``sandbox``) grants these to Landlock and nothing else; the preflight
(``preflight``) proves a sandbox user can read the interpreter's folders; the fork server
(``zygote``) computes the public files once, before any submission.
"""

from __future__ import annotations

import functools
import os
import stat
import sys

__all__ = ["python_paths", "public_files", "within", "SYSTEM_READ_ONLY", "SYSTEM_DEVICES"]


def python_paths() -> list[str]:
    """The directories this interpreter reads its code from (read-only in the sandbox)."""
    paths = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
             os.path.dirname(os.path.dirname(os.path.abspath(__file__)))}  # the rx150lab package
    search = [p for p in sys.path if p and os.path.isdir(p)]
    paths.update(search)
    for directory in search:   # a package linked in from elsewhere (Nix, a shared tree)
        try:
            paths.update(e.path for e in os.scandir(directory) if e.is_symlink())
        except OSError:
            pass
    for name in ("numpy", "scipy", "sympy", "matplotlib", "IPython", "dynamixel_sdk", "serial"):
        module = sys.modules.get(name)
        if module is not None and getattr(module, "__file__", None):
            paths.add(os.path.dirname(os.path.dirname(os.path.realpath(module.__file__))))
    paths.add(os.path.dirname(os.path.realpath(sys.executable)))
    return sorted({os.path.realpath(p) for p in paths if os.path.exists(p)})


SYSTEM_READ_ONLY = ["/usr", "/lib", "/lib64", "/lib32", "/bin", "/sbin", "/proc",
                    "/sys/devices/system/cpu"]
SYSTEM_DEVICES = ["/dev/null", "/dev/zero", "/dev/full", "/dev/urandom", "/dev/random"]


@functools.cache
def _public_tree(top: str) -> tuple[bool, tuple[str, ...]]:
    try:
        st = os.lstat(top)
    except OSError:
        return True, ()
    if stat.S_ISLNK(st.st_mode):
        return True, ()   # its target is granted (or not) on its own
    if not stat.S_ISDIR(st.st_mode):
        return bool(st.st_mode & stat.S_IROTH), (top,) if st.st_mode & stat.S_IROTH else ()
    if st.st_mode & (stat.S_IROTH | stat.S_IXOTH) != (stat.S_IROTH | stat.S_IXOTH):
        return False, ()
    try:
        entries = sorted(os.listdir(top))
    except OSError:
        return False, ()
    whole, parts = True, []
    for name in entries:
        ok, found = _public_tree(os.path.join(top, name))
        whole = whole and ok
        parts.extend(found)
    return (True, (top,)) if whole else (False, tuple(parts))


def public_files(top: str) -> list[str]:
    """The largest trees and files under ``top`` that every user of the machine may read
    (Landlock grants those and nothing else of ``/etc``: not ``/etc/shadow``, not a private
    key, not the sudoers, even for a sandbox that runs as uid 0). Computed once per process."""
    return list(_public_tree(os.path.realpath(top))[1])


def within(path: str, tree: str) -> bool:
    """``path`` is ``tree`` or inside it (then ``tree`` must not be readable)."""
    try:
        return os.path.commonpath([path, tree]) == tree
    except ValueError:
        return False

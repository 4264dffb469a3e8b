"""A control group per submission (Linux): a process limit that binds, root included, a memory
limit for the whole sandbox, and one call that kills every process in it.

``RLIMIT_NPROC`` counts a user's processes and uid 0 is exempt from it, so it cannot stop a
fork bomb of code graded as root, and with a shared sandbox user one submission's bomb would
starve the others. A control group counts the processes *in it*, whoever runs them:

- cgroup v2 (``/sys/fs/cgroup`` of type ``cgroup2``): one directory per submission with
  ``pids.max``, ``memory.max`` (``memory.swap.max`` 0) and ``cgroup.kill`` (Linux 5.14+);
- cgroup v1 or a hybrid layout: a directory in each of the ``pids``, ``memory`` and ``freezer``
  hierarchies (and the v2 one, for ``cgroup.kill``), whichever this machine mounts.

The grader creates the directories (``Cgroups.create``); the sandbox's first process writes
itself into each ``cgroup.procs`` (``join``) before it starts anything, so every process of the
submission is counted from the start; ``kill`` ends them all (frozen first, so a process cannot
fork while the others are being killed), ``remove`` takes the directories away. Everything is
created under the grader's own control group (its limits still hold), or, where cgroup v2 does
not let a busy group have children with controllers, under the hierarchy's root.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass, field

__all__ = ["Cgroups", "SubmissionCgroup", "join", "PIDS_MAX"]

#: processes (threads included) one submission may have at once
PIDS_MAX = 256
#: the sandbox's memory: the worker's own limit plus this, for the supervisor and its children
MEMORY_MARGIN = 256 * 2**20
_ROOT = "/sys/fs/cgroup"


@dataclass
class _Hierarchy:
    mount: str
    version: int                 # 1 or 2
    controllers: frozenset[str]  # v1: the controllers bound to it; v2: those we may use
    base: str = ""               # where this grader's groups go


def _read(path: str) -> str:
    with open(path) as f:
        return f.read()


def _write(path: str, text: str) -> None:
    with open(path, "w") as f:
        f.write(text)


def _mounts() -> list[tuple[str, str, str, str]]:
    """(mount point, root inside the hierarchy, fs type, super options) of cgroup mounts."""
    found = []
    try:
        lines = _read("/proc/self/mountinfo").splitlines()
    except OSError:
        return found
    for line in lines:
        left, _, right = line.partition(" - ")
        fields, tail = left.split(), right.split()
        if len(fields) >= 5 and len(tail) >= 3 and tail[0] in ("cgroup", "cgroup2"):
            found.append((fields[4].replace("\\040", " "), fields[3], tail[0], tail[2]))
    return found


def _own_paths() -> dict[str, str]:
    """This process's group in each hierarchy: {"2": path} for v2, {controller: path} for v1."""
    own = {}
    try:
        lines = _read("/proc/self/cgroup").splitlines()
    except OSError:
        return own
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        if parts[0] == "0" and parts[1] == "":
            own["2"] = parts[2]
        for name in parts[1].split(","):
            if name:
                own[name] = parts[2]
    return own


def _inside(mount: str, root: str, path: str) -> str:
    rel = os.path.relpath(path, root) if root != "/" else path.lstrip("/")
    return os.path.normpath(os.path.join(mount, rel if rel != "." else ""))


def _v2_controllers(directory: str) -> set[str]:
    try:
        return set(_read(os.path.join(directory, "cgroup.controllers")).split())
    except OSError:
        return set()


def _v2_base(mount: str, own: str, wanted: set[str]) -> tuple[str, set[str]]:
    """A v2 group this grader may make children with ``wanted`` controllers in: its own
    (if the kernel lets it delegate them), else the root; the controllers it got."""
    fallback = ("", set())
    for candidate in (own, mount):
        if not os.access(candidate, os.W_OK):
            continue
        have = _v2_controllers(candidate) & wanted
        control = os.path.join(candidate, "cgroup.subtree_control")
        try:
            enabled = set(_read(control).split())
            missing = have - enabled
            if missing:
                _write(control, " ".join("+" + c for c in sorted(missing)))
            return candidate, have
        except OSError:   # a group with processes cannot delegate controllers (EBUSY)
            if not fallback[0]:
                fallback = (candidate, set())   # children without controllers: kill only
    return fallback


def _hierarchies() -> list[_Hierarchy]:
    own = _own_paths()
    found = []
    for mount, root, fstype, options in _mounts():
        if fstype == "cgroup2":
            path = _inside(mount, root, own.get("2", "/"))
            base, controllers = _v2_base(mount, path, {"pids", "memory"})
            if base:
                found.append(_Hierarchy(mount, 2, frozenset(controllers), base))
        else:
            names = {o for o in options.split(",") if o in ("pids", "memory", "freezer")}
            for name in names:
                if name in own:
                    base = _inside(mount, root, own[name])
                    if os.access(base, os.W_OK):
                        found.append(_Hierarchy(mount, 1, frozenset(names), base))
                    break
    return found


@dataclass
class SubmissionCgroup:
    """One submission's groups: a directory per hierarchy (the supervisor and all below it),
    and in the hierarchies that can kill or freeze, a ``worker`` directory inside it that the
    worker joins, so its processes can be ended without the supervisor that reports on them."""

    dirs: list[str]
    pids: str | None = None       # the directory holding pids.max
    memory: str | None = None
    kill_file: str | None = None  # a v2 cgroup.kill (the whole submission)
    freezer: tuple[str, int] | None = None   # (directory, cgroup version)
    worker_dirs: list[str] = field(default_factory=list)
    worker_kill_file: str | None = None
    worker_freezer: tuple[str, int] | None = None
    _removed: bool = field(default=False, repr=False)

    def procs(self, dirs: list[str] | None = None) -> set[int]:
        """Every process in ``dirs`` (default: all the submission's groups) now, as the grader
        sees their pids."""
        found: set[int] = set()
        for d in (self.dirs + self.worker_dirs) if dirs is None else dirs:
            try:
                found.update(int(p) for p in _read(os.path.join(d, "cgroup.procs")).split())
            except (OSError, ValueError):
                pass
        return found

    def forks_refused(self) -> int:
        """How many times a fork in the group hit ``pids.max`` (0 without a pids group)."""
        if self.pids is None:
            return 0
        try:
            for line in _read(os.path.join(self.pids, "pids.events")).splitlines():
                key, _, value = line.partition(" ")
                if key == "max":
                    return int(value)
        except (OSError, ValueError):
            pass
        return 0

    @staticmethod
    def _freeze(freezer: tuple[str, int] | None, frozen: bool) -> bool:
        if freezer is None:
            return False
        directory, version = freezer
        try:
            if version == 2:
                _write(os.path.join(directory, "cgroup.freeze"), "1" if frozen else "0")
                events = os.path.join(directory, "cgroup.events")
                want = f"frozen {int(frozen)}"
                check = lambda: want in _read(events).splitlines()   # noqa: E731
            else:
                state = os.path.join(directory, "freezer.state")
                _write(state, "FROZEN" if frozen else "THAWED")
                want = "FROZEN" if frozen else "THAWED"
                check = lambda: _read(state).strip() == want   # noqa: E731
            deadline = time.monotonic() + 2.0
            while not check():
                if time.monotonic() > deadline:
                    return False
                time.sleep(0.002)
            return True
        except OSError:
            return False

    def _kill_all_in(self, kill_file, freezer, dirs, keep: set[int] = frozenset()) -> int:
        if kill_file is not None and not keep:
            try:
                _write(kill_file, "1")   # the kernel's: forks racing with it are killed too
                return 1
            except OSError:
                pass
        frozen = self._freeze(freezer, True)
        killed = 0
        deadline = time.monotonic() + 5.0
        try:
            while True:
                victims = {p for p in self.procs(dirs) - keep if not _zombie(p)}
                for pid in victims:
                    try:
                        os.kill(pid, signal.SIGKILL)
                        killed += 1
                    except ProcessLookupError:
                        pass
                if not victims or frozen or time.monotonic() > deadline:
                    break
                time.sleep(0.005)
        finally:
            if freezer is not None:
                self._freeze(freezer, False)   # even if freezing did not finish in time
        return killed

    def kill_worker(self) -> None:
        """SIGKILL the worker and every process it started; the supervisor lives on."""
        if self.worker_dirs:
            self._kill_all_in(self.worker_kill_file, self.worker_freezer, self.worker_dirs)
        else:   # no group of its own: everything in the submission's but the supervisor
            self._kill_all_in(None, self.freezer, self.dirs, keep=self._supervisors())

    def _supervisors(self) -> set[int]:
        """The submission's supervisor: the one process in the group whose parent is not."""
        procs = self.procs()
        keep = set()
        for pid in procs:
            try:
                with open(f"/proc/{pid}/stat", "rb") as f:
                    stat = f.read()
                if int(stat[stat.rfind(b")") + 2:].split()[1]) not in procs:
                    keep.add(pid)
            except (OSError, ValueError, IndexError):
                pass
        return keep

    def kill(self) -> None:
        """SIGKILL every process in the group (``cgroup.kill``, else frozen and one by one)."""
        self._kill_all_in(self.kill_file, self.freezer, None)

    def remove(self, timeout: float = 3.0) -> bool:
        """Kill what is left and remove the directories; False if a group stayed busy."""
        if self._removed:
            return True
        self.kill()
        deadline = time.monotonic() + timeout
        left = list(self.worker_dirs) + list(self.dirs)   # the inner ones first
        while left:
            for d in list(left):
                try:
                    os.rmdir(d)
                    left.remove(d)
                except FileNotFoundError:
                    left.remove(d)
                except OSError:
                    pass
            if not left:
                break
            if time.monotonic() > deadline:
                return False
            self.kill()
            time.sleep(0.01)
        self._removed = True
        return True


def _zombie(pid: int) -> bool:
    """Dead but not yet reaped (killing it again counts nothing)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
        return stat[stat.rfind(b")") + 2:stat.rfind(b")") + 3] in (b"Z", b"X")
    except OSError:
        return True


def _remove_tree(top: str) -> None:
    """Kill what is in ``top`` and below, then remove it, innermost first."""
    for directory, subdirs, _ in sorted(os.walk(top), key=lambda w: -w[0].count(os.sep)):
        del subdirs
        kill = os.path.join(directory, "cgroup.kill")
        SubmissionCgroup([directory], kill_file=kill if os.path.exists(kill) else None).remove(
            timeout=1.0)


def _sweep(base: str) -> None:
    """Remove the groups of graders that ended without removing theirs (killed with SIGKILL:
    the out-of-memory killer, a lane that stopped answering)."""
    try:
        entries = os.listdir(base)
    except OSError:
        return
    for entry in entries:
        name, _, pid = entry.partition("-")
        if name != "rx150lab" or not pid.isdigit() or int(pid) == os.getpid():
            continue
        if os.path.exists(f"/proc/{pid}"):
            continue   # a grader still running (or a process that took its pid: left alone)
        _remove_tree(os.path.join(base, entry))


def join(dirs: list[str]) -> None:
    """Move this process into each of ``dirs`` (called by the sandbox's first process)."""
    me = str(os.getpid())
    for d in dirs:
        _write(os.path.join(d, "cgroup.procs"), me)


class Cgroups:
    """This grader's control groups, one per submission under ``rx150lab-<pid>``."""

    def __init__(self, pids_max: int = PIDS_MAX):
        self.pids_max = pids_max
        self._parents: list[str] = []
        self._count = 0
        self._hierarchies = [h for h in _hierarchies() if self._make_parent(h)]
        self.kill_at_once = any(h.version == 2 for h in self._hierarchies)
        self.binds_pids = any("pids" in h.controllers for h in self._hierarchies)
        self.binds_memory = any("memory" in h.controllers for h in self._hierarchies)
        self.freezes = any(h.version == 2 or "freezer" in h.controllers
                           for h in self._hierarchies)

    def _make_parent(self, h: _Hierarchy) -> bool:
        _sweep(h.base)
        parent = os.path.join(h.base, f"rx150lab-{os.getpid()}")
        try:
            os.makedirs(parent, exist_ok=True)
            if h.version == 2 and not os.path.exists(os.path.join(parent, "cgroup.kill")):
                raise OSError("cgroup.kill needs Linux 5.14")
            if h.version == 2 and h.controllers:
                _write(os.path.join(parent, "cgroup.subtree_control"),
                       " ".join("+" + c for c in sorted(h.controllers)))
        except OSError:
            try:
                os.rmdir(parent)
            except OSError:
                pass
            return False
        h.base = parent
        self._parents.append(parent)
        return True

    @property
    def usable(self) -> bool:
        """True when groups can be made at all (at least one hierarchy)."""
        return bool(self._hierarchies)

    def describe(self) -> str:
        """What a submission's group does here, in words (the grader's start line)."""
        if not self._hierarchies:
            return "no control groups"
        version = "v2" if all(h.version == 2 for h in self._hierarchies) else (
            "v1" if all(h.version == 1 for h in self._hierarchies) else "v1+v2")
        what = []
        if self.binds_pids:
            what.append(f"pids {self.pids_max}")
        if self.binds_memory:
            what.append("memory")
        what.append("kill" if self.kill_at_once else "freeze+kill" if self.freezes
                    else "kill one by one")
        return f"cgroup {version} ({', '.join(what)})"

    def create(self, memory_bytes: int | None) -> SubmissionCgroup:
        """A fresh group for one submission (``OSError`` if the kernel refuses)."""
        self._count += 1
        group = SubmissionCgroup([])
        try:
            for h in self._hierarchies:
                d = os.path.join(h.base, f"s{self._count}")
                os.mkdir(d)
                group.dirs.append(d)
                if h.version == 2 or "freezer" in h.controllers:
                    w = os.path.join(d, "worker")
                    os.mkdir(w)
                    group.worker_dirs.append(w)
                if h.version == 2:
                    group.kill_file = os.path.join(d, "cgroup.kill")
                    group.freezer = (d, 2)
                    group.worker_kill_file = os.path.join(w, "cgroup.kill")
                    group.worker_freezer = (w, 2)
                elif "freezer" in h.controllers and group.freezer is None:
                    group.freezer = (d, 1)
                    group.worker_freezer = group.worker_freezer or (w, 1)
                if "pids" in h.controllers:
                    _write(os.path.join(d, "pids.max"), str(self.pids_max))
                    group.pids = d
                if "memory" in h.controllers and memory_bytes:
                    self._limit_memory(d, h.version, memory_bytes + MEMORY_MARGIN)
                    group.memory = d
        except OSError:
            group.remove()
            raise
        return group

    @staticmethod
    def _limit_memory(d: str, version: int, limit: int) -> None:
        if version == 2:
            _write(os.path.join(d, "memory.max"), str(limit))
            try:
                _write(os.path.join(d, "memory.swap.max"), "0")
            except OSError:
                pass   # no swap accounting: the limit then counts memory only
            return
        _write(os.path.join(d, "memory.limit_in_bytes"), str(limit))
        try:
            _write(os.path.join(d, "memory.memsw.limit_in_bytes"), str(limit))
        except OSError:
            pass

    def close(self) -> None:
        """Remove this grader's parent groups (each submission's group is removed first)."""
        for parent in self._parents:
            for entry in os.listdir(parent) if os.path.isdir(parent) else ():
                path = os.path.join(parent, entry)
                if os.path.isdir(path):   # a submission's group left behind: kill, remove
                    kill = os.path.join(path, "cgroup.kill")
                    worker = os.path.join(path, "worker")
                    SubmissionCgroup([path], kill_file=kill if os.path.exists(kill) else None,
                                     worker_dirs=[worker] if os.path.isdir(worker) else []
                                     ).remove()
            try:
                os.rmdir(parent)
            except OSError:
                pass
        self._parents.clear()

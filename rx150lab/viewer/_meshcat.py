"""meshcat 0.3.2, wrapped so that none of its known bugs reaches a user.

- ``import meshcat`` warns (pyzmq's deprecated ``zmq.eventloop.ioloop``), which breaks
  ``python -W error``: imported here, when a view first needs it, with that one warning
  silenced.
- Commands with float32 or integer numpy values are refused by its msgpack encoder: ``plain``
  turns every numpy value into Python floats and lists before packing.
- Its server subprocess binds the web port on every interface, never reads its stdout/stderr
  pipes (so it deadlocks after some hundred browser connections), blocks every call forever once
  it dies (no zmq timeout), ``close()`` raises, and a parent killed by a signal orphans it. We
  start the server ourselves (``rx150lab.viewer._server``): web port on 127.0.0.1, output to a
  log file, a watchdog that exits when its parent is gone; the client (``ZmqLink``) has
  timeouts, says when the server died, and ``close()`` kills and reaps the process.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import tempfile
import threading
import time
import warnings
import weakref
from pathlib import Path

import numpy as np
import umsgpack
import zmq

from ..platform_support import detached


class _Later:
    """A module imported on first use: meshcat's import (its server's tornado and more, a
    quarter of a second) is paid by the first view drawn, not by every ``import rx150lab``."""

    def __init__(self, name: str):
        self._name, self._module = name, None

    def __getattr__(self, attr: str):
        if self._module is None:
            import importlib

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                self._module = importlib.import_module(self._name)
        return getattr(self._module, attr)


meshcat = _Later("meshcat")   # the package: geometry, animation and the viewer's JS bundle
mc_animation = _Later("meshcat.animation")
mc_geometry = _Later("meshcat.geometry")

__all__ = ["ViewerError", "ViewerServerError", "plain", "pack", "pack_transform",
           "transform_command", "viewer_js", "ZmqLink",
           "mc_geometry", "mc_animation"]


class ViewerError(RuntimeError):
    """The 3D viewer could not do what was asked; the message says why and what to do."""


class ViewerServerError(ViewerError):
    """The meshcat server process died or stopped answering."""


def plain(x):
    """A command with every numpy value made a Python float/int/list (meshcat's packer refuses
    float32 and numpy integers).

    >>> plain({"matrix": np.eye(2, dtype=np.float32), "n": np.int64(3)})
    {'matrix': [[1.0, 0.0], [0.0, 1.0]], 'n': 3}
    """
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "iub":
            return x.tolist()
        return x.astype(float).tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def pack(command: dict) -> bytes:
    """msgpack bytes of a lowered meshcat command (what the JS viewer's handle_command takes)."""
    return umsgpack.packb(plain(command))


def _msgpack_str(b: bytes) -> bytes:
    n = len(b)
    if n < 32:
        return bytes([0xA0 | n]) + b
    if n < 256:
        return b"\xd9" + bytes([n]) + b
    return b"\xda" + n.to_bytes(2, "big") + b


_DOUBLES = np.dtype([("tag", "u1"), ("value", ">f8")])
_TRANSFORM_HEAD = (b"\x83" + _msgpack_str(b"type") + _msgpack_str(b"set_transform")
                   + _msgpack_str(b"path"))


def pack_transform(path: str, T) -> bytes:
    """``pack(transform_command(path, T))``, byte for byte, without the pure-Python packer: the
    one command a live view sends every frame.

    >>> T = np.arange(16.0).reshape(4, 4)
    >>> pack_transform("/meshcat/a", T) == pack(transform_command("/meshcat/a", T))
    True
    """
    m = np.empty(16, dtype=_DOUBLES)
    m["tag"] = 0xCB  # float 64
    m["value"] = np.asarray(T, dtype=float).T.reshape(16)
    return (_TRANSFORM_HEAD + _msgpack_str(path.encode()) + _msgpack_str(b"matrix")
            + b"\xdc\x00\x10" + m.tobytes())


def transform_command(path: str, T) -> dict:
    """A ``set_transform`` command; meshcat wants the matrix column-major as 16 floats."""
    return {"type": "set_transform", "path": path,
            "matrix": np.asarray(T, dtype=float).T.reshape(16).tolist()}


_VIEWER_JS: str | None = None


def viewer_js() -> str:
    """meshcat's bundled viewer (three.js + the meshcat scene code, ~850 kB), read once."""
    global _VIEWER_JS
    if _VIEWER_JS is None:
        path = Path(meshcat.viewer_assets_path()) / "dist" / "main.min.js"
        _VIEWER_JS = path.read_text(encoding="utf-8")
    return _VIEWER_JS


# -- the zmq server -----------------------------------------------------------------------------

_CONTEXT: zmq.Context | None = None


def _context() -> zmq.Context:
    global _CONTEXT
    if _CONTEXT is None:
        _CONTEXT = zmq.Context()
    return _CONTEXT


_LIVE: weakref.WeakSet = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    for link in list(_LIVE):
        link.close()


class ZmqLink:
    """A meshcat server we own, and a client that never blocks forever.

    Commands are pipelined (a DEALER socket against the server's REP): a frame of several
    transforms costs one wait, not one round trip each. Every wait has ``timeout_s``; if the
    server does not answer, the error says whether it died (with the end of its log) or hangs.
    """

    def __init__(self, timeout_s: float = 5.0, start_timeout_s: float = 20.0):
        self.timeout_s = float(timeout_s)
        self._lock = threading.Lock()
        self._log_dir = tempfile.mkdtemp(prefix="rx150lab-meshcat-")
        self.log_path = Path(self._log_dir) / "server.log"
        log = open(self.log_path, "wb")  # noqa: SIM115 (handed to the child)
        env = dict(os.environ, PYTHONWARNINGS="ignore::DeprecationWarning")
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-u", "-m", "rx150lab.viewer._server"],
                # stdin: a pipe we never write, whose end tells the server we are gone
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, env=env,
                # its own session (process group on Windows): interrupting a notebook cell
                # must not take the server down; its watchdogs end it when we are gone
                **detached())
        finally:
            log.close()
        self._closed = False
        _LIVE.add(self)
        self._finalizer = weakref.finalize(self, _kill, self.proc)
        # not at exit by itself: weakref's exit hook runs before the viewers' own, and would kill
        # the server under a view still following the arm (a false "server exited" at the end of
        # every script); the viewers' exit hook closes their links first, then ours the rest
        self._finalizer.atexit = False
        try:
            self.zmq_url, self.web_url = self._read_urls(start_timeout_s)
        except BaseException:
            self.close()
            raise
        self._connect()

    def _read_urls(self, timeout_s: float) -> tuple[str, str]:
        urls: dict[str, str] = {}

        def reader():
            for raw in self.proc.stdout:
                line = raw.decode("utf-8", "replace").strip()
                key, _, value = line.partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
                if len(urls) == 2:
                    break

        t = threading.Thread(target=reader, daemon=True)
        t.start()
        t.join(timeout_s)
        self.proc.stdout.close()  # the server sends everything after its URLs to its log
        if len(urls) != 2:
            code = self.proc.poll()
            what = f"exited with code {code}" if code is not None else \
                f"did not start within {timeout_s:g} s"
            raise ViewerServerError(
                f"the meshcat server {what}. Its log ({self.log_path}) ends with:\n"
                f"{self.log_tail()}\nUse Viewer(..., mode='widget') in a notebook, or "
                f"mode='off' to draw nothing.")
        return urls["zmq_url"], urls["web_url"]

    def _connect(self) -> None:
        sock = _context().socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.SNDTIMEO, int(self.timeout_s * 1000))
        sock.connect(self.zmq_url)
        self._sock = sock
        self._poller = zmq.Poller()
        self._poller.register(sock, zmq.POLLIN)

    def log_tail(self, n: int = 2000) -> str:
        try:
            text = self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return "(no log)"
        return text[-n:].strip() or "(empty)"

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return not self._closed and self.proc.poll() is None

    def _dead(self, doing: str) -> ViewerServerError:
        code = self.proc.poll()
        if code is not None:
            why = f"exited (code {code}) while {doing}"
        else:
            why = f"did not answer within {self.timeout_s:g} s while {doing}"
        return ViewerServerError(
            f"the meshcat server (pid {self.proc.pid}) {why}. Its log ends with:\n"
            f"{self.log_tail(600)}\nClose this viewer (viewer.close()) and make a new one.")

    def request(self, frames: list[list[bytes]], doing: str = "drawing") -> list[bytes]:
        """Send each multipart request, then wait for every reply (in order)."""
        with self._lock:
            if self._closed:
                raise ViewerError("this viewer is closed; make a new Viewer(...)")
            if self.proc.poll() is not None:
                raise self._dead(doing)
            try:
                for parts in frames:
                    self._sock.send_multipart([b"", *parts])
            except zmq.Again:
                raise self._dead(doing) from None
            replies = []
            deadline = time.monotonic() + self.timeout_s
            while len(replies) < len(frames):
                left = deadline - time.monotonic()
                if left <= 0 or not self._poller.poll(max(1, int(left * 1000))):
                    # a half-answered batch leaves replies in flight: start a fresh socket
                    self._sock.close(0)
                    self._connect()
                    raise self._dead(doing)
                msg = self._sock.recv_multipart()
                replies.append(msg[-1])
            return replies

    def send_commands(self, commands: list[dict], doing: str = "drawing") -> None:
        frames = [[c["type"].encode(), c["path"].encode(), pack(c)] for c in commands]
        for reply in self.request(frames, doing):
            if reply != b"ok":
                raise ViewerError(f"the meshcat server refused a command: {reply!r}")

    def scene_html(self) -> str:
        return self.request([[b"get_scene"]], "exporting the scene")[0].decode("utf-8")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        sock = getattr(self, "_sock", None)
        if sock is not None:
            sock.close(0)
        self._finalizer()
        _LIVE.discard(self)


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:  # pragma: no cover - a process that ignores SIGKILL
        pass
    for pipe in (proc.stdin, proc.stdout):
        if pipe is not None and not pipe.closed:
            pipe.close()

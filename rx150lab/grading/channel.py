"""The grader's line of JSON messages to and from a sandbox (one object per line, over pipes).

Only JSON crosses, parsed strictly and within hard limits (``limits.loads``: size, nesting depth
and item count measured on the raw bytes before anything is decoded; no NaN literals): the
grader never unpickles or evaluates anything the sandbox sends. A sandbox can write garbage, or
nothing, into its end; the grader's side then sees ``ChannelError`` (with the reason) or
``ChannelTimeout`` and grades on.

>>> r, w = os.pipe()
>>> Channel(None, w).send({"ev": "ready"}); Channel(r, None).recv(1.0)
{'ev': 'ready'}
"""

from __future__ import annotations

import json
import os
import select
import time

from .limits import JSONRefused, loads

__all__ = ["Channel", "ChannelError", "ChannelClosed", "ChannelTimeout", "MAX_MESSAGE"]

#: the largest message the grader accepts (a value holds at most a million numbers)
MAX_MESSAGE = 64 * 1024 * 1024


class ChannelError(Exception):
    """The other end sent something that is not a message."""


class ChannelClosed(ChannelError):
    """The other end closed its side (the process ended)."""


class ChannelTimeout(Exception):
    """No message arrived in time."""


class Channel:
    """Newline-delimited JSON over a read fd and a write fd (either may be None)."""

    def __init__(self, read_fd: int | None, write_fd: int | None):
        self.read_fd = read_fd
        self.write_fd = write_fd
        self._buffer = bytearray()

    def send(self, message: dict) -> None:
        data = json.dumps(message, allow_nan=False, separators=(",", ":")).encode() + b"\n"
        view = memoryview(data)
        while view:
            n = os.write(self.write_fd, view)
            view = view[n:]

    def recv(self, timeout: float | None = None) -> dict:
        """The next message; ``ChannelTimeout`` after ``timeout`` s (None: wait forever)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            end = self._buffer.find(b"\n")
            if end >= 0:
                line = bytes(self._buffer[:end])
                del self._buffer[:end + 1]
                return self._parse(line)
            if len(self._buffer) > MAX_MESSAGE:
                self._buffer.clear()  # a flood, not a message: the channel is unusable
                raise ChannelClosed(f"a message longer than {MAX_MESSAGE // 2**20} MiB")
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ChannelTimeout()
                ready, _, _ = select.select([self.read_fd], [], [], left)
                if not ready:
                    raise ChannelTimeout()
            try:
                chunk = os.read(self.read_fd, 1 << 20)
            except BlockingIOError:
                continue
            except OSError as exc:
                raise ChannelClosed(str(exc)) from None
            if not chunk:
                raise ChannelClosed("the process closed its end")
            self._buffer += chunk

    @staticmethod
    def _parse(line: bytes) -> dict:
        try:
            message = loads(line, max_bytes=MAX_MESSAGE, what="the line")
        except JSONRefused as exc:
            raise ChannelError(f"not a message: {exc}") from None
        if not isinstance(message, dict):
            raise ChannelError("not a message (not a JSON object)")
        return message

    def close(self) -> None:
        for fd in (self.read_fd, self.write_fd):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.read_fd = self.write_fd = None

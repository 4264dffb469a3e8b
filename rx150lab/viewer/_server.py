"""The meshcat server process the viewer starts (``python -m rx150lab.viewer._server``).

meshcat's own ``ZMQWebSocketBridge``, with three changes: the web port listens on 127.0.0.1 only
(meshcat binds every interface, so anyone on the network could watch or drive the scene), the
process writes nothing to the pipe its parent reads once it has printed its two URLs (meshcat's
parent never drains it, and the server hangs once the pipe is full), a browser that vanished
does not break the next command, and a watchdog ends the process when its parent is gone
(meshcat's server lives on, holding its ports, after a killed kernel).
"""

from __future__ import annotations

import os
import sys
import threading
import time
import warnings

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    from meshcat.servers.zmqserver import ZMQWebSocketBridge
    from tornado.websocket import WebSocketClosedError

WATCHDOG_PERIOD_S = 0.5


class LocalBridge(ZMQWebSocketBridge):
    """meshcat's bridge with its web server bound to ``host`` (127.0.0.1) instead of 0.0.0.0,
    and which survives a browser that went away without closing its websocket (meshcat's own
    raises WebSocketClosedError in the middle of a command, never answers it, and its client
    then waits forever)."""

    def forward_to_websockets(self, frames):
        _cmd, _path, data = frames
        for ws in list(self.websocket_pool):
            try:
                ws.write_message(data, binary=True)
            except WebSocketClosedError:
                self.websocket_pool.discard(ws)

    def make_app(self):
        app = super().make_app()
        listen = app.listen

        def listen_on_host(port, **kwargs):
            return listen(port, address=self.host, **kwargs)

        app.listen = listen_on_host
        return app


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(WATCHDOG_PERIOD_S)
        if os.getppid() != parent:
            os._exit(0)


def _watch_stdin() -> None:
    # The viewer holds our stdin pipe open: its end means the viewer is gone, on every OS
    # (Windows does not reparent an orphan, so getppid() alone never changes there).
    try:
        while sys.stdin.buffer.read(4096):
            pass
    except (OSError, ValueError):
        pass
    os._exit(0)


def main() -> None:
    parent = os.getppid()
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if sys.stdin is not None and not sys.stdin.isatty():
        threading.Thread(target=_watch_stdin, daemon=True).start()
    bridge = LocalBridge(host="127.0.0.1")
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    # from now on stdout goes where stderr goes (the log file): nobody reads the pipe any more
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()

"""``rx150lab sim``: a simulated RX150 served until Ctrl-C, on a pseudo-terminal or a TCP port.

Linux and macOS serve it on a pseudo-terminal (``pty``) by default, which any DYNAMIXEL
program opens like a U2D2; Windows has none, so there (and anywhere with ``tcp_port``) it is
served on 127.0.0.1 (``tcp``), which pyserial and ``open_port`` open as
``socket://127.0.0.1:PORT``. ``NO_PTY_HELP`` is what a Windows user is told instead, and
``MACOS_PTY_NOTE`` why Python programs on macOS want the TCP port too.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading

from ..platform_support import has_pty, is_macos

__all__ = ["serve_until_stopped", "NO_PTY_HELP", "MACOS_PTY_NOTE", "can_serve"]

NO_PTY_HELP = (
    "`rx150lab sim` serves the simulator on a pseudo-terminal, which Windows does not have. "
    "Instead:\n"
    "  - in Python and the lab notebooks the simulator runs in-process: Arm(), or "
    "ServoBus(open_port('sim'));\n"
    "  - for another DYNAMIXEL program, serve it on a loopback TCP port: `rx150lab sim --tcp "
    "8150`, then open socket://127.0.0.1:8150 (rx150lab.dynamixel.open_port, `rx150lab scan "
    "--port socket://127.0.0.1:8150`, or pyserial's serial_for_url).")


#: why a pty on macOS does not suit pyserial at the RX150's rate
MACOS_PTY_NOTE = (
    "Note (macOS): pyserial, and so dynamixel_sdk, sets 1 Mbps with an IOKit call "
    "(IOSSIOSPEED) that pseudo-terminals do not support, so a Python program opening this pty "
    "at 1 Mbps fails; serve the simulator with `rx150lab sim --tcp 8150` for those and open "
    "socket://127.0.0.1:8150.")


def can_serve(tcp_port: int | None) -> bool:
    """Whether this OS can serve the simulator as asked (a pty needs Linux or macOS)."""
    return tcp_port is not None or has_pty()


def serve_until_stopped(bus, tcp_port: int | None = None, speed: float = 1.0) -> int:
    """Serve ``bus`` (on a pty, or on 127.0.0.1:``tcp_port``) until Ctrl-C or SIGTERM; prints
    where on stdout first, then how to use it on stderr. Returns the exit status (0)."""
    if tcp_port is None:
        from .pty import serve_pty

        server = serve_pty(bus)
        where = server.path
    else:
        from .tcp import serve_tcp

        server = serve_tcp(bus, tcp_port)
        where = server.url
    stop = threading.Event()
    # Ctrl-C and SIGTERM are how the server is meant to stop: a clean exit 0, no traceback.
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT,
                                                                       signal.SIGTERM)}
    try:
        with contextlib.closing(server):
            print(where, flush=True)
            faster = f", {speed:g}x real time" if speed != 1.0 else ""
            print(f"Serving a simulated RX150 (IDs 1-6, 1 Mbps{faster}) on {where}; open it "
                  f"like a U2D2, e.g. `rx150lab scan --port {where}`. Ctrl-C stops.",
                  file=sys.stderr, flush=True)
            if tcp_port is None and is_macos():
                print(MACOS_PTY_NOTE, file=sys.stderr, flush=True)
            while not stop.wait(0.2):
                pass
            print(f"Stopped serving {where}.", file=sys.stderr, flush=True)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    return 0

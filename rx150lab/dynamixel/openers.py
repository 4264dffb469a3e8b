"""Port openers by name: how ``open_port(name)`` opens a port that is not a serial device.

The bus layer knows no simulator. A layer above it registers an opener for a name (the
package's top, ``rx150lab/__init__.py``, registers ``"sim"``: the simulated RX150 of
``rx150lab.sim``), and ``open_port`` calls it with the baud rate and the options it was given.
Any name without an opener is a serial device.

>>> port_opener("sim") is not None, port_opener("/dev/ttyUSB0")
(True, None)
"""

from __future__ import annotations

from collections.abc import Callable

from .. import arguments

__all__ = ["register_port_opener", "port_opener", "PortOpener"]

#: ``opener(baud_rate, **options) -> PortHandler``, the options being ``open_port``'s keywords
PortOpener = Callable[..., object]

_OPENERS: dict[str, PortOpener] = {}


def register_port_opener(name: str, opener: PortOpener | None) -> None:
    """Let ``open_port(name, ...)`` open its port with ``opener(baud_rate, **options)``
    (registering a name again replaces its opener; None takes it away)."""
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a non-empty str (e.g. 'sim'), got {name!r}")
    opener = arguments.function(opener, "opener", "opener(baud_rate, **options)")
    if opener is None:
        _OPENERS.pop(name, None)
    else:
        _OPENERS[name] = opener


def port_opener(name: str) -> PortOpener | None:
    """The opener registered for ``name``, or None (``name`` is then a serial device)."""
    return _OPENERS.get(name)

"""rx150lab: robot-arm kinematics and control on the Trossen / Interbotix ReactorX 150.

>>> from rx150lab import RX150
>>> RX150.servo_ids["gripper"]
6
"""

from __future__ import annotations

from importlib import import_module

from .dynamixel.openers import register_port_opener
from .model import RX150

__version__ = "0.1.0"
__all__ = ["RX150", "Arm", "Viewer", "__version__"]


def _open_sim_port(baud_rate: int, **options):
    """``open_port("sim")``: the bus layer knows no simulator, so the package, above both, wires
    the name to it (imported only when a simulated port is asked for)."""
    return import_module("rx150lab.sim").open_sim_port(baud_rate, **options)


register_port_opener("sim", _open_sim_port)

# Heavier layers load on first use, so `import rx150lab` stays fast for the CLI and the grader.
_LAZY = {"Arm": "rx150lab.arm", "Viewer": "rx150lab.viewer"}


def __getattr__(name: str):
    if name == "Arm":
        return import_module(_LAZY[name]).Arm
    if name in _LAZY:
        try:
            module = import_module(_LAZY[name])
        except ModuleNotFoundError as exc:
            if exc.name == _LAZY[name]:
                raise ImportError(
                    f"rx150lab.{name} is not available in this version of rx150lab "
                    f"({_LAZY[name]} is not built yet)"
                ) from None
            raise
        return getattr(module, name)
    raise AttributeError(f"module 'rx150lab' has no attribute {name!r}")

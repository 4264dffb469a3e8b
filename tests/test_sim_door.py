"""The simulator has one door: ``rx150lab.sim`` (``open_sim_port`` behind ``open_port("sim")``).

The bus layer never imports the simulator, not even lazily: the package's top wires the "sim"
port name to it. The layers above (the Arm, the checks, the grader) import only the door, never
a module inside it.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import dynamixel_sdk as sdk
import pytest

from rx150lab.dynamixel import ArgumentError, ArgumentTypeError, open_port
from rx150lab.dynamixel.openers import port_opener, register_port_opener

ROOT = Path(__file__).resolve().parent.parent / "rx150lab"


def _imported(path: Path) -> list[str]:
    """Every module a file imports, at any level and inside functions, relative ones resolved,
    and every module named to ``import_module`` / ``__import__`` as a constant string."""
    package = ".".join(path.relative_to(ROOT.parent).with_suffix("").parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")
            if node.level:
                base = base[:len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.append(name)
            out += [f"{name}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(
                node.func, "id", None)) in ("import_module", "__import__"):
            out += [a.value for a in node.args[:1]
                    if isinstance(a, ast.Constant) and isinstance(a.value, str)]
    return out


def test_the_scan_sees_relative_lazy_and_dynamic_imports():
    names = _imported(ROOT / "dynamixel" / "port.py")
    assert "rx150lab.dynamixel.errors" in names and "dynamixel_sdk" in names
    # the package's top wires the port name: import_module("rx150lab.sim") in a function
    assert "rx150lab.sim" in _imported(ROOT / "__init__.py")
    assert "rx150lab.sim" in _imported(ROOT / "arm" / "connect.py")  # a lazy `from ..sim import`


@pytest.mark.parametrize("path", sorted((ROOT / "dynamixel").glob("*.py")),
                         ids=lambda p: p.name)
def test_the_bus_layer_never_imports_the_simulator(path):
    bad = [n for n in _imported(path) if n == "rx150lab.sim" or n.startswith("rx150lab.sim.")]
    assert not bad, f"{path.name} imports {bad}"


@pytest.mark.parametrize("layer", ["arm", "check", "grading", "viewer", "kinematics", "ik",
                                   "trajectory", "top"])
def test_the_layers_above_use_only_the_door(layer):
    # "top": the package's own modules beside the packages (cli, doctor, demo, labs, ...)
    paths = ROOT.glob("*.py") if layer == "top" else (ROOT / layer).rglob("*.py")
    for path in sorted(paths):
        inside = [n for n in _imported(path) if n.startswith("rx150lab.sim.")
                  and n.split(".")[2] not in _door_names()]
        assert not inside, f"{path.relative_to(ROOT.parent)} imports {inside}, inside the simulator"


def _door_names() -> set[str]:
    import rx150lab.sim

    return set(rx150lab.sim.__all__)


def test_open_port_sim_works_in_a_fresh_interpreter():
    code = ("import dynamixel_sdk as sdk, sys\n"
            "from rx150lab.dynamixel import open_port\n"
            "port = open_port('sim')\n"
            "assert isinstance(port, sdk.PortHandler), type(port)\n"
            "print(type(port).__module__, type(port).__name__, port.is_open, port.getBaudRate(),"
            " sdk.PacketHandler(2.0).ping(port, 6)[:2])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["rx150lab.sim.port", "SimPortHandler", "True", "1000000",
                                  "(1060,", "0)"]


def test_importing_the_bus_layer_alone_loads_no_simulator():
    code = ("import sys\n"
            "from rx150lab.dynamixel import open_port\n"
            "import rx150lab.dynamixel.bus\n"
            "print(sorted(m for m in sys.modules if m.startswith('rx150lab.sim')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def test_open_port_passes_its_options_through_the_door():
    from rx150lab.sim import ManualClock, World, open_sim_port

    world = World(clock=ManualClock())
    port = open_port("sim", 57600, bus=world.bus, pace_wire=True)
    assert port.bus is world.bus and port.getBaudRate() == 57600 and port.pace_wire
    assert open_port("sim", speed=10).bus.clock.speed == 10.0
    assert open_sim_port(bus=world.bus).bus is world.bus
    with pytest.raises(ArgumentError, match="leave speed out"):
        open_port("sim", speed=10, clock=ManualClock())
    with pytest.raises(ArgumentError, match="leave clock out"):
        open_port("sim", bus=world.bus, clock=ManualClock())
    with pytest.raises(ArgumentTypeError, match="open_port\\('sim', speed=10\\)"):
        open_port("sim", speed="fast")
    with pytest.raises(ArgumentError, match="real port"):
        open_port("/dev/ttyUSB0", speed=10)


def test_a_registered_opener_serves_its_name():
    seen = []

    def opener(baud_rate, **options):
        seen.append((baud_rate, options))
        return sdk.PortHandler("loopback")

    register_port_opener("test-loopback", opener)
    try:
        port = open_port("test-loopback", 57600)
        assert port.getPortName() == "loopback"
        assert seen == [(57600, {"bus": None, "pace_wire": False, "clock": None, "speed": None})]
    finally:
        register_port_opener("test-loopback", None)
    assert port_opener("test-loopback") is None
    with pytest.raises(ArgumentTypeError, match="not a port name"):
        open_port(42)
    with pytest.raises(TypeError, match="opener must be a function"):
        register_port_opener("x", 42)
    with pytest.raises(TypeError, match="non-empty str"):
        register_port_opener("", opener)

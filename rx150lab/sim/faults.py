"""Faults to practise on: a simulated RX150 set up the way real arms go wrong in a lab.

``parse_fault("baud:5=57600")`` reads one spec (``rx150lab sim --fault``), ``apply_faults(bus,
faults)`` configures a simulated arm with them, through the servos' and the bus's public
methods, so every fault shows over the wire exactly as a real servo would show it:

- ``missing:ID``: the servo is unplugged (no answer at any baud rate)
- ``baud:ID=BPS``: the servo listens at another baud rate
- ``clash:ID``: a second servo (a spare of the same model) answers to the ID: replies garble
- ``latency=MS``: the USB adapter holds each reply MS ms (an FTDI latency timer at 16 ms)
- ``voltage=V``: every servo measures V volts (Input Voltage error outside its limits)
- ``overheat:ID``: the servo is above its Temperature Limit (Overheating latched, torque off)
- ``error:ID=KIND``: a latched hardware error: overload, electrical, encoder, overheating,
  voltage
- ``mode:ID=MODE``: Operating Mode in EEPROM: current, velocity, position, extended,
  current_position, pwm
- ``rdt:ID=N``: Return Delay Time register N (N x 2 us)

>>> from rx150lab.sim import ManualClock, simulated_rx150
>>> bus = simulated_rx150(clock=ManualClock())
>>> apply_faults(bus, ["missing:4", "rdt:6=250"])
>>> [s.servo_id for s in bus.servos], bus.find(6)[0].register("return_delay_time")
([1, 2, 3, 5, 6], 250)
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterable
from dataclasses import dataclass

from ..dynamixel.control_table import BAUD_RATES, OPERATING_MODES
from ..dynamixel.protocol import MAX_ID
from .servo import SimServo
from .wire import SimBus

__all__ = ["Fault", "FaultSpecError", "parse_fault", "apply_faults", "add_fault_argument",
           "FAULT_FORMS",
           "HARDWARE_ERROR_KINDS", "MODE_NAMES"]

#: every kind and its form, as the help and the error messages show them
FAULT_FORMS = {
    "missing": "missing:ID", "baud": "baud:ID=BPS", "clash": "clash:ID",
    "latency": "latency=MS", "voltage": "voltage=VOLTS", "overheat": "overheat:ID",
    "error": "error:ID=overload|electrical|encoder|overheating|voltage",
    "mode": "mode:ID=position|extended|velocity|current|current_position|pwm",
    "rdt": "rdt:ID=0-254",
}
#: ``error:ID=KIND`` -> the Hardware Error Status bit's name
HARDWARE_ERROR_KINDS = {"overload": "Overload", "electrical": "Electrical Shock",
                        "encoder": "Motor Encoder", "overheating": "Overheating",
                        "voltage": "Input Voltage"}
#: ``mode:ID=NAME`` -> Operating Mode value
MODE_NAMES = {"position": 3, "extended": 4, "velocity": 1, "current": 0,
              "current_position": 5, "pwm": 16}
assert all(OPERATING_MODES[v] for v in MODE_NAMES.values())
_NEEDS_ID = {"missing", "baud", "clash", "overheat", "error", "mode", "rdt"}
_NEEDS_VALUE = {"baud", "latency", "voltage", "error", "mode", "rdt"}
_SPEC = re.compile(r"^([a-z_]+)(?::([^=]*))?(?:=(.*))?$")


class FaultSpecError(ValueError):
    """A ``--fault`` spec that cannot be read (the message says which part and the forms)."""


@dataclass(frozen=True)
class Fault:
    """One fault: its kind, the servo ID (None for the whole bus) and its value."""

    kind: str
    servo_id: int | None = None
    value: float | int | str | None = None

    def __str__(self) -> str:
        where = f":{self.servo_id}" if self.servo_id is not None else ""
        value = f"={self.value:g}" if isinstance(self.value, float) else \
            f"={self.value}" if self.value is not None else ""
        return f"{self.kind}{where}{value}"


def _forms() -> str:
    return "; the kinds: " + ", ".join(FAULT_FORMS.values())


def parse_fault(spec: str | Fault) -> Fault:
    """One fault spec ``KIND[:ID][=VALUE]`` -> a ``Fault``; a ``FaultSpecError`` says what is
    wrong with a spec that does not fit.

    >>> parse_fault("baud:5=57600")
    Fault(kind='baud', servo_id=5, value=57600)
    >>> str(parse_fault("latency=16"))
    'latency=16'
    >>> parse_fault("baud:5")
    Traceback (most recent call last):
    ...
    rx150lab.sim.faults.FaultSpecError: fault 'baud:5': baud needs a value: baud:ID=BPS; ...
    """
    if isinstance(spec, Fault):
        return parse_fault(str(spec))
    if not isinstance(spec, str):
        raise FaultSpecError(f"a fault is a string KIND[:ID][=VALUE], e.g. 'missing:4', got "
                             f"{type(spec).__name__} {spec!r}")
    m = _SPEC.match(spec.strip().lower())
    if m is None or m.group(1) not in FAULT_FORMS:
        kind = m.group(1) if m else spec
        raise FaultSpecError(f"fault {spec!r}: {kind!r} is not a fault kind{_forms()}")
    kind, sid, value = m.groups()
    form = FAULT_FORMS[kind]
    if kind in _NEEDS_ID and sid is None:
        raise FaultSpecError(f"fault {spec!r}: {kind} needs a servo ID: {form}, e.g. "
                             f"{form.replace('ID', '4').split('|')[0]}")
    if kind not in _NEEDS_ID and sid is not None:
        raise FaultSpecError(f"fault {spec!r}: {kind} is the whole bus's, no servo ID: {form}")
    if kind in _NEEDS_VALUE and value in (None, ""):
        raise FaultSpecError(f"fault {spec!r}: {kind} needs a value: {form}{_forms()}")
    if kind not in _NEEDS_VALUE and value is not None:
        raise FaultSpecError(f"fault {spec!r}: {kind} takes no value: {form}")
    servo_id = None
    if sid is not None:
        if not sid.isdigit() or not 0 <= int(sid) <= MAX_ID:
            raise FaultSpecError(f"fault {spec!r}: the servo ID {sid!r} is not 0-{MAX_ID}: "
                                 f"{form}")
        servo_id = int(sid)
    return Fault(kind, servo_id, _value(spec, kind, value, form))


def _value(spec: str, kind: str, text: str | None, form: str):
    if text is None:
        return None

    def bad(what: str) -> FaultSpecError:
        return FaultSpecError(f"fault {spec!r}: {text!r} is not {what}: {form}")

    if kind == "baud":
        if not text.isdigit() or int(text) not in BAUD_RATES.values():
            raise bad("an X-series baud rate (" + ", ".join(map(str, BAUD_RATES.values())) + ")")
        return int(text)
    if kind == "rdt":
        if not text.isdigit() or int(text) > 254:
            raise bad("a Return Delay Time register value 0-254 (x 2 us)")
        return int(text)
    if kind == "error":
        if text not in HARDWARE_ERROR_KINDS:
            raise bad("a hardware error (" + ", ".join(HARDWARE_ERROR_KINDS) + ")")
        return text
    if kind == "mode":
        if text not in MODE_NAMES:
            raise bad("an operating mode (" + ", ".join(MODE_NAMES) + ")")
        return text
    lo, hi, what = (0.0, 1000.0, "a latency 0-1000 ms") if kind == "latency" else \
        (0.0, 30.0, "a supply voltage 0-30 V")
    try:
        number = float(text.removesuffix("ms").removesuffix("v"))
    except ValueError:
        raise bad(what) from None
    if not lo <= number <= hi:  # NaN fails too
        raise bad(what)
    return number


def apply_faults(target, faults: Iterable[str | Fault]) -> None:
    """Configure a simulated arm with ``faults`` (specs or ``Fault``s). ``target`` is a
    ``SimBus``, or anything with one as ``.bus`` (a ``World``, a ``SimPortHandler``). At most one
    fault of each kind per servo (and one ``latency``, one ``voltage``)."""
    bus = target if isinstance(target, SimBus) else getattr(target, "bus", None)
    if not isinstance(bus, SimBus):
        raise TypeError(f"apply_faults needs a SimBus (or a World or sim port), got "
                        f"{type(target).__name__}")
    if isinstance(faults, (str, Fault)):
        faults = [faults]
    parsed = [parse_fault(f) for f in faults]
    seen = set()
    for f in parsed:
        if (f.kind, f.servo_id) in seen:
            where = "the bus" if f.servo_id is None else f"servo {f.servo_id}"
            raise FaultSpecError(f"fault {f}: {f.kind} is given twice for {where}; give each "
                                 f"kind once")
        seen.add((f.kind, f.servo_id))
        if f.servo_id is not None and not bus.find(f.servo_id):
            ids = sorted({s.servo_id for s in bus.servos})
            raise FaultSpecError(f"fault {f}: no simulated servo has ID {f.servo_id}; the IDs "
                                 f"are {', '.join(map(str, ids))}")
    # missing last: a fault configured on a servo that is then unplugged still applies
    for f in sorted(parsed, key=lambda f: f.kind == "missing"):
        _apply(bus, f)


def _apply(bus: SimBus, f: Fault) -> None:
    if f.kind == "latency":
        bus.usb_latency_s = f.value / 1000.0
        return
    if f.kind == "voltage":
        for s in bus.servos:
            s.set_conditions(input_voltage_v=f.value)
        return
    servo = bus.find(f.servo_id)[0]
    if f.kind == "missing":
        bus.disconnect(servo)
    elif f.kind == "baud":
        servo.poke("baud_rate", next(k for k, v in BAUD_RATES.items() if v == f.value))
    elif f.kind == "clash":
        spare = SimServo(servo.model_number, f.servo_id, bus.servo_clock, name=servo.name)
        spare.poke("baud_rate", servo.register("baud_rate"))
        spare.poke("return_delay_time", servo.register("return_delay_time"))
        bus.add(spare)
    elif f.kind == "overheat":
        servo.set_conditions(temperature_c=servo.register("temperature_limit") + 8)
    elif f.kind == "error":
        servo.latch_hardware_error(HARDWARE_ERROR_KINDS[f.value])
    elif f.kind == "mode":
        if MODE_NAMES[f.value] not in servo.table.operating_modes:
            raise FaultSpecError(f"fault {f}: the {servo.table.model_name} has no {f.value} mode; "
                                 f"it has {', '.join(servo.table.operating_modes.values())}")
        servo.poke("operating_mode", MODE_NAMES[f.value])
        servo.reboot()
    elif f.kind == "rdt":
        servo.poke("return_delay_time", f.value)


def add_fault_argument(p: argparse.ArgumentParser) -> None:
    """``--fault KIND[:ID][=VALUE]``, repeatable (``rx150lab sim``, ``rx150lab doctor``): a bad
    spec is a usage error that says what is wrong."""
    def fault(text: str) -> Fault:
        try:
            return parse_fault(text)
        except FaultSpecError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    p.add_argument("--fault", metavar="KIND[:ID][=VALUE]", action="append", default=[],
                   type=fault, help="set the simulated arm up with a fault to practise on "
                                    "(repeatable): " + ", ".join(FAULT_FORMS.values()))

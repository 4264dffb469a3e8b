"""``rx150lab doctor``: everything that stops a lab session, found and explained in one run.

The checks, in order: the port (absent, busy, no permission, the udev rule), the USB latency
(Linux's FTDI ``latency_timer``, and on any OS the measured ping round trip), then every servo
at every baud rate the port supports: missing, on another baud rate, two on one ID, the wrong
model for its joint, then each one's firmware, input voltage, temperature, latched hardware
errors, Operating Mode, Return Delay Time and the other EEPROM values the Interbotix driver
sets (``rx150lab.dynamixel.arm_eeprom``). Each check returns ``Finding``s naming the servo and
the fix; ``--fix`` repairs what software can (baud rate, modes, Return Delay Time, limits, a
latched error by reboot, the latency timer, the udev rule as root) and checks again. IDs are
never changed: two servos on one ID need a person to unplug one.

Exit status: 0 the arm is ready, 1 problems were found, 2 the port does not exist.

>>> findings, status = diagnose("sim", faults=["rdt:6=250"])
>>> status, [f.servo_id for f in findings if f.severity == PROBLEM]
(1, [6])
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from .dynamixel import ServoBus, open_port
from .dynamixel.arm_eeprom import expected_eeprom
from .dynamixel.control_table import OPERATING_MODES
from .dynamixel.errors import (
    HARDWARE_ERROR_FIXES,
    DynamixelError,
    PortBusy,
    PortNotFound,
    PortPermissionDenied,
    hardware_error_names,
)
from .model import RX150, ArmModel
from .platform_support import is_linux, is_macos, is_windows

__all__ = ["Finding", "diagnose", "check_port", "check_latency_timer", "check_round_trip",
           "check_servos", "repair", "configure", "run", "PROBLEM", "ADVICE", "OK",
           "UDEV_RULE_PATH", "SCAN_IDS", "ROUND_TRIP_LIMIT_MS"]

PROBLEM, ADVICE, OK = "problem", "advice", "ok"
#: IDs looked for at every baud rate (the arm's, a factory-fresh servo's 1, and re-IDed ones)
SCAN_IDS = range(0, 32)
#: a ping round trip slower than this means the USB latency timer is not at 1 ms (a U2D2
#: at 1 ms answers a ping in about 1-2 ms; at the 16 ms default in 16 ms or more)
ROUND_TRIP_LIMIT_MS = 8.0
#: pings whose median is the round trip
PINGS = 15
NOMINAL_VOLTAGE_V = 12.0
UDEV_RULE_PATH = "/etc/udev/rules.d/99-rx150lab.rules"
#: rules that give everyone the U2D2 (ours, or Interbotix's own)
_UDEV_RULES = (UDEV_RULE_PATH, "/etc/udev/rules.d/99-interbotix-udev.rules")
_UDEV_RULE = (
    '# rx150lab doctor: the U2D2 (FTDI FT232H) readable by everyone, latency timer 1 ms, '
    'ModemManager off it, /dev/ttyDXL\n'
    'SUBSYSTEM=="tty", ATTRS{idVendor}=="0403", ATTRS{idProduct}=="6014", '
    'ENV{ID_MM_DEVICE_IGNORE}="1", ATTR{device/latency_timer}="1", MODE="0666", '
    'SYMLINK+="ttyDXL"\n')
_LATENCY_HELP = {
    "windows": "Device Manager > Ports (COM & LPT) > USB Serial Port (COMn) > Properties > Port "
               "Settings > Advanced > Latency Timer (msec): 1, then unplug and replug the U2D2",
    "macos": "the FTDI VCP driver's latency is set in its Info.plist (LatencyTimer 1) or use "
             "Apple's built-in driver (AppleUSBFTDI), whose latency is already low; then "
             "unplug and replug the U2D2",
    "linux": "echo 1 | sudo tee /sys/bus/usb-serial/devices/ttyUSB0/latency_timer (until the "
             "next replug), or `sudo rx150lab doctor --fix` to install a udev rule that sets it "
             "at every plug-in",
}


@dataclass(frozen=True)
class Finding:
    """One thing the doctor found: ``severity`` (problem: stops a session; advice; ok), the
    servo (ID and joint, None for the port), what is wrong and the fix. ``repair`` is what
    ``--fix`` does about it (None: a person must)."""

    severity: str
    servo_id: int | None
    joint: str | None
    what: str
    fix: str = ""
    repair: tuple | None = field(default=None, compare=False, repr=False)
    #: a measurement behind the finding (the round trip's ms)
    measured_ms: float | None = field(default=None, compare=False, repr=False)

    def describe(self) -> str:
        """The finding as the doctor prints it."""
        who = "" if self.servo_id is None else f"servo {self.servo_id}" + (
            f" ({self.joint})" if self.joint else "") + ": "
        text = f"[{self.severity.upper():7}] {who}{self.what}"
        if self.fix:
            text += f"\n          fix: {self.fix}" + (" (--fix does this)" if self.repair else "")
        return text


def _os_name() -> str:
    return "windows" if is_windows() else "macos" if is_macos() else "linux"


# -- the port -----------------------------------------------------------------------------------

def _usb_tty(name: str) -> str | None:
    """The kernel name (ttyUSB0) of a Linux USB serial device, else None (a pty, a URL, sim)."""
    if not is_linux() or "://" in name or name == "sim":
        return None
    tty = os.path.basename(os.path.realpath(name))
    return tty if tty.startswith(("ttyUSB", "ttyACM")) else None


def check_port(name: str, faults: Sequence = (), fix: bool = False):
    """Open ``name`` (``"sim"``: a simulated arm with ``faults``) -> (findings, the port or None).
    """
    if name == "sim":
        from .sim import open_sim_port

        return [Finding(OK, None, None, "simulated RX150" + (
            f" with faults {', '.join(map(str, faults))}" if faults else ""))], \
            open_sim_port(faults=faults)
    findings = []
    try:
        port = open_port(name)
    except PortNotFound as exc:
        return [Finding(PROBLEM, None, None, str(exc), "plug the U2D2 in and give its port "
                        "with --port")], None
    except PortBusy as exc:
        return [Finding(PROBLEM, None, None, str(exc), "close the other program")], None
    except PortPermissionDenied as exc:
        if fix and _can_install_udev():
            findings.append(_install_udev())
            return findings + [Finding(PROBLEM, None, None, str(exc), "unplug and replug the "
                                       "U2D2 so that the new udev rule applies")], None
        return [Finding(PROBLEM, None, None, str(exc), "sudo usermod -aG dialout $USER (then "
                        "log out and in), or `sudo rx150lab doctor --fix` for a udev rule")], None
    findings.append(Finding(OK, None, None, f"{name} opens"))
    if _usb_tty(name) and not any(os.path.exists(p) for p in _UDEV_RULES):
        if fix and _can_install_udev():
            findings.append(_install_udev())
        else:
            findings.append(Finding(ADVICE, None, None, "no udev rule for the U2D2: the port "
                                    "may need the dialout group and its latency timer resets "
                                    "to 16 ms at every plug-in",
                                    "`sudo rx150lab doctor --fix` installs " + UDEV_RULE_PATH))
    return findings, port


def _can_install_udev() -> bool:
    return is_linux() and hasattr(os, "geteuid") and os.geteuid() == 0


def _install_udev() -> Finding:
    with open(UDEV_RULE_PATH, "w", encoding="ascii") as f:
        f.write(_UDEV_RULE)
    os.system("udevadm control --reload-rules && udevadm trigger")  # noqa: S605 - fixed text
    return Finding(OK, None, None, f"installed {UDEV_RULE_PATH} (everyone may open the U2D2, "
                   f"latency timer 1 ms, ModemManager leaves it alone, /dev/ttyDXL); to undo: "
                   f"sudo rm {UDEV_RULE_PATH} && sudo udevadm control --reload-rules")


def check_latency_timer(name: str, fix: bool = False) -> list[Finding]:
    """Linux: the FTDI driver's latency timer of the port (1 ms wanted; 16 ms is its default)."""
    tty = _usb_tty(name)
    path = f"/sys/bus/usb-serial/devices/{tty}/latency_timer"
    if tty is None or not os.path.exists(path):
        return []
    with open(path, encoding="ascii") as f:
        value = int(f.read().strip() or 0)
    if value <= 1:
        return [Finding(OK, None, None, f"{tty} latency timer {value} ms")]
    if fix:
        try:
            with open(path, "w", encoding="ascii") as f:
                f.write("1")
            return [Finding(OK, None, None, f"set {path} from {value} to 1 ms (until the next "
                            "replug; a udev rule keeps it)")]
        except OSError as exc:
            return [Finding(PROBLEM, None, None, f"could not set {path}: {exc}",
                            _LATENCY_HELP["linux"])]
    return [Finding(PROBLEM, None, None, f"{tty} latency timer is {value} ms: every reply waits "
                    f"that long, so a control loop runs at a few Hz", _LATENCY_HELP["linux"],
                    repair=("latency",))]


def check_round_trip(bus: ServoBus, servo_id: int, pings: int = PINGS,
                     timer: bool = False) -> list[Finding]:
    """The ping round trip to ``servo_id``, ``pings`` times (wall time; the USB latency shows
    here): a problem when even the fastest is slower than ``ROUND_TRIP_LIMIT_MS``.
    ``timer``: the port has a Linux latency_timer file that ``--fix`` can set."""
    times = []
    for _ in range(pings):
        t = time.perf_counter()
        bus.ping(servo_id)
        times.append((time.perf_counter() - t) * 1000)
    # The latency timer delays every reply, the fastest too; a busy host only slows some, so
    # the fastest decides and the median is what a control loop sees.
    ms, fastest = statistics.median(times), min(times)
    said = f"ping round trip {ms:.1f} ms (median of {pings}, fastest {fastest:.1f} ms)"
    if fastest <= ROUND_TRIP_LIMIT_MS:
        return [Finding(OK, None, None, said, measured_ms=ms)]
    return [Finding(PROBLEM, None, None, f"{said}: the USB adapter holds every reply (a latency "
                    f"timer above 1 ms)",
                    "set the latency timer to 1 ms: " + _LATENCY_HELP[_os_name()],
                    repair=("latency",) if timer else None, measured_ms=ms)]


# -- the servos ---------------------------------------------------------------------------------

def check_servos(bus: ServoBus, model: ArmModel = RX150,
                 timeout_ms: float | None = None) -> list[Finding]:
    """Every servo of the arm at every baud rate, then each answering one's registers.
    ``timeout_ms`` is how long a silent ID is waited for (None: the port's packet timeout)."""
    arm_baud = model.baud_rate
    # no retries: a joint missing at the arm's rate is pinged again below
    hits = bus.scan(SCAN_IDS, "all", retries=0, timeout_ms=timeout_ms)
    findings: list[Finding] = []
    by_id: dict[int, list] = {}
    for h in hits:
        by_id.setdefault(h.servo_id, []).append(h)
    joints = {model.servo_ids[j]: j for j in model.all_servo_names}
    for sid, joint in joints.items():
        mine = by_id.get(sid, [])
        if any(h.garbled for h in mine):
            findings.append(Finding(
                PROBLEM, sid, joint, f"replies to ID {sid} are garbled: two servos answer to it",
                f"unplug all but one servo, re-ID the extra one with `rx150lab set-id {sid} NEW` "
                f"(a free ID), plug the arm back; the doctor never changes IDs itself"))
            continue
        here = [h for h in mine if h.baud_rate == arm_baud]
        if not here:  # once more with the port's full timeout: a reply late on a loaded host
            mine = bus.scan([sid], "all", retries=1)
            here = [h for h in mine if h.baud_rate == arm_baud and not h.garbled]
            mine = [h for h in mine if not h.garbled]
        if not here:
            other = [h.baud_rate for h in mine]
            if other:
                findings.append(Finding(
                    PROBLEM, sid, joint, f"answers at {other[0]} bps, not {arm_baud} bps",
                    f"`rx150lab set-baud {sid} {arm_baud} --baud {other[0]}`",
                    repair=("baud", sid, other[0])))
            else:
                findings.append(Finding(
                    PROBLEM, sid, joint, f"does not answer at any baud rate (IDs "
                    f"{SCAN_IDS.start}-{SCAN_IDS.stop - 1} tried)",
                    "check its cable (the daisy chain from the servo before it) and that the "
                    "12 V supply is on; a replaced servo answers at ID 1, 57600 bps: give it "
                    f"ID {sid} and 1 Mbps with `rx150lab set-id` and `set-baud`"))
            continue
        hit = here[0]
        want = model.servo_models[joint]
        if hit.model_name != want:
            findings.append(Finding(PROBLEM, sid, joint, f"is an {hit.model_name}, the {joint} "
                                    f"needs an {want}", "fit the right servo"))
            continue
        findings.append(Finding(OK, sid, joint, f"{hit.model_name}, firmware "
                                f"v{hit.firmware_version}"))
        findings += _check_registers(bus, sid, joint, model)
    for sid, extra in sorted(by_id.items()):
        if sid not in joints:
            h = extra[0]
            findings.append(Finding(
                PROBLEM, sid, None, f"an unexpected servo ({h.model_name}) answers at ID {sid}, "
                f"{h.baud_rate} bps", "if it is one of the arm's, give it its ID with `rx150lab "
                f"set-id {sid} NEW` (and `set-baud`), else unplug it"))
    return findings


def _check_registers(bus: ServoBus, sid: int, joint: str, model: ArmModel) -> list[Finding]:
    out = []

    def read(name: str) -> int:
        return int(bus.read(sid, name, check_alert=False))

    volts = read("present_input_voltage") / 10
    lo, hi = read("min_voltage_limit") / 10, read("max_voltage_limit") / 10
    voltage_ok = lo <= volts <= hi
    if not voltage_ok:
        out.append(Finding(PROBLEM, sid, joint, f"input voltage {volts:.1f} V is outside its "
                           f"limits {lo:.1f}-{hi:.1f} V", HARDWARE_ERROR_FIXES[0]))
    elif abs(volts - NOMINAL_VOLTAGE_V) > 1.0:
        out.append(Finding(ADVICE, sid, joint, f"input voltage {volts:.1f} V (12 V nominal)",
                           "check the 12 V supply and its cable"))
    temp, limit = read("present_temperature"), read("temperature_limit")
    hot = temp > limit
    if hot:
        out.append(Finding(PROBLEM, sid, joint, f"{temp} C, above its Temperature Limit "
                           f"{limit} C", HARDWARE_ERROR_FIXES[2]))
    elif temp > limit - 10:
        out.append(Finding(ADVICE, sid, joint, f"{temp} C, close to its limit {limit} C",
                           "let it cool before a long session"))
    bits = read("hardware_error_status")
    if bits:
        names = hardware_error_names(bits)
        fixes = " ".join(HARDWARE_ERROR_FIXES[b] for b in HARDWARE_ERROR_FIXES if bits >> b & 1)
        stays = (hot and bits & 4) or (not voltage_ok and bits & 1)
        out.append(Finding(PROBLEM, sid, joint, f"latched hardware error: {', '.join(names)} "
                           f"(torque stays off until a reboot)",
                           f"{fixes} Then `rx150lab reboot {sid}`" + (
                               " once the cause is gone" if stays else ""),
                           repair=None if stays else ("reboot", sid)))
    for name, value in expected_eeprom(joint, model).items():
        if name == "baud_rate":
            continue
        now = read(name)
        if name == "secondary_id" and now > 252 and value > 252:
            continue
        if now != value:
            out.append(Finding(PROBLEM, sid, joint, _eeprom_what(name, now, value, joint),
                               f"write {name} = {value} (torque off first), as the Interbotix "
                               f"driver leaves it", repair=("eeprom", sid, name, value)))
    return out


def _eeprom_what(name: str, now: int, value: int, joint: str) -> str:
    if name == "operating_mode":
        return (f"Operating Mode is {OPERATING_MODES.get(now, now)}; the {joint} runs in "
                f"{OPERATING_MODES[value]} mode")
    if name == "return_delay_time":
        return (f"Return Delay Time is {now} ({now * 2} us before every reply); 0 expected")
    return f"{name} is {now}, {value} expected"


# -- repairs, and the whole run -------------------------------------------------------------

def repair(bus: ServoBus, name: str, findings: Sequence[Finding]) -> list[Finding]:
    """Do each finding's ``repair``; what happened, as findings."""
    done = []
    todo = [f for f in findings if f.repair]
    # reboots first (a latched error refuses writes), EEPROM writes, baud rates last
    order = {"reboot": 0, "eeprom": 1, "baud": 2, "latency": 3}
    for f in sorted(todo, key=lambda f: order[f.repair[0]]):
        kind, *params = f.repair
        try:
            if kind == "reboot":
                bus.reboot(params[0])
                done.append(Finding(OK, f.servo_id, f.joint, "rebooted"))
            elif kind == "eeprom":
                sid, reg, value = params
                bus.torque_off(sid)
                bus.write(sid, reg, value, check_alert=False)
                done.append(Finding(OK, f.servo_id, f.joint, f"wrote {reg} = {value}"))
            elif kind == "baud":
                sid, baud = params
                other = ServoBus(bus.port, baud_rate=baud)
                other.set_baud(sid, bus.model.baud_rate)
                done.append(Finding(OK, f.servo_id, f.joint, f"baud rate {baud} -> "
                                    f"{bus.model.baud_rate} bps"))
            elif kind == "latency":
                done += check_latency_timer(name, fix=True)
        except DynamixelError as exc:
            done.append(Finding(PROBLEM, f.servo_id, f.joint, f"--fix failed: {exc}"))
    return done


def diagnose(name: str = "sim", faults: Sequence = (), fix: bool = False,
             model: ArmModel = RX150, port=None) -> tuple[list[Finding], int]:
    """Every check on port ``name`` (or an opened ``port``) -> (findings, exit status).
    With ``fix``: repair, then the findings of a second run after them."""
    if port is None:
        findings, port = check_port(name, faults, fix)
        if port is None:
            missing = any("no serial port" in f.what or "could not open" in f.what
                          for f in findings)
            return findings, 2 if missing else 1
    else:
        findings = []
    findings += check_latency_timer(name, fix)
    bus = ServoBus(port, baud_rate=model.baud_rate, model=model)
    # The round trip first, to one of the arm's servos that answers: it sets how long a scan
    # waits for a silent ID (a few round trips, not the SDK's 34 ms: a scan of every baud rate
    # then takes seconds, not minutes).
    first = bus.scan(sorted(model.servo_ids.values()), retries=1)
    timeout_ms = None
    answering = [h.servo_id for h in first if not h.garbled]
    if answering:
        trip = check_round_trip(bus, answering[0], timer=_usb_tty(name) is not None)
        timeout_ms = min(1000.0, max(5.0, 3 * trip[0].measured_ms))
        findings += trip
    findings += check_servos(bus, model, timeout_ms)
    if fix and any(f.repair for f in findings):
        done = repair(ServoBus(port, baud_rate=model.baud_rate, model=model), name, findings)
        again, status = diagnose(name, model=model, port=port)
        return [f for f in findings if f.severity == OK and f.servo_id is None] + done + \
            [Finding(OK, None, None, "checked again after the repairs:")] + again, status
    status = 1 if any(f.severity == PROBLEM for f in findings) else 0
    return findings, status


# -- the command line -------------------------------------------------------------------------

def configure(p: argparse.ArgumentParser) -> None:
    """``rx150lab doctor``'s options."""
    from .sim import add_fault_argument

    p.add_argument("--port", default="sim",
                   help="the U2D2's port (COM5, /dev/ttyUSB0, /dev/ttyDXL, socket://HOST:PORT) "
                        "or sim (default, with --fault to practise)")
    p.add_argument("--fix", action="store_true",
                   help="repair what software can (baud rate, modes, Return Delay Time, "
                        "limits, reboot a latched error, the latency timer) and check again")
    add_fault_argument(p)


def run(args: argparse.Namespace) -> int:
    """Run the doctor; print every finding; the exit status."""
    if args.fault and args.port != "sim":
        args.parser.error(f"--fault sets up a simulated arm: use it with --port sim, not "
                          f"--port {args.port}")
    findings, status = diagnose(args.port, args.fault, args.fix)
    for f in findings:
        print(f.describe())
    problems = sum(f.severity == PROBLEM for f in findings)
    if status == 0:
        print("The arm is ready.")
    elif status == 2:
        print(f"error: the port {args.port!r} does not exist", file=sys.stderr)
    else:
        print(f"{problems} problem(s) stop a lab session." + (
            "" if args.fix else " `rx150lab doctor --fix` repairs those marked so."))
    return status


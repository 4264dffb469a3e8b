"""Several servos in one packet: Sync Read, Fast Sync Read, Sync Write and Bulk Read.

Part of ``ServoBus`` (a base class). These are the control loop's calls, so the SDK's group
objects are built once per (register, IDs) and reused; every value is checked against its
servo's range and limits before the packet goes out, and each reply's error byte is checked
(``GroupSyncRead`` itself drops it), so a servo reporting a hardware error is named.

>>> from rx150lab.dynamixel import ServoBus
>>> bus = ServoBus("sim")
>>> bus.sync_read([1, 2, 3], "model_number").tolist()
[1020, 1020, 1020]
"""

from __future__ import annotations

from collections.abc import Sequence

import dynamixel_sdk as sdk
import numpy as np
from dynamixel_sdk.robotis_def import COMM_RX_CORRUPT, COMM_SUCCESS
from numpy.typing import ArrayLike

from . import servo_ids
from .control_table import Register
from .errors import (
    ArgumentError,
    ArgumentTypeError,
    ServoCommunicationError,
    UnknownRegister,
    servo_label,
)
from .protocol import BROADCAST_ID, ERROR_MASK, STATUS_OVERHEAD
from .register_units import decode
from .servo_ids import Ids, ServoRef

__all__ = ["GroupTransfers"]

#: Group objects kept per bus before the cache starts over.
_MAX_GROUPS = 64


def _spans(regs: Sequence[Register], gap: int = 32) -> list[tuple[int, int]]:
    """Address spans covering ``regs``, split where a gap is wider than ``gap`` bytes."""
    spans: list[list[int]] = []
    for r in sorted(regs, key=lambda r: r.address):
        if spans and r.address - spans[-1][1] <= gap:
            spans[-1][1] = max(spans[-1][1], r.end)
        else:
            spans.append([r.address, r.end])
    return [(lo, hi) for lo, hi in spans]


class GroupTransfers:
    """Sync/Bulk reads and writes (part of ServoBus)."""

    def _group_registers(self, ids: tuple[int, ...], register: str | Register) -> list[Register]:
        if type(register) is not str:
            self._known_register(ids[0], register)   # a Register is fine; anything else is not
        key = (ids, register)
        regs = self._groups.get(key)
        if regs is None:
            regs = self._groups[key] = self._group_registers_uncached(ids, register)
        return regs

    def _group_registers_uncached(self, ids: tuple[int, ...], register) -> list[Register]:
        self._known_register(ids[0], register)    # a typo is refused before any servo is pinged
        regs = [self.register(i, register) for i in ids]
        first = regs[0]
        for i, r in zip(ids, regs):
            if (r.address, r.size) != (first.address, first.size):
                raise UnknownRegister(i, f"{servo_label(i)}: {r.name} is at address {r.address} "
                                         f"on its model but at {first.address} on servo "
                                         f"{ids[0]}'s; read them in separate calls")
        return regs

    def _values_to_si(self, ids: tuple[int, ...], regs: list[Register], values) -> np.ndarray:
        convs = [self._conversion(i, r) for i, r in zip(ids, regs)]
        if all(c is convs[0] for c in convs):
            if convs[0] is None:
                return np.array(values, dtype=float)
            return np.asarray(convs[0].to_si(np.array(values)), dtype=float)
        return np.array([c.to_si(v) if c else v for c, v in zip(convs, values)], dtype=float)

    def sync_read(self, ids: Ids, register: str | Register, *, si: bool = False, fast: bool = False,
                  check_alert: bool = True) -> np.ndarray:
        """One register of several servos in one Sync Read (or Fast Sync Read, one reply packet
        for all): an array in the order of ``ids``. **Raw** register units (int64, signed where
        the register is) unless ``si=True`` (float, SI; see ``register_units``). ``ids=None`` is
        the arm's joints, ``"all"`` every servo.

        >>> from rx150lab.dynamixel import ServoBus
        >>> ServoBus("sim").sync_read("all", "firmware_version").tolist()
        [46, 46, 46, 46, 46, 46]
        """
        ids = self._ids(ids)
        regs = self._group_registers(ids, register)
        raw = self._sync_read_raw(ids, regs[0].address, regs[0].size, fast=fast,
                                  what=regs[0].name, check_alert=check_alert)
        values = [decode(r, raw[i]) for i, r in zip(ids, regs)]
        if si:
            return self._values_to_si(ids, regs, values)
        return np.array(values, dtype=np.int64)

    def sync_read_registers(self, ids: Ids, registers: Sequence[str], *, si: bool = False,
                            fast: bool = False) -> dict[str, np.ndarray]:
        """Several adjacent registers of several servos in one Sync Read of the span covering
        them (as Interbotix's driver reads 126-137): {name: array in the order of ``ids``}, raw
        unless ``si=True``.

        >>> from rx150lab.dynamixel import ServoBus
        >>> r = ServoBus("sim").sync_read_registers(
        ...     [1, 2], ["present_velocity", "present_position"])
        >>> sorted(r)
        ['present_position', 'present_velocity']
        """
        ids = self._ids(ids)
        if isinstance(registers, str) or not isinstance(registers, Sequence) or not registers:
            raise ArgumentTypeError(f"registers: {registers!r}; give a list of register names, "
                                    f"e.g. ['present_velocity', 'present_position']")
        if len(set(registers)) != len(registers):
            raise ArgumentError(f"registers: {list(registers)} names a register twice")
        per_name = {n: self._group_registers(ids, n) for n in registers}
        lo = min(regs[0].address for regs in per_name.values())
        hi = max(regs[0].end for regs in per_name.values())
        raw = self._sync_read_raw(ids, lo, hi - lo, fast=fast, what=", ".join(registers),
                                  check_alert=True)
        out = {}
        for name, regs in per_name.items():
            vals = [decode(r, raw[i][r.address - lo:]) for i, r in zip(ids, regs)]
            out[name] = self._values_to_si(ids, regs, vals) if si else \
                np.array(vals, dtype=np.int64)
        return out

    def _sync_group(self, address: int, length: int, ids: tuple[int, ...]) -> sdk.GroupSyncRead:
        key = (address, length, ids)
        group = self._sync_readers.get(key)
        if group is None:
            if len(self._sync_readers) > _MAX_GROUPS:
                self._sync_readers.clear()
            group = sdk.GroupSyncRead(self.port, self.ph, address, length)
            for i in ids:
                group.addParam(i)
            self._sync_readers[key] = group
        return group

    def _sync_read_raw(self, ids: tuple[int, ...], address: int, length: int, *, fast: bool,
                       what: str, check_alert: bool) -> dict[int, bytes]:
        group = self._sync_group(address, length, ids)
        once = self._fast_sync_read_once if fast else self._sync_read_once
        replies, culprit, garbled = self._retry(lambda: once(group, ids, length))
        if replies is None:
            if fast:
                # A fast reply cannot say which servo failed: a plain Sync Read can.
                self._sync_read_raw(ids, address, length, fast=False, what=what,
                                    check_alert=check_alert)
                raise ServoCommunicationError(
                    ids[0],
                    f"Fast Sync Read of {what} from servos {list(ids)} failed {self.retries + 1} "
                    f"times on {self.port_name}, though a plain Sync Read works: the servos' "
                    f"firmware may lack Fast Sync Read (0x8A). Use fast=False.")
            raise self._unanswered(culprit, what, garbled, (STATUS_OVERHEAD + length) * len(ids))
        for i in ids:
            error = replies[i][1]
            if error:
                self._check_status(i, error, None, None, check_alert)
        return {i: replies[i][0] for i in ids}

    def _sync_read_once(self, group, ids, length):
        result = group.txPacket()
        if result != COMM_SUCCESS:
            return None, result, ids[0]
        replies = {}
        # GroupSyncRead.rxPacket drops each reply's error byte; read them one by one instead.
        for i in ids:
            data, result, error = self.ph.readRx(self.port, i, length)
            if result != COMM_SUCCESS:
                return None, result, i
            if len(data) < length and not error & ERROR_MASK:
                return None, COMM_RX_CORRUPT, i
            replies[i] = (bytes(data), error)
        return replies, COMM_SUCCESS, None

    def _fast_sync_read_once(self, group, ids, length):
        result = group.fastSyncReadTxPacket()
        if result != COMM_SUCCESS:
            return None, result, ids[0]
        raw, result, _ = self.ph.fastSyncReadRx(self.port, BROADCAST_ID,
                                                (length + 4) * len(ids))
        if result != COMM_SUCCESS:
            return None, result, ids[0]
        # Blocks of [error, id, data (length), crc (2)], one per servo, in request order.
        replies, k = {}, 0
        while k + length + 2 <= len(raw):
            replies[raw[k + 1]] = (bytes(raw[k + 2:k + 2 + length]), raw[k])
            k += length + 4
        missing = [i for i in ids if i not in replies]
        if missing:
            return None, COMM_RX_CORRUPT, missing[0]
        return replies, COMM_SUCCESS, None

    def sync_write(self, ids: Ids, register: str | Register, values: ArrayLike, *,
                   si: bool = False) -> None:
        """One register of several servos in one Sync Write: ``values`` is one value per servo
        (or one for all), **raw** register units unless ``si=True``. Sync Write has no replies,
        so every value is checked against the register's range and the servo's limits first;
        one bad value and nothing is sent.

        >>> from rx150lab.dynamixel import ServoBus
        >>> bus = ServoBus("sim")
        >>> bus.sync_write([1, 2], "goal_position", [0.1, -0.2], si=True)
        """
        self._sync_write(ids, register, values, si, "values")

    def _sync_write(self, ids: Ids, register: str | Register, values: ArrayLike, si: bool,
                    what: str) -> None:
        ids = self._ids(ids)
        values = servo_ids.per_servo_values(values, ids, what)
        self._precheck(ids, register, values, si)
        regs = self._group_registers(ids, register)
        raws = self._raw_values(ids, regs, values, si)
        first = regs[0]
        key = (first.address, first.size, ids)
        group = self._sync_writers.get(key)
        if group is None:
            if len(self._sync_writers) > _MAX_GROUPS:
                self._sync_writers.clear()
            group = self._sync_writers[key] = sdk.GroupSyncWrite(self.port, self.ph,
                                                                 first.address, first.size)
        for i, r, raw in zip(ids, regs, raws):
            data = list(raw.to_bytes(r.size, "little", signed=r.signed))
            if not group.changeParam(i, data):
                group.addParam(i, data)
        result = self._locked(group.txPacket)
        if result != COMM_SUCCESS:
            raise self._comm_failure(result)
        for i, r, raw in zip(ids, regs, raws):
            self._after_write(i, r, raw)

    def bulk_read(self, items: Sequence[tuple[ServoRef, str]], *,
                  si: bool = False) -> dict[int, int | float]:
        """Different registers of different servos in one Bulk Read: ``[(id, register), ...]``
        (each ID once) -> {id: value}, raw unless ``si=True``. For example Present Current on the
        XM430s and Present Load on the XL430s together.

        >>> from rx150lab.dynamixel import ServoBus
        >>> ServoBus("sim").bulk_read([(1, "model_number"), (4, "firmware_version")])
        {1: 1020, 4: 46}
        """
        pairs = self._bulk_items(items)
        regs = {sid: self.register(sid, name) for sid, name in pairs}
        group = sdk.GroupBulkRead(self.port, self.ph)
        for sid, r in regs.items():
            group.addParam(sid, r.address, r.size)

        def once():
            result = group.txPacket()
            if result != COMM_SUCCESS:
                return None, result, next(iter(regs))
            replies = {}
            for sid, r in regs.items():
                data, result, error = self.ph.readRx(self.port, sid, r.size)
                if result != COMM_SUCCESS:
                    return None, result, sid
                replies[sid] = (bytes(data), error)
            return replies, COMM_SUCCESS, None

        replies, culprit, garbled = self._retry(once)
        if replies is None:
            raise self._unanswered(culprit, regs[culprit].name, garbled,
                                   STATUS_OVERHEAD + regs[culprit].size)
        out = {}
        for sid, r in regs.items():
            data, error = replies[sid]
            if error:
                self._check_status(sid, error, r, None, True)
            v = decode(r, data)
            out[sid] = self._to_si(sid, r, v) if si else v
        return out

    def _bulk_items(self, items) -> list[tuple[int, str]]:
        if isinstance(items, (str, bytes, dict)) or not isinstance(items, Sequence) or not items:
            raise ArgumentTypeError(f"items: {items!r}; give a list of (servo ID, register name) "
                                    f"pairs, e.g. [(1, 'present_current'), (4, 'present_load')]")
        pairs = []
        for item in items:
            if not isinstance(item, (tuple, list)) or len(item) != 2:
                raise ArgumentTypeError(f"items: {item!r} is not a (servo ID, register name) "
                                        f"pair")
            pairs.append((servo_ids.servo_id(item[0], self.model, "items"), item[1]))
        ids = [sid for sid, _ in pairs]
        if len(set(ids)) != len(ids):
            twice = next(i for i in ids if ids.count(i) > 1)
            raise ArgumentError(f"items: {servo_label(twice)} appears twice; a Bulk Read reads "
                                f"one span per servo (use sync_read_registers for several "
                                f"registers)")
        for sid, name in pairs:
            self._known_register(sid, name)
        return pairs

    def control_table(self, servo_id: ServoRef, *,
                      indirect: bool = False) -> list[tuple[Register, int]]:
        """Every register of a servo with its value (raw register units), read in one or two Reads
        even while the servo reports a hardware error (for ``rx150lab info``)."""
        servo_id = self._sid(servo_id)
        table = self.table(servo_id)
        regs = [r for r in table if indirect or not r.name.startswith("indirect_")]
        out = []
        for lo, hi in _spans(regs):
            block = self.read_block(servo_id, lo, hi - lo, check_alert=False)
            out += [(r, decode(r, block[r.address - lo:])) for r in regs
                    if lo <= r.address < hi]
        return out

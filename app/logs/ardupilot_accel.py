"""Accelerometer streams of ArduPilot logs, across firmware generations.

- ``IMU`` with an instance column ``I`` (4.x), or ``IMU``/``IMU2``/``IMU3`` (3.x, ``TimeMS`` or ``TimeUS``)
- ``ACC`` with ``I``, or ``ACC1``..``ACC3``; their ``SampleUS`` is the sensor's own sample time
- the batch sampler: an ``ISBH`` header then ``ISBD`` rows of 32 samples each, rebuilt into one high-rate
  series per instance; a batch whose rows are missing, duplicated or out of sequence is dropped
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.logs.model import AccelStream
from app.logs.plausibility import ACCEL_LIMIT_MPS2, clean
from app.logs.tables import MessageSet, MessageTable, as_int64

I64 = npt.NDArray[np.int64]
F32 = npt.NDArray[np.float32]
Raw = tuple[str, int, I64, F32]  # source, instance, time (us since boot), accel (n, 3) m/s^2

ISB_ACCEL = 0
ISB_ROW = 32


def _instanced(table: MessageTable, source: str, time_column: str | None = None) -> list[Raw]:
    """One raw stream per sensor instance of a table with AccX/AccY/AccZ (and maybe ``I``)."""
    found = (time_column, 1) if time_column else table.time_column()
    if found is None or not table.has("AccX", "AccY", "AccZ"):
        return []
    instances = [(0, table)]
    if "I" in table.columns:
        (column,), _ = table.fetch(["I"])
        inst = as_int64(column)
        del column
        if inst is None or (inst.size and (inst.min() < 0 or inst.max() > 255)):
            return []  # not sensor instance numbers: the table is not what its name says
        small = inst.astype(np.uint8)
        del inst
        present = np.flatnonzero(np.bincount(small)).tolist()
        if len(present) > 1:
            # one sweep of the file per sensor: each reads its own messages, in file order, and the
            # pages are handed back behind it
            instances = [(i, table.take(np.flatnonzero(small == i))) for i in present]
        elif present:
            instances = [(present[0], table)]
    out: list[Raw] = []
    for i, part in instances:
        (t_raw,), xyz = part.fetch([found[0]], ("AccX", "AccY", "AccZ"), np.float32)  # float32: exact
        t = as_int64(t_raw)
        if t is None:
            return []  # no times: a corrupt FMT made the time column text
        if found[1] != 1:
            t = t * found[1]  # not in place: a table may hand out its stored column
        out.append((source, i, t, xyz))
    return out


def _numbered(ms: MessageSet, base: str) -> list[Raw]:
    """``base`` with an instance column, or one message name per sensor: ``IMU``/``IMU2``/``IMU3``,
    ``ACC1``/``ACC2``/``ACC3``."""
    found: list[Raw] = []
    names = [base] + [f"{base}{k}" for k in range(1, 4)]
    for name in names:
        table = ms.get(name)
        if table is None:
            continue
        suffix = name[len(base):]
        instance = int(suffix) - 1 if suffix else 0
        time_column = "SampleUS" if table.has("SampleUS") else None
        for source, inst, t, xyz in _instanced(table, base, time_column):
            found.append((source, inst if "I" in table.columns else instance, t, xyz))
    return found


def batch_accel(ms: MessageSet, warnings: list[str]) -> list[Raw]:
    """Rebuild ISBH/ISBD accelerometer batches into one series per sensor instance."""
    head, rows = ms.get("ISBH"), ms.get("ISBD")
    if head is None or rows is None:
        return []
    head_columns = ("N", "type", "instance", "mul", "smp_cnt", "SampleUS", "smp_rate")
    if not head.has(*head_columns) or not rows.has("N", "seqno", "x", "y", "z"):
        warnings.append("ISBH/ISBD: batch sampler messages lack the columns of a batch; batches ignored")
        return []
    found = {k: head.ints(k) for k in head_columns[:-1]}
    row_n, seq = rows.ints("N"), rows.ints("seqno")
    rates = head.columns["smp_rate"]
    samples: list[npt.NDArray[np.int16]] = []
    for axis in rows.fetch(("x", "y", "z"))[0]:
        if axis.dtype != np.int16 or axis.shape[1:] != (ISB_ROW,):
            break  # not rows of 32 samples ('a'): a corrupt FMT
        samples.append(np.asarray(axis, dtype=np.int16))
    h = {k: v for k, v in found.items() if v is not None}
    if (len(h) < len(found) or len(samples) < 3 or row_n is None or seq is None
            or rates.dtype.kind not in "iuf" or rates.ndim != 1):
        warnings.append("ISBH/ISBD: batch messages hold text or NaN where numbers belong; batches ignored")
        return []
    owner = np.searchsorted(head.order, rows.order, side="right") - 1
    matched = owner >= 0
    matched[matched] = row_n[matched] == h["N"][owner[matched]]
    member_rows = np.flatnonzero(matched)
    member_owner = owner[matched]  # non-decreasing: rows follow their header in the file
    good: dict[int, list[tuple[int, I64]]] = {}
    dropped = 0
    for b in np.flatnonzero(h["type"] == ISB_ACCEL).tolist():
        members = member_rows[np.searchsorted(member_owner, b) : np.searchsorted(member_owner, b, "right")]
        count, rate = int(h["smp_cnt"][b]), float(rates[b])
        need = -(-count // ISB_ROW)
        if (
            count <= 0 or float(h["mul"][b]) <= 0 or not 0 < rate < 1e5 or members.size != need
            or not np.array_equal(seq[members], np.arange(need))
        ):
            dropped += 1
        else:
            good.setdefault(int(h["instance"][b]), []).append((b, members))
    if dropped:
        warnings.append(f"ISBD: dropped {dropped} incomplete or inconsistent accelerometer batches")
    out: list[Raw] = []
    for inst, batches in sorted(good.items()):
        total = sum(int(h["smp_cnt"][b]) for b, _ in batches)
        t, xyz = np.empty(total, np.int64), np.empty((total, 3), np.float32)
        at = 0
        for b, members in batches:
            count = int(h["smp_cnt"][b])
            mul = float(h["mul"][b])
            for k, axis in enumerate(samples):
                xyz[at : at + count, k] = axis[members].reshape(-1)[:count] / mul
            step_us = 1e6 / float(rates[b])
            t[at : at + count] = int(h["SampleUS"][b]) + np.round(np.arange(count) * step_us).astype(np.int64)
            at += count
        out.append(("ISBD", inst, t, xyz))
    return out


def raw_accel(ms: MessageSet, warnings: list[str]) -> list[Raw]:
    """Every accelerometer stream in the log as read, times in microseconds since boot."""
    return _numbered(ms, "IMU") + _numbered(ms, "ACC") + batch_accel(ms, warnings)


def accel_streams(raw: list[Raw], start_us: int, warnings: list[str]) -> list[AccelStream]:
    """The streams of ``raw_accel`` cleaned, with times in seconds since ``start_us``.

    Consumes ``raw``: each stream's raw arrays are let go as soon as it is converted.
    """
    streams = []
    while raw:
        source, inst, t, xyz = raw.pop(0)
        keep = clean(f"{source}[{inst}]", t, xyz, warnings, ACCEL_LIMIT_MPS2)
        if not keep.all():
            t, xyz = t[keep], xyz[keep]
        if t.size:
            t_s = t.astype(np.float64)  # exact: boot times in microseconds are far below 2**53
            t_s -= start_us
            t_s /= 1e6
            streams.append(AccelStream(source, inst, t_s, xyz))
    if not streams:
        warnings.append("no accelerometer data (no IMU, ACC or ISBD messages)")
    return streams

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
from app.logs.tables import MessageSet, MessageTable

I64 = npt.NDArray[np.int64]
F64 = npt.NDArray[np.float64]
Raw = tuple[str, int, I64, F64]  # source, instance, time (us since boot), accel (n, 3) m/s^2

ISB_ACCEL = 0
ISB_ROW = 32


def _instanced(table: MessageTable, source: str, time_column: str | None = None) -> list[Raw]:
    if not table.has("AccX", "AccY", "AccZ"):
        return []
    t = table.columns[time_column].astype(np.int64) if time_column else table.time_us()
    if t is None:
        return []
    xyz = np.empty((len(table), 3), np.float64)
    for k, c in enumerate(("AccX", "AccY", "AccZ")):
        xyz[:, k] = table.columns[c]
    if "I" not in table.columns:
        return [(source, 0, t, xyz)]
    inst = table.columns["I"].astype(np.int64)
    if inst.size and (inst.min() < 0 or inst.max() > 255):
        return []  # not a sensor instance number: the table is not what its name says
    small = inst.astype(np.uint8)
    present = np.flatnonzero(np.bincount(small))
    if present.size <= 1:
        return [(source, int(present[0]) if present.size else 0, t, xyz)]
    # one stable (radix) sort groups the interleaved instances; each group is then a slice
    order = np.argsort(small, kind="stable")
    bounds = np.searchsorted(inst[order], present[1:])
    t_parts, xyz_parts = np.split(t[order], bounds), np.split(xyz[order], bounds)
    return [(source, int(i), tp, xp) for i, tp, xp in zip(present.tolist(), t_parts, xyz_parts, strict=True)]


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
    h = {k: head.columns[k] for k in ("N", "type", "instance", "mul", "smp_cnt", "SampleUS", "smp_rate")}
    owner = np.searchsorted(head.order, rows.order, side="right") - 1
    matched = owner >= 0
    matched[matched] = rows.columns["N"][matched].astype(np.int64) == h["N"][owner[matched]].astype(np.int64)
    member_rows = np.flatnonzero(matched)
    member_owner = owner[matched]  # non-decreasing: rows follow their header in the file
    series: dict[int, tuple[list[I64], list[F64]]] = {}
    dropped = 0
    seq = rows.columns["seqno"].astype(np.int64)
    samples = [rows.columns[c] for c in ("x", "y", "z")]
    for b in np.flatnonzero(h["type"] == ISB_ACCEL).tolist():
        members = member_rows[np.searchsorted(member_owner, b) : np.searchsorted(member_owner, b, "right")]
        count, mul, rate = int(h["smp_cnt"][b]), float(h["mul"][b]), float(h["smp_rate"][b])
        need = -(-count // ISB_ROW)
        if (
            count <= 0 or mul <= 0 or not 0 < rate < 1e5 or members.size != need
            or not np.array_equal(seq[members], np.arange(need))
        ):
            dropped += 1
            continue
        xyz = np.stack([axis[members].reshape(-1)[:count] for axis in samples], axis=1)
        t = int(h["SampleUS"][b]) + np.round(np.arange(count) * (1e6 / rate)).astype(np.int64)
        bucket = series.setdefault(int(h["instance"][b]), ([], []))
        bucket[0].append(t)
        bucket[1].append(xyz.astype(np.float64) / mul)
    if dropped:
        warnings.append(f"ISBD: dropped {dropped} incomplete or inconsistent accelerometer batches")
    return [("ISBD", i, np.concatenate(ts), np.concatenate(vs)) for i, (ts, vs) in sorted(series.items())]


def raw_accel(ms: MessageSet, warnings: list[str]) -> list[Raw]:
    """Every accelerometer stream in the log as read, times in microseconds since boot."""
    return _numbered(ms, "IMU") + _numbered(ms, "ACC") + batch_accel(ms, warnings)


def accel_streams(raw: list[Raw], start_us: int, warnings: list[str]) -> list[AccelStream]:
    """The streams of ``raw_accel`` cleaned, with times in seconds since ``start_us``."""
    streams = []
    for source, inst, t, xyz in raw:
        keep = clean(f"{source}[{inst}]", t, xyz, warnings, ACCEL_LIMIT_MPS2)
        if keep.all():
            streams.append(AccelStream(source, inst, (t - start_us) / 1e6, xyz))
        elif keep.any():
            streams.append(AccelStream(source, inst, (t[keep] - start_us) / 1e6, xyz[keep]))
    if not streams:
        warnings.append("no accelerometer data (no IMU, ACC or ISBD messages)")
    return streams


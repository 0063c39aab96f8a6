"""DataFlash cases the real logs do not cover, on files written by our writer and checked with pymavlink:
every format character, a format redefined mid-log, old ACC1..ACC3 names, inconsistent batches."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import DFReader

from app.logs import read_log
from app.logs.dataflash import read_dataflash
from app.sim.dataflash_writer import ARDUCOPTER_4_3, DataFlashWriter, MessageFormat

T0 = 1_000_000
# FMT allows 16 fields: every format character, in two messages
EVERY_CHAR = (
    MessageFormat(200, "ALL1", "QabBhHiIfdnNZ", "TimeUS,A,b,B,h,H,i,I,f,d,n,N,Z"),
    MessageFormat(201, "ALL2", "QcCeELMqg", "TimeUS,c,C,e,E,L,M,q,g"),
)


def _pymavlink(path: Path, name: str) -> list[Any]:
    reader = DFReader.DFReader_binary(str(path), zero_time_base=False)
    found = []
    while (m := reader.recv_match(type=[name])) is not None:
        found.append(m)
    reader.close()
    return found


def test_every_format_character_decodes_as_pymavlink_does(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    n = 40
    writer = DataFlashWriter()
    values = {
        "TimeUS": T0 + np.arange(n) * 1000,
        "A": rng.integers(-30000, 30000, (n, 32)),
        "b": rng.integers(-128, 128, n), "B": rng.integers(0, 256, n),
        "h": rng.integers(-2**15, 2**15, n), "H": rng.integers(0, 2**16, n),
        "i": rng.integers(-2**31, 2**31, n), "I": rng.integers(0, 2**32, n),
        "f": rng.normal(0, 100, n), "d": rng.normal(0, 1e6, n),
        "n": ["ab"] * n, "N": ["sixteen chars ok"] * n, "Z": ["a longer text, with commas"] * n,
        "c": rng.uniform(-300, 300, n), "C": rng.uniform(0, 600, n),
        "e": rng.uniform(-2e7, 2e7, n), "E": rng.uniform(0, 4e7, n),
        "L": rng.uniform(-90, 90, n), "M": rng.integers(0, 100, n),
        "q": rng.integers(-2**62, 2**62, n), "g": rng.normal(0, 10, n),
    }
    for fmt in EVERY_CHAR:
        writer.add_messages(fmt, {c: values[c] for c in fmt.column_names})
    path = tmp_path / "every.bin"
    writer.write(path)
    messages = read_dataflash(path)
    for fmt in EVERY_CHAR:
        theirs = _pymavlink(path, fmt.name)
        table = messages.get(fmt.name)
        assert table is not None and len(table) == len(theirs) == n
        for column in fmt.column_names:
            ours = table.columns[column]
            reference = [getattr(m, column) for m in theirs]
            if column == "A":
                assert np.array_equal(ours, np.array([list(r) for r in reference]))
            elif ours.dtype == object:
                assert ours.tolist() == reference, column
            else:
                assert np.array_equal(ours, np.array(reference, dtype=ours.dtype)), column


def _imu_log(path: Path, fmt: MessageFormat, t0: int, n: int, acc_z: float) -> None:
    writer = DataFlashWriter()
    columns = {c: np.zeros(n) for c in fmt.column_names}
    columns.update(TimeUS=t0 + np.arange(n) * 2500, AccZ=np.full(n, acc_z))
    writer.add_messages(fmt, columns)
    writer.write(path)


def test_format_redefined_mid_log(tmp_path: Path) -> None:
    """A log continued by another firmware defines the same type id again with another layout; each
    message takes the FMT before it. (pymavlink cannot serve as the reference here: it re-reads the
    log with the formats of its end, so it misreads the first part.)"""
    imu = ARDUCOPTER_4_3["IMU"]
    short = MessageFormat(imu.type_id, "IMU", "QfffB", "TimeUS,AccX,AccY,AccZ,T2")
    _imu_log(tmp_path / "a.bin", imu, T0, 30, -9.8)
    _imu_log(tmp_path / "b.bin", short, T0 + 10**6, 20, -9.7)
    joined = tmp_path / "joined.bin"
    joined.write_bytes((tmp_path / "a.bin").read_bytes() + (tmp_path / "b.bin").read_bytes())

    table = read_dataflash(joined).get("IMU")
    assert table is not None and len(table) == 50
    assert np.array_equal(table.columns["AccZ"], np.repeat(np.float32([-9.8, -9.7]), [30, 20]))
    assert "T2" not in table.columns and "GyrX" not in table.columns  # only the columns both share
    log = read_log(joined)
    (stream,) = log.accel
    assert len(stream) == 50
    assert np.allclose(stream.accel_mps2[:30, 2], -9.8) and np.allclose(stream.accel_mps2[30:, 2], -9.7)


def test_old_acc_names_are_instances_timed_by_sample_time(tmp_path: Path) -> None:
    writer = DataFlashWriter()
    n = 100
    for k in (1, 2):
        fmt = MessageFormat(170 + k, f"ACC{k}", "QQfff", "TimeUS,SampleUS,AccX,AccY,AccZ")
        sample_us = T0 + np.arange(n) * 1000 + 7 * k
        writer.add_messages(fmt, {"TimeUS": sample_us + 300, "SampleUS": sample_us, "AccX": np.zeros(n),
                                  "AccY": np.zeros(n), "AccZ": np.full(n, -9.0 - k)})
    path = tmp_path / "acc.bin"
    writer.write(path)
    log = read_log(path)
    streams = {(a.source, a.instance): a for a in log.accel}
    assert set(streams) == {("ACC", 0), ("ACC", 1)}
    assert np.allclose(streams[("ACC", 1)].accel_mps2[:, 2], -11.0)
    assert streams[("ACC", 0)].rate_hz == pytest.approx(1000.0)
    # SampleUS, not TimeUS: instance 1 samples 7 us after instance 0
    offset_us = (streams[("ACC", 1)].t_s[0] - streams[("ACC", 0)].t_s[0]) * 1e6
    assert round(offset_us) == 7


def test_inconsistent_batches_are_dropped_with_a_warning(tmp_path: Path) -> None:
    isbh, isbd = ARDUCOPTER_4_3["ISBH"], ARDUCOPTER_4_3["ISBD"]
    writer = DataFlashWriter()
    batches, rows_per_batch, mul = 4, 32, 200.0
    spacing = 1_000_000  # a batch of 1024 samples at 2 kHz lasts 0.512 s
    heads = {"TimeUS": T0 + np.arange(batches) * spacing, "N": np.arange(batches), "type": np.zeros(batches),
             "instance": np.zeros(batches), "mul": np.full(batches, mul), "smp_cnt": np.full(batches, 1024),
             "SampleUS": T0 + np.arange(batches) * spacing - 600, "smp_rate": np.full(batches, 2000.0)}
    writer.add_messages(isbh, heads)
    seq = np.tile(np.arange(rows_per_batch), batches)
    owner = np.repeat(np.arange(batches), rows_per_batch)
    keep = ~((owner == 2) & (seq == 5))  # batch 2 loses one row
    raw = np.full((seq.size, 32), int(-9.81 * mul))
    writer.add_messages(isbd, {"TimeUS": (T0 + owner * spacing + 10 + seq)[keep], "N": owner[keep],
                               "seqno": seq[keep], "x": raw[keep] * 0, "y": raw[keep] * 0, "z": raw[keep]})
    path = tmp_path / "batches.bin"
    writer.write(path)
    log = read_log(path)
    (batch,) = [a for a in log.accel if a.source == "ISBD"]
    assert len(batch) == 3 * 1024
    assert np.allclose(batch.accel_mps2[:, 2], int(-9.81 * mul) / mul)
    assert round(batch.rate_hz) == 2000
    assert any("dropped 1 incomplete or inconsistent" in w for w in log.warnings)

"""Damaged and hostile DataFlash binaries: ``read_log`` returns a FlightLog or raises one LogFormatError.

The contract, for any bytes: a FlightLog whose ``warnings`` say what was skipped, or exactly one
``LogFormatError`` with a one-line reason; never another exception, never output, never a hang. Damage
costs only the messages it touches: the length chain resynchronises on the next intact message.

Corrupt copies of two real logs are written to tmp_path; the originals are never modified.
"""

from __future__ import annotations

import random
import re
import struct
import time
import tracemalloc
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.errors import LogFormatError
from app.logs import FlightLog, read_log
from app.logs.dataflash import read_dataflash
from app.logs.plausibility import ACCEL_LIMIT_MPS2, MAX_GAP_US
from tests.conftest import realdata_path

HOVER = "propcut/good_prop_hover_1.BIN"  # ArduCopter 4.1, three IMUs at 25 Hz
BATCH = "parser/2023-07-06_10-12-18.bin"  # ArduCopter 4.x with the ISBH/ISBD batch sampler
BASES = [HOVER, BATCH]
HEAD = b"\xa3\x95"
FMT_LENGTH = 89
# offsets inside an FMT record: header (3), Type, Length, Name (4), Format (16), Columns (64)
FMT_LENGTH_AT, FMT_FORMAT_AT, FMT_COLUMNS_AT = 4, 9, 25
SKIPPED = re.compile(r"skipped (\d+) corrupt bytes in (\d+) region\(s\), first at offset (\d+)")


class Base:
    """A real log and what an undamaged read of it gives (a plain class: hypothesis prints its repr)."""

    def __init__(
        self, data: bytes, log: FlightLog, positions: dict[str, np.ndarray], lengths: dict[str, int],
        fmt_at: dict[str, int], ends: frozenset[int],
    ) -> None:
        self.data = data
        self.log = log
        self.positions = positions  # message name -> file offsets of its messages
        self.lengths = lengths  # message name -> message length
        self.fmt_at = fmt_at  # message name -> file offset of its FMT record
        self.ends = ends  # every offset at which a message ends

    def __repr__(self) -> str:
        return f"Base({Path(self.log.path).name}, {len(self.data)} bytes)"

    def imu(self) -> np.ndarray:
        return self.positions["IMU"]

    def first_data_end(self) -> int:
        """Where the first message that is not an FMT ends: a shorter prefix holds no data."""
        return min(int(p[0]) + self.lengths[n] for n, p in self.positions.items() if n != "FMT" and p.size)


def _message_positions(path: Path) -> dict[str, np.ndarray]:
    """Message name -> file offsets of the messages the reader accepted (``order`` is the offset)."""
    tables = read_dataflash(path).tables
    return {name: np.sort(np.asarray(tables[name].order, np.int64)) for name in tables}


@cache
def _base(relative: str) -> Base:
    path = realdata_path(relative)
    data = path.read_bytes()
    positions = _message_positions(path)
    fmt = read_dataflash(path).tables["FMT"]
    names = [str(n) for n in fmt.columns["Name"]]
    lengths = dict(zip(names, (int(n) for n in fmt.columns["Length"]), strict=True)) | {"FMT": FMT_LENGTH}
    fmt_at = dict(zip(names, (int(p) for p in fmt.order), strict=True))
    every = np.concatenate(list(positions.values()))
    assert data[int(every[0]) : int(every[0]) + 2] == HEAD and all(
        data[int(p) : int(p) + 2] == HEAD for p in every[:: max(1, every.size // 1000)]
    ), "message order is no longer the file offset: update _message_positions"
    ends = np.concatenate([p + lengths[n] for n, p in positions.items()])
    return Base(data, read_log(path), positions, lengths, fmt_at, frozenset(ends.tolist()))


@pytest.fixture(scope="module", params=BASES, ids=["hover", "batch"])
def base(request: pytest.FixtureRequest) -> Base:
    return _base(request.param)


@pytest.fixture(scope="module")
def hover() -> Base:
    return _base(HOVER)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One file for the hypothesis tests to overwrite (tmp_path is per test, not per example)."""
    return tmp_path_factory.mktemp("corrupt") / "log.bin"


def outcome(path: Path) -> FlightLog | LogFormatError:
    """read_log under the contract: a sane FlightLog, or a LogFormatError with a one-line reason."""
    try:
        log = read_log(path)
    except LogFormatError as err:
        reason = str(err)
        assert reason and reason == reason.strip() and "\n" not in reason, repr(reason)
        return err
    assert isinstance(log, FlightLog)
    assert all(isinstance(w, str) and w and "\n" not in w for w in log.warnings), log.warnings
    assert np.isfinite(log.duration_s) and log.duration_s >= 0.0
    for a in log.accel:
        assert a.accel_mps2.shape == (len(a), 3)
        # increasing in whole microseconds; seconds as float64 may tie only for absurd (> 2**53 us) times
        assert np.all(np.diff(a.t_s) >= 0), f"{a.source}[{a.instance}] time runs backwards"
        assert np.all(np.abs(a.accel_mps2) <= ACCEL_LIMIT_MPS2)
    return log


def read_ok(path: Path) -> FlightLog:
    result = outcome(path)
    assert isinstance(result, FlightLog), f"expected a FlightLog, got LogFormatError: {result}"
    return result


def imu_samples(log: FlightLog) -> dict[int, int]:
    return {a.instance: len(a) for a in log.accel if a.source == "IMU"}


def imu_positions(path: Path) -> np.ndarray:
    """File offsets of the IMU messages the reader accepted."""
    return _message_positions(path).get("IMU", np.zeros(0, np.int64))


def assert_same_accel(log: FlightLog, original: FlightLog) -> None:
    assert [(a.source, a.instance) for a in log.accel] == [(a.source, a.instance) for a in original.accel]
    for ours, theirs in zip(log.accel, original.accel, strict=True):
        assert np.array_equal(ours.t_s, theirs.t_s), (ours.source, ours.instance)
        assert np.array_equal(ours.accel_mps2, theirs.accel_mps2), (ours.source, ours.instance)


def skipped_regions(log: FlightLog) -> tuple[int, int, int]:
    """(bytes, regions, first offset) of the reader's 'skipped corrupt bytes' warning."""
    found = [m for w in log.warnings if (m := SKIPPED.search(w))]
    assert len(found) == 1, log.warnings
    n, regions, first = (int(g) for g in found[0].groups())
    return n, regions, first


def boundary_near(b: Base, offset: int) -> int:
    """The start of the first IMU message at or after ``offset``: a message boundary."""
    imu = b.imu()
    return int(imu[np.searchsorted(imu, offset)])


def patched(data: bytes, at: int, new: bytes) -> bytes:
    return data[:at] + new + data[at + len(new) :]


# --- truncation -------------------------------------------------------------------------------------


def test_truncated_at_many_offsets(base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    size = len(base.data)
    first_data = base.first_data_end()
    rng = random.Random(20240611)
    cuts = {1, 2, 3, 10, 88, 89, 90, 178, 1000, first_data - 1, first_data, first_data + 1, size - 1}
    cuts |= set(rng.sample(range(3, first_data), 8))  # inside the FMT definitions
    cuts |= set(rng.sample(range(first_data, size), 25))
    imu, imu_len = base.imu(), base.lengths["IMU"]
    path = tmp_path / "cut.bin"
    for cut in sorted(cuts):
        path.write_bytes(base.data[:cut])
        result = outcome(path)
        if cut < first_data:
            assert isinstance(result, LogFormatError), cut  # no data message is complete yet
            continue
        assert isinstance(result, FlightLog), (cut, result)
        # the chain is intact up to the cut: exactly the IMU messages that end before it are read
        expected = imu[imu + imu_len <= cut]
        assert np.array_equal(imu_positions(path), expected), cut
        assert sum(imu_samples(result).values()) >= len(expected) - 3, cut
        if cut not in base.ends:
            assert any("trailing bytes that are not a complete message" in w for w in result.warnings), cut
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("cut", [1, 2])
def test_one_or_two_bytes_of_a_log(base: Base, tmp_path: Path, cut: int) -> None:
    path = tmp_path / "tiny.bin"
    path.write_bytes(base.data[:cut])
    with pytest.raises(LogFormatError, match="not a flight log"):
        read_log(path)


# --- bit flips --------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize(("flips", "fraction"), [(1, 0.999), (10, 0.99), (1000, 0.95)])
def test_random_bit_flips_cost_only_the_messages_they_hit(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], seed: int, flips: int, fraction: float
) -> None:
    rng = random.Random(seed * 7919 + flips)
    data = bytearray(base.data)
    flipped = [rng.randrange(len(data)) for _ in range(flips)]
    for at in flipped:
        data[at] ^= 1 << rng.randrange(8)
    path = tmp_path / "flipped.bin"
    path.write_bytes(data)
    log = read_ok(path)
    assert capfd.readouterr() == ("", "")
    fmt_at = base.fmt_at["IMU"]
    if any(fmt_at <= at < fmt_at + FMT_LENGTH for at in flipped):
        return  # the one definition of IMU is hit (1 in 20 runs of 1000 flips): IMU may be unreadable
    before, after = imu_samples(base.log), imu_samples(log)
    assert before.keys() <= after.keys()
    for inst, n in before.items():
        assert after[inst] >= fraction * n, (inst, after[inst], n)
    if flips <= 10:
        for a in base.log.accel:
            if a.source == "ISBD":  # a flip in a batch header drops a whole batch of ~1000 samples
                found = [s for s in log.accel if (s.source, s.instance) == ("ISBD", a.instance)]
                assert found and len(found[0]) >= 0.9 * len(a)


def test_damaged_start_of_file(base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """The first KiB overwritten: the FMT headers that tell a DataFlash log are further in."""
    path = tmp_path / "bad_start.bin"
    path.write_bytes(random.Random(3).randbytes(1024) + base.data[1024:])
    log = read_ok(path)
    assert imu_samples(log) == imu_samples(base.log)
    n, _, first = skipped_regions(log)
    assert first == 0 and n >= 1024  # and the messages of the dozen FMT definitions that were there
    assert capfd.readouterr() == ("", "")


# --- inserted blocks --------------------------------------------------------------------------------


@pytest.mark.parametrize("size", [1, 100, 4096, 100_000])
@pytest.mark.parametrize("kind", ["random", "zeros"])
def test_inserted_block_at_a_message_boundary(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], kind: str, size: int
) -> None:
    at = boundary_near(base, len(base.data) // 2)
    block = random.Random(size).randbytes(size) if kind == "random" else bytes(size)
    path = tmp_path / "inserted.bin"
    path.write_bytes(base.data[:at] + block + base.data[at:])
    log = read_ok(path)
    imu = base.imu()
    expected = np.concatenate([imu[imu < at], imu[imu >= at] + size])
    found = imu_positions(path)
    # every IMU message after the block is read at its shifted place; before it, at most the one
    # message that the block directly follows may be taken for a message cut short
    missing = set(expected.tolist()) - set(found.tolist())
    assert missing <= {int(imu[imu < at][-1])}, sorted(missing)
    assert set(found.tolist()) <= set(expected.tolist())
    n, regions, first = skipped_regions(log)
    longest = max(base.lengths.values())
    assert regions == 1 and at - longest <= first <= at and size <= n <= size + longest
    if kind == "zeros" and size >= 512:
        assert any("blocks of zeros" in w for w in log.warnings), log.warnings
    assert sum(imu_samples(log).values()) >= sum(imu_samples(base.log).values()) - 3
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("seed", range(4))
def test_inserted_block_inside_a_message(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], seed: int
) -> None:
    rng = random.Random(seed)
    at = rng.randrange(base.first_data_end(), len(base.data))
    size = rng.choice([7, 333, 5000, 65536])
    block = rng.randbytes(size) if seed % 2 else bytes(size)
    path = tmp_path / "inserted.bin"
    path.write_bytes(base.data[:at] + block + base.data[at:])
    log = read_ok(path)
    imu, longest = base.imu(), max(base.lengths.values())
    expected = np.concatenate([imu[imu < at], imu[imu >= at] + size])
    missing = set(expected.tolist()) - set(imu_positions(path).tolist())
    # lost: only IMU messages the block cut into, or the one it directly follows
    assert all(at - 2 * longest <= p < at for p in missing), sorted(missing)
    n, _, first = skipped_regions(log)
    assert n >= size and at - longest <= first <= at + longest
    assert capfd.readouterr() == ("", "")


def test_trailing_zeros_are_ignored_quickly(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "padded.bin"
    padding = 16 * 1024 * 1024 + 5
    with path.open("wb") as fh:
        fh.write(base.data)
        fh.truncate(len(base.data) + padding)  # the zeros cost the test nothing to write
    tracemalloc.start()
    started = time.process_time()
    try:
        log = read_ok(path)
        seconds = time.process_time() - started
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert seconds < 1.5, f"{seconds:.2f} s of CPU for {padding} zero bytes: a per-byte loop?"
    assert peak < len(base.data) + padding, f"peak {peak / 2**20:.0f} MiB"
    assert any(re.search(r"ignored \d+ trailing zero bytes", w) for w in log.warnings), log.warnings
    assert_same_accel(log, base.log)
    assert np.array_equal(imu_positions(path), base.imu())
    assert capfd.readouterr() == ("", "")


def test_fake_header_flood(base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """Thousands of ``A3 95 <known type>`` at random spacing: looks like messages, chains like none."""
    rng = random.Random(99)
    known = sorted({base.data[int(p[0]) + 2] for p in base.positions.values() if p.size})
    flood = bytearray()
    for _ in range(5000):
        flood += HEAD + bytes([rng.choice(known)]) + rng.randbytes(rng.randrange(0, 80))
    at = boundary_near(base, len(base.data) // 3)
    path = tmp_path / "flood.bin"
    path.write_bytes(base.data[:at] + flood + base.data[at:])
    started = time.process_time()
    log = read_ok(path)
    assert time.process_time() - started < 2.0
    imu = base.imu()
    expected = np.concatenate([imu[imu < at], imu[imu >= at] + len(flood)])
    found = imu_positions(path)
    missing = set(expected.tolist()) - set(found.tolist())
    assert missing <= {int(imu[imu < at][-1])}, sorted(missing)
    # whatever the flood contributed lies inside it
    extra = set(found.tolist()) - set(expected.tolist())
    assert all(at <= p < at + len(flood) for p in extra)
    n, _, first = skipped_regions(log)
    assert n >= len(flood) // 2 and first <= at + 100
    for inst, count in imu_samples(base.log).items():
        assert imu_samples(log)[inst] >= count - 1
    assert log.duration_s <= base.log.duration_s + MAX_GAP_US / 1e6
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize(
    "marker", [b"\xa3\x95", b"\xa3\x95\x80", b"\xa3\x95\xa2"], ids=["bare", "fmt", "imu"]
)
def test_marker_floods_are_read_in_bounded_time(
    hover: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], marker: bytes
) -> None:
    """Four MiB of nothing but markers: a candidate every 2 or 3 bytes. ``A3 95 80`` is a million FMT
    candidates (none a definition); ``A3 95 A2`` (IMU, 54 = 18 * 3 bytes) even chains into messages."""
    flood = marker * ((4 << 20) // len(marker))
    at = boundary_near(hover, len(hover.data) // 2)
    path = tmp_path / "flood.bin"
    path.write_bytes(hover.data[:at] + flood + hover.data[at:])
    started = time.process_time()
    log = read_ok(path)
    seconds = time.process_time() - started
    assert seconds < 3.0, f"{seconds:.2f} s of CPU"
    assert any("false message headers" in w for w in log.warnings), log.warnings
    for inst, count in imu_samples(hover.log).items():
        assert imu_samples(log)[inst] >= count - 1
    assert capfd.readouterr() == ("", "")


def test_marker_flood_memory_is_per_candidate_arrays(hover: Base, tmp_path: Path) -> None:
    """A marker every 3 bytes that chains: working memory stays a few arrays per candidate (about 27
    bytes per byte of this file), never a Python object per candidate (a dict of them: about 68)."""
    flood = b"\xa3\x95\xa2" * (1 << 19)
    path = tmp_path / "flood.bin"
    data = hover.data[: hover.first_data_end()] + flood
    path.write_bytes(data)
    tracemalloc.start()
    try:
        read_ok(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 40 * len(data), f"{peak / len(data):.1f} bytes per byte of file"


# --- damaged FMT definitions ------------------------------------------------------------------------


def _other_counts(path: Path, base: Base, but: str) -> tuple[dict[str, int], dict[str, int]]:
    """Message counts of every name except ``but``, of the damaged and of the original log."""
    ours = {n: int(p.size) for n, p in _message_positions(path).items() if n != but}
    theirs = {n: int(p.size) for n, p in base.positions.items() if n != but}
    return ours, theirs


@pytest.mark.parametrize(
    ("name", "field", "value", "warning"),
    [
        ("IMU", FMT_FORMAT_AT, b"X", r"FMT of IMU has unknown format character\(s\) 'X'"),
        ("IMU", FMT_LENGTH_AT, bytes([53]), r"FMT of IMU declares length 53 but format '\w+' needs 54"),
        ("ATT", FMT_FORMAT_AT + 2, b"?", r"FMT of ATT has unknown format character\(s\) '\?'"),
        ("ATT", FMT_LENGTH_AT, bytes([200]), r"FMT of ATT declares length 200"),
    ],
)
def test_damaged_fmt_skips_its_messages_only(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str],
    name: str, field: int, value: bytes, warning: str,
) -> None:
    path = tmp_path / "bad_fmt.bin"
    path.write_bytes(patched(base.data, base.fmt_at[name] + field, value))
    log = read_ok(path)
    assert any(re.search(warning, w) and "skipped" in w for w in log.warnings), log.warnings
    ours, theirs = _other_counts(path, base, but=name)
    assert ours == theirs
    if name == "IMU":
        assert not imu_samples(log)
        assert any("corrupt bytes" in w for w in log.warnings)  # the IMU messages, now unreadable
    else:
        assert imu_samples(log) == imu_samples(base.log)
        assert log.attitude_deg is None
    assert capfd.readouterr() == ("", "")


def test_batch_fmt_with_unknown_character_leaves_imu_intact(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    batch = _base(BATCH)
    path = tmp_path / "bad_isbd.bin"
    path.write_bytes(patched(batch.data, batch.fmt_at["ISBD"] + FMT_FORMAT_AT + 3, b"!"))
    log = read_ok(path)
    assert any("FMT of ISBD" in w for w in log.warnings), log.warnings
    assert not [a for a in log.accel if a.source == "ISBD"]
    assert imu_samples(log) == imu_samples(batch.log)
    assert capfd.readouterr() == ("", "")


def test_number_column_turned_text_by_one_bit(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """'f' (0x66) and 'n' (0x6E) differ in one bit and are both 4 bytes: AccX becomes 4 characters."""
    fmt_at = base.fmt_at["IMU"]
    fmt = base.data[fmt_at + FMT_FORMAT_AT : fmt_at + FMT_FORMAT_AT + 16].split(b"\0")[0].decode()
    columns = base.data[fmt_at + FMT_COLUMNS_AT : fmt_at + FMT_LENGTH].split(b"\0")[0].decode().split(",")
    k = columns.index("AccX")
    assert fmt[k] == "f"
    path = tmp_path / "text_accx.bin"
    path.write_bytes(patched(base.data, fmt_at + FMT_FORMAT_AT + k, b"n"))
    log = read_ok(path)
    assert not imu_samples(log)  # text is no acceleration: every sample is dropped, and said so
    for inst in imu_samples(base.log):
        assert any(w.startswith(f"IMU[{inst}]: dropped") and "not finite" in w for w in log.warnings)
    assert log.attitude_deg is not None and len(log.attitude_deg) == len(base.log.attitude_deg or [])
    assert capfd.readouterr() == ("", "")


def test_parameter_value_turned_text(base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    fmt_at = base.fmt_at["PARM"]
    fmt = base.data[fmt_at + FMT_FORMAT_AT : fmt_at + FMT_FORMAT_AT + 16]
    k = fmt.index(b"f")  # Value
    path = tmp_path / "text_parm.bin"
    path.write_bytes(patched(base.data, fmt_at + FMT_FORMAT_AT + k, b"n"))
    log = read_ok(path)
    assert log.params == {}
    assert imu_samples(log) == imu_samples(base.log)
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize(("name", "column", "char"), [("GPS", "GMS", "n"), ("GPS", "TimeUS", "d")])
def test_gps_column_turned_text_or_float_by_one_flip(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], name: str, column: str, char: str
) -> None:
    """Regression: GPS time of week as text ('I' -> 'n', same size) raised ValueError out of read_log."""
    fmt_at = base.fmt_at[name]
    columns = base.data[fmt_at + FMT_COLUMNS_AT : fmt_at + FMT_LENGTH].split(b"\0")[0].decode().split(",")
    path = tmp_path / "odd_gps.bin"
    path.write_bytes(patched(base.data, fmt_at + FMT_FORMAT_AT + columns.index(column), char.encode()))
    log = read_ok(path)
    if column == "GMS":
        assert log.utc_start is None  # no GPS time of week: no date, rather than a wrong one
    assert imu_samples(log) == imu_samples(base.log)
    assert capfd.readouterr() == ("", "")


def test_unit_id_out_of_character_range(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """UNIT.Id is a signed byte; one flipped top bit makes it negative, which is no character."""
    at = int(base.positions["UNIT"][0]) + 3 + 8  # after the header and TimeUS
    data = bytearray(base.data)
    data[at] |= 0x80
    path = tmp_path / "unit.bin"
    path.write_bytes(data)
    log = read_ok(path)
    assert_same_accel(log, base.log)
    assert capfd.readouterr() == ("", "")


def test_batch_header_with_a_renamed_column(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    batch = _base(BATCH)
    at = batch.fmt_at["ISBH"] + FMT_COLUMNS_AT
    columns = batch.data[at : at + 64]
    assert columns.startswith(b"TimeUS,N,")
    path = tmp_path / "isbh.bin"
    path.write_bytes(patched(batch.data, at + 7, b"O"))  # N -> O: the batch number is gone
    log = read_ok(path)
    assert not [a for a in log.accel if a.source == "ISBD"]
    assert imu_samples(log) == imu_samples(batch.log)
    assert any("ISB" in w for w in log.warnings), log.warnings
    assert capfd.readouterr() == ("", "")


# --- corrupt values ---------------------------------------------------------------------------------


def _set_time(data: bytes, position: int, time_us: int) -> bytes:
    return patched(data, position + 3, struct.pack("<Q", time_us))


def test_gps_boot_time_beyond_any_date(base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    assert base.log.utc_start is not None
    path = tmp_path / "gps_time.bin"
    data = base.data
    for p in base.positions["GPS"].tolist():
        data = _set_time(data, p, 2**63 - 1)
    path.write_bytes(data)
    log = read_ok(path)
    assert log.utc_start is None
    assert imu_samples(log) == imu_samples(base.log)
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("time_us", [2**62, 2**63 + 5, 2**40])
def test_corrupt_time_of_the_first_imu_message(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], time_us: int
) -> None:
    """A far-future (or, read as int64, far-past) first timestamp must not hide the whole stream."""
    path = tmp_path / "first_time.bin"
    path.write_bytes(_set_time(base.data, int(base.imu()[0]), time_us))
    log = read_ok(path)
    for inst, n in imu_samples(base.log).items():
        assert imu_samples(log)[inst] >= n - 1
    assert abs(log.duration_s - base.log.duration_s) < 1.0
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("name", ["IMU", "ATT"])
def test_corrupt_time_of_the_last_message(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], name: str
) -> None:
    """A far-future last timestamp must not stretch the log to millennia (the hover grid needs RAM)."""
    path = tmp_path / "last_time.bin"
    path.write_bytes(_set_time(base.data, int(base.positions[name][-1]), 2**50))
    log = read_ok(path)
    assert abs(log.duration_s - base.log.duration_s) < 1.0
    assert capfd.readouterr() == ("", "")


def test_a_run_of_corrupt_times_in_the_middle(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """Three IMU messages in a row a year late: the samples after them still count."""
    imu = base.imu()
    middle = imu.size // 2
    data = base.data
    for k, p in enumerate(imu[middle : middle + 9 : 3].tolist()):  # one instance: every third message
        data = _set_time(data, p, 365 * 86400 * 10**6 + k)
    path = tmp_path / "late_run.bin"
    path.write_bytes(data)
    log = read_ok(path)
    assert sum(imu_samples(log).values()) >= sum(imu_samples(base.log).values()) - 3
    assert abs(log.duration_s - base.log.duration_s) < 1.0
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("time_us", [2**63 + 5, 2**52])
def test_a_stray_stream_with_absurd_times_leaves_the_time_base_alone(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], time_us: int
) -> None:
    """Two well-formed IMU messages of a sensor that does not exist (what a flood of fake headers can
    chain into): their times, read as int64 far in the past or the future, must move neither the time
    origin nor the end of the log."""
    at = boundary_near(base, len(base.data) // 2)
    stray = b""
    for k in range(2):
        body = struct.pack("<QB", time_us + k, 7) + bytes(base.lengths["IMU"] - 3 - 9)
        stray += HEAD + bytes([base.data[at + 2]]) + body
    path = tmp_path / "stray.bin"
    path.write_bytes(base.data[:at] + stray + base.data[at:])
    log = read_ok(path)
    assert log.start_us == base.log.start_us
    assert abs(log.duration_s - base.log.duration_s) < 1e-6
    assert_same_accel(
        FlightLog(**{**vars(log), "accel": [a for a in log.accel if a.instance != 7]}), base.log
    )
    assert capfd.readouterr() == ("", "")


def test_signalling_nan_floats_are_read_quietly(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """A float32 signalling NaN (7FA00000) raises 'invalid value' when widened; it is just a NaN."""
    imu = base.imu()
    data = base.data
    for p in imu[:: max(1, imu.size // 50)].tolist():
        data = patched(data, p + 3 + 8 + 1 + 12, struct.pack("<I", 0x7FA00000))  # AccX
    path = tmp_path / "snan.bin"
    path.write_bytes(data)
    log = read_ok(path)
    assert any("not finite" in w for w in log.warnings), log.warnings
    assert capfd.readouterr() == ("", "")


def test_signalling_nan_half_floats_are_read_quietly(
    base: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """ATT.Roll 'c' (0x63) flipped to 'g' (0x67), a half float, and signalling NaNs (7D00) in it: numpy
    widens half floats bit by bit, so the NaN stays signalling and the first arithmetic on it raises."""
    fmt_at = base.fmt_at["ATT"]
    columns = base.data[fmt_at + FMT_COLUMNS_AT : fmt_at + FMT_LENGTH].split(b"\0")[0].split(b",")
    k = columns.index(b"Roll")
    assert base.data[fmt_at + FMT_FORMAT_AT + k] == ord("c") and k == 2
    data = patched(base.data, fmt_at + FMT_FORMAT_AT + k, b"g")
    att = base.positions["ATT"]
    for p in att[:: max(1, att.size // 20)].tolist():
        data = patched(data, p + 3 + 8 + 2, struct.pack("<H", 0x7D00))  # after TimeUS and DesRoll
    path = tmp_path / "half_snan.bin"
    path.write_bytes(data)
    log = read_ok(path)
    assert log.attitude_deg is not None
    assert any(w.startswith("ATT.Roll,Pitch,Yaw: dropped") and "not finite" in w for w in log.warnings)
    assert capfd.readouterr() == ("", "")


# --- not logs at all --------------------------------------------------------------------------------


def _not_logs(hover: Base) -> dict[str, tuple[bytes, str]]:
    rng = random.Random(5)
    return {
        "empty": (b"", "empty file"),
        "one byte": (b"\xa3", "not a flight log"),
        "fmt of fmt only": (hover.data[:FMT_LENGTH], "no DataFlash"),
        "fmt definitions only": (hover.data[: hover.first_data_end() - 1], "no DataFlash"),
        "fmt header and garbage": (b"\xa3\x95\x80" + rng.randbytes(4000), "no DataFlash"),
        "png": (b"\x89PNG\r\n\x1a\n" + rng.randbytes(2000), "PNG"),
        "zip": (b"PK\x03\x04" + rng.randbytes(2000), "zip"),
        "text": (b"flight notes: props changed, motors checked\n" * 50, "text"),
        "short imu csv": (b"time,accx,accy,accz\n0.0,0.1,0.2,9.8\n" * 50, "an IMU CSV with only"),
        "random": (rng.randbytes(1 << 20), "not a flight log"),
        "zeros": (bytes(10_000), "zero bytes"),
    }


@pytest.mark.parametrize(
    "case", ["empty", "one byte", "fmt of fmt only", "fmt definitions only", "fmt header and garbage",
             "png", "zip", "text", "short imu csv", "random", "zeros"],
)
def test_not_a_log(hover: Base, tmp_path: Path, capfd: pytest.CaptureFixture[str], case: str) -> None:
    content, reason = _not_logs(hover)[case]
    path = tmp_path / "file.bin"
    path.write_bytes(content)
    result = outcome(path)
    assert isinstance(result, LogFormatError), f"{case}: read as a log"
    assert reason in str(result), str(result)
    assert capfd.readouterr() == ("", "")


def test_missing_file_and_directory(tmp_path: Path) -> None:
    for path in (tmp_path / "nope.bin", tmp_path):
        with pytest.raises(LogFormatError, match="cannot read file") as err:
            read_log(path)
        assert "\n" not in str(err.value)


# --- properties -------------------------------------------------------------------------------------

QUIET = settings(
    max_examples=80, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@QUIET
@given(prefix=st.integers(0, 3), body=st.binary(max_size=4096))
def test_any_bytes_give_a_log_or_a_format_error(
    hover: Base, scratch: Path, capfd: pytest.CaptureFixture[str], prefix: int, body: bytes
) -> None:
    # nothing, a bare FMT header, the FMT of FMT, all FMT definitions: the later, the deeper it gets
    heads = [b"", b"\xa3\x95\x80", hover.data[:FMT_LENGTH], hover.data[: hover.first_data_end()]]
    scratch.write_bytes(heads[prefix] + body)
    outcome(scratch)
    assert capfd.readouterr() == ("", "")


@QUIET
@given(
    where=st.floats(0.0, 1.0, exclude_max=True), length=st.integers(1, 3000), delete=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_small_damage_costs_little(
    hover: Base, scratch: Path, capfd: pytest.CaptureFixture[str],
    where: float, length: int, delete: bool, seed: int,
) -> None:
    """A slice deleted, or overwritten with random bytes, anywhere: hypothesis picks where and how much."""
    size = len(hover.data)
    at = int(where * size)
    length = min(length, size - at)
    noise = b"" if delete else random.Random(seed).randbytes(length)
    scratch.write_bytes(hover.data[:at] + noise + hover.data[at + length :])
    result = outcome(scratch)
    if isinstance(result, FlightLog):  # the hover grid spans the duration: garbage must not stretch it
        assert result.duration_s <= hover.log.duration_s + MAX_GAP_US / 1e6
    fmt_at = hover.fmt_at["IMU"]
    # the one exception: damage that destroys the IMU format definition leaves nothing to read IMU by
    hits_imu_fmt = at < fmt_at + FMT_LENGTH and at + length > fmt_at
    if length < 1024 and not hits_imu_fmt:
        assert isinstance(result, FlightLog), str(result)
        before, after = sum(imu_samples(hover.log).values()), sum(imu_samples(result).values())
        assert after >= 0.9 * before, (after, before)
    assert capfd.readouterr() == ("", "")

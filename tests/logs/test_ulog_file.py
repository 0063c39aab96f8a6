"""read_ulog_file against pyulog 1.3: on real PX4 logs, on small ULog files written here, on damaged copies.

pyulog stays the reference: every synthetic file is read by both, and where the two are meant to differ the
comment says why and only our reader is checked.
"""

from __future__ import annotations

import contextlib
import io
import os
import random
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Collection, Iterator
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
import pytest
import pyulog
from pyulog.core import ULogException, ULogIncompatibleFlagException

from app.errors import LogFormatError
from app.logs.ulog import TOPICS
from app.logs.ulog_file import ULogFile, read_ulog_file
from tests.conftest import realdata_path

FILES = ["ulog/13.ulg", "ulog/sample_log_small.ulg"]
REPO = Path(__file__).resolve().parents[2]
SYNC_MAGIC = b"\x2f\x73\x13\x20\x25\x0c\xbb\x12"
Columns = dict[tuple[str, int], dict[str, Any]]


# --- a small ULog writer ------------------------------------------------------------------------------------

def _message(kind: str, body: bytes) -> bytes:
    return struct.pack("<HB", len(body), ord(kind)) + body


def _header(start_us: int = 1_000_000) -> bytes:
    return b"ULog\x01\x12\x35" + b"\x01" + struct.pack("<Q", start_us)


def _flag_bits(incompat: bytes = bytes(8), offsets: tuple[int, int, int] = (0, 0, 0)) -> bytes:
    return _message("B", bytes(8) + incompat + struct.pack("<3Q", *offsets))


def _format(text: str) -> bytes:
    return _message("F", text.encode())


def _key_value(kind: str, type_and_key: str, value: bytes) -> bytes:
    key = type_and_key.encode()
    return _message(kind, bytes([len(key)]) + key + value)


def _info(key: str, value: str | int) -> bytes:
    if isinstance(value, str):
        return _key_value("I", f"char[{len(value.encode())}] {key}", value.encode())
    return _key_value("I", f"uint32_t {key}", struct.pack("<I", value))


def _param(key: str, value: int | float) -> bytes:
    if isinstance(value, int):
        return _key_value("P", f"int32_t {key}", struct.pack("<i", value))
    return _key_value("P", f"float {key}", struct.pack("<f", value))


def _add(multi_id: int, msg_id: int, name: str) -> bytes:
    return _message("A", struct.pack("<BH", multi_id, msg_id) + name.encode())


def _data(msg_id: int, payload: bytes) -> bytes:
    return _message("D", struct.pack("<H", msg_id) + payload)


def _logging(level: str, timestamp_us: int, text: str) -> bytes:
    return _message("L", struct.pack("<BQ", ord(level), timestamp_us) + text.encode())


def _dropout(ms: int) -> bytes:
    return _message("O", struct.pack("<H", ms))


def _sync() -> bytes:
    return _message("S", SYNC_MAGIC)


# a plain topic: timestamp and one float, then trailing padding the logger leaves off
SIMPLE_FORMAT = _format("simple:uint64_t timestamp;float x;uint8_t[4] _padding0;")


def _simple(i: int, msg_id: int = 1) -> bytes:
    return _data(msg_id, struct.pack("<Qf", 1000 * (i + 1), i / 4))


def _simple_columns(indices: Collection[int]) -> dict[str, Any]:
    return {"timestamp": np.array([1000 * (i + 1) for i in indices], dtype=np.uint64),
            "x": np.array([i / 4 for i in indices], dtype=np.float32)}


def _simple_log(*data: bytes, before: bytes = b"") -> bytes:
    return _header() + _flag_bits() + SIMPLE_FORMAT + before + _add(0, 1, "simple") + b"".join(data)


# --- reading and comparing ---------------------------------------------------------------------------------

def _pyulog(path: Path | str, names: Collection[str] | None = None) -> pyulog.ULog:
    """pyulog's reading, its console warnings swallowed (and its file closed: it leaves it open on errors)."""
    with open(path, "rb") as fh, contextlib.redirect_stdout(io.StringIO()):
        return pyulog.ULog(fh, None if names is None else list(names))


def _both(tmp_path: Path, raw: bytes, wanted: Collection[str] = ("simple",),
          name: str = "x.ulg") -> tuple[ULogFile, pyulog.ULog]:
    path = tmp_path / name
    path.write_bytes(raw)
    return read_ulog_file(str(path), wanted), _pyulog(path)


def _assert_topics_same(log: ULogFile, ref: pyulog.ULog) -> None:
    """Same topics and instances, same field names in the same order, same dtypes and values (NaN = NaN)."""
    assert len({(t.name, t.multi_id) for t in log.topics}) == len(log.topics), "a topic instance given twice"
    _assert_columns(log, {(d.name, d.multi_id): d.data for d in ref.data_list})


def _assert_rest_same(log: ULogFile, ref: pyulog.ULog, corrupt: bool = True) -> None:
    assert log.start_us == ref.start_timestamp
    assert log.info == ref.msg_info_dict
    assert log.initial_params == ref.initial_parameters
    assert log.changed_params == [(key, value) for _, key, value in ref.changed_parameters]
    assert log.messages == [(m.timestamp, m.message) for m in ref.logged_messages]
    assert log.dropouts_ms == [d.duration for d in ref.dropouts]
    if corrupt:
        assert log.corrupt == ref.file_corruption


def _assert_same(log: ULogFile, ref: pyulog.ULog) -> None:
    _assert_topics_same(log, ref)
    _assert_rest_same(log, ref)


def _assert_columns(log: ULogFile, expected: Columns) -> None:
    got = {(t.name, t.multi_id): t.data for t in log.topics}
    assert sorted(got) == sorted(expected)
    for key, columns in expected.items():
        assert list(got[key]) == list(columns), key
        for field, column in columns.items():
            np.testing.assert_array_equal(got[key][field], column, strict=True, err_msg=f"{key} {field}")


class _TooSlow(Exception):
    pass


@contextlib.contextmanager
def _deadline(seconds: float) -> Iterator[None]:
    """Interrupts a reading that loops (SIGALRM: the main thread, where pytest runs tests)."""
    def expire(signum: int, frame: FrameType | None) -> None:
        raise _TooSlow(f"still reading after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


# --- real logs ---------------------------------------------------------------------------------------------

@pytest.mark.realdata
@pytest.mark.parametrize("name", FILES)
def test_real_logs_read_as_pyulog_reads_them(name: str) -> None:
    path = realdata_path(name)
    ref = _pyulog(path)
    assert len(ref.data_list) >= 5 and len(ref.initial_parameters) > 800 and ref.logged_messages
    log = read_ulog_file(str(path), {d.name for d in ref.data_list})
    _assert_same(log, ref)
    assert not log.corrupt


@pytest.mark.realdata
@pytest.mark.parametrize("name", FILES)
def test_real_logs_give_only_the_wanted_topics(name: str) -> None:
    path = realdata_path(name)
    everything = _pyulog(path)
    assert any(d.name not in TOPICS for d in everything.data_list)  # the choice leaves something out
    log = read_ulog_file(str(path), TOPICS)
    assert sorted((t.name, t.multi_id) for t in log.topics) == sorted(
        (d.name, d.multi_id) for d in everything.data_list if d.name in TOPICS)
    assert log.topics
    _assert_same(log, _pyulog(path, TOPICS))


# --- synthetic files ---------------------------------------------------------------------------------------

ESC_FORMATS = (
    # the outer type first: nested types are looked up when the topic is added, not when defined
    _format("esc_status:uint64_t timestamp;uint8_t count;uint8_t[3] _padding0;float[3] v;esc_report[2] esc;"
            "int16_t temp;char[2] tag;uint8_t[4] _padding1;")
    + _format("esc_report:int32_t rpm;float voltage;uint8_t flags;uint8_t[3] _padding0;")
)
ESC_FIELDS = [
    "timestamp", "count", "_padding0[0]", "_padding0[1]", "_padding0[2]", "v[0]", "v[1]", "v[2]",
    *[f"esc[{i}].{f}" for i in range(2)
      for f in ["rpm", "voltage", "flags", "_padding0[0]", "_padding0[1]", "_padding0[2]"]],
    "temp", "tag[0]", "tag[1]",
]
ESC_DTYPES = ["u8", "u1", "u1", "u1", "u1", "f4", "f4", "f4", *(["i4", "f4", "u1", "u1", "u1", "u1"] * 2),
              "i2", "i1", "i1"]
ESC_ROW = struct.Struct("<QB3B3f" + "ifB3B" * 2 + "h2b")  # 52 bytes: the topic without its trailing padding


def _esc_row(i: int, instance: int) -> tuple[Any, ...]:
    v = [i + 0.5, float("nan") if i == 1 else -i, 1e30]
    esc = [(1000 * i + 7 * k - 5000, 12.5 + k + instance, 1 << k, 9, 8, 7) for k in range(2)]
    return (10_000 * (i + 1) + instance, 2, 11, 22, 33, *v, *[x for e in esc for x in e], -300 * i, ord("o"),
            -ord("k"))


def _esc_columns(rows: list[tuple[Any, ...]]) -> dict[str, Any]:
    return {f: np.array([r[k] for r in rows], dtype=t) for k, (f, t) in enumerate(zip(ESC_FIELDS, ESC_DTYPES,
                                                                                          strict=True))}


ESC_EXPECTED = {("esc_status", k): _esc_columns([_esc_row(i, k) for i in range(4)]) for k in range(2)}


def _esc_log(padded: Collection[tuple[int, int]] = ()) -> bytes:
    """Two instances of a topic of nested types, 4 rows each; the (row, instance) in ``padded`` written with
    the trailing padding (4 bytes), the others without it, as the PX4 logger writes them."""
    out = [_header(), _flag_bits(), ESC_FORMATS, _add(0, 3, "esc_status"), _add(1, 4, "esc_status")]
    for i in range(4):
        for instance in range(2):
            pad = bytes(4) if (i, instance) in padded else b""
            out.append(_data(3 + instance, ESC_ROW.pack(*_esc_row(i, instance)) + pad))
    return b"".join(out)


def test_nested_types_arrays_and_padding(tmp_path: Path) -> None:
    log, ref = _both(tmp_path, _esc_log(), wanted={"esc_status"})
    _assert_same(log, ref)
    # the padding in the middle is a field; the trailing one is not, and was left off every data message
    _assert_columns(log, ESC_EXPECTED)
    assert np.isnan(log.topics[0].data["v[1]"][1]) and not log.corrupt


def test_data_written_with_its_trailing_padding_is_kept(tmp_path: Path) -> None:
    # Divergence: pyulog 1.3 computes the largest allowed payload after removing the trailing padding
    # fields (its comment says "including padding fields at end"), so it drops these messages and calls the
    # file corrupt. A payload that fills the whole topic holds the same values: we keep it.
    padded = {(1, 0), (2, 0), (3, 1)}
    log, _ = _both(tmp_path, _esc_log(padded), wanted={"esc_status"})
    _assert_columns(log, ESC_EXPECTED)
    assert not log.corrupt


@pytest.mark.parametrize("size", [0, 8, 11, 17, 100])
def test_a_data_message_of_the_wrong_size_is_dropped(tmp_path: Path, size: int) -> None:
    # the topic is 12 bytes, 16 with its trailing padding: shorter or longer than that is not this topic
    wrong = _data(1, bytes(range(size)))
    log, ref = _both(tmp_path, _simple_log(_simple(0), wrong, _simple(1), wrong, _simple(2)))
    _assert_same(log, ref)
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1, 2])})
    assert log.corrupt


def test_data_of_a_message_id_never_added_is_corruption(tmp_path: Path) -> None:
    stray = _data(9, struct.pack("<Qf", 5, 5.0))
    log, ref = _both(tmp_path, _simple_log(_simple(0), stray, _simple(1), stray, _simple(2)))
    _assert_same(log, ref)
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1, 2])})
    assert log.corrupt


def test_a_topic_not_wanted_is_left_out_and_is_no_corruption(tmp_path: Path) -> None:
    raw = (_header() + _flag_bits() + SIMPLE_FORMAT + _format("other:uint64_t timestamp;float y;")
           + _add(0, 1, "simple") + _add(0, 2, "other") + _simple(0) + _data(2, struct.pack("<Qf", 5, 5.0))
           + _simple(1))
    log, ref = _both(tmp_path, raw, wanted={"simple"})
    assert sorted(d.name for d in ref.data_list) == ["other", "simple"] and not ref.file_corruption
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1])})
    assert not log.corrupt


def test_a_message_id_added_again_is_a_new_subscription(tmp_path: Path) -> None:
    # as in pyulog: the data of the earlier subscription under that id are not kept
    raw = (_header() + _flag_bits() + SIMPLE_FORMAT + _format("other:uint64_t timestamp;int16_t y;")
           + _add(0, 1, "simple") + _add(1, 2, "simple") + _simple(0) + _simple(1, msg_id=2)
           + _add(3, 1, "other") + _data(1, struct.pack("<Qh", 77, -5)) + _simple(2, msg_id=2))
    log, ref = _both(tmp_path, raw, wanted={"simple", "other"})
    _assert_same(log, ref)
    other = {"timestamp": np.array([77], np.uint64), "y": np.array([-5], np.int16)}
    _assert_columns(log, {("simple", 1): _simple_columns([1, 2]), ("other", 3): other})
    assert not log.corrupt


@pytest.mark.parametrize("garbage", [
    b"\x00\x00\x00\x13\x37 damaged block \x01\x02",  # a message of type 0 and size 0
    b"\x20\x4e\xee" + bytes(range(40)),  # type 0xee of 20000 bytes: over pyulog's 10000 for a new type
], ids=["zero", "oversized"])
def test_garbage_is_skipped_up_to_the_next_data_message(tmp_path: Path, garbage: bytes) -> None:
    after = [_simple(i) for i in range(3, 2000)]  # more than the oversized message claims
    raw = _simple_log(_simple(0), _simple(1), garbage, _simple(2), _sync(), *after)
    log, ref = _both(tmp_path, raw)
    # pyulog 1.3 loses the message between the garbage and the sync marker; this reader resumes at the
    # first data message of a known topic that starts a run of plausible messages, which is that one
    _assert_columns(log, {("simple", 0): _simple_columns(range(2000))})
    assert log.corrupt and ref.file_corruption


def test_garbage_in_a_log_without_sync_markers_costs_one_message(tmp_path: Path) -> None:
    """Old PX4 logs hold no sync markers: after a damaged header the reader finds the next data message
    of a known topic (pyulog 1.3 keeps none of them here)."""
    raw = _simple_log(*[_simple(i) for i in range(500)])
    at = raw.index(_simple(250))
    damaged = tmp_path / "x.ulg"
    damaged.write_bytes(raw[:at + 2] + b"\x00" + raw[at + 3:])  # that message's type byte
    log = read_ulog_file(str(damaged), ("simple",))
    _assert_columns(log, {("simple", 0): _simple_columns([*range(250), *range(251, 500)])})
    assert log.corrupt


def test_unknown_message_types_are_skipped(tmp_path: Path) -> None:
    """The ULog spec: "A valid ULog parser must ... ignore unknown messages"; pyulog steps over a message of
    an unknown type whose header is plausible (type not 0, size 1 to 10000) and calls the file sound."""
    new_kind = _message("X", b"a message type of a later ULog version")
    raw = (_header() + _flag_bits() + SIMPLE_FORMAT + new_kind + _param("P1", 3) + _add(0, 1, "simple")
           + _simple(0) + new_kind + _simple(1) + _simple(2))
    log, ref = _both(tmp_path, raw)
    assert not ref.file_corruption and ref.initial_parameters == {"P1": 3}
    _assert_same(log, ref)
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1, 2])})


@pytest.mark.parametrize("fill", [b"\x00", b"\xff"], ids=["zeros", "ones"])
def test_trailing_fill_is_not_read_as_messages(tmp_path: Path, fill: bytes) -> None:
    raw = _simple_log(*[_simple(i) for i in range(50)], _logging("6", 77, "landed"))
    clean, clean_ref = _both(tmp_path, raw, name="clean.ulg")
    _assert_same(clean, clean_ref)
    padded = tmp_path / "padded.ulg"
    padded.write_bytes(raw + fill * (1 << 20))
    started = time.monotonic()
    log = read_ulog_file(str(padded), {"simple"})
    assert time.monotonic() - started < 1
    _assert_columns(log, {("simple", 0): _simple_columns(range(50))})
    assert log.messages == [(77, "landed")]
    # Divergence: pyulog reads fill of over 64 KiB (0x00: type 0, 0xff: size 65535 and type 0xff) as a
    # corrupt message and steps over it a byte at a time (10 s for 1 MiB of 0xff). Pre-allocated space the
    # logger did not reach is no damage: only the topics are compared with pyulog, on a shorter fill.
    shorter = tmp_path / "shorter.ulg"
    shorter.write_bytes(raw + fill * (1 << 17))
    ref = _pyulog(shorter)
    assert ref.file_corruption
    _assert_topics_same(log, ref)
    _assert_rest_same(log, ref, corrupt=False)
    assert not log.corrupt


def test_a_file_cut_inside_its_last_message(tmp_path: Path) -> None:
    head = _simple_log(_simple(0), _dropout(12), _simple(1))
    last = _simple(2)
    for cut in range(1, len(last)):
        log, ref = _both(tmp_path, head + last[:cut], name=f"cut{cut}.ulg")
        _assert_same(log, ref)
        _assert_columns(log, {("simple", 0): _simple_columns([0, 1])})
        assert log.dropouts_ms == [12] and not log.corrupt, cut
    log, ref = _both(tmp_path, head + last, name="whole.ulg")
    _assert_same(log, ref)
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1, 2])})


@pytest.mark.parametrize("first", ["add", "logging"])
def test_parameters_before_the_data_are_initial_after_are_changes(tmp_path: Path, first: str) -> None:
    definitions = (_header(1234) + _flag_bits() + SIMPLE_FORMAT + _info("sys_name", "PX4")
                   + _info("ver_sw", 7) + _param("MAV_TYPE", 2) + _param("IMU_GYRO_CUTOFF", 30.0)
                   + _param("MAV_TYPE", 13))
    # the data section starts at the first subscription or log text, as in pyulog
    starts = _add(0, 1, "simple")
    if first == "logging":
        starts = _logging("6", 10, "armed") + _param("MAV_TYPE", 4) + starts
    raw = (definitions + starts + _param("MAV_TYPE", 3) + _simple(0) + _info("ver_hw", "FMU_V5")
           + _param("IMU_GYRO_CUTOFF", 25.5) + _dropout(40) + _logging("4", 2000, "low battery") + _simple(1))
    log, ref = _both(tmp_path, raw)
    _assert_same(log, ref)
    assert log.start_us == 1234 and not log.corrupt
    assert log.info == {"sys_name": "PX4", "ver_sw": 7, "ver_hw": "FMU_V5"}
    assert log.initial_params == {"MAV_TYPE": 13, "IMU_GYRO_CUTOFF": 30.0}
    changes = [("MAV_TYPE", 3), ("IMU_GYRO_CUTOFF", 25.5)]
    texts = [(2000, "low battery")]
    if first == "logging":
        changes, texts = [("MAV_TYPE", 4), *changes], [(10, "armed"), *texts]
    assert log.changed_params == changes
    assert log.messages == texts and log.dropouts_ms == [40]
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1])})


def _appended_log(incompat: bytes) -> tuple[bytes, int]:
    """A log whose writer crashed inside a data message and appended more data at an offset the flag bits
    give: the part before the offset ends in the first 9 of that message's 17 bytes."""
    body = SIMPLE_FORMAT + _param("P", 1) + _add(0, 1, "simple") + _simple(0) + _simple(1) + _simple(7)[:9]
    offset = 16 + len(_flag_bits()) + len(body)
    appended = _simple(2) + _logging("3", 99, "hardfault") + _simple(3)
    return _header() + _flag_bits(incompat, (offset, 0, 0)) + body + appended, offset


def test_data_appended_after_a_crash(tmp_path: Path) -> None:
    raw, offset = _appended_log(b"\x01" + bytes(7))
    log, ref = _both(tmp_path, raw)
    assert ref.has_data_appended and ref._appended_offsets == [offset]
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1, 2, 3])})
    assert log.messages == [(99, "hardfault")] and log.initial_params == {"P": 1} and not log.corrupt
    # Divergence: pyulog 1.3 turns its subscriptions into data sets at the end of each part it reads, so in
    # the appended part no data message has a subscription: it keeps rows 0 and 1 only and calls the file
    # corrupt. The appended data are the log's own: we keep them. The rest is read alike.
    _assert_rest_same(log, ref, corrupt=False)


def test_appended_offsets_without_the_appended_flag_are_ignored(tmp_path: Path) -> None:
    """Offsets count only "if appending bit is set" (ULog spec); pyulog reads straight through them here."""
    raw, offset = _appended_log(bytes(8))
    raw = raw[:offset - 9] + raw[offset:]  # the message cut at the offset is whole: nothing was appended
    log, ref = _both(tmp_path, raw)
    assert not ref.has_data_appended and not ref.file_corruption
    _assert_same(log, ref)
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1, 2, 3])})


@pytest.mark.parametrize("incompat", [b"\x02" + bytes(7), b"\x01\x00\x00\x04" + bytes(4)],
                         ids=["bit1", "byte3"])
def test_unknown_incompatible_flags_are_a_format_error(tmp_path: Path, incompat: bytes) -> None:
    """The ULog spec: a parser "must refuse to parse a log which contains unknown incompatibility bits set";
    pyulog raises ULogIncompatibleFlagException (which the reader before this one turned into a
    LogFormatError)."""
    path = tmp_path / "x.ulg"
    path.write_bytes(_header() + _flag_bits(incompat) + SIMPLE_FORMAT + _add(0, 1, "simple") + _simple(0))
    with pytest.raises(ULogIncompatibleFlagException):
        _pyulog(path)
    with pytest.raises(LogFormatError):
        read_ulog_file(str(path), {"simple"})


@pytest.mark.parametrize("formats", [
    ["big:uint64_t timestamp;float[100000000] x;"],
    ["big:uint64_t timestamp;inner[5000] a;", "inner:float[5000] b;"],
    # an empty type never adds to the size: nested 65535 x 65535 times it once hung the reader
    ["E:", "Y:E[65535] e;", "big:uint64_t timestamp;Y[65535] y;"],
    ["E:", "Y:" + ";".join(f"E e{i}" for i in range(5000)),
     "big:uint64_t timestamp;" + ";".join(f"Y y{i}" for i in range(5000))],
    ["big:uint64_t timestamp;uint8_t[8000] x;"],  # fits a message, but more fields than any topic
], ids=["array", "nested", "empty-nested", "empty-fields", "wide"])
def test_formats_of_impossible_size_are_rejected_quickly(tmp_path: Path, formats: list[str]) -> None:
    """A topic larger than a message can hold (65535 bytes) can have no data: such a format, a few bytes in a
    crafted file, must not make the reader build millions of field names. Read in a child process limited to
    1 GiB, so that a failure is quick and harmless."""
    path = tmp_path / "big.ulg"
    path.write_bytes(_header() + _flag_bits() + b"".join(_format(f) for f in formats) + _add(0, 1, "big")
                     + _data(1, bytes(8)) + SIMPLE_FORMAT + _add(0, 2, "simple") + _simple(0, msg_id=2))
    started = time.monotonic()
    assert _read_bounded(path, 20) == "True [('simple', 1)]"
    assert time.monotonic() - started < 10


def _read_bounded(path: Path, seconds: float) -> str:
    """read_ulog_file in a child limited to 1 GiB and ``seconds``; its line of output."""
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30)); "
            "from app.logs.ulog_file import read_ulog_file; "
            "log = read_ulog_file(sys.argv[1], {'big', 'simple'}); "
            "print(log.corrupt, [(t.name, len(t.data['timestamp'])) for t in log.topics])")
    try:
        done = subprocess.run([sys.executable, "-c", code, str(path)], cwd=REPO, capture_output=True,
                              text=True, timeout=seconds, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    except subprocess.TimeoutExpired:
        pytest.fail(f"still reading after {seconds} s")
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.split("\n")[0]


@pytest.mark.parametrize("adds", [
    [_add(0, 1, "big")] * 50_000,  # one wide topic added again and again: its layout is built once
    [_add(i % 256, i, "big") for i in range(1, 2000)],  # under many ids
], ids=["repeated", "many-ids"])
def test_many_subscriptions_of_a_wide_topic_cost_little(tmp_path: Path, adds: list[bytes]) -> None:
    path = tmp_path / "wide.ulg"
    path.write_bytes(_header() + _flag_bits() + _format("big:uint64_t timestamp;uint8_t[4000] x;")
                     + b"".join(adds) + SIMPLE_FORMAT + _add(0, 9000, "simple") + _simple(0, msg_id=9000))
    started = time.monotonic()
    assert _read_bounded(path, 20).endswith("[('simple', 1)]")
    assert time.monotonic() - started < 10


def test_messages_too_short_for_their_type_are_corruption(tmp_path: Path) -> None:
    """A 'L' is level, timestamp and text; a 'O' its duration: shorter ones are damaged headers, and a file
    of millions of them must not become millions of kept messages."""
    raw = _simple_log(_simple(0), _message("L", b""), _message("O", b""), _message("S", b""), _simple(1))
    log, _ = _both(tmp_path, raw)
    assert log.messages == [] and log.dropouts_ms == [] and log.corrupt
    _assert_columns(log, {("simple", 0): _simple_columns([0, 1])})
    flood = tmp_path / "flood.ulg"
    flood.write_bytes(_simple_log(_simple(0)) + _message("L", b"") * 2_000_000 + _simple(1))
    started = time.monotonic()
    assert _read_bounded(flood, 20) == "True [('simple', 2)]"
    assert time.monotonic() - started < 10


def test_topics_come_in_pyulogs_order(tmp_path: Path) -> None:
    """By name, then instance: the analysis' choice between equally good accelerometer streams follows
    the order, and was pyulog's before this reader."""
    raw = (_header() + _flag_bits() + SIMPLE_FORMAT + _format("other:uint64_t timestamp;float x;")
           + _add(1, 1, "simple") + _add(0, 2, "simple") + _add(0, 3, "other")
           + _simple(0, 1) + _simple(0, 2) + _data(3, struct.pack("<Qf", 5, 1.0)))
    log, ref = _both(tmp_path, raw, wanted=("simple", "other"))
    order = [(t.name, t.multi_id) for t in log.topics]
    assert order == [("other", 0), ("simple", 0), ("simple", 1)]
    assert order == [(d.name, d.multi_id) for d in ref.data_list]


@pytest.mark.parametrize("content", [
    b"", b"ULog\x01\x12\x35\x01" + bytes(7), b"ULog\x01\x12\x36\x01" + bytes(100),
    b"not a log at all\n" * 10, b"\x00" * 4096,
], ids=["empty", "15-bytes", "bad-magic", "text", "zeros"])
def test_not_a_ulog_file_is_a_format_error(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "x.ulg"
    path.write_bytes(content)
    with pytest.raises(ULogException):
        _pyulog(path)
    with pytest.raises(LogFormatError, match="not a readable ULog file"):
        read_ulog_file(str(path), TOPICS)


def test_a_header_alone_is_an_empty_log(tmp_path: Path) -> None:
    log, ref = _both(tmp_path, _header(42))
    _assert_same(log, ref)
    assert log.start_us == 42 and log.topics == [] and not log.corrupt


# --- damaged real logs -------------------------------------------------------------------------------------

def _read_in_time(path: Path) -> ULogFile | None:
    started = time.monotonic()
    try:
        with _deadline(5):
            log: ULogFile | None = read_ulog_file(str(path), TOPICS)
    except LogFormatError as err:
        assert str(err) and "\n" not in str(err)
        log = None
    assert time.monotonic() - started < 5
    return log


@pytest.mark.realdata
@pytest.mark.parametrize("seed", range(10))
def test_damage_never_hangs_or_raises_anything_else(
    seed: int, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    source = realdata_path("ulog/sample_log_small.ulg")
    raw = source.read_bytes()
    whole = {(t.name, t.multi_id): t.data for t in read_ulog_file(str(source), TOPICS).topics}
    rng = random.Random(seed)

    flipped = bytearray(raw)
    for _ in range(rng.choice([1, 10, 100, 1000, 10_000])):
        flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
    flips = tmp_path / "flips.ulg"
    flips.write_bytes(bytes(flipped))
    _read_in_time(flips)

    # a cut copy: what it still holds is a start of what the whole file holds, and is no corruption
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(raw[: rng.randrange(16, len(raw))])
    log = _read_in_time(cut)
    assert log is not None and not log.corrupt
    for topic in log.topics:
        full = whole[(topic.name, topic.multi_id)]
        assert list(topic.data) == list(full)
        for field, column in topic.data.items():
            np.testing.assert_array_equal(column, full[field][: len(column)], strict=True)
    assert capfd.readouterr() == ("", "")

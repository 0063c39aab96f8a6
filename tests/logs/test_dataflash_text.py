"""The DataFlash text reader against pymavlink's DFReader_text, on text logs made from real binaries."""

from __future__ import annotations

import array
import dataclasses
import random
import time
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import DFReader

from app.errors import LogFormatError
from app.logs import read_log
from app.logs.dataflash import read_dataflash
from app.logs.dataflash_text import read_dataflash_text
from app.logs.tables import MessageSet
from tests.conftest import PARSER_BINARIES, PROPCUT_BINARIES, realdata_path

BINARIES = PARSER_BINARIES + [PROPCUT_BINARIES[0], PROPCUT_BINARIES[-1]]
COMPARED = ["IMU", "CTUN", "MODE", "XKF1", "GPS", "ATT", "RCOU", "VIBE", "PARM", "MSG", "ISBH", "ISBD"]
DELIM = ", "


def _text(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)  # round-trips exactly
    if isinstance(value, array.array):
        return "[" + " ".join(map(str, value)) + "]"
    return str(value)


@dataclass
class Converted:
    """A text log written from a binary, with what pymavlink reads from each."""

    bin_path: Path
    path: Path
    binary: dict[str, list[list[Any]]]  # COMPARED messages as pymavlink's binary reader gives them
    text: dict[str, list[list[Any]]]  # the same, as its text reader gives them
    formats: dict[str, tuple[str, list[str]]]  # format characters and columns per name
    counts: Counter[str]  # lines written per name
    text_counts: Counter[str]  # messages pymavlink's text reader returns per name
    dropped: set[int]  # line numbers pymavlink's text reader drops


def _pymavlink_drops(line: str, fields: int) -> bool:
    """Whether DFReader_text skips a line: its rstrip() turns a final ", " (an empty last string) into ","
    and it ignores lines without a delimiter (messages without fields), except for its FMT special case."""
    elements = line.rstrip().split(DELIM)
    if len(elements) == 5 and elements[-1] == ",":
        elements[-1:] = ["", ""]
    return len(elements) < max(2, fields + 1)


def _write_text(src: Path, dst: Path) -> Converted:
    reader = DFReader.DFReader_binary(str(src), zero_time_base=False)
    binary: dict[str, list[list[Any]]] = defaultdict(list)
    counts: Counter[str] = Counter()
    dropped: set[int] = set()
    formats: dict[str, tuple[str, list[str]]] = {}
    with open(dst, "w", encoding="utf-8") as out:
        line = 0
        while (m := reader.recv_msg()) is not None:
            values = [getattr(m, c) for c in m.fmt.columns]
            text = DELIM.join([m.get_type(), *map(_text, values)])
            assert "\n" not in text
            out.write(text + "\n")
            line += 1
            counts[m.get_type()] += 1
            formats[m.get_type()] = (m.fmt.format, list(m.fmt.columns))
            if _pymavlink_drops(text, len(m.fmt.format)):
                dropped.add(line)
            if m.get_type() in COMPARED:
                binary[m.get_type()].append(values)
    reader.close()
    theirs = DFReader.DFReader_text(str(dst), zero_time_base=False)
    text_values: dict[str, list[list[Any]]] = defaultdict(list)
    text_counts: Counter[str] = Counter()
    while (m := theirs.recv_msg()) is not None:
        text_counts[m.get_type()] += 1
        if m.get_type() in COMPARED:
            text_values[m.get_type()].append([getattr(m, c) for c in m.fmt.columns])
    theirs.close()
    return Converted(src, dst, binary, text_values, formats, counts, text_counts, dropped)


@pytest.fixture(scope="module", params=BINARIES)
def converted(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Converted:
    src = realdata_path(request.param)
    return _write_text(src, tmp_path_factory.mktemp("text") / (src.stem + ".log"))


@pytest.mark.realdata
def test_same_messages_as_pymavlink(converted: Converted) -> None:
    started = time.monotonic()
    ours = read_dataflash_text(str(converted.path))
    assert time.monotonic() - started < 5  # the largest is 10 MB; 50 MB take about 4 s
    # some old firmwares log an FMT with fewer column names than fields (EKF5 in erlebrain), never used
    assert all("of FMT definitions that cannot be used" in w for w in ours.warnings)
    assert {n: len(t) for n, t in ours.tables.items()} == dict(converted.counts)
    for name, table in ours.tables.items():
        kept = int(np.isin(table.order, list(converted.dropped), invert=True).sum())
        assert converted.text_counts[name] == kept, name


def _expected_column(char: str, values: list[Any]) -> np.ndarray[Any, Any]:
    if char == "a":
        return np.array([[int(v) for v in a] for a in values], np.int16).reshape(-1, 32)
    if char == "M":
        return np.array([int(v) for v in values], np.int64)
    if char in "nNZ":
        return np.array(values, dtype=object)
    if char in "fdgcCeEL":
        return np.array([float(v) for v in values], np.float64)
    return np.array([int(v) for v in values], np.uint64 if char == "Q" else np.int64)


@pytest.mark.realdata
def test_values_equal_pymavlink_text_and_binary(converted: Converted) -> None:
    ours = read_dataflash_text(str(converted.path))
    binary_tables = read_dataflash(converted.bin_path)
    for name in COMPARED:
        if name not in converted.binary:
            assert name not in ours.tables
            continue
        table = ours.tables[name]
        chars, columns = converted.formats[name]
        assert list(table.columns) == columns
        kept = np.isin(table.order, list(converted.dropped), invert=True)
        for i, (col, char) in enumerate(zip(columns, chars, strict=True)):
            got = table.columns[col]
            from_binary = _expected_column(char, [row[i] for row in converted.binary[name]])
            np.testing.assert_array_equal(got, from_binary, err_msg=f"{name}.{col} vs binary")
            assert got.dtype == from_binary.dtype, f"{name}.{col}"
            if char == "a":
                continue  # pymavlink's text reader returns the array's text
            from_text = [row[i] for row in converted.text[name]]
            if char in "nNZ" and i == len(columns) - 1:
                # pymavlink cuts a last string at an embedded ", "; we keep the whole string
                assert from_text == [str(s).split(DELIM)[0] for s in got[kept]], f"{name}.{col}"
                continue
            expected = _expected_column(char, from_text)
            np.testing.assert_array_equal(got[kept], expected, err_msg=f"{name}.{col}")
        reference = binary_tables.tables[name]
        assert table.units == reference.units and table.multipliers == reference.multipliers, name


def _same(a: Any, b: Any) -> bool:
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    return bool(a == b)


@pytest.mark.realdata
def test_flight_log_from_text_equals_the_one_from_the_binary(converted: Converted) -> None:
    from_text = read_log(converted.path)
    from_binary = read_log(converted.bin_path)
    assert from_text.format == "dataflash-text" and from_binary.format == "dataflash-bin"
    for f in dataclasses.fields(from_text):
        if f.name not in ("path", "format", "warnings"):
            assert _same(getattr(from_text, f.name), getattr(from_binary, f.name)), f.name


def _small_log(tmp_path: Path) -> Path:
    return _write_text(realdata_path("parser/backend_log_80k.bin"), tmp_path / "small.log").path


def _read_quietly(path: Path, capfd: pytest.CaptureFixture[str]) -> MessageSet | None:
    try:
        result: MessageSet | None = read_dataflash_text(str(path))
    except LogFormatError as err:
        assert str(err) and "\n" not in str(err)
        result = None
    assert capfd.readouterr() == ("", "")
    return result


@pytest.mark.realdata
def test_malformed_lines_are_counted_once_per_kind(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    path = _small_log(tmp_path)
    lines = path.read_text().split("\n")
    imu = next(ln for ln in lines if ln.startswith("IMU, "))
    fields = imu.split(DELIM)
    bad = [
        DELIM.join(fields[:-1]),  # a field short
        DELIM.join(fields[:-1]),
        DELIM.join([*fields, "1.0"]),  # a field too many
        DELIM.join([fields[0], "12x", *fields[2:]]),  # TimeUS is not a number
        DELIM.join([fields[0], fields[1], "0.5", *fields[3:]]),  # I is an integer
        DELIM.join(["NOPE", *fields[1:]]),
        "garbage without a delimiter",
        "",
    ]
    at = len(lines) // 2
    broken = tmp_path / "broken.log"
    broken.write_text("\n".join(lines[:at] + bad + lines[at:]))
    clean = read_dataflash_text(str(path))
    ours = _read_quietly(broken, capfd)
    assert ours is not None
    assert {n: len(t) for n, t in ours.tables.items()} == {n: len(t) for n, t in clean.tables.items()}
    assert sorted(ours.warnings) == sorted([
        "skipped 3 line(s) with the wrong number of fields ('IMU': 3)",
        "skipped 2 line(s) with values that do not parse ('IMU': 2)",
        "skipped 2 line(s) of message names no earlier FMT defines ('NOPE': 1, 'garbage without ': 1)",
    ])
    # the lines after the damage keep their own line numbers
    assert ours.tables["IMU"].order[-1] == clean.tables["IMU"].order[-1] + len(bad)


@pytest.mark.realdata
@pytest.mark.parametrize("seed", range(8))
def test_damaged_text_gives_messages_or_a_format_error(
    seed: int, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    rng = random.Random(seed)
    raw = _small_log(tmp_path).read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(raw[: rng.randrange(len(raw))])
    _read_quietly(cut, capfd)
    junk = bytearray(raw)
    for _ in range(rng.choice([1, 5, 50])):
        at = rng.randrange(len(junk))
        junk[at:at] = bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 300)))
    damaged = tmp_path / "junk.log"
    damaged.write_bytes(bytes(junk))
    result = _read_quietly(damaged, capfd)
    assert result is None or "FMT" in result.tables


@pytest.mark.parametrize(
    "content",
    [b"", b"\n\n", b"IMU, 1, 2, 3\n", bytes(random.Random(3).getrandbits(8) for _ in range(50_000)),
     b"FMT, 200, 10, BAD, Xy, A,B\nBAD, 1, 2\n", b"FMT, 200, 10, BAD, BB, A\n"],
)
def test_not_text_logs_are_format_errors(
    content: bytes, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "x.log"
    path.write_bytes(content)
    assert _read_quietly(path, capfd) is None


def test_formats_units_redefinition_and_comma_delimiter(tmp_path: Path) -> None:
    path = tmp_path / "tiny.log"
    path.write_bytes(
        b"FMT,128,89,FMT,BBnNZ,Type,Length,Name,Format,Columns\n"
        b"FMT,10,20,ABC,QcMZ,TimeUS,Alt,Mode,Text\n"
        b"FMT,11,7,UNIT,QbZ,TimeUS,Id,Label\n"
        b"FMT,12,7,MULT,Qbd,TimeUS,Id,Mult\n"
        b"FMT,13,7,FMTU,QBNN,TimeUS,FmtType,UnitIds,MultIds\n"
        b"UNIT,0,115,s\nUNIT,0,109,m\nMULT,0,70,1e-06\nMULT,0,66,0.01\n"
        b"FMTU,0,10,sm--,FB\n"
        b"FMT,14,7,TXT,QZ,TimeUS,Text\n"
        b"ABC,100,12.5,5,x\r\n"
        b"ABC,200,-1.25,6,y\n"
        b"TXT,1,hello, world\n"
        b"TXT,2,caf\xe9\n"
        b"FMT,10,20,ABC,Qf,TimeUS,Alt\n"
        b"ABC,300,7.5\n"
    )
    ms = read_dataflash_text(str(path))
    abc = ms.tables["ABC"]
    assert list(abc.columns) == ["TimeUS", "Alt"]  # the columns both definitions share
    assert abc.columns["TimeUS"].tolist() == [100, 200, 300]
    assert abc.columns["Alt"].tolist() == [12.5, -1.25, 7.5]
    assert abc.order.tolist() == [12, 13, 17]
    assert abc.units == {"TimeUS": "s", "Alt": "m"} and abc.multipliers == {"TimeUS": 1e-06, "Alt": 0.01}
    assert ms.tables["TXT"].columns["Text"].tolist() == ["hello, world", "café"]
    assert ms.warnings == ["1 line(s) are not UTF-8 and were read as Latin-1"]


def test_mode_names_and_arrays(tmp_path: Path) -> None:
    path = tmp_path / "arrays.log"
    row = list(range(-16, 16))
    path.write_text(
        "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n"
        "FMT, 20, 20, MODE, QMB, TimeUS,Mode,Rsn\n"
        "FMT, 21, 99, ISBD, QHa, TimeUS,N,x\n"
        "MODE, 1, Loiter, 2\n"
        f"ISBD, 2, 0, [{' '.join(map(str, row))}]\n"
        f"ISBD, 3, 1, {','.join(map(str, row))}\n"
        "ISBD, 4, 2, [1 2 3]\n"
    )
    ms = read_dataflash_text(str(path))
    assert ms.tables["MODE"].columns["Mode"].tolist() == ["Loiter"]  # not a number: kept as text
    x = ms.tables["ISBD"].columns["x"]
    assert x.dtype == np.int16 and x.tolist() == [row, row]
    assert ms.warnings == ["skipped 1 line(s) with values that do not parse ('ISBD': 1)"]


def _log_with(*lines: str) -> str:
    """A text log of 100 IMU samples at 400 Hz plus ``lines`` (FMT lines and their messages)."""
    imu = "".join(f"IMU, {1000 + i * 2500}, 0.1, 0.2, -9.8\n" for i in range(100))
    return (
        "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n"
        "FMT, 1, 20, IMU, Qfff, TimeUS,AccX,AccY,AccZ\n" + imu + "".join(f"{ln}\n" for ln in lines)
    )


ISBH_FMT = "FMT, 4, 20, ISBH, QHBBHHQf, TimeUS,N,type,instance,mul,smp_cnt,SampleUS,smp_rate"
ISB_ROW = "[" + " ".join(["1"] * 32) + "]"
ISB_XYZ = ", ".join([ISB_ROW] * 3)


@pytest.mark.parametrize(
    "content",
    [
        # columns read as integers that an FMT declares as text, floats (NaN) or arrays
        "FMT, 1, 20, IMU, Nfff, TimeUS,AccX,AccY,AccZ\n" + "IMU, abc, 0.1, 0.2, -9.8\n" * 10,
        "FMT, 1, 20, IMU, ffff, TimeUS,AccX,AccY,AccZ\n" + "IMU, nan, 0.1, 0.2, -9.8\n" * 10,
        "FMT, 1, 20, IMU, QNfff, TimeUS,I,AccX,AccY,AccZ\n" + "IMU, 5, x, 0.1, 0.2, -9.8\n" * 10,
        "FMT, 1, 20, IMU, Qffff, TimeUS,I,AccX,AccY,AccZ\n" + "IMU, 5, nan, 0.1, 0.2, -9.8\n" * 10,
        "FMT, 1, 20, IMU, Qaff, TimeUS,AccX,AccY,AccZ\n" + f"IMU, 5, {ISB_ROW}, 0.2, -9.8\n" * 10,
        _log_with("FMT, 2, 20, MODE, Qf, TimeUS,Mode", "MODE, 1000, nan"),
        _log_with("FMT, 3, 20, ARM, QN, TimeUS,ArmState", "ARM, 1000, yes"),
        _log_with("FMT, 3, 20, EV, QN, TimeUS,Id", "EV, 1000, yes"),
        _log_with("FMT, 3, 20, GPS, QNNNf, TimeUS,GWk,GMS,I,Spd", "GPS, 1000, a, b, c, 1.0"),
        _log_with("FMT, 3, 20, GPS, QffBf, TimeUS,GWk,GMS,I,Spd", "GPS, 1000, nan, 1000, 0, 1.0"),
        _log_with("FMT, 3, 20, GPS, QqIBf, TimeUS,GWk,GMS,I,Spd", "GPS, 1000, 9000000000000, 1000, 0, 1.0"),
        _log_with("FMT, 3, 20, VIBE, QNffff, TimeUS,IMU,VibeX,VibeY,VibeZ,Clip", "VIBE, 1000, a, 1, 1, 1, 0"),
        _log_with("FMT, 3, 20, PARM, QNa, TimeUS,Name,Value", f"PARM, 1000, SYSID_THISMAV, {ISB_ROW}"),
        _log_with(ISBH_FMT, "FMT, 5, 20, ISBD, QNHaaa, TimeUS,N,seqno,x,y,z",
                  "ISBH, 1000, 1, 0, 0, 10, 32, 1000, 1000.0", f"ISBD, 1000, q, 0, {ISB_XYZ}"),
        _log_with(ISBH_FMT.replace("QHBBHHQf", "QfBBHHQf"), "FMT, 5, 20, ISBD, QHHaaa, TimeUS,N,seqno,x,y,z",
                  "ISBH, 1000, nan, 0, 0, 10, 32, 1000, 1000.0", f"ISBD, 1000, 1, 0, {ISB_XYZ}"),
        _log_with(ISBH_FMT, "FMT, 5, 20, ISBD, QHHhhh, TimeUS,N,seqno,x,y,z",
                  "ISBH, 1000, 1, 0, 0, 10, 32, 1000, 1000.0", "ISBD, 1000, 1, 0, 1, 2, 3"),
    ],
)
def test_columns_of_the_wrong_kind_are_not_used(content: str, tmp_path: Path) -> None:
    """Regression: these raised ValueError, TypeError or OverflowError (or warned) out of read_log."""
    path = tmp_path / "odd.log"
    path.write_text(content)
    log = read_log(path)  # filterwarnings=error: a cast warning fails too
    assert all(len(a) and np.all(np.isfinite(a.accel_mps2)) for a in log.accel)


def test_mode_names_of_text_logs_are_flight_modes(tmp_path: Path) -> None:
    """Regression: a MODE column of names (as Mission Planner writes 3.x text logs) raised ValueError."""
    path = tmp_path / "named.log"
    path.write_text(_log_with(
        "FMT, 2, 20, MODE, QMB, TimeUS,Mode,ThrCrs", "MODE, 1000, Stabilize, 0", "MODE, 50000, AltHold, 0",
        "MODE, 60000, AltHold, 0", "MODE, 100000, Loiter, 0", "MODE, 150000, Zoom, 0",
    ))
    log = read_log(path)
    assert [(m.start_s, m.end_s, m.number, m.name) for m in log.modes] == [
        (0.0, 0.049, 0, "STABILIZE"), (0.049, 0.099, 2, "ALT_HOLD"), (0.099, 0.149, 5, "LOITER"),
        (0.149, log.duration_s, -1, "ZOOM"),
    ]

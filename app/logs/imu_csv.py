"""IMU CSV -> FlightLog: a time column and three accelerometer columns, for autopilots propwatch cannot read.

Names match case-insensitively; other columns (gyro, ...) are ignored. Time: ``timestamp``, ``time``, ``t``,
``seconds``/``sec(s)``, optionally with a unit ``_s``/``_sec``, ``_ms``/``_msec``, ``_us``/``_usec``
(``time (s)`` reads as ``time_s``). Accelerometer: ``accelerometer_m_s2``, ``accelerometer``,
``acceleration``, ``accel``, ``acc`` or ``a`` and the axis, directly or after ``_``, ``.`` or ``[``:
``x/y/z``, ``0..2`` or ``1..3`` (``a``: ``x/y/z`` only), optionally with a unit (``_m_s2``, ``_g``, ...):
``accel_x``, ``AccX``, ``ax``, ``accelerometer_m_s2[0]`` and ``accelerometer_m_s2_1`` all match.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from itertools import repeat

import numpy as np

from app.errors import LogFormatError
from app.logs.files import read_bytes
from app.logs.model import AccelStream, FlightLog, FloatArray, Identity
from app.logs.plausibility import ACCEL_LIMIT_MPS2, STANDARD_GRAVITY, clean

MIN_ROWS = 100
DELIMITERS = ",;\t"
_TIME = re.compile(r"(timestamp|time|t|seconds|secs?)(?:_(s|secs?|seconds|ms|msec|us|usec))?")
_ACCEL = re.compile(r"(accelerometer_m_s2|accelerometer|acceleration|accel|acc|a)[_.\[]?([xyz0-3])\]?"
                    r"((?:_(?:m_s2|m_s_2|m/s\^?2|mps2|ms2|g))?)")
_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
_VALUES = re.compile(r"[\s\d.:eE+-]*")
_HALF_DAY_S = 43_200.0
_REFUSED = "not a flight log: "


@dataclass(frozen=True)
class ImuColumns:
    """Where the columns propwatch reads are in an IMU CSV; ``time_unit`` is None unless the name says."""

    delimiter: str
    names: tuple[str, ...]
    time: int
    accel: tuple[int, int, int]
    time_unit: str | None


def _norm(name: str) -> str:
    return re.sub(r"[\s()]+", "_", name.strip().strip("\"'").lower()).strip("_")


def delimiter_of(line: str) -> str | None:
    """The separator of a CSV line (the most frequent of comma, semicolon, tab), None if it has none."""
    count, best = max((line.count(d), -i) for i, d in enumerate(DELIMITERS))
    return DELIMITERS[-best] if count else None


def _fields(line: str, delimiter: str) -> list[str]:
    return next(csv.reader([line], delimiter=delimiter))


def _is_value(field: str) -> bool:
    return bool(_VALUES.fullmatch(field) and re.search(r"\d", field))


def csv_header(head: bytes) -> str | None:
    """The first line of ``head`` when the file starts like a CSV: printable UTF-8 lines with the same
    comma-, semicolon- or tab-separated fields, the second holding a number. None otherwise."""
    first, _, rest = head.partition(b"\n")
    second = rest.lstrip(b"\r\n").partition(b"\n")[0]
    try:
        line, data = first.rstrip(b"\r").decode("utf-8"), second.rstrip(b"\r").decode("utf-8")
    except UnicodeDecodeError:
        return None
    delimiter = delimiter_of(line)
    if delimiter is None or not (line + data).replace("\t", " ").isprintable():
        return None
    values = _fields(data, delimiter)
    if len(values) != len(_fields(line, delimiter)) or not any(_is_value(v) for v in values):
        return None
    return line


def _found(names: list[str]) -> str:
    shown = ", ".join(n.strip() or "(unnamed)" for n in names[:12])
    return shown + (f", ... ({len(names)} columns)" if len(names) > 12 else "")


def imu_columns(line: str) -> ImuColumns:
    """The columns of an IMU CSV header line; LogFormatError with what the header lacks otherwise."""
    delimiter = delimiter_of(line)
    if delimiter is None:
        raise LogFormatError(f"{_REFUSED}the first line has no comma-, semicolon- or tab-separated names")
    raw = _fields(line, delimiter)
    names = [_norm(n) for n in raw]
    if any(_is_value(n) for n in names) and all(_VALUES.fullmatch(n) for n in names):
        raise LogFormatError(f"{_REFUSED}a CSV without a header line (the first line holds values, not "
                             "column names)")
    groups: dict[tuple[str, str], dict[str, int]] = {}
    for i, name in enumerate(names):
        m = _ACCEL.fullmatch(name)
        if m and not (m[1] == "a" and m[2].isdigit()):
            groups.setdefault((m[1], m[3]), {}).setdefault(m[2], i)
    complete = [(axes[w[0]], axes[w[1]], axes[w[2]])
                for axes in groups.values() for w in ("xyz", "012", "123") if set(w) <= set(axes)]
    if not groups:
        raise LogFormatError(f"{_REFUSED}a CSV without accelerometer columns (found: {_found(raw)})")
    if not complete:
        like = _found([raw[i] for axes in groups.values() for i in axes.values()])
        raise LogFormatError(f"{_REFUSED}a CSV with fewer than three accelerometer axes (found: {like})")
    times = [(i, m) for i, m in ((i, _TIME.fullmatch(n)) for i, n in enumerate(names)) if m]
    if not times:
        raise LogFormatError(f"{_REFUSED}a CSV without a time column (found: {_found(raw)})")
    i, m = times[0]
    unit = m[2] or ("s" if m[1].startswith("sec") else "")  # s..., ms..., us...
    return ImuColumns(delimiter, tuple(raw), i, complete[0], {"s": "s", "m": "ms", "u": "us"}.get(unit[:1]))


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return float("nan")


def _floats(texts: list[str]) -> FloatArray:
    """Numbers of one column, vectorised; unparsable cells become NaN (per cell, only when there are any)."""
    try:
        return np.array(texts, dtype=np.float64)
    except ValueError:
        return np.array([_float(t) for t in texts], dtype=np.float64)


def _clock_s(texts: list[str]) -> FloatArray:
    """``HH:MM:SS.ffffff`` -> seconds, unwrapped where the clock passes midnight."""
    if set(map(str.count, texts, repeat(":"))) == {2}:
        hms = _floats(":".join(texts).split(":")).reshape(-1, 3)
    else:
        hms = np.array([(_floats(t.split(":")) if t.count(":") == 2 else np.full(3, np.nan)) for t in texts])
    seconds: FloatArray = hms @ np.array([3600.0, 60.0, 1.0])
    ok = np.flatnonzero(np.isfinite(seconds))
    wraps = np.cumsum(np.diff(seconds[ok]) < -_HALF_DAY_S)
    seconds[ok[1:]] += 86_400.0 * wraps
    return seconds


def _time_s(texts: list[str], unit: str | None) -> FloatArray:
    """Seconds from a time column: clock times if the cells hold ``:``, else numbers in ``unit``.

    Without a unit in the column's name it is told from the median step between rows: below 0.5 seconds
    (above 2 Hz), 0.5 to 50 milliseconds (20 Hz to 2 kHz), else microseconds.
    """
    if any(":" in t for t in texts[:50]):
        return _clock_s(texts)
    values = _floats(texts)
    if unit is None:
        steps = np.diff(values[np.isfinite(values)])
        step = float(np.median(steps)) if steps.size else 0.0
        unit = "s" if step < 0.5 else "ms" if step < 50 else "us"
    return values * _UNITS[unit]


def _read_text(path: str) -> str:
    data = read_bytes(path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise LogFormatError(f"a CSV that is not UTF-8 text (invalid byte at offset {err.start})") from None
    return text


def read_imu_csv(path: str) -> FlightLog:
    """A FlightLog with one accelerometer stream (source ``CSV``) from an IMU CSV.

    Times are seconds from the time column (see ``_time_s``: ``HH:MM:SS.ffffff`` clock times crossing
    midnight, or numbers whose unit is the name's ``_s``/``_ms``/``_us``, else told from their steps).
    Accelerations are m/s^2; when the median magnitude of the vector is between 0.5 and 2 they are taken
    as g and converted (with a warning). Rows with missing, unparsable or non-finite values, accelerations
    beyond 32 g, and rows whose time does not increase are dropped, each with a warning. Raises
    LogFormatError when the header lacks columns, the file is not UTF-8 text, or under ``MIN_ROWS`` rows
    remain.
    """
    lines = _read_text(path).splitlines()
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        raise LogFormatError("empty file")
    cols = imu_columns(lines[first])
    wanted = (cols.time, *cols.accel)
    need = max(wanted) + 1
    body = [line for line in lines[first + 1 :] if line.strip()]
    if any('"' in line for line in body[:50]):
        rows = list(csv.reader(body, delimiter=cols.delimiter))
    else:
        rows = [line.split(cols.delimiter, need) for line in body]
    full = [r for r in rows if len(r) >= need]
    if len(full) < MIN_ROWS:
        raise LogFormatError(f"an IMU CSV with only {len(full)} rows (at least {MIN_ROWS} needed)")
    t = _time_s([r[cols.time] for r in full], cols.time_unit)
    accel = np.stack([_floats([r[i] for r in full]) for i in cols.accel], axis=1)
    ok = np.isfinite(t) & np.isfinite(accel).all(axis=1)
    warnings: list[str] = []
    dropped = len(rows) - int(ok.sum())
    if dropped:
        warnings.append(f"CSV: dropped {dropped} rows with missing, unparsable or non-finite values")
    t, accel = t[ok], accel[ok]
    magnitude = float(np.median(np.linalg.norm(accel, axis=1))) if accel.size else 0.0
    if 0.5 <= magnitude <= 2.0:
        accel *= STANDARD_GRAVITY
        warnings.append(f"CSV: accelerations read as g (median magnitude {magnitude:.2f}), "
                        "converted to m/s^2")
    t_us = np.round(t * 1e6).astype(np.int64)
    keep = clean("CSV accel", t_us, accel, warnings, limit=ACCEL_LIMIT_MPS2)
    t_us, accel = t_us[keep], accel[keep]
    if t_us.size < MIN_ROWS:
        raise LogFormatError(f"an IMU CSV with only {t_us.size} usable rows (at least {MIN_ROWS} needed)")
    t_s = (t_us - t_us[0]) / 1e6
    stream = AccelStream(source="CSV", instance=0, t_s=t_s, accel_mps2=accel.astype(np.float32))
    return FlightLog(path=path, format="imu-csv", start_us=int(t_us[0]), duration_s=float(t_s[-1]),
                     identity=Identity(autopilot="unknown"), accel=[stream], warnings=warnings)

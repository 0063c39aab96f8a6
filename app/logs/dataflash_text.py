"""ArduPilot DataFlash text logs (.log) -> MessageSet, value for value what pymavlink's DFReader_text gives.

One message a line, ``NAME, v1, v2, ...``; FMT lines give each name its format characters and columns.
Text values are already scaled, so numbers are taken as written: integers as int64 (``Q`` uint64), scaled
and float fields as float64, strings as str. Two deliberate differences from pymavlink: ``M`` (flight
mode) is int64 when every value is an integer (pymavlink leaves the text), and a last string field keeps
the rest of the line where pymavlink cuts it at an embedded delimiter. ``a`` arrays are 32 integers, in
brackets or not, separated by spaces or commas, and become (n, 32) int16. Units and multipliers come from
FMTU/UNIT/MULT as in the binary reader (the UNIT label and the MULT factor of each column).

Lines are grouped by name and each column converted in one pass; lines that do not fit their format are
skipped and counted, one warning per kind.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from app.errors import LogFormatError
from app.logs.dataflash_format import FORMAT_CHARS
from app.logs.tables import MessageSet, MessageTable

Column = npt.NDArray[np.generic]
Bad = npt.NDArray[np.bool_]
I64 = npt.NDArray[np.int64]

_INTS = {c: np.uint64 if c == "Q" else np.int64 for c in "bBhHiIqQ"}
_FLOATS = "fdgcCeEL"
_STRINGS = "nNZ"
_TRAILING_SPACE = " \t\r\x0b\x0c"  # what pymavlink's bytes.rstrip() removes


@dataclass(frozen=True)
class _Format:
    name: str
    format: str
    columns: tuple[str, ...]


_FMT = _Format("FMT", "BBnNZ", ("Type", "Length", "Name", "Format", "Columns"))


class _Skipped:
    """Lines skipped, by reason and message name; one warning per reason."""

    def __init__(self) -> None:
        self.counts: dict[str, Counter[str]] = {}

    def add(self, reason: str, name: str, count: int = 1) -> None:
        if count:
            self.counts.setdefault(reason, Counter())[name[:16]] += count

    def warnings(self) -> list[str]:
        out = []
        for reason, names in self.counts.items():
            top = ", ".join(f"{n!r}: {c}" for n, c in names.most_common(5))
            more = ", ..." if len(names) > 5 else ""
            out.append(f"skipped {sum(names.values())} line(s) {reason} ({top}{more})")
        return out


def _lines(raw: bytes) -> tuple[list[str], int]:
    """Lines as pymavlink sees them (split at newlines, trailing blanks removed), and how many were not
    UTF-8 and read as Latin-1 instead (as the binary reader does with such strings)."""
    try:
        texts = raw.decode("utf-8-sig").split("\n")
        latin = 0
    except UnicodeDecodeError:
        texts, latin = [], 0
        for chunk in raw.split(b"\n"):
            try:
                texts.append(chunk.decode("utf-8-sig"))
            except UnicodeDecodeError:
                texts.append(chunk.decode("latin-1"))
                latin += 1
    # rstrip eats the space of a final ", " before an empty last field; give it back
    return [ln + " " if ln.endswith(",") else ln for ln in (t.rstrip(_TRAILING_SPACE) for t in texts)], latin


Parser = type[int] | type[float]


def _parse_each(col: Sequence[str], parse: Parser, dtype: type[np.generic]) -> tuple[Column, Bad]:
    out = np.zeros(len(col), dtype)
    bad = np.zeros(len(col), np.bool_)
    for i, text in enumerate(col):
        try:
            out[i] = parse(text)
        except (ValueError, OverflowError):
            bad[i] = True
    return out, bad


def _numbers(col: Sequence[str], parse: Parser, dtype: type[np.generic]) -> tuple[Column, Bad]:
    try:
        return np.fromiter(map(parse, col), dtype, len(col)), np.zeros(len(col), np.bool_)
    except (ValueError, OverflowError):  # find the culprits only when there are some
        return _parse_each(col, parse, dtype)


def _arrays(col: Sequence[str]) -> tuple[Column, Bad]:
    """``a`` fields: 32 int16 each. All rows at once; row by row only when some do not parse."""
    rows = [text.replace("[", " ").replace("]", " ").replace(",", " ").split() for text in col]
    bad = np.fromiter((len(r) != 32 for r in rows), np.bool_, len(rows))
    values = np.zeros((len(rows), 32), np.int64)
    try:
        values[~bad] = np.array([r for r, b in zip(rows, bad.tolist(), strict=True) if not b], np.int64)
    except (ValueError, OverflowError):
        for i, row in enumerate(rows):
            try:
                values[i] = [int(v) for v in row] if not bad[i] else 0
            except (ValueError, OverflowError):
                bad[i] = True
    bad |= ((values < -32768) | (values > 32767)).any(axis=1)
    return np.where(bad[:, None], 0, values).astype(np.int16), bad


def _convert(char: str, col: Sequence[str]) -> tuple[Column, Bad]:
    if char in _INTS:
        return _numbers(col, int, _INTS[char])
    if char in _FLOATS:
        return _numbers(col, float, np.float64)
    if char in _STRINGS:
        return np.array([s.split("\0", 1)[0] for s in col], dtype=object), np.zeros(len(col), np.bool_)
    if char == "M":
        values, bad = _numbers(col, int, np.int64)
        return (values if not bad.any() else np.array(col, dtype=object)), np.zeros(len(col), np.bool_)
    return _arrays(col)


def _table(fmt: _Format, lines: list[str], order: I64, delim: str, skipped: _Skipped) -> MessageTable:
    """The lines of one name under one format, columns converted; lines that do not fit are skipped."""
    k = len(fmt.format)
    fields = np.fromiter((ln.count(delim) for ln in lines), np.int64, len(lines))
    fits = fields == k
    if k and fmt.format[-1] in _STRINGS:
        fits |= fields > k
    skipped.add("with the wrong number of fields", fmt.name, int((~fits).sum()))
    rows = [ln.split(delim, k)[1:] for ln, ok in zip(lines, fits.tolist(), strict=True) if ok]
    cells = list(zip(*rows, strict=True)) if rows else [() for _ in range(k)]
    bad = np.zeros(len(rows), np.bool_)
    columns: dict[str, Column] = {}
    for name, char, col in zip(fmt.columns, fmt.format, cells, strict=True):
        columns[name], col_bad = _convert(char, col)
        bad |= col_bad
    skipped.add("with values that do not parse", fmt.name, int(bad.sum()))
    keep = ~bad
    return MessageTable(fmt.name, {c: v[keep] for c, v in columns.items()}, order[fits][keep])


def _definitions(fmt: MessageTable, skipped: _Skipped) -> dict[str, list[tuple[int, _Format]]]:
    """Each name's formats with the line number where each takes effect (a name may be redefined)."""
    defs: dict[str, list[tuple[int, _Format]]] = {}
    cols_of = (fmt.columns[c] for c in ("Name", "Format", "Columns"))
    for line, name, chars, cols in zip(fmt.order.tolist(), *cols_of, strict=True):
        columns = tuple(cols.split(",")) if cols else ()
        if name == "FMT":
            continue  # FMT describes itself; readers know it in advance
        if (not name or any(c not in FORMAT_CHARS for c in chars) or len(columns) != len(chars)
                or len(set(columns)) != len(columns)):
            skipped.add("of FMT definitions that cannot be used", name)
            continue
        defs.setdefault(name, []).append((line, _Format(name, chars, columns)))
    return defs


def _numeric(table: MessageTable | None, column: str, kinds: str = "iu") -> bool:
    """Whether the table has this column as integers (or ``kinds``): an odd FMT can make it anything."""
    return table is not None and column in table.columns and table.columns[column].dtype.kind in kinds


def _by_id(table: MessageTable | None, column: str) -> dict[str, Any]:
    """UNIT or MULT as id character -> value."""
    if table is None or not _numeric(table, "Id"):
        return {}
    pairs = zip(table.columns["Id"].tolist(), table.columns[column].tolist(), strict=True)
    return {chr(i): v for i, v in pairs if 0 <= i < 0x110000}


def _units(tables: dict[str, MessageTable], defs: dict[str, list[tuple[int, _Format]]]) -> None:
    """Units (UNIT labels) and multipliers (MULT) per column from FMTU, as the binary reader gives them."""
    fmt, fmtu, unit, mult = (tables.get(n) for n in ("FMT", "FMTU", "UNIT", "MULT"))
    if fmtu is None or fmt is None or not (_numeric(fmtu, "FmtType") and fmtu.has("UnitIds", "MultIds")):
        return
    name_of = {int(t): str(n) for t, n in zip(fmt.columns["Type"].tolist(), fmt.columns["Name"], strict=True)}
    labels = {k: str(v) for k, v in _by_id(unit, "Label").items()}
    mults = {k: float(v) for k, v in _by_id(mult, "Mult").items()} if _numeric(mult, "Mult", "iuf") else {}
    for t, unit_ids, mult_ids in zip(*(fmtu.columns[c].tolist() for c in ("FmtType", "UnitIds", "MultIds")),
                                     strict=True):
        name = name_of.get(int(t), "")
        table = tables.get(name)
        if table is None or name not in defs:
            continue
        for col, u, m in zip(defs[name][-1][1].columns, str(unit_ids), str(mult_ids), strict=False):
            if u in labels and col in table.columns:
                table.units[col] = labels[u]
            if m in mults and col in table.columns:
                table.multipliers[col] = mults[m]


def read_dataflash_text(path: str | Path) -> MessageSet:
    """All messages of a DataFlash text log. Raises LogFormatError when it has no usable FMT line."""
    raw = Path(path).read_bytes()
    # pymavlink's rule: ", " separates fields unless the log only has "FMT," without the space
    delim = ", " if b"FMT, " in raw else "," if b"FMT," in raw else None
    if delim is None:
        raise LogFormatError("no FMT lines: not a DataFlash text log")
    lines, latin = _lines(raw)
    del raw  # the lines hold the text now; a 50 MB log need not be held twice
    skipped = _Skipped()
    groups: dict[str, list[int]] = {}
    for i, line in enumerate(lines):
        if line:  # a line without a delimiter is a message without fields, or garbage of unknown name
            groups.setdefault(line.partition(delim)[0], []).append(i)

    def take(idx: list[int] | I64) -> list[str]:
        return [lines[i] for i in idx]

    fmt_idx = np.asarray(groups.pop("FMT", []), np.int64)
    tables = {"FMT": _table(_FMT, take(fmt_idx), fmt_idx + 1, delim, skipped)}
    defs = _definitions(tables["FMT"], skipped)
    if not defs:
        raise LogFormatError("no usable FMT lines: not a DataFlash text log")
    for name, found in groups.items():
        idx = np.asarray(found, np.int64)
        starts = np.array([line for line, _ in defs.get(name, [])], np.int64)
        which = np.searchsorted(starts, idx + 1, side="right") - 1  # the FMT in force at each line
        skipped.add("of message names no earlier FMT defines", name, int((which < 0).sum()))
        parts = [
            _table(fmt, take(idx[which == j]), idx[which == j] + 1, delim, skipped)
            for j, (_, fmt) in enumerate(defs.get(name, [])) if (which == j).any()
        ]
        table = MessageTable.concat(name, parts)
        if len(table):
            tables[name] = table
    _units(tables, defs)
    warnings = skipped.warnings()
    if latin:
        warnings.append(f"{latin} line(s) are not UTF-8 and were read as Latin-1")
    return MessageSet(tables, warnings)

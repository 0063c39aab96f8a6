"""ArduPilot DataFlash binary logs (.bin): a vectorized reader over a memory map.

Every message is ``A3 95 <type>`` and a payload whose length an earlier FMT message gave. We find all
candidate headers with numpy, give each the length of the format in force at its position, and follow
the length chain (``chain.walk_chain``), which drops false headers and resynchronises after corruption.
Tables are decoded lazily, one message name at a time, by gathering whole rows into a structured array.
"""

from __future__ import annotations

import mmap
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt

from app.errors import LogFormatError
from app.logs.chain import Chain, walk_chain
from app.logs.dataflash_format import (
    FMT_DTYPE,
    FMT_LENGTH,
    FMT_TYPE,
    MessageFormat,
    decode_column,
    fmt_of_fmt,
    parse_fmt,
)
from app.logs.tables import MessageSet, MessageTable

U8 = npt.NDArray[np.uint8]
I64 = npt.NDArray[np.int64]


def find_headers(data: U8) -> I64:
    """Offsets of every ``A3 95`` pair, comparing two bytes at a time at even and at odd offsets."""
    size = int(data.size)
    if size < 3:
        return np.zeros(0, np.int64)
    marker = np.uint16(0x95A3)
    even = np.flatnonzero(data[: (size - 1) // 2 * 2].view("<u2") == marker) * 2
    odd = np.flatnonzero(data[1 : 1 + (size - 2) // 2 * 2].view("<u2") == marker) * 2 + 1
    heads = np.concatenate([even, odd])
    heads.sort(kind="stable")
    heads = heads[heads + 3 <= size]
    return heads.astype(np.int64)


class DataFlashLog:
    """The message chain of one DataFlash binary; ``messages()`` gives the decoded tables."""

    def __init__(self, data: U8) -> None:
        self.data = data
        self.size = int(data.size)
        self.warnings: list[str] = []
        heads = find_headers(data)
        self.types = data[heads + 2].astype(np.int64) if heads.size else np.zeros(0, np.int64)
        self.heads = heads
        rejected: set[int] = set()
        for _ in range(4):
            formats, notes = self._formats(rejected)
            def_index, lengths = self._lengths(formats)
            chain = walk_chain(heads, lengths, self.size)
            # an FMT that is not on the chain sat inside another message; forget it and walk again
            off_chain = {f.position for f in formats if f.position >= 0} - set(
                heads[chain.accepted & (self.types == FMT_TYPE)].tolist()
            )
            if not off_chain:
                break
            rejected |= off_chain
        self.formats = formats
        self.warnings.extend(sorted(set(notes)))
        self.chain = chain
        keep = chain.accepted & (def_index >= 0)
        self.msg_pos = heads[keep]
        self.msg_def = def_index[keep]
        self._by_def: tuple[I64, I64] | None = None
        if not self.msg_pos.size:
            raise LogFormatError("no DataFlash messages found (no FMT definitions on a message chain)")
        self.warnings.extend(_chain_warnings(chain, data, int(heads.size - keep.sum())))

    def _formats(self, rejected: set[int]) -> tuple[list[MessageFormat], list[str]]:
        """Every plausible FMT in file order (the FMT of FMT first); unusable ones become notes."""
        pos = self.heads[(self.types == FMT_TYPE) & (self.heads + FMT_LENGTH <= self.size)]
        pos = pos[~np.isin(pos, np.fromiter(rejected, np.int64, len(rejected)))]
        formats = [fmt_of_fmt()]
        notes: list[str] = []
        if pos.size:
            rows = _gather(self.data, pos, FMT_DTYPE)
            for p, rec in zip(pos.tolist(), rows, strict=True):
                fmt, why = parse_fmt(rec, p)
                if fmt is not None and fmt.type_id != FMT_TYPE:
                    formats.append(fmt)
                elif why:
                    notes.append(why + "; its messages were skipped")
        return formats, notes

    def _lengths(self, formats: list[MessageFormat]) -> tuple[I64, I64]:
        """For each header: the index into ``formats`` of the definition in force there, and its length."""
        by_type: dict[int, list[int]] = {}
        for i, f in enumerate(formats):
            by_type.setdefault(f.type_id, []).append(i)
        single = np.full(256, -1, np.int64)
        first_pos = np.zeros(256, np.int64)
        for t, idx in by_type.items():
            if len(idx) == 1:
                single[t] = idx[0]
                first_pos[t] = formats[idx[0]].position
        candidate = single[self.types]
        def_index = np.where(self.heads > first_pos[self.types], candidate, -1)
        for t, idx in by_type.items():
            if len(idx) > 1:  # redefined mid-log: each message takes the last definition before it
                sel = np.flatnonzero(self.types == t)
                fpos = np.array([formats[i].position for i in idx], np.int64)
                k = np.searchsorted(fpos, self.heads[sel], side="right") - 1
                def_index[sel[k >= 0]] = np.asarray(idx, np.int64)[k[k >= 0]]
        lengths = np.array([f.length for f in formats] + [0], np.int64)  # index -1: no format
        return def_index, lengths[def_index]

    def messages(self) -> MessageSet:
        return MessageSet(_LazyTables(self), list(self.warnings))

    def _positions(self, def_index: int) -> I64:
        """Positions of the messages of one format definition, grouped once for all of them."""
        if self._by_def is None:
            order = np.argsort(self.msg_def.astype(np.uint16), kind="stable")  # radix sort
            bounds = np.searchsorted(self.msg_def[order], np.arange(len(self.formats) + 1))
            self._by_def = (self.msg_pos[order], bounds)
        pos, bounds = self._by_def
        return pos[bounds[def_index] : bounds[def_index + 1]]

    def decode(self, name: str, units: dict[int, tuple[str, str]], labels: dict[str, str],
               mults: dict[str, float]) -> MessageTable:
        parts = []
        for i, fmt in enumerate(self.formats):
            if fmt.name != name:
                continue
            pos = self._positions(i)
            table = MessageTable(name, _LazyColumns(self.data, fmt, pos), pos)
            unit_ids, mult_ids = units.get(fmt.type_id, ("", ""))
            for col, u, m in zip(fmt.columns, unit_ids, mult_ids, strict=False):
                if u in labels:
                    table.units[col] = labels[u]
                if m in mults:
                    table.multipliers[col] = mults[m]
            parts.append(table)
        return MessageTable.concat(name, parts)

    def names(self) -> list[str]:
        used = set(np.flatnonzero(np.bincount(self.msg_def, minlength=len(self.formats))).tolist())
        return sorted({f.name for i, f in enumerate(self.formats) if i in used})


class _LazyTables(Mapping[str, MessageTable]):
    """Decodes a message name on first access; the analysis touches only a few of them."""

    def __init__(self, log: DataFlashLog) -> None:
        self._log = log
        self._names = log.names()
        self._cache: dict[str, MessageTable] = {}
        self._units: tuple[dict[int, tuple[str, str]], dict[str, str], dict[str, float]] | None = None

    def __getitem__(self, name: str) -> MessageTable:
        if name not in self._names:
            raise KeyError(name)
        if name not in self._cache:
            self._cache[name] = self._log.decode(name, *self._unit_tables())
        return self._cache[name]

    def _unit_tables(self) -> tuple[dict[int, tuple[str, str]], dict[str, str], dict[str, float]]:
        """FMTU (type -> one unit and one multiplier id per column), UNIT and MULT; empty before 3.6."""
        if self._units is None:
            units: dict[int, tuple[str, str]] = {}
            labels: dict[str, str] = {}
            mults: dict[str, float] = {}
            if "FMTU" in self._names:
                fmtu = self._log.decode("FMTU", {}, {}, {})
                for t, u, m in zip(*(fmtu.columns[c].tolist() for c in ("FmtType", "UnitIds", "MultIds")),
                                   strict=True):
                    units[int(t)] = (str(u), str(m))
            if "UNIT" in self._names:
                unit = self._log.decode("UNIT", {}, {}, {})
                labels = {chr(int(i)): str(v) for i, v in zip(unit.columns["Id"].tolist(),
                                                             unit.columns["Label"].tolist(), strict=True)}
            if "MULT" in self._names:
                mult = self._log.decode("MULT", {}, {}, {})
                mults = {chr(int(i)): float(v) for i, v in zip(mult.columns["Id"].tolist(),
                                                              mult.columns["Mult"].tolist(), strict=True)}
            self._units = (units, labels, mults)
        return self._units

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


class _LazyColumns(Mapping[str, npt.NDArray[np.generic]]):
    """Columns of one format. The rows are gathered from the file once, when a column is first read;
    columns are decoded from them on each access (a strided copy), so nothing is held twice."""

    def __init__(self, data: U8, fmt: MessageFormat, pos: I64) -> None:
        self._data, self._fmt, self._pos = data, fmt, pos
        self._rows: npt.NDArray[np.void] | None = None

    def __getitem__(self, column: str) -> npt.NDArray[np.generic]:
        if column not in self._fmt.columns:
            raise KeyError(column)
        if self._rows is None:
            self._rows = _gather(self._data, self._pos, self._fmt.dtype)
        return decode_column(self._rows[column], self._fmt.char(column))

    def __iter__(self) -> Iterator[str]:
        return iter(self._fmt.columns)

    def __len__(self) -> int:
        return len(self._fmt.columns)

    def __contains__(self, column: object) -> bool:
        return column in self._fmt.columns


def _gather(data: U8, pos: I64, dtype: np.dtype[np.void]) -> npt.NDArray[np.void]:
    """The records of ``dtype`` starting at each of ``pos``, copied into one array.

    The file is viewed as overlapping records, one starting at every byte, so numpy copies each
    record whole with a single fancy index.
    """
    count = int(data.size) - dtype.itemsize + 1
    if not pos.size or count <= 0:
        return np.zeros(0, dtype)
    # copied as opaque bytes: numpy copies a void item with one memcpy, a structured one field by field
    records = np.ndarray(shape=(count,), dtype=np.dtype((np.void, dtype.itemsize)), buffer=data,
                         offset=0, strides=(1,))
    return records[pos].view(dtype)


def _chain_warnings(chain: Chain, data: U8, false_headers: int) -> list[str]:
    gaps = chain.gaps
    if not gaps:
        return []
    notes = []
    tail = gaps[-1] if gaps[-1][1] == data.size else None
    body = gaps[:-1] if tail else gaps
    zero_bytes = 0
    for start, end in gaps:
        if not data[start:end].any():
            zero_bytes += end - start
    if body:
        total = sum(e - s for s, e in body)
        notes.append(
            f"skipped {total} corrupt bytes in {len(body)} region(s), first at offset {body[0][0]}"
        )
    if tail:
        s, e = tail
        what = "zero bytes" if not data[s:e].any() else "bytes that are not a complete message"
        notes.append(f"ignored {e - s} trailing {what} at offset {s}")
    if zero_bytes >= 512 and not (tail and zero_bytes == tail[1] - tail[0]):
        notes.append(f"{zero_bytes} of the skipped bytes are blocks of zeros")
    mb = max(data.size / 1e6, 1.0)
    if false_headers / mb > 1000:
        notes.append(f"ignored {false_headers} false message headers ({false_headers / mb:.0f} per MB)")
    return notes


def read_dataflash(path: str | Path) -> MessageSet:
    """All messages of a DataFlash binary log. Raises LogFormatError when no message chain is found."""
    with open(path, "rb") as fh:
        size = fh.seek(0, 2)
        if size == 0:
            raise LogFormatError("empty file")
        mapped = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    data = np.frombuffer(mapped, dtype=np.uint8)
    return DataFlashLog(data).messages()

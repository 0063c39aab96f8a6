"""ArduPilot DataFlash binary logs (.bin): a vectorized reader over a memory map.

Every message is ``A3 95 <type>`` and a payload whose length an earlier FMT message gave. We find all
candidate headers with numpy, give each the length of the format in force at its position, and follow
the length chain (``chain.walk_chain``), which drops false headers and resynchronises after corruption.
Tables are decoded lazily, one message name at a time, by gathering whole rows into a structured array.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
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
    decoded_dtype,
    fmt_of_fmt,
    parse_fmt,
)
from app.logs.mapped import BLOCK_BYTES, BLOCK_RECORDS, MappedFile
from app.logs.tables import LazyColumns, MessageSet, MessageTable

U8 = npt.NDArray[np.uint8]
I64 = npt.NDArray[np.int64]
NOT_NUMBER_CHARS = "nNZa"  # text, and ``a`` arrays of 32 values, which fill no one matrix column
# message names are identifiers: a byte that cannot start one marks a false FMT header
_NAME_START = np.zeros(256, np.bool_)
_NAME_START[[ord(c) for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_"]] = True


def find_headers(mapped: MappedFile) -> tuple[I64, U8]:
    """Offset and type byte of every ``A3 95`` pair, two bytes compared at a time, chunk by chunk.

    Offsets are int32 when the file is below 2 GiB: half the memory for every per-message array.
    """
    marker = np.uint16(0x95A3)
    offset_type = np.int32 if mapped.size < 2**31 - 2**16 else np.int64
    heads: list[I64] = []
    types: list[U8] = []
    for start, chunk in mapped.chunks(overlap=2):
        found = []
        for parity in (0, 1):
            pairs = chunk[parity : parity + (chunk.size - parity) // 2 * 2]
            found.append(np.flatnonzero(pairs.view("<u2") == marker) * 2 + parity)
        local = np.concatenate(found)
        local.sort(kind="stable")
        # a header needs its type byte; headers in the overlap belong to the next chunk
        local = local[(local + 2 < chunk.size) & (local < BLOCK_BYTES)]
        heads.append((local + start).astype(offset_type))
        types.append(chunk[local + 2])
    if not heads:
        return np.zeros(0, offset_type), np.zeros(0, np.uint8)
    return np.concatenate(heads), np.concatenate(types)


class DataFlashLog:
    """The message chain of one DataFlash binary; ``messages()`` gives the decoded tables."""

    def __init__(self, mapped: MappedFile) -> None:
        self.mapped = mapped
        self.size = mapped.size
        self.warnings: list[str] = []
        heads, types = find_headers(mapped)
        rejected: set[int] = set()
        for _ in range(4):
            formats, notes = self._formats(heads, types, rejected)
            def_index, lengths = _lengths(heads, types, formats)
            chain = walk_chain(heads, lengths, self.size, padded=self._zero_filled)
            del lengths
            # an FMT that is not on the chain sat inside another message; forget it and walk again
            off_chain = {f.position for f in formats if f.position >= 0} - set(
                heads[chain.accepted & (types == FMT_TYPE)].tolist()
            )
            if not off_chain:
                break
            rejected |= off_chain
        self.formats = formats
        self.warnings.extend(sorted(set(notes)))
        keep = chain.accepted & (def_index >= 0)
        msg_def = def_index[keep].astype(np.uint16 if len(formats) < 2**16 else np.int32)
        if not msg_def.size:
            raise LogFormatError("no DataFlash messages found (no FMT definitions on a message chain)")
        if not msg_def.any():  # definition 0 is the FMT of FMT
            raise LogFormatError("no DataFlash data messages found (the log holds only FMT definitions)")
        self.warnings.extend(_chain_warnings(chain, mapped.data, int(heads.size - msg_def.size)))
        # group message positions by format definition once; every table is then one slice
        order = np.argsort(msg_def, kind="stable")  # a radix sort when keys are 16-bit
        self._positions = heads[keep][order]
        self._bounds = np.searchsorted(msg_def[order], np.arange(len(formats) + 1))

    def _formats(
        self, heads: I64, types: U8, rejected: set[int]
    ) -> tuple[list[MessageFormat], list[str]]:
        """Every plausible FMT in file order (the FMT of FMT first); unusable ones become notes."""
        pos = heads[(types == FMT_TYPE) & (heads + FMT_LENGTH <= self.size)]
        pos = pos[~np.isin(pos, np.fromiter(rejected, np.int64, len(rejected)))]
        pos = pos[_NAME_START[self.mapped.data[pos + 5]]]  # parse_fmt would reject the others one by one
        formats = [fmt_of_fmt()]
        notes: list[str] = []
        if pos.size:
            rows = self.mapped.gather(pos, FMT_DTYPE)
            for p, rec in zip(pos.tolist(), rows.tolist(), strict=True):
                fmt, why = parse_fmt(rec, p)
                if fmt is not None and fmt.type_id != FMT_TYPE:
                    formats.append(fmt)
                elif why:
                    notes.append(why + "; its messages were skipped")
        return formats, notes

    def _zero_filled(self, end: int) -> bool:
        """Whether a message ending at ``end`` may be a cut-short one that zero fill completed."""
        data = self.mapped.data
        return end < self.size and data[end] == 0 and data[end - 1] == 0

    def messages(self) -> MessageSet:
        return MessageSet(_LazyTables(self), list(self.warnings))

    def positions(self, def_index: int) -> I64:
        return self._positions[self._bounds[def_index] : self._bounds[def_index + 1]]

    def decode(self, name: str, units: dict[int, tuple[str, str]], labels: dict[str, str],
               mults: dict[str, float]) -> MessageTable:
        parts = []
        for i, fmt in enumerate(self.formats):
            if fmt.name != name:
                continue
            pos = self.positions(i)
            table = MessageTable(name, _FileColumns(self.mapped, fmt, pos), pos)
            unit_ids, mult_ids = units.get(fmt.type_id, ("", ""))
            for col, u, m in zip(fmt.columns, unit_ids, mult_ids, strict=False):
                if u in labels:
                    table.units[col] = labels[u]
                if m in mults:
                    table.multipliers[col] = mults[m]
            parts.append(table)
        return MessageTable.concat(name, parts)

    def names(self) -> list[str]:
        used = np.flatnonzero(np.diff(self._bounds)).tolist()
        return sorted({self.formats[i].name for i in used})


def _lengths(heads: I64, types: U8, formats: list[MessageFormat]) -> tuple[I64, I64]:
    """For each header: the index into ``formats`` of the definition in force there, and its length."""
    by_type: dict[int, list[int]] = {}
    for i, f in enumerate(formats):
        by_type.setdefault(f.type_id, []).append(i)
    single = np.full(256, -1, np.int32)
    first_pos = np.zeros(256, heads.dtype)
    for t, idx in by_type.items():
        if len(idx) == 1:
            single[t] = idx[0]
            first_pos[t] = formats[idx[0]].position
    def_index = np.where(heads > first_pos[types], single[types], -1)
    for t, idx in by_type.items():
        if len(idx) > 1:  # redefined mid-log: each message takes the last definition before it
            sel = np.flatnonzero(types == t)
            fpos = np.array([formats[i].position for i in idx], np.int64)
            k = np.searchsorted(fpos, heads[sel], side="right") - 1
            def_index[sel[k >= 0]] = np.asarray(idx, np.int32)[k[k >= 0]]
    lengths = np.array([f.length for f in formats] + [0], heads.dtype)  # index -1: no format
    return def_index, lengths[def_index]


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
            # corrupt definitions can drop these columns or make them text or floats; ids are characters
            if (fmtu := self._unit_table("FMTU", ["FmtType"], ["UnitIds", "MultIds"])) is not None:
                for t, u, m in zip(*(fmtu.columns[c].tolist() for c in ("FmtType", "UnitIds", "MultIds")),
                                   strict=True):
                    units[int(t)] = (str(u), str(m))
            if (unit := self._unit_table("UNIT", ["Id"], ["Label"])) is not None:
                labels = {chr(int(i)): str(v) for i, v in zip(unit.columns["Id"].tolist(),
                                                             unit.columns["Label"].tolist(), strict=True)
                          if 0 <= int(i) < 0x110000}
            mult = self._unit_table("MULT", ["Id"], ["Mult"])
            factor = mult.columns["Mult"] if mult is not None else None
            if mult is not None and factor is not None and factor.dtype.kind in "iuf" and factor.ndim == 1:
                mults = {chr(int(i)): float(v) for i, v in zip(mult.columns["Id"].tolist(),
                                                              mult.columns["Mult"].tolist(), strict=True)
                         if 0 <= int(i) < 0x110000}
            self._units = (units, labels, mults)
        return self._units

    def _unit_table(self, name: str, numbers: Sequence[str], others: Sequence[str]) -> MessageTable | None:
        """FMTU, UNIT or MULT if present with its columns, and integers where integers belong."""
        if name not in self._names:
            return None
        table = self._log.decode(name, {}, {}, {})
        ok = table.has(*numbers, *others) and all(table.ints(c) is not None for c in numbers)
        return table if ok else None

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


class _FileColumns(LazyColumns):
    """Columns of one format, decoded from the mapped file on each access and never held. Messages
    are copied in blocks, so decoding needs little memory beyond the columns it returns."""

    def __init__(self, mapped: MappedFile, fmt: MessageFormat, pos: I64) -> None:
        self._mapped, self._fmt, self._pos = mapped, fmt, pos
        self._dtype = fmt.dtype

    def __getitem__(self, column: str) -> npt.NDArray[np.generic]:
        if column not in self._fmt.columns:
            raise KeyError(column)
        return self.fetch([column])[0][0]

    def fetch(
        self, names: Sequence[str], matrix: Sequence[str] = (), dtype: type[np.floating] = np.float64
    ) -> tuple[list[npt.NDArray[np.generic]], npt.NDArray[np.floating]]:
        chars = [self._fmt.char(c) for c in names]
        out = []
        for ch in chars:
            kind, shape = decoded_dtype(ch)
            out.append(np.empty((self._pos.size, *shape), kind))
        values = np.empty((self._pos.size, len(matrix)), dtype)
        matrix_chars = [self._fmt.char(c) for c in matrix]
        for start in range(0, self._pos.size, BLOCK_RECORDS):
            rows = self._mapped.gather(self._pos[start : start + BLOCK_RECORDS], self._dtype)
            end = start + rows.size
            for column, ch, dest in zip(names, chars, out, strict=True):
                dest[start:end] = decode_column(rows[column], ch)
            for k, (column, ch) in enumerate(zip(matrix, matrix_chars, strict=True)):
                # one flipped bit turns a float ('f') of an FMT into text ('n'), a string ('Z') into an array
                values[start:end, k] = np.nan if ch in NOT_NUMBER_CHARS else decode_column(rows[column], ch)
        return out, values

    def take(self, index: I64) -> _FileColumns:
        return _FileColumns(self._mapped, self._fmt, self._pos[index])

    def __iter__(self) -> Iterator[str]:
        return iter(self._fmt.columns)

    def __len__(self) -> int:
        return len(self._fmt.columns)

    def __contains__(self, column: object) -> bool:
        return column in self._fmt.columns


def _chain_warnings(chain: Chain, data: U8, false_headers: int) -> list[str]:
    gaps = chain.gaps
    if not gaps:
        return []
    notes = []
    tail = gaps[-1] if gaps[-1][1] == data.size else None
    body = gaps[:-1] if tail else gaps
    if body:
        total = sum(e - s for s, e in body)
        notes.append(
            f"skipped {total} corrupt bytes in {len(body)} region(s), first at offset {body[0][0]}"
        )
    if tail:
        s, e = tail
        zeros = _zero_suffix(data, s, e)  # a log cut short is often zero-filled after the cut
        if zeros < e - s:
            what = "bytes that are not a complete message"
            notes.append(f"ignored {e - s - zeros} trailing {what} at offset {s}")
        if zeros:
            notes.append(f"ignored {zeros} trailing zero bytes at offset {e - zeros}")
    zero_bytes = sum(_zero_suffix(data, s, e) for s, e in body)
    if zero_bytes >= 512:
        notes.append(f"{zero_bytes} of the skipped bytes are blocks of zeros")
    mb = max(data.size / 1e6, 1.0)
    if false_headers / mb > 1000:
        notes.append(f"ignored {false_headers} false message headers ({false_headers / mb:.0f} per MB)")
    return notes


def _zero_suffix(data: U8, start: int, end: int, block: int = 1 << 20) -> int:
    """How many zero bytes ``data[start:end]`` ends with, scanned from the end a block at a time."""
    pos = end
    while pos > start:
        lo = max(start, pos - block)
        if data[lo:pos].any():
            return end - (lo + int(np.flatnonzero(data[lo:pos])[-1]) + 1)
        pos = lo
    return end - start


def read_dataflash(path: str | Path) -> MessageSet:
    """All messages of a DataFlash binary log. Raises LogFormatError when no message chain is found."""
    mapped = MappedFile.open(path)
    if not mapped.size:
        raise LogFormatError("empty file")
    return DataFlashLog(mapped).messages()

"""The messages of a PX4 ULog file (docs.px4.io, "ULog File Format"): topics as numpy columns, info,
parameters, log text and dropouts.

One Python step per message finds where each data message starts (ULog records carry no marker to scan
for); the payloads of each wanted topic are then gathered and decoded by numpy at once. Fields are named
and topics ordered as pyulog names and orders them (``accel[0]``, ``esc[1].rpm``); a data message whose
payload does not fit its topic is dropped, as pyulog drops it (one that keeps its trailing padding is
kept). A message of a type newer than this reader is skipped, as the format asks. A header no log could
hold (type 0, a body too short for its type, an unknown type longer than 10,000 bytes) is corruption:
reading resumes at the next data message that starts a run of plausible ones, or after the next sync
marker, whichever comes first. Hostile files cost time and memory in proportion to their size: topics,
their layouts and the kept text messages are bounded.
"""

from __future__ import annotations

import itertools
import mmap
import struct
from array import array
from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from app.errors import LogFormatError
from app.logs.mapped import BLOCK_BYTES, MappedFile

MAGIC = b"ULog\x01\x12\x35"
SYNC = b"\x2f\x73\x13\x20\x25\x0c\xbb\x12"
_TYPES: dict[str, tuple[struct.Struct, str]] = {  # ULog type -> its struct, numpy type (bool, char as pyulog)
    kind: (struct.Struct("<" + code), numpy_type) for kind, code, numpy_type in [
        ("int8_t", "b", "i1"), ("uint8_t", "B", "u1"), ("int16_t", "h", "<i2"), ("uint16_t", "H", "<u2"),
        ("int32_t", "i", "<i4"), ("uint32_t", "I", "<u4"), ("int64_t", "q", "<i8"), ("uint64_t", "Q", "<u8"),
        ("float", "f", "<f4"), ("double", "d", "<f8"), ("bool", "?", "i1"), ("char", "c", "i1"),
    ]
}
_KNOWN = frozenset(b"ABCDFILMOPQRS")
_DATA, _ADD, _FORMAT, _INFO, _PARAM, _LOG, _TAGGED, _DROPOUT, _FLAGS = (ord(c) for c in "DAFIPLCOB")
_NESTING = 8  # deeper nested types than any PX4 message: a format that names itself is corrupt
_HEADER = struct.Struct("<HBH")  # msg_size, msg_type and, for a data message, its msg_id
_MAX_PAYLOAD = 0xFFFF
_MAX_UNKNOWN = 10000  # pyulog's bound: a message of unknown type longer than this is corruption
_APPENDED = 1  # incompat_flags[0]: data appended after a crash, at the offsets the flag bits give
# the shortest body each message type can have: a shorter one is a damaged header
_MIN_BODY = {ord(kind): size for kind, size in
             [("A", 4), ("B", 40), ("C", 11), ("F", 1), ("I", 2), ("L", 9), ("M", 3), ("O", 2), ("P", 2),
              ("Q", 3), ("R", 2), ("S", 8)]}
_MAX_FIELDS = 4096  # flattened fields of one topic; PX4's widest have a few hundred
_MAX_LAYOUTS = 1024  # topic layouts built per file (each 'A' of a wanted topic after a format changed)
_MAX_KEPT = 100_000  # text messages and dropouts kept: a real log has hundreds
_CONFIRM = 3  # plausible messages in a row that make a place to resume after corruption
Formats = dict[str, list[tuple[str, int, str]]]


@dataclass
class Topic:
    name: str
    multi_id: int
    data: dict[str, npt.NDArray[Any]]


@dataclass
class ULogFile:
    start_us: int
    topics: list[Topic] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    initial_params: dict[str, Any] = field(default_factory=dict)
    changed_params: list[tuple[str, Any]] = field(default_factory=list)
    messages: list[tuple[int, str]] = field(default_factory=list)  # (timestamp us, text) of each 'L'
    dropouts_ms: list[int] = field(default_factory=list)
    corrupt: bool = False


@dataclass
class _Subscription:
    name: str
    multi_id: int
    dtype: np.dtype[Any]
    max_size: int  # with the trailing padding the logger may leave off
    # offsets of its data messages, 8 bytes each where a list would take 36; a msg_id added again is a
    # new subscription, as in pyulog
    at: array[int] = field(default_factory=lambda: array("q"))


Layout = tuple[np.dtype[Any], int]  # a topic's packed fields and its size with trailing padding


def _text(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("utf-8", "ignore")


def _size(name: str, formats: Formats, memo: dict[str, tuple[int, int]], depth: int = 0) -> tuple[int, int]:
    """Bytes and scalar fields of one message of ``name``, checked before the fields are listed: a
    damaged format can declare arrays of millions, or nest empty types to no end."""
    if name in memo:
        return memo[name]
    if depth > _NESTING:
        raise KeyError(name)
    size = count = 0
    for kind, length, _ in formats[name]:
        if kind in _TYPES:
            one = (_TYPES[kind][0].size, 1)
        else:
            one = _size(kind, formats, memo, depth + 1)
            if not one[0]:
                raise ValueError(f"{kind} has no fields")
        size += max(length, 1) * one[0]
        count += max(length, 1) * one[1]
        if size > _MAX_PAYLOAD or count > _MAX_FIELDS:
            raise ValueError(f"{name} is larger than any ULog message")
    memo[name] = size, count
    return size, count


def _flat_fields(name: str, formats: Formats, prefix: str = "") -> list[tuple[str, str]]:
    """(field name, ULog type) of every scalar in ``name``, nested types and arrays flattened."""
    out: list[tuple[str, str]] = []
    for kind, count, fname in formats[name]:
        names = [f"{prefix}{fname}[{i}]" for i in range(count)] if count else [prefix + fname]
        for n in names:
            if kind in _TYPES:
                out.append((n, kind))
            else:
                out.extend(_flat_fields(kind, formats, n + "."))
    return out


def _format(body: str) -> tuple[str, list[tuple[str, int, str]]]:
    name, _, spec = body.partition(":")
    fields = []
    for item in filter(None, spec.split(";")):
        kind, fname = item.split(" ", 1)
        count = 0
        if "[" in kind:
            kind, _, size = kind.partition("[")
            count = int(size.rstrip("]"))
            if not 0 <= count <= 0xFFFF:  # as pyulog
                raise ValueError(f"array size {count}")
        fields.append((kind, count, fname))
    return name, fields


def _layout(name: str, formats: Formats) -> Layout:
    size, _ = _size(name, formats, {})
    fields = _flat_fields(name, formats)
    while fields and fields[-1][0].startswith("_padding"):  # the logger may leave trailing padding off
        fields.pop()
    return np.dtype([(n, _TYPES[kind][1]) for n, kind in fields]), size


def _value(body: bytes) -> tuple[str, Any]:
    """Key and value of an info or parameter message."""
    key_len = body[0]
    kind, _, key = _text(body[1:1 + key_len]).partition(" ")
    raw = body[1 + key_len:]
    if kind.startswith("char["):
        return key, _text(raw)
    if kind not in _TYPES:
        return key, raw  # as pyulog: arrays and unknown types as their bytes (none is read here)
    return key, _TYPES[kind][0].unpack_from(raw)[0]


class _Walk:
    """One pass over the messages; data messages of wanted topics are only located here."""

    def __init__(self, mapped: MappedFile, buf: mmap.mmap, wanted: Collection[str], log: ULogFile) -> None:
        self.mapped, self.buf, self.wanted, self.log = mapped, buf, wanted, log
        self.formats: Formats = {}
        self.layouts: dict[str, Layout] = {}  # built once per topic name until a format changes
        self.built = 0
        self.subs: dict[int, _Subscription] = {}
        # msg_id -> its subscription's ``at.append`` and the payload sizes that fit it
        self.appenders: dict[int, tuple[Callable[[int], None], int, int]] = {}
        self.known_ids: set[int] = set()
        self.in_data = False  # past the definitions section: parameters from here on are changes

    def run(self, start: int, end: int) -> None:
        # the loop runs once per message (millions in a large log): its names are locals, a wanted
        # topic's offsets are appended through the bound method, the flag below is set once
        buf, header, appenders, known = self.buf, _HEADER.unpack_from, self.appenders, self.known_ids
        data, least = _DATA, _MIN_BODY
        pos = released = start
        release_at = start + BLOCK_BYTES
        in_data = self.in_data
        while pos + 5 <= end:
            size, kind, msg_id = header(buf, pos)
            nxt = pos + 3 + size
            if nxt > end:
                break  # cut off: the log ends inside this message
            if kind == data and size >= 2:
                entry = appenders.get(msg_id)
                if entry is not None:
                    add, low, high = entry
                    if low <= size <= high:
                        add(pos)
                    else:
                        self.log.corrupt = True  # pyulog's check: a payload of another size is not its
                elif msg_id not in known:
                    self.log.corrupt = True
                if not in_data:
                    self.in_data = in_data = True
            elif kind in _KNOWN and kind != data and size >= least[kind]:
                self._other(kind, buf[pos + 3:nxt])
                in_data = self.in_data
            elif kind not in _KNOWN and kind and 0 < size <= _MAX_UNKNOWN:
                pass  # a message type newer than this reader: skipped, as the format asks
            elif self._padding_from(pos, end):
                break
            else:
                self.log.corrupt = True
                nxt = self._resume(pos, end)
            pos = nxt
            if pos > release_at:  # pages read are given back: the footprint is the output
                self.mapped.release(released, pos)
                released, release_at = pos, pos + BLOCK_BYTES
        self.mapped.release(released, end)

    def _padding_from(self, pos: int, end: int) -> bool:
        """Whether only fill bytes (0x00 or 0xff, as left by pre-allocation) remain."""
        fill = self.buf[pos:pos + 1]
        if fill not in (b"\0", b"\xff"):
            return False
        step = 64  # a corrupt stretch is told from fill in its first bytes, without copying the rest
        while pos < end:
            if self.buf[pos:min(end, pos + step)].strip(fill):
                return False
            pos, step = pos + step, 1 << 20
        return True

    def _resume(self, pos: int, end: int) -> int:
        """Where to read on after a damaged header at ``pos``: the first later data message of a known
        topic that starts _CONFIRM plausible messages in a row (old logs have no sync markers; pyulog
        steps on a byte at a time), or the end of the next sync marker if that comes first; else ``end``.
        Candidates are found a mebibyte at a time by numpy, so garbage costs no Python step per byte."""
        sync = self.buf.find(SYNC, pos + 1, end)
        limit = end - 5 if sync < 0 else sync
        known = np.fromiter(self.known_ids, np.int64, len(self.known_ids))
        u8 = self.mapped.data
        start = pos + 1
        while known.size and start < limit:
            stop = min(limit, start + (1 << 20))
            at = np.flatnonzero(u8[start + 2:stop + 2] == _DATA) + start
            ids = u8[at + 3].astype(np.int64) | u8[at + 4].astype(np.int64) << 8
            for candidate in at[np.isin(ids, known)].tolist():
                if self._plausible(candidate, end):
                    return int(candidate)
            start = stop
        return sync + len(SYNC) if sync >= 0 else end

    def _plausible(self, pos: int, end: int) -> bool:
        for _ in range(_CONFIRM):
            if pos == end:
                return True
            if pos + 5 > end:
                return False
            size, kind, msg_id = _HEADER.unpack_from(self.buf, pos)
            if kind not in _KNOWN or size < _MIN_BODY.get(kind, 2) or pos + 3 + size > end:
                return False
            if kind == _DATA and msg_id not in self.known_ids:
                return False
            pos += 3 + size
        return True

    def _other(self, kind: int, body: bytes) -> None:
        log = self.log
        if kind in (_ADD, _LOG, _TAGGED):
            self.in_data = True
        try:
            if kind == _ADD:
                self._add(body)
            elif kind == _FORMAT:
                name, fields = _format(_text(body))
                if self.formats.get(name) != fields:
                    self.formats[name] = fields
                    self.layouts.clear()  # it may be nested in any topic
            elif kind == _INFO:
                key, value = _value(body)
                log.info[key] = value
            elif kind == _PARAM:
                key, value = _value(body)
                if self.in_data:
                    log.changed_params.append((key, value))
                else:
                    log.initial_params[key] = value
            elif kind == _LOG and len(log.messages) < _MAX_KEPT:
                log.messages.append((int.from_bytes(body[1:9], "little"), _text(body[9:])))
            elif kind == _DROPOUT and len(log.dropouts_ms) < _MAX_KEPT:
                log.dropouts_ms.append(int.from_bytes(body[:2], "little"))
        except (KeyError, ValueError, IndexError, struct.error, TypeError, MemoryError):
            log.corrupt = True  # a damaged definition: its topic is left out

    def _add(self, body: bytes) -> None:
        msg_id, name = int.from_bytes(body[1:3], "little"), _text(body[3:])
        self.known_ids.add(msg_id)
        self.subs.pop(msg_id, None)
        self.appenders.pop(msg_id, None)
        if name not in self.wanted:  # the others' formats are never looked at
            return
        layout = self.layouts.get(name)
        if layout is None:
            if self.built >= _MAX_LAYOUTS:
                raise ValueError("more topic layouts than any log defines")
            self.built += 1
            layout = self.layouts[name] = _layout(name, self.formats)
        dtype, size = layout
        sub = self.subs[msg_id] = _Subscription(name, body[0], dtype, size)
        self.appenders[msg_id] = sub.at.append, 2 + dtype.itemsize, 2 + size

    def topics(self) -> list[Topic]:
        """In pyulog's order, by name and instance: the analysis' choice of stream breaks ties by it."""
        out = []
        for sub in sorted(self.subs.values(), key=lambda s: (s.name, s.multi_id)):
            if not sub.at or not sub.dtype.itemsize:
                continue
            table = self.mapped.gather(np.frombuffer(sub.at, dtype=np.int64) + 5, sub.dtype)
            out.append(Topic(sub.name, sub.multi_id, {n: table[n] for n in sub.dtype.names or ()}))
        return out


def _appended(buf: mmap.mmap) -> list[int]:
    """Offsets of data appended after a crash. LogFormatError for a log that says it cannot be read
    without a feature this reader lacks (an unknown incompatible flag)."""
    size, kind = struct.unpack_from("<HB", buf, 16) if len(buf) >= 19 else (0, 0)
    if kind != _FLAGS or size < 40 or len(buf) < 19 + 40:
        return []
    incompat = buf[19 + 8:19 + 16]
    if incompat[0] & ~_APPENDED or any(incompat[1:]):
        raise LogFormatError("not a readable ULog file: it sets an incompatible flag this reader lacks")
    if not incompat[0] & _APPENDED:
        return []
    return [o for o in struct.unpack_from("<3Q", buf, 19 + 16) if o]


def read_ulog_file(path: str, wanted: Collection[str]) -> ULogFile:
    """The wanted topics and the rest of what the file says. LogFormatError when it is not ULog."""
    mapped = MappedFile.open(path)
    buf = mapped.mapping
    if buf is None or mapped.size < 16:
        raise LogFormatError("not a readable ULog file: shorter than its 16-byte header")
    if buf[:7] != MAGIC:
        raise LogFormatError("not a readable ULog file: no ULog header")
    log = ULogFile(start_us=int.from_bytes(buf[8:16], "little"))
    walk = _Walk(mapped, buf, frozenset(wanted), log)
    # data appended after a crash starts at offsets the first message (flag bits) gives: the part
    # before each may end inside a message, so each part is walked from its own start
    bounds = [16, *sorted(o for o in _appended(buf) if 16 < o < mapped.size), mapped.size]
    for start, end in itertools.pairwise(bounds):
        walk.run(start, end)
    log.topics = walk.topics()
    return log

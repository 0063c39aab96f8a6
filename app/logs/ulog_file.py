"""The messages of a PX4 ULog file (docs.px4.io, "ULog File Format"): topics as numpy columns, info,
parameters, log text and dropouts.

One Python step per message finds where each data message starts (ULog records carry no marker to scan
for); the payloads of each wanted topic are then gathered and decoded by numpy at once. Fields are named
as pyulog names them (``accel[0]``, ``esc[1].rpm``) and the checks on data messages are its checks. A
message of unknown type is corruption: reading resumes after the next sync marker.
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
_SIZE = np.dtype([("size", "<u2")])
_MAX_PAYLOAD = 0xFFFF
_MAX_UNKNOWN = 10000  # pyulog's bound: a message of unknown type longer than this is corruption
_APPENDED = 1  # incompat_flags[0]: data appended after a crash, at the offsets the flag bits give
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


def _text(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("utf-8", "ignore")


def _size(name: str, formats: Formats, depth: int = 0) -> int:
    """Bytes of one message of ``name``, checked before its fields are listed: a damaged format can
    declare arrays of millions."""
    if depth > _NESTING:
        raise KeyError(name)
    size = 0
    for kind, count, _ in formats[name]:
        size += max(count, 1) * (_TYPES[kind][0].size if kind in _TYPES else _size(kind, formats, depth + 1))
        if size > _MAX_PAYLOAD:
            raise ValueError(f"{name} is larger than any ULog message")
    return size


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


def _subscription(name: str, multi_id: int, formats: Formats) -> _Subscription:
    size = _size(name, formats)
    fields = _flat_fields(name, formats)
    while fields and fields[-1][0].startswith("_padding"):  # the logger may leave trailing padding off
        fields.pop()
    dtype = np.dtype([(n, _TYPES[kind][1]) for n, kind in fields])
    return _Subscription(name, multi_id, dtype, size)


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
        self.subs: dict[int, _Subscription] = {}
        self.appenders: dict[int, Callable[[int], None]] = {}  # msg_id -> its subscription's ``at.append``
        self.known_ids: set[int] = set()
        self.in_data = False  # past the definitions section: parameters from here on are changes

    def run(self, start: int, end: int) -> None:
        # the loop runs once per message (millions in a large log): its names are locals, a wanted
        # topic's offsets are appended through the bound method, the flag below is set once
        buf, header, appenders, known = self.buf, _HEADER.unpack_from, self.appenders, self.known_ids
        data = _DATA
        pos = released = start
        release_at = start + BLOCK_BYTES
        in_data = self.in_data
        while pos + 5 <= end:
            size, kind, msg_id = header(buf, pos)
            nxt = pos + 3 + size
            if nxt > end:
                break  # cut off: the log ends inside this message
            if kind == data and size >= 2:
                add = appenders.get(msg_id)
                if add is not None:
                    add(pos)
                elif msg_id not in known:
                    self.log.corrupt = True
                if not in_data:
                    self.in_data = in_data = True
            elif kind in _KNOWN and kind != data:
                self._other(kind, pos, buf[pos + 3:nxt])
                in_data = self.in_data
            elif kind and 0 < size <= _MAX_UNKNOWN and kind != data:
                pass  # a message type newer than this reader: skipped, as the format asks
            elif self._padding_from(pos, end):
                break
            else:
                self.log.corrupt = True
                found = buf.find(SYNC, pos + 1, end)
                if found < 0:
                    break
                nxt = found + len(SYNC)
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

    def _other(self, kind: int, pos: int, body: bytes) -> None:
        log = self.log
        if kind in (_ADD, _LOG, _TAGGED):
            self.in_data = True
        try:
            if kind == _ADD:
                msg_id, name = int.from_bytes(body[1:3], "little"), _text(body[3:])
                self.known_ids.add(msg_id)
                self.subs.pop(msg_id, None)
                self.appenders.pop(msg_id, None)
                if name in self.wanted:  # the others' formats are never looked at
                    sub = self.subs[msg_id] = _subscription(name, body[0], self.formats)
                    self.appenders[msg_id] = sub.at.append
            elif kind == _FORMAT:
                name, fields = _format(_text(body))
                self.formats[name] = fields
            elif kind == _INFO:
                key, value = _value(body)
                log.info[key] = value
            elif kind == _PARAM:
                key, value = _value(body)
                if self.in_data:
                    log.changed_params.append((key, value))
                else:
                    log.initial_params[key] = value
            elif kind == _LOG:
                log.messages.append((int.from_bytes(body[1:9], "little"), _text(body[9:])))
            elif kind == _DROPOUT:
                log.dropouts_ms.append(int.from_bytes(body[:2], "little"))
        except (KeyError, ValueError, IndexError, struct.error, TypeError):
            log.corrupt = True  # a damaged definition: its topic is left out

    def topics(self) -> list[Topic]:
        out = []
        for sub in self.subs.values():
            at = np.frombuffer(sub.at, dtype=np.int64) if sub.at else np.zeros(0, np.int64)
            sizes = self.mapped.gather(at, _SIZE)["size"].astype(np.int64) - 2
            itemsize = sub.dtype.itemsize
            fits = (sizes >= itemsize) & (sizes <= sub.max_size)
            if not fits.all():
                self.log.corrupt = True  # pyulog's check: a payload of another size is not this topic's
            starts = at[fits] + 5
            if not starts.size or not itemsize:
                continue
            table = self.mapped.gather(starts, sub.dtype)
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

"""MAVLink framing of a telemetry log (.tlog): find the records, check their CRC, decode payloads.

A tlog record is an 8-byte big-endian UTC timestamp (microseconds) followed by one MAVLink 1 or 2 frame.
Records are located with numpy, never byte by byte, so megabytes of garbage cost milliseconds. Message
layouts and CRC_EXTRA come from pymavlink's ardupilotmega dialect; pymavlink's parser is not used.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache

import numpy as np
import numpy.typing as npt
from pymavlink.dialects.v20 import ardupilotmega as dialect

from app.errors import LogFormatError

IntArray = npt.NDArray[np.int64]
Columns = dict[str, npt.NDArray[np.generic]]

_STX_V1, _STX_V2 = 0xFE, 0xFD
_IFLAG_SIGNED = 0x01
_SIGNATURE_LEN = 13
_TIMESTAMP_LEN = 8
# A plausible record timestamp lies between 1970 and 2112 (< 2**52 us): its top byte is zero and the next
# is below 0x10. That rules out almost every 0xFE/0xFD byte that does not start a record.
_MAX_SECOND_BYTE = 0x10
# A real tlog holds at most one record per 16 bytes and its frames never overlap; far more candidates, or
# more bytes to checksum than the file has, is crafted noise and would only cost time and memory.
_MAX_CANDIDATES_PER_BYTE = 1 / 16
_MAX_CRC_BYTES_PER_BYTE = 4
_GLITCH_US = 60_000_000  # a record time this far from its neighbours' median is a damaged timestamp

_KNOWN_IDS = np.array(sorted(dialect.mavlink_map), np.int64)
_CRC_EXTRA = np.array([dialect.mavlink_map[i].crc_extra for i in _KNOWN_IDS.tolist()], np.int64)
_NUMPY_CODES = {"Q": "u8", "q": "i8", "I": "u4", "i": "i4", "H": "u2", "h": "i2", "B": "u1", "b": "i1",
                "f": "f4", "d": "f8", "c": "S1"}


@dataclass(frozen=True)
class Frames:
    """The frames of a tlog that passed their CRC, in file order, plus what was skipped to find them."""

    data: npt.NDArray[np.uint8]
    record_us: IntArray
    msgid: IntArray
    sysid: IntArray
    compid: IntArray
    payload_at: IntArray
    payload_len: IntArray
    skipped_bytes: int
    bad_crc: int
    unknown_id: int

    def __len__(self) -> int:
        return int(self.msgid.size)


def _x25_step(crc: IntArray, byte: IntArray) -> IntArray:
    tmp = (byte ^ crc) & 0xFF
    tmp = (tmp ^ (tmp << 4)) & 0xFF
    return (crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)


def _x25(buf: npt.NDArray[np.uint8], start: IntArray, length: IntArray, extra: IntArray) -> IntArray:
    """MAVLink's X.25 CRC of ``buf[start:start+length]`` followed by ``extra``, for many frames at once."""
    order = np.argsort(-length, kind="stable")
    s, n = start[order], length[order]
    crc = np.full(s.size, 0xFFFF, np.int64)
    # Longest frames first, so the frames still running at byte i are a prefix of the arrays.
    running = np.searchsorted(-n, -np.arange(int(n[0]) if n.size else 0), side="left")
    for i, k in enumerate(running.tolist()):
        crc[:k] = _x25_step(crc[:k], buf[s[:k] + i].astype(np.int64))
    crc = _x25_step(crc, extra[order])
    out = np.empty_like(crc)
    out[order] = crc
    return out


def _steady(ts: IntArray) -> IntArray:
    """Record times with isolated damaged values (the CRC does not cover them) replaced by the median of
    their neighbours; a real clock step moves the median too and is kept."""
    if ts.size < 5:
        return ts
    med = np.median(np.lib.stride_tricks.sliding_window_view(np.pad(ts, 2, mode="edge"), 5), axis=1)
    return np.where(np.abs(ts - med) > _GLITCH_US, med, ts).astype(np.int64)


def _empty(buf: npt.NDArray[np.uint8]) -> Frames:
    none = np.zeros(0, np.int64)
    return Frames(buf, none, none, none, none, none, none, int(buf.size), 0, 0)


def scan_frames(data: bytes) -> Frames:
    """Every record whose frame passes its CRC; a record inside an accepted frame is a false start."""
    buf = np.frombuffer(data, np.uint8)
    if buf.size <= _TIMESTAMP_LEN + 8:
        return _empty(buf)
    stx = buf[_TIMESTAMP_LEN:]
    hit = ((stx == _STX_V1) | (stx == _STX_V2)) & (buf[:-_TIMESTAMP_LEN] == 0)
    hit &= buf[1 : 1 - _TIMESTAMP_LEN] < _MAX_SECOND_BYTE
    rec = np.flatnonzero(hit).astype(np.int64)
    if rec.size > buf.size * _MAX_CANDIDATES_PER_BYTE + 1024:
        raise LogFormatError("too many overlapping MAVLink frame candidates: not a tlog")
    ts = np.zeros(rec.size, np.int64)
    for j in range(1, _TIMESTAMP_LEN):
        ts = (ts << 8) | buf[rec + j].astype(np.int64)
    rec, ts = rec[ts > 0], ts[ts > 0]

    def at(offset: IntArray) -> IntArray:
        return buf.take(offset, mode="clip").astype(np.int64)

    f = rec + _TIMESTAMP_LEN
    v2 = at(f) == _STX_V2
    plen = at(f + 1)
    flags = np.where(v2, at(f + 2), 0)
    hdr = np.where(v2, 10, 6)
    end = f + hdr + plen + 2 + np.where(flags & _IFLAG_SIGNED, _SIGNATURE_LEN, 0)
    msgid = np.where(v2, at(f + 7) | (at(f + 8) << 8) | (at(f + 9) << 16), at(f + 5))
    slot = np.minimum(np.searchsorted(_KNOWN_IDS, msgid), _KNOWN_IDS.size - 1)
    known = _KNOWN_IDS[slot] == msgid
    # MAVLink 2 says to drop frames with incompatibility flags we do not understand.
    usable = (end <= buf.size) & ((flags & ~_IFLAG_SIGNED) == 0)
    check = np.flatnonzero(usable & known)
    if int((hdr[check] + plen[check]).sum()) > buf.size * _MAX_CRC_BYTES_PER_BYTE + 65536:
        raise LogFormatError("too many overlapping MAVLink frame candidates: not a tlog")
    body = f[check] + hdr[check] + plen[check]
    crc = _x25(buf, f[check] + 1, hdr[check] - 1 + plen[check], _CRC_EXTRA[slot[check]])
    good = np.zeros(rec.size, bool)
    good[check] = crc == (at(body) | (at(body + 1) << 8))

    accepted: list[int] = []
    last = 0
    skipped = 0
    for i, p, e in zip(np.flatnonzero(good).tolist(), rec[good].tolist(), end[good].tolist(), strict=True):
        if p >= last:
            skipped += p - last
            accepted.append(i)
            last = e
    skipped += int(buf.size) - last
    acc = np.array(accepted, np.int64)
    # Failed candidates outside accepted frames: damaged frames, or frames of another dialect.
    inside = np.searchsorted(rec[acc], rec, side="right") - 1
    outside = (inside < 0) | (rec >= end[acc][np.maximum(inside, 0)]) if acc.size else np.ones(rec.size, bool)
    bad_crc = int(np.count_nonzero(outside & usable & known & ~good))
    unknown = int(np.count_nonzero(outside & usable & ~known))
    return Frames(
        data=buf,
        record_us=_steady(ts[acc]),
        msgid=msgid[acc],
        sysid=np.where(v2, at(f + 5), at(f + 3))[acc],
        compid=np.where(v2, at(f + 6), at(f + 4))[acc],
        payload_at=(f + hdr)[acc],
        payload_len=plen[acc],
        skipped_bytes=skipped,
        bad_crc=bad_crc,
        unknown_id=unknown,
    )


@cache
def message_dtype(msgid: int) -> np.dtype[np.void]:
    """A packed numpy record type of a message's payload, fields in wire order, extensions included."""
    cls = dialect.mavlink_map[msgid]
    tokens = re.findall(r"(\d*)([a-zA-Z])", cls.unpacker.format[1:])
    fields: list[tuple[str, str] | tuple[str, str, int]] = []
    for name, (count, code) in zip(cls.ordered_fieldnames, tokens, strict=True):
        if code == "s":
            fields.append((name, f"S{count or 1}"))
        elif count and int(count) > 1:
            fields.append((name, "<" + _NUMPY_CODES[code], int(count)))
        else:
            fields.append((name, "<" + _NUMPY_CODES[code]))
    return np.dtype(fields)


def decode(frames: Frames, which: IntArray, msgid: int) -> Columns:
    """Columns of the frames at ``which`` (all of message ``msgid``); truncated MAVLink 2 payloads and
    MAVLink 1 payloads without extension fields are zero-padded, as the protocol defines."""
    dtype = message_dtype(msgid)
    width = np.arange(dtype.itemsize)
    at = frames.payload_at[which][:, None] + width
    present = width < frames.payload_len[which][:, None]
    raw = np.where(present, frames.data.take(at, mode="clip"), 0).astype(np.uint8)
    table = raw.view(dtype).reshape(-1)
    return {name: table[name] for name in dtype.names or ()}

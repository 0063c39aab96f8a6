"""Which kind of log a file is, from its first bytes. The file name is never consulted."""

from __future__ import annotations

import struct

from app.errors import LogFormatError
from app.logs.files import read_bytes
from app.logs.model import LogFormat

ULOG_MAGIC = b"ULog\x01\x12\x35"
DATAFLASH_FMT_HEADER = b"\xa3\x95\x80"
DATAFLASH_FMT_LENGTH = 89
SNIFF_BYTES = 64 * 1024
# tlog records are stamped in microseconds since 1970; accept 2000..2100
_TLOG_MIN_US, _TLOG_MAX_US = 946_684_800 * 10**6, 4_102_444_800 * 10**6

_OTHER_FORMATS = [
    (b"\x89PNG\r\n\x1a\n", "a PNG image"), (b"PK\x03\x04", "a zip archive"), (b"\x1f\x8b", "gzip data"),
    (b"%PDF", "a PDF document"), (b"\xff\xd8\xff", "a JPEG image"), (b"GIF8", "a GIF image"),
    (b"BZh", "bzip2 data"), (b"\xfd7zXZ", "xz data"), (b"7z\xbc\xaf", "a 7z archive"),
    (b"\x7fELF", "an executable"), (b"SQLite format 3", "an SQLite database"),
]


def _fmt_records(head: bytes) -> bool:
    """Two FMT headers one FMT record apart: DataFlash, even when the start of the file is damaged."""
    at = head.find(DATAFLASH_FMT_HEADER)
    while at >= 0:
        if head.startswith(DATAFLASH_FMT_HEADER, at + DATAFLASH_FMT_LENGTH):
            return True
        at = head.find(DATAFLASH_FMT_HEADER, at + 1)
    return False


def _tlog_records(head: bytes) -> int:
    """How many consecutive tlog records (timestamp + MAVLink frame) the buffer starts with."""
    pos, count = 0, 0
    while pos + 10 <= len(head) and count < 4:
        (stamp,) = struct.unpack_from(">Q", head, pos)
        magic, length = head[pos + 8], head[pos + 9]
        if not _TLOG_MIN_US <= stamp <= _TLOG_MAX_US or magic not in (0xFE, 0xFD):
            break
        if magic == 0xFE:
            frame = 8 + length
        else:
            frame = 12 + length + (13 if pos + 10 < len(head) and head[pos + 10] & 1 else 0)
        pos += 8 + frame
        count += 1
    return count


def sniff(path: str) -> LogFormat:
    """The log format of ``path``; LogFormatError naming what the file looks like otherwise."""
    head = read_bytes(path, SNIFF_BYTES)
    if not head:
        raise LogFormatError("empty file")
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if DATAFLASH_FMT_HEADER in head[:512] or _fmt_records(head):
        return "dataflash-bin"
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if text.startswith(b"FMT,") or text.startswith(b"FMT ,"):
        return "dataflash-text"
    if _tlog_records(head) >= min(3, max(1, len(head) // 300)):
        return "tlog"
    for magic, what in _OTHER_FORMATS:
        if head.startswith(magic):
            raise LogFormatError(f"not a flight log: the file is {what}")
    if not head.strip(b"\0"):
        raise LogFormatError("not a flight log: the file holds only zero bytes")
    from app.logs.imu_csv import csv_header, imu_columns  # only files no other reader takes pay for it

    header = csv_header(text)
    if header is not None:
        imu_columns(header)  # LogFormatError naming what the CSV lacks
        return "imu-csv"
    try:
        head.decode("utf-8")
        looks = "text"
    except UnicodeDecodeError:
        looks = "binary data"
    raise LogFormatError(
        f"not a flight log: {looks} that is neither DataFlash (.bin/.log), MAVLink telemetry (.tlog), "
        "PX4 ULog (.ulg) nor an IMU CSV (.csv)"
    )

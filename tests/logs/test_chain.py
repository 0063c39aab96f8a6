"""The length-chain walker on hand-made record streams."""

from __future__ import annotations

import numpy as np

from app.logs.chain import walk_chain
from app.logs.dataflash import find_headers
from app.logs.mapped import MappedFile


def _records(lengths: list[int], fill: int = 0x11) -> bytearray:
    out = bytearray()
    for n in lengths:
        out += b"\xa3\x95" + bytes([n]) + bytes([fill]) * (n - 3)
    return out


def _walk(buf: bytes) -> tuple[list[int], list[tuple[int, int]]]:
    data = np.frombuffer(bytes(buf), np.uint8)
    heads, types = find_headers(MappedFile(data))
    lengths = types.astype(np.int64)  # these records carry their own length as their type byte
    chain = walk_chain(heads, lengths, data.size)
    return heads[chain.accepted].tolist(), chain.gaps


def test_clean_stream_is_one_chain() -> None:
    buf = _records([10, 20, 10, 30])
    accepted, gaps = _walk(buf)
    assert accepted == [0, 10, 30, 40]
    assert gaps == []


def test_false_header_inside_payload_is_ignored() -> None:
    buf = _records([10, 40, 10])
    buf[10 + 8 : 10 + 11] = b"\xa3\x95\x05"  # a marker inside the second record's payload
    accepted, gaps = _walk(buf)
    assert accepted == [0, 10, 50]
    assert gaps == []


def test_resynchronises_after_garbage_and_reports_the_gap() -> None:
    buf = _records([10, 10]) + bytes(range(0x20, 0x60)) + _records([10, 10, 10])
    accepted, gaps = _walk(buf)
    assert accepted == [0, 10, 84, 94, 104]
    assert gaps == [(20, 84)]


def test_lone_marker_in_garbage_needs_a_confirming_successor() -> None:
    garbage = bytearray(64)
    garbage[5:8] = b"\xa3\x95\x08"  # claims 8 bytes, but what follows is not a record
    buf = _records([10]) + garbage + _records([10, 10])
    accepted, _ = _walk(buf)
    assert accepted == [0, 74, 84]


def test_truncated_last_record_is_a_trailing_gap() -> None:
    buf = _records([10, 10, 30])[:-5]
    accepted, gaps = _walk(buf)
    assert accepted == [0, 10]
    assert gaps == [(20, len(buf))]


def test_empty_and_markerless_buffers() -> None:
    assert _walk(b"") == ([], [])
    assert _walk(bytes(100)) == ([], [(0, 100)])


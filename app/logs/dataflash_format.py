"""DataFlash FMT messages: format characters, numpy layouts, and validation of FMT candidates."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

HEAD = b"\xa3\x95"
FMT_TYPE = 0x80
FMT_LENGTH = 89

# char -> (numpy field type, divisor). Divisors are computed as pymavlink does (1 / multiplier) so
# that scaled values are bit-identical to its output.
FORMAT_CHARS: dict[str, tuple[str, float | None]] = {
    "a": ("(32,)<i2", None),
    "b": ("i1", None),
    "B": ("u1", None),
    "g": ("<f2", None),
    "h": ("<i2", None),
    "H": ("<u2", None),
    "i": ("<i4", None),
    "I": ("<u4", None),
    "f": ("<f4", None),
    "d": ("<f8", None),
    "n": ("S4", None),
    "N": ("S16", None),
    "Z": ("S64", None),
    "c": ("<i2", 1 / 0.01),
    "C": ("<u2", 1 / 0.01),
    "e": ("<i4", 1 / 0.01),
    "E": ("<u4", 1 / 0.01),
    "L": ("<i4", 1 / 1.0e-7),
    "M": ("i1", None),
    "q": ("<i8", None),
    "Q": ("<u8", None),
}

_SIZES = {c: np.dtype(t).itemsize for c, (t, _) in FORMAT_CHARS.items()}
# a FMT record as FMT_DTYPE's row (``tolist``): head, msg, Type, Length, Name, Format, Columns
FmtRecord = tuple[bytes, int, int, int, bytes, bytes, bytes]

FMT_DTYPE = np.dtype(
    [("head", "S2"), ("msg", "u1"), ("Type", "u1"), ("Length", "u1"),
     ("Name", "S4"), ("Format", "S16"), ("Columns", "S64")]
)


@dataclass(frozen=True)
class MessageFormat:
    """One FMT definition, valid for messages after ``position`` until the type is redefined."""

    type_id: int
    name: str
    format: str
    columns: tuple[str, ...]
    length: int
    position: int

    @property
    def dtype(self) -> np.dtype[np.void]:
        """The whole message, header included, as a packed structured type."""
        fields = [("_head", "S3")] + [
            (col, FORMAT_CHARS[ch][0]) for col, ch in zip(self.columns, self.format, strict=True)
        ]
        return np.dtype(fields)

    def char(self, column: str) -> str:
        return self.format[self.columns.index(column)]


def _ascii(raw: bytes) -> str | None:
    text = raw.split(b"\0", 1)[0]
    if not text or any(b < 0x20 or b > 0x7E for b in text):
        return None
    return text.decode("ascii")


def parse_fmt(record: FmtRecord, position: int) -> tuple[MessageFormat | None, str | None]:
    """A MessageFormat from one FMT record, or the reason it is unusable."""
    _, _, type_id, declared, raw_name, raw_format, raw_columns = record
    name = _ascii(raw_name)
    fmt = raw_format.split(b"\0", 1)[0].decode("latin-1")
    if name is None or not name.isidentifier():
        return None, None  # not an FMT at all: a false header inside some payload
    cols_text = _ascii(raw_columns) or ""
    columns = tuple(cols_text.split(",")) if cols_text else ()
    bad = sorted({c for c in fmt if c not in FORMAT_CHARS})
    if bad:
        return None, f"FMT of {name} has unknown format character(s) {''.join(bad)!r}"
    length = 3 + sum(_SIZES[c] for c in fmt)
    if declared != length:
        return None, f"FMT of {name} declares length {declared} but format {fmt!r} needs {length}"
    if len(columns) != len(fmt) or len(set(columns)) != len(columns):
        return None, f"FMT of {name} has {len(columns)} column names for {len(fmt)} fields"
    return MessageFormat(type_id, name, fmt, columns, length, position), None


def fmt_of_fmt() -> MessageFormat:
    """FMT describes itself; readers know it before reading any message."""
    return MessageFormat(
        FMT_TYPE, "FMT", "BBnNZ", ("Type", "Length", "Name", "Format", "Columns"), FMT_LENGTH, -1
    )


def decoded_dtype(ch: str) -> tuple[np.dtype[np.generic], tuple[int, ...]]:
    """The numpy type and per-row shape ``decode_column`` gives for a format char."""
    if FORMAT_CHARS[ch][1] is not None or ch in "fgd":
        return np.dtype(np.float64), ()
    if ch in "nNZ":
        return np.dtype(object), ()
    if ch == "a":
        return np.dtype(np.int16), (32,)
    return np.dtype(np.uint64 if ch == "Q" else np.int64), ()


def decode_column(raw: npt.NDArray[np.generic], ch: str) -> npt.NDArray[np.generic]:
    """Raw little-endian values of one column, scaled and typed as pymavlink returns them."""
    divisor = FORMAT_CHARS[ch][1]
    if divisor is not None:
        return raw.astype(np.float64) / divisor
    if ch in "fgd":
        # corrupt bytes can be signalling NaNs, which raise 'invalid value' in every operation: make
        # them quiet ones (widening 'f' does so in hardware, 'g' and 'd' need the multiplication)
        with np.errstate(invalid="ignore"):
            values = raw.astype(np.float64)
            values *= 1.0
        return values
    if ch in "nNZ":
        return np.array([_text(v) for v in raw.tolist()], dtype=object)
    if ch == "a":
        return raw.astype(np.int16)
    return raw.astype(np.uint64 if ch == "Q" else np.int64)


def _text(raw: bytes) -> str:
    raw = raw.split(b"\0", 1)[0]
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("iso-8859-1")

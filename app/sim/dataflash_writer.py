"""Vectorized writer of ArduPilot DataFlash binary logs (``.bin``), the format pymavlink's DFReader reads.

A message is ``0xA3 0x95 <type id>`` followed by its fields, little-endian and unpadded. FMT messages
define each type; UNIT, MULT and FMTU attach units. Each ``add_*`` call packs a whole block of messages
with one numpy structured array; ``write`` orders every message once (header first, then by TimeUS) and
scatters the blocks into the output (a big block already in time order goes in with one masked copy), so
no Python code runs per message.

    writer = DataFlashWriter()
    writer.add_messages(ARDUCOPTER_4_3["IMU"], {"TimeUS": t_us, "I": 0, "AccZ": acc_z, ...})
    writer.add_text(t0_us, "ArduCopter V4.3.6")
    writer.write("flight.bin")
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from os import PathLike
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

HEAD1, HEAD2 = 0xA3, 0x95

# Format char -> (numpy dtype, factor applied to the physical value before it is stored as an integer).
# Mirrors pymavlink's FORMAT_TO_STRUCT; 'M' (flight mode) is uint8_t in the firmware.
_CHARS: dict[str, tuple[str, float | None]] = {
    "a": ("<i2", None), "b": ("i1", None), "B": ("u1", None), "g": ("<f2", None),
    "h": ("<i2", None), "H": ("<u2", None), "i": ("<i4", None), "I": ("<u4", None),
    "f": ("<f4", None), "d": ("<f8", None), "n": ("S4", None), "N": ("S16", None), "Z": ("S64", None),
    "c": ("<i2", 100.0), "C": ("<u2", 100.0), "e": ("<i4", 100.0), "E": ("<u4", 100.0),
    "L": ("<i4", 1e7), "M": ("u1", None), "q": ("<i8", None), "Q": ("<u8", None),
}
ARRAY_LEN = 32  # an 'a' field is int16[32]

# The unit and multiplier tables ArduCopter 4.x writes at the start of every log.
UNITS: dict[str, str] = {
    "-": "", "?": "UNKNOWN", "A": "A", "a": "Ah", "d": "deg", "b": "B", "k": "deg/s", "D": "deglatitude",
    "e": "deg/s/s", "E": "rad/s", "G": "Gauss", "h": "degheading", "i": "A.s", "J": "W.s", "L": "rad/s/s",
    "m": "m", "n": "m/s", "o": "m/s/s", "O": "degC", "%": "%", "S": "satellites", "s": "s", "q": "rpm",
    "r": "rad", "U": "deglongitude", "u": "ppm", "v": "V", "P": "Pa", "w": "Ohm", "W": "Watt", "X": "W.h",
    "Y": "us", "z": "Hz", "#": "instance",
}
MULTS: dict[str, float] = {
    "-": 0.0, "?": 1.0, "2": 1e2, "1": 1e1, "0": 1.0, "A": 1e-1, "B": 1e-2, "C": 1e-3, "D": 1e-4,
    "E": 1e-5, "F": 1e-6, "G": 1e-7, "I": 1e-9, "!": 3.6, "/": 3600.0,
}

# pymavlink 2.4.50's recv_msg takes FMTU's first field (TimeUS) for FmtType and crashes when that value is
# a defined type id, so header messages, which carry the first data time, must not start below 256 us.
MIN_START_US = 256

_HEADER_FIELDS = [("@h1", "u1"), ("@h2", "u1"), ("@type", "u1")]  # '@' cannot clash with a column name


@dataclass(frozen=True)
class MessageFormat:
    """One message type as its FMT message defines it, plus the FMTU unit and multiplier ids."""

    type_id: int
    name: str
    format: str
    columns: str  # comma-separated, exactly as in FMT
    units: str = ""  # one UNITS id per column, or "" for no FMTU
    mults: str = ""  # one MULTS id per column

    def __post_init__(self) -> None:
        cols = self.column_names
        problems = []
        if not 0 <= self.type_id <= 255:
            problems.append(f"type id {self.type_id} outside 0..255")
        if not (0 < len(self.name) <= 4 and self.name.isascii()):
            problems.append("name must be 1-4 ASCII characters")
        if not 0 < len(self.format) <= 16 or any(c not in _CHARS for c in self.format):
            problems.append(f"format {self.format!r} must be 1-16 of {''.join(_CHARS)}")
        if len(cols) != len(self.format) or len(set(cols)) != len(cols) or len(self.columns) > 64:
            problems.append("columns must be unique, one per format char, at most 64 characters in all")
        if (self.units or self.mults) and not len(self.units) == len(self.mults) == len(self.format):
            # pymavlink indexes the multiplier string by the unit string's positions
            problems.append("units and mults must both have one id per column")
        if any(u not in UNITS for u in self.units) or any(m not in MULTS for m in self.mults):
            problems.append("unknown unit or multiplier id")
        if problems:
            raise ValueError(f"message format {self.name!r}: " + "; ".join(problems))

    @property
    def column_names(self) -> tuple[str, ...]:
        return tuple(self.columns.split(","))

    @cached_property
    def dtype(self) -> np.dtype[np.void]:
        """The packed record, header bytes included: its itemsize is the message length."""
        fields: list[tuple[Any, ...]] = list(_HEADER_FIELDS)
        for col, char in zip(self.column_names, self.format, strict=True):
            base = _CHARS[char][0]
            fields.append((col, base, (ARRAY_LEN,)) if char == "a" else (col, base))
        return np.dtype(fields)

    @property
    def length(self) -> int:
        return self.dtype.itemsize


FMT = MessageFormat(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns", "-b---", "-----")
UNIT = MessageFormat(112, "UNIT", "QbZ", "TimeUS,Id,Label", "s--", "F--")
FMTU = MessageFormat(111, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds", "s---", "F---")
MULT = MessageFormat(113, "MULT", "Qbd", "TimeUS,Id,Mult", "s--", "F--")
PARM = MessageFormat(32, "PARM", "QNff", "TimeUS,Name,Value,Default", "s---", "F---")
MSG = MessageFormat(59, "MSG", "QZ", "TimeUS,Message", "s-", "F-")


def _fmt(type_id: int, name: str, fmt: str, cols: str, units: str, mults: str) -> MessageFormat:
    return MessageFormat(type_id, name, fmt, cols, units, mults)


# Type ids, formats and units exactly as an ArduCopter 4.3.6 log (CubeOrange) defines them.
ARDUCOPTER_4_3: dict[str, MessageFormat] = {f.name: f for f in (
    FMT, UNIT, FMTU, MULT, PARM, MSG,
    _fmt(0, "CTUN", "Qffffffefffhh", "TimeUS,ThI,ABst,ThO,ThH,DAlt,Alt,BAlt,DSAlt,SAlt,TAlt,DCRt,CRt",
         "s----mmmmmmnn", "F----00B000BB"),
    _fmt(44, "XKF1", "QBccCfffffffccce", "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH",
         "s#ddhnnnnmmmkkkm", "F-BBB0000000BBBB"),
    _fmt(62, "RCOU", "QHHHHHHHHHHHHHH", "TimeUS," + ",".join(f"C{i}" for i in range(1, 15)),
         "sYYYYYYYYYYYYYY", "F--------------"),
    _fmt(68, "ATT", "QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF",
         "sddddhhdh-", "FBBBBBBBB-"),
    _fmt(83, "BAT", "QBfffffcfB", "TimeUS,Instance,Volt,VoltR,Curr,CurrTot,EnrgTot,Temp,Res,RemPct",
         "s#vvAaXOw%", "F-000C0?00"),
    _fmt(87, "GPS", "QBBIHBcLLeffffB", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U",
         "s#---SmDUmnhnh-", "F----0BGGB000--"),
    _fmt(115, "MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn", "s---", "F---"),
    _fmt(160, "ACC", "QBQfff", "TimeUS,I,SampleUS,AccX,AccY,AccZ", "s#sooo", "F-F000"),
    _fmt(161, "GYR", "QBQfff", "TimeUS,I,SampleUS,GyrX,GyrY,GyrZ", "s#sEEE", "F-F000"),
    _fmt(162, "IMU", "QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
         "s#EEEooo--O--zz", "F-000000-----00"),
    _fmt(163, "ISBH", "QHBBHHQf", "TimeUS,N,type,instance,mul,smp_cnt,SampleUS,smp_rate",
         "s-----sz", "F-----F-"),
    _fmt(164, "ISBD", "QHHaaa", "TimeUS,N,seqno,x,y,z", "s--ooo", "F--???"),
    _fmt(165, "VIBE", "QBfffI", "TimeUS,IMU,VibeX,VibeY,VibeZ,Clip", "s#ooo-", "F-000-"),
    _fmt(180, "EV", "QB", "TimeUS,Id", "s-", "F-"),
    _fmt(185, "ARM", "QBIBB", "TimeUS,ArmState,ArmChecks,Forced,Method", "s----", "F----"),
    _fmt(200, "VER", "QBHBBBBIZH", "TimeUS,BT,BST,Maj,Min,Pat,FWT,GH,FWS,APJ", "s---------", "F---------"),
)}


def _column(where: str, char: str, values: npt.ArrayLike, n: int) -> npt.NDArray[Any]:
    """Physical values -> the stored dtype, shape (n,) or (n, 32); scaled, rounded and range-checked."""
    base, scale = _CHARS[char]
    dtype = np.dtype(base)
    shape = (n, ARRAY_LEN) if char == "a" else (n,)
    arr = np.asarray(values)
    try:
        arr = np.broadcast_to(arr, shape)
    except ValueError:
        raise ValueError(f"{where}: shape {arr.shape} does not fit {n} messages") from None
    if dtype.kind == "S":
        if arr.dtype.kind == "U":
            arr = np.char.encode(arr, "utf-8")
        if arr.dtype.kind != "S":
            raise ValueError(f"{where}: expected text, got {arr.dtype}")
        if arr.size and int(np.char.str_len(arr).max()) > dtype.itemsize:
            raise ValueError(f"{where}: text longer than {dtype.itemsize} bytes")  # never truncate silently
        return arr.astype(dtype)
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{where}: expected numbers, got {arr.dtype}")
    if dtype.kind == "f":
        return arr.astype(dtype)
    if scale is not None or arr.dtype.kind == "f":
        scaled = arr.astype(np.float64) * (1.0 if scale is None else scale)
        if not np.isfinite(scaled).all():
            raise ValueError(f"{where}: non-finite value for an integer field")
        arr = np.rint(scaled)  # round half to even: deterministic and unbiased
    info = np.iinfo(dtype)
    if arr.size and (arr.min() < info.min or arr.max() > info.max):
        raise ValueError(f"{where}: stored values must lie in {info.min}..{info.max}")
    return arr.astype(dtype)


def pack(fmt: MessageFormat, columns: Mapping[str, npt.ArrayLike], n: int) -> npt.NDArray[np.uint8]:
    """``n`` messages of ``fmt`` as an (n, length) byte array; every column given, scalars broadcast."""
    missing = [c for c in fmt.column_names if c not in columns]
    unknown = [c for c in columns if c not in fmt.column_names]
    if missing or unknown:
        raise ValueError(f"{fmt.name}: missing columns {missing}, unknown columns {unknown}")
    rec = np.zeros(n, dtype=fmt.dtype)
    rec["@h1"], rec["@h2"], rec["@type"] = HEAD1, HEAD2, fmt.type_id
    for col, char in zip(fmt.column_names, fmt.format, strict=True):
        rec[col] = _column(f"{fmt.name}.{col}", char, columns[col], n)
    return rec.view(np.uint8).reshape(n, fmt.length)


class _Block(NamedTuple):
    name: str
    time_us: npt.NDArray[np.uint64]
    data: npt.NDArray[np.uint8]  # (n, message length)


class DataFlashWriter:
    """Collects message blocks and writes them as one DataFlash log. Same calls, same bytes."""

    def __init__(self) -> None:
        self._formats: dict[int, MessageFormat] = {}
        self._blocks: list[_Block] = []
        for fmt in (FMT, UNIT, FMTU, MULT):  # ArduCopter 4.x defines these four first
            self.add_format(fmt)

    @property
    def formats(self) -> tuple[MessageFormat, ...]:
        return tuple(self._formats.values())

    def add_format(self, fmt: MessageFormat) -> None:
        """Define a type (``add_messages`` does it implicitly); redefining an id or a name fails."""
        known = self._formats.get(fmt.type_id)
        if known is not None and known != fmt:
            raise ValueError(f"type id {fmt.type_id} is already {known.name} {known.format}")
        if known is None and any(f.name == fmt.name for f in self._formats.values()):
            raise ValueError(f"message name {fmt.name} is already defined with another type id")
        self._formats[fmt.type_id] = fmt

    def add_messages(self, fmt: MessageFormat, columns: Mapping[str, npt.ArrayLike]) -> int:
        """Add len(TimeUS) messages; values in physical units (deg, m, degrees of latitude...). Returns n.

        Messages with equal TimeUS keep the order in which they were added.
        """
        if fmt.name in (FMT.name, UNIT.name, MULT.name, FMTU.name):
            raise ValueError(f"{fmt.name} messages are written by the writer itself")
        if "TimeUS" not in fmt.column_names or fmt.format[fmt.column_names.index("TimeUS")] != "Q":
            raise ValueError(f"{fmt.name}: needs a TimeUS column of type Q to be ordered by time")
        time_us = np.asarray(columns.get("TimeUS", ()))
        if time_us.ndim != 1:
            raise ValueError(f"{fmt.name}.TimeUS: expected a 1-d array, got shape {time_us.shape}")
        n = int(time_us.size)
        data = pack(fmt, columns, n)  # validates the columns even when n == 0
        self.add_format(fmt)
        if n:
            self._blocks.append(_Block(fmt.name, _column(f"{fmt.name}.TimeUS", "Q", time_us, n), data))
        return n

    def add_text(self, time_us: int, text: str) -> None:
        """One MSG (status text, at most 64 bytes of UTF-8)."""
        self.add_messages(MSG, {"TimeUS": [time_us], "Message": [text]})

    def add_params(
        self, time_us: int, values: Mapping[str, float], defaults: Mapping[str, float] | None = None
    ) -> None:
        """PARM messages at one time, in the mapping's order; a missing default is logged as NaN."""
        names = list(values)
        default = [float("nan") if defaults is None else defaults.get(k, float("nan")) for k in names]
        self.add_messages(PARM, {"TimeUS": np.full(len(names), time_us, np.uint64), "Name": names,
                                 "Value": [values[k] for k in names], "Default": default})

    def add_param(self, time_us: int, name: str, value: float, default: float = float("nan")) -> None:
        self.add_params(time_us, {name: value}, {name: default})

    def message_counts(self) -> dict[str, int]:
        """Messages per type name as ``write`` will emit them, header messages included."""
        counts: dict[str, int] = {}
        for block in self._header_blocks() + self._blocks:
            counts[block.name] = counts.get(block.name, 0) + len(block.time_us)
        return counts

    def _first_time_us(self) -> int:
        return min((int(b.time_us.min()) for b in self._blocks), default=MIN_START_US)

    def _header_blocks(self) -> list[_Block]:
        t0 = self._first_time_us()  # header messages carry the first data time, as the firmware's do
        fmts = list(self._formats.values())
        with_units = [f for f in fmts if f.units]
        tables: list[tuple[MessageFormat, int, dict[str, npt.ArrayLike]]] = [
            (FMT, len(fmts), {"Type": [f.type_id for f in fmts], "Length": [f.length for f in fmts],
                              "Name": [f.name for f in fmts], "Format": [f.format for f in fmts],
                              "Columns": [f.columns for f in fmts]}),
            (UNIT, len(UNITS), {"TimeUS": t0, "Id": [ord(k) for k in UNITS], "Label": list(UNITS.values())}),
            (MULT, len(MULTS), {"TimeUS": t0, "Id": [ord(k) for k in MULTS], "Mult": list(MULTS.values())}),
            (FMTU, len(with_units), {"TimeUS": t0, "FmtType": [f.type_id for f in with_units],
                                     "UnitIds": [f.units for f in with_units],
                                     "MultIds": [f.mults for f in with_units]}),
        ]
        blocks = [_Block(fmt.name, np.zeros(n, np.uint64), pack(fmt, cols, n)) for fmt, n, cols in tables]
        return blocks

    def to_array(self) -> npt.NDArray[np.uint8]:
        """The whole log as bytes: FMT (FMT's own first), UNIT, MULT, FMTU, then all messages by TimeUS."""
        if self._first_time_us() < MIN_START_US:
            raise ValueError(f"the first message must have TimeUS >= {MIN_START_US} (see MIN_START_US)")
        header = self._header_blocks()
        blocks = header + self._blocks
        sizes = [len(b.time_us) for b in blocks]
        phase = np.repeat(np.arange(len(blocks)) >= len(header), sizes)  # header before any data
        time_us = np.concatenate([b.time_us for b in blocks])
        length = np.repeat([b.data.shape[1] for b in blocks], sizes).astype(np.int64)
        order = np.lexsort((time_us, phase))  # stable: ties keep block order, then row order
        sorted_length = length[order]
        start = np.empty_like(length)
        start[order] = np.cumsum(sorted_length) - sorted_length
        out = np.empty(int(length.sum()), np.uint8)
        block_of = np.repeat(np.arange(len(blocks)), sizes)[order]
        first = 0
        for index, (block, n) in enumerate(zip(blocks, sizes, strict=True)):
            width = block.data.shape[1]
            if block.data.size > out.size // 8 and bool((block.time_us[1:] >= block.time_us[:-1]).all()):
                # A big block whose rows keep their order in the output is copied through one boolean
                # mask: several times faster than scattering each of its bytes.
                out[np.repeat(block_of == index, sorted_length)] = block.data.reshape(-1)
            else:
                step = max(1, (1 << 22) // width)  # bound the scatter index to ~32 MB
                for i in range(0, n, step):
                    dest = start[first + i : first + min(n, i + step)]
                    out[dest[:, None] + np.arange(width)] = block.data[i : i + step]
            first += n
        return out

    def to_bytes(self) -> bytes:
        return self.to_array().tobytes()

    def write(self, path: str | PathLike[str]) -> int:
        """Write the log to ``path``; returns its size in bytes."""
        data = self.to_array()
        with open(path, "wb") as fh:
            data.tofile(fh)
        return int(data.size)

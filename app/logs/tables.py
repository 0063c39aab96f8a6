"""Decoded DataFlash messages, one table per message name, shared by the binary and the text reader.

Values are scaled exactly as pymavlink scales them (``c``/``C``/``e``/``E`` divided by 100, ``L`` by 1e7,
``f`` and ``g`` widened to float64), strings are ``str``, ``a`` arrays are (n, 32) int16.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.generic]
TIME_COLUMNS = {"TimeUS": 1, "TimeMS": 1000}  # column -> microseconds per unit


def as_int64(column: Array) -> npt.NDArray[np.int64] | None:
    """An integer column as int64; None when it holds no integers.

    A corrupt or crafted FMT can declare any column as text, floats (NaN and inf included) or an ``a``
    array, and casting those would raise or warn; the column is then as good as absent.
    """
    if column.ndim != 1:
        return None
    if column.dtype.kind in "iu":
        # uint64 (Q) is viewed, not copied: a corrupt value beyond int64 wraps, and time checks drop it
        return column.view(np.int64) if column.dtype == np.uint64 else column.astype(np.int64, copy=False)
    if column.dtype.kind == "f" and bool((np.abs(column) < 2.0**63).all()):  # False for NaN
        return column.astype(np.int64)
    return None


class LazyColumns(Mapping[str, Array]):
    """Columns decoded on demand from a file, for readers whose tables are too big to decode whole."""

    @abstractmethod
    def take(self, index: npt.NDArray[np.int64]) -> LazyColumns:
        """The same columns for the rows at ``index`` only, still undecoded."""

    @abstractmethod
    def fetch(
        self, names: Sequence[str], matrix: Sequence[str] = (), dtype: type[np.floating] = np.float64
    ) -> tuple[list[Array], npt.NDArray[np.floating]]:
        """In one pass over the file: ``names`` decoded as they are, and the numeric ``matrix`` columns
        decoded straight into the columns of one (n, k) array of ``dtype``."""


@dataclass
class MessageTable:
    """Every message of one name, in file order. ``order`` ranks messages across all tables of a log."""

    name: str
    columns: Mapping[str, npt.NDArray[np.generic]]
    order: npt.NDArray[np.int64]
    units: dict[str, str] = field(default_factory=dict)
    multipliers: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.order.size)

    def has(self, *names: str) -> bool:
        return all(n in self.columns for n in names)

    def time_column(self) -> tuple[str, int] | None:
        """The boot-time column and its microseconds per unit; None when messages carry no time."""
        return next(((c, us) for c, us in TIME_COLUMNS.items() if c in self.columns), None)

    def ints(self, name: str) -> npt.NDArray[np.int64] | None:
        """Column ``name`` as int64; None when it is absent or holds no integers (see ``as_int64``)."""
        return as_int64(self.columns[name]) if name in self.columns else None

    def time_us(self) -> npt.NDArray[np.int64] | None:
        """Boot time of each message in microseconds, from TimeUS or TimeMS; None without either."""
        found = self.time_column()
        t = None if found is None else self.ints(found[0])
        return None if t is None or found is None else t * found[1]

    def fetch(
        self, names: Sequence[str], matrix: Sequence[str] = (), dtype: type[np.floating] = np.float64
    ) -> tuple[list[Array], npt.NDArray[np.floating]]:
        """``names`` as they are, and ``matrix`` as one (n, k) array; one pass for lazy tables."""
        if isinstance(self.columns, LazyColumns):
            return self.columns.fetch(names, matrix, dtype)
        values = np.empty((len(self), len(matrix)), dtype)
        for k, name in enumerate(matrix):
            column = self.columns[name]
            # a text or array column is no number
            values[:, k] = np.nan if column.dtype == object or column.ndim != 1 else column
        return [self.columns[n] for n in names], values

    def fetch_matrix(self, *names: str, dtype: type[np.floating] = np.float64) -> npt.NDArray[np.floating]:
        return self.fetch((), names, dtype)[1]

    def take(self, index: npt.NDArray[np.int64]) -> MessageTable:
        """The messages at ``index``: a subset, or the same messages in another order."""
        if isinstance(self.columns, LazyColumns):
            cols: Mapping[str, Array] = self.columns.take(index)
        else:
            cols = {k: v[index] for k, v in self.columns.items()}
        return MessageTable(self.name, cols, self.order[index], self.units, self.multipliers)

    def select(self, mask: npt.NDArray[np.bool_]) -> MessageTable:
        return self.take(np.flatnonzero(mask))

    @staticmethod
    def concat(name: str, parts: Iterable[MessageTable]) -> MessageTable:
        """Join tables of one name (a format redefined mid-log): the columns all parts share, in order."""
        parts = [p for p in parts if len(p)]
        if not parts:
            return MessageTable(name, {}, np.zeros(0, np.int64))
        if len(parts) == 1:
            return parts[0]
        shared = [c for c in parts[0].columns if all(c in p.columns for p in parts[1:])]
        order = np.concatenate([p.order for p in parts])
        idx = np.argsort(order, kind="stable")
        cols = {c: np.concatenate([p.columns[c] for p in parts])[idx] for c in shared}
        units = {c: u for p in parts for c, u in p.units.items() if c in shared}
        mults = {c: m for p in parts for c, m in p.multipliers.items() if c in shared}
        return MessageTable(name, cols, order[idx], units, mults)


@dataclass
class MessageSet:
    """The tables of one DataFlash log plus what the reader had to skip."""

    tables: Mapping[str, MessageTable]
    warnings: list[str] = field(default_factory=list)

    def get(self, name: str) -> MessageTable | None:
        t = self.tables.get(name)
        return t if t is not None and len(t) else None

    def time_at_order(
        self, order: npt.NDArray[np.int64], clocks: Iterable[str]
    ) -> npt.NDArray[np.int64] | None:
        """Boot time (us) of messages that carry none, from the last message of ``clocks`` before each."""
        known_o: list[npt.NDArray[np.int64]] = []
        known_t: list[npt.NDArray[np.int64]] = []
        for name in clocks:
            t = self.get(name)
            tu = t.time_us() if t is not None else None
            if t is not None and tu is not None:
                known_o.append(t.order)
                known_t.append(tu)
        if not known_o:
            return None
        o = np.concatenate(known_o)
        tt = np.concatenate(known_t)
        idx = np.argsort(o, kind="stable")
        o, tt = o[idx], np.maximum.accumulate(tt[idx])
        pos = np.searchsorted(o, order, side="right") - 1
        return np.where(pos >= 0, tt[np.clip(pos, 0, None)], tt[0] if tt.size else 0)

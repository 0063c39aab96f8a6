"""A read-only memory map of a log that gives its pages back after each pass over them.

Readers touch the file in sorted sweeps. Mapped pages count towards the process's resident memory
until unmapped, so after each block of a sweep the block's pages are released (the kernel keeps them
in its page cache; touching them again costs a minor fault). A reader's footprint is then its
output, not the file.
"""

from __future__ import annotations

import mmap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import numpy.typing as npt

U8 = npt.NDArray[np.uint8]
I64 = npt.NDArray[np.int64]
BLOCK_BYTES = 1 << 22
BLOCK_RECORDS = 1 << 16


class MappedFile:
    def __init__(self, data: U8, mapping: mmap.mmap | None = None) -> None:
        self.data = data
        self.size = int(data.size)
        self.mapping = mapping

    @classmethod
    def open(cls, path: str | Path) -> MappedFile:
        with open(path, "rb") as fh:
            if fh.seek(0, 2) == 0:
                return cls(np.zeros(0, np.uint8))
            mapping = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        return cls(np.frombuffer(mapping, dtype=np.uint8), mapping)

    def release(self, start: int, end: int) -> None:
        """Drop the whole pages inside ``[start, end)`` from this process's resident memory."""
        if self.mapping is None:
            return
        first = -(-start // mmap.PAGESIZE) * mmap.PAGESIZE
        last = end // mmap.PAGESIZE * mmap.PAGESIZE if end < self.size else self.size
        if last > first:
            self.mapping.madvise(mmap.MADV_DONTNEED, first, last - first)

    def chunks(self, overlap: int) -> Iterator[tuple[int, U8]]:
        """Consecutive views of the file, each extended by ``overlap`` bytes into the next."""
        for start in range(0, self.size, BLOCK_BYTES):
            end = min(start + BLOCK_BYTES + overlap, self.size)
            yield start, self.data[start:end]
            self.release(start, end)

    def gather(self, pos: I64, dtype: np.dtype[np.void]) -> npt.NDArray[np.void]:
        """The records of ``dtype`` starting at each of ``pos``, copied into one array.

        The file is viewed as overlapping records, one starting at every byte, so numpy copies each
        record with one memcpy (as opaque bytes: a structured item would be copied field by field).
        Even a message read at 10 Hz has a row on most pages of a high-rate log, so every read
        hands its pages back.
        """
        count = self.size - dtype.itemsize + 1
        out = np.empty(pos.size, np.dtype((np.void, dtype.itemsize)))
        if not pos.size or count <= 0:
            return out.view(dtype)
        records = np.ndarray(shape=(count,), dtype=out.dtype, buffer=self.data, offset=0, strides=(1,))
        # blocks of at most BLOCK_RECORDS records within BLOCK_BYTES of the file: a sparse table's rows
        # lie on most pages of the file, and a block's pages stay mapped until the block is copied
        cuts = np.flatnonzero(np.diff(pos // BLOCK_BYTES)) + 1
        if cuts.size > pos.size // 256 + 16:
            cuts = cuts[:0]  # positions out of file order: blocks by count alone
        edges = sorted({0, pos.size, *cuts.tolist(), *range(0, pos.size, BLOCK_RECORDS)})
        for first, last in zip(edges[:-1], edges[1:], strict=True):
            block = pos[first:last]
            out[first:last] = records[block]
            self.release(int(block.min()), int(block.max()) + dtype.itemsize)
        return out.view(dtype)

"""Follow a chain of length-prefixed records through a byte buffer, vectorized.

Binary logs are records that start with a marker and whose length is known from their header. A bare
scan for the marker also finds false markers inside payloads (about 24 per MB in DataFlash logs), so the
true records are those reached by hopping from one record to the next by its length. Hopping is
sequential, but almost every hop lands on the very next candidate; only false candidates and corrupt
regions break that. We therefore loop in Python only over those breaks, not over records.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Chain:
    """Which candidates are records, and the byte ranges no record covered."""

    accepted: npt.NDArray[np.bool_]
    gaps: list[tuple[int, int]]

    def skipped_bytes(self) -> int:
        return sum(end - start for start, end in self.gaps)


def walk_chain(
    starts: IntArray, lengths: IntArray, size: int, confirm: int = 1,
    padded: Callable[[int], bool] | None = None,
) -> Chain:
    """Records among sorted candidate ``starts`` with ``lengths`` (0 = not a record) in ``size`` bytes.

    After a break the walk resumes at the first candidate whose own chain continues ``confirm`` more
    records (or ends exactly at the end of the buffer, or at a candidate of unknown length: a marker
    where the record says the next one starts), so a lone false marker in garbage is not taken.

    ``padded(end)`` says whether a record ending at byte ``end`` may be one cut short and completed by
    fill bytes; such a record is not taken at the end of a run, where no next record vouches for it.
    """
    n = int(starts.size)
    accepted = np.zeros(n, dtype=np.bool_)
    if n == 0:
        return Chain(accepted, [(0, size)] if size else [])
    ends = starts + lengths
    usable = (lengths > 0) & (ends <= size)
    # almost every record ends where the next candidate starts; search only for the others
    simple = np.zeros(n, dtype=np.bool_)
    simple[:-1] = usable[:-1] & (ends[:-1] == starts[1:])
    rest = np.flatnonzero(usable & ~simple)
    found = np.searchsorted(starts, ends[rest]).astype(np.int64)
    hit = found < n
    hit[hit] = starts[found[hit]] == ends[rest[hit]]
    linked = simple.copy()
    linked[rest[hit]] = True
    clean_end = usable & (ends == size)

    linked_far, target = rest[hit], found[hit]
    good = usable & (linked | clean_end)
    for _ in range(confirm):
        follow = np.zeros(n, dtype=np.bool_)
        follow[:-1] = simple[:-1] & (good[1:] | ~usable[1:])
        follow[linked_far] = good[target] | ~usable[target]
        good &= clean_end | follow

    breaks = np.flatnonzero(~simple)  # always holds n - 1

    runs: list[tuple[int, int]] = []
    gaps: list[tuple[int, int]] = []
    covered_to = 0
    # the start of the buffer is a sync point of its own; only resynchronisation needs confirming
    cur = 0 if starts[0] == 0 and usable[0] else _resync(good, starts, 0)
    while cur >= 0:
        if int(starts[cur]) > covered_to:
            gaps.append((covered_to, int(starts[cur])))
        last = int(breaks[np.searchsorted(breaks, cur)])
        if not usable[last] or (
            padded is not None and not linked[last] and not clean_end[last] and padded(int(ends[last]))
        ):
            last -= 1
        if last < cur:
            # the chain ran into a candidate of unknown or truncated length
            covered_to = int(starts[cur])
            cur = _resync(good, starts, covered_to + 1)
            continue
        runs.append((cur, last))
        covered_to = int(ends[last])
        # a record that jumps over a false marker inside it links to a later candidate (``linked_far``,
        # sorted); looked up per break, never as a table: floods of false markers make millions of them
        k = int(np.searchsorted(linked_far, last))
        linked_on = k < linked_far.size and int(linked_far[k]) == last
        cur = int(target[k]) if linked_on else _resync(good, starts, covered_to)
    if covered_to < size:
        gaps.append((covered_to, size))

    for first, last in runs:
        accepted[first : last + 1] = True
    return Chain(accepted, gaps)


def _resync(good: npt.NDArray[np.bool_], starts: IntArray, position: int) -> int:
    """Index of the first confirmed candidate at or after byte ``position``; -1 if none.

    Searched in growing windows: right after a break the next good record is usually close.
    """
    k = int(np.searchsorted(starts, position))
    step = 256
    while k < good.size:
        window = good[k : k + step]
        if window.any():
            return k + int(np.argmax(window))
        k += window.size
        step *= 4
    return -1

"""Hover windows of a FlightLog cut into fixed-length accelerometer segments, per axis."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.analysis.hover import HoverWindow
from app.logs.model import AccelStream, FlightLog

AXES = ("x", "y", "z")
F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Segments:
    """Equal-length pieces of hover accelerometer data: ``axes[axis]`` is (segments, samples)."""

    source: str
    instance: int
    rate_hz: float
    axes: dict[str, F64]

    def __len__(self) -> int:
        return int(self.axes["z"].shape[0])


def best_stream(log: FlightLog) -> AccelStream | None:
    """The stream that resolves rotor vibration best (highest rate), as DESIGN.md asks."""
    return log.best_accel()


def cut_segments(stream: AccelStream, windows: list[HoverWindow], segment_s: float) -> Segments:
    """Non-overlapping segments of ``segment_s`` inside the hover windows, contiguous samples only.

    Batch-sampled streams have gaps between batches; a segment never spans a gap, so with batches
    shorter than ``segment_s`` a stream yields no segment.
    """
    rate = stream.rate_hz
    length = int(round(segment_s * rate)) if rate > 0 else 0
    pieces: list[npt.NDArray[np.float32]] = []
    if length >= 8:
        t = stream.t_s
        gap = np.flatnonzero(np.diff(t) > 2.5 / rate) + 1
        run_starts = np.concatenate([[0], gap])
        run_ends = np.concatenate([gap, [t.size]])
        for w in windows:
            lo, hi = np.searchsorted(t, [w.start_s, w.end_s])
            for rs, re_ in zip(run_starts.tolist(), run_ends.tolist(), strict=True):
                a, b = max(lo, rs), min(hi, re_)
                for start in range(a, b - length + 1, length):
                    pieces.append(stream.accel_mps2[start : start + length])
    stacked = np.stack(pieces).astype(np.float64) if pieces else np.zeros((0, max(length, 0), 3))
    return Segments(
        stream.source, stream.instance, rate, {axis: stacked[:, :, k] for k, axis in enumerate(AXES)}
    )

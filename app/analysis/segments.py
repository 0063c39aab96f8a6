"""Hover windows of a FlightLog cut into fixed-length accelerometer segments, per axis."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.analysis.hover import HoverWindow
from app.logs.model import AccelStream

AXES = ("x", "y", "z")
F64 = npt.NDArray[np.float64]
MIN_SAMPLES = 8  # fewer samples than this draw no pattern worth the name


@dataclass(frozen=True)
class Segments:
    """Equal-length pieces of hover accelerometer data: ``axes[axis]`` is (segments, samples)."""

    source: str
    instance: int
    rate_hz: float
    axes: dict[str, F64]

    def __len__(self) -> int:
        return int(self.axes["z"].shape[0])


def contiguous_runs(t: npt.NDArray[np.float64], rate: float) -> tuple[list[int], list[int]]:
    """Start and end indices of the stretches without a gap (batch-sampled streams have many)."""
    gap = np.flatnonzero(np.diff(t) > 2.5 / rate) + 1
    return np.concatenate([[0], gap]).tolist(), np.concatenate([gap, [t.size]]).tolist()


def segment_length(stream: AccelStream, segment_s: float) -> int:
    """Samples per segment: ``segment_s`` worth, or a whole batch when the stream's batches are shorter.

    The typical stretch is the one holding the median sample: a handful of dropped samples in a long log
    leave short stretches between them, which must not shorten every segment of the flight."""
    rate = stream.rate_hz
    if rate <= 0 or stream.t_s.size < 2:
        return 0
    wanted = int(round(segment_s * rate))
    starts, ends = contiguous_runs(stream.t_s, rate)
    lengths = np.sort(np.subtract(ends, starts))
    typical = int(lengths[np.searchsorted(np.cumsum(lengths), lengths.sum() / 2)])
    return min(wanted, typical)


def cut_segments(stream: AccelStream, windows: list[HoverWindow], length: int,
                 rate_hz: float | None = None) -> Segments:
    """Non-overlapping segments of ``length`` samples inside the hover windows, contiguous only.

    A segment never spans a gap between batches; shorter stretches are left out. ``rate_hz`` is the
    stream's rate when the caller has it (a median over every sample: worth computing once).
    """
    pieces: list[npt.NDArray[np.float32]] = []
    rate = stream.rate_hz if rate_hz is None else rate_hz
    if length >= MIN_SAMPLES:
        t = stream.t_s
        starts, ends = contiguous_runs(t, rate)
        for w in windows:
            lo, hi = np.searchsorted(t, [w.start_s, w.end_s])
            for rs, re_ in zip(starts, ends, strict=True):
                a, b = max(lo, rs), min(hi, re_)
                for start in range(a, b - length + 1, length):
                    pieces.append(stream.accel_mps2[start : start + length])
    stacked = np.stack(pieces).astype(np.float64) if pieces else np.zeros((0, max(length, 0), 3))
    return Segments(
        stream.source, stream.instance, rate,
        {axis: stacked[:, :, k] for k, axis in enumerate(AXES)},
    )


def evenly(segments: Segments, limit: int) -> Segments:
    """At most ``limit`` of the segments, evenly spread over all of them (in order)."""
    count = len(segments)
    if count <= limit:
        return segments
    keep = np.unique(np.linspace(0, count - 1, limit).round().astype(np.intp))
    return Segments(segments.source, segments.instance, segments.rate_hz,
                    {axis: data[keep] for axis, data in segments.axes.items()})

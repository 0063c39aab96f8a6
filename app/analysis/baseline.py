"""A healthy baseline per axis: a reference snowflake and the healthy-vs-healthy similarity spread.

A similarity means nothing on its own (its scale moves with image size, dot size and window length,
DESIGN.md "Decisions"), so the baseline keeps many healthy segments and scores each against a reference
built from all the others (leave-one-out). The spread of those scores sets the thresholds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.analysis.sdp import SdpParams, binary_matrix, pearson, window_grey
from app.errors import AnalysisError

F64 = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]
MIN_SEGMENTS = 3
MIN_STD = 0.02  # a floor: a handful of near-identical healthy segments must not make any change a fault


@dataclass(frozen=True)
class Range:
    """The normalization range of one axis: None for each window's own min and max (eq 6)."""

    low: float | None = None
    high: float | None = None


def greys(segments: F64, params: SdpParams, value_range: Range) -> F64:
    """Grey matrices (segments, px, px) as float, one per segment."""
    out = np.empty((segments.shape[0], params.image_px, params.image_px), np.float64)
    for i, seg in enumerate(segments):  # one window at a time: a stack of canvases misses the caches
        out[i] = window_grey(seg, params, value_range.low, value_range.high)
    return out


def similarity(a: U8, b: U8) -> float:
    """Pearson r of two binary matrices, as a similarity in [0, 1]: anti-correlated is dissimilar."""
    return max(0.0, pearson(a, b))


@dataclass(frozen=True)
class AxisBaseline:
    reference: U8  # binary consensus of every healthy segment
    reference_grey: U8
    value_range: Range
    healthy: tuple[float, ...]  # leave-one-out similarity of each healthy segment
    k_fault: float
    k_suspect: float

    @property
    def healthy_mean(self) -> float:
        return float(np.mean(self.healthy))

    @property
    def healthy_std(self) -> float:
        return max(float(np.std(self.healthy, ddof=1)), MIN_STD)

    @property
    def threshold(self) -> float:
        """Below this a segment is as unlike the healthy ones as a fault."""
        return self.healthy_mean - self.k_fault * self.healthy_std

    @property
    def suspect_below(self) -> float:
        return self.healthy_mean - self.k_suspect * self.healthy_std


def robust_range(segments: F64, percentile: float = 1.0) -> Range:
    """The baseline's own range of one axis, without its most extreme samples."""
    low, high = np.percentile(segments, [percentile, 100.0 - percentile])
    return Range(float(low), float(high))


def build_axis(
    segments: F64, params: SdpParams, value_range: Range, k_fault: float, k_suspect: float
) -> AxisBaseline:
    """Reference and leave-one-out spread from at least MIN_SEGMENTS healthy segments of one axis."""
    if segments.shape[0] < MIN_SEGMENTS:
        raise AnalysisError(
            f"a baseline needs at least {MIN_SEGMENTS} hover segments per axis, got {segments.shape[0]}"
        )
    grey = greys(segments, params, value_range)
    total = grey.sum(axis=0)
    count = grey.shape[0]
    reference_grey = np.round(total / count).astype(np.uint8)
    healthy = []
    for i in range(count):
        others = np.round((total - grey[i]) / (count - 1)).astype(np.uint8)
        healthy.append(similarity(binary_matrix(grey[i].astype(np.uint8)), binary_matrix(others)))
    return AxisBaseline(
        binary_matrix(reference_grey), reference_grey, value_range, tuple(healthy), k_fault, k_suspect
    )

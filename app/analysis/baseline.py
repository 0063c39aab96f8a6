"""A healthy baseline per axis: a reference snowflake and the healthy-vs-healthy similarity spread.

A similarity means nothing on its own (its scale moves with image size, dot size and window length,
DESIGN.md "Decisions"), so the baseline keeps many healthy segments and measures how alike healthy
data is when rendered exactly as a scored flight will be. One short segment at 25 Hz holds too few dots
for a stable pattern, so patterns are drawn from groups of segments (their mean grey), and the spread
within flights comes from holding out each contiguous group of the baseline in turn and scoring it
against a reference built from the rest.

Healthy flights of one airframe differ from each other more than the stretches of one flight do (wind,
payload, battery, the regime the steady stretches were flown in). That between-flight spread is measured
by holding out each baseline flight against a reference of the others, and pooled with a prior
(``app/analysis/prior.py``) that stands in for it entirely when the baseline is a single flight.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.analysis.sdp import SdpParams, binary_matrices, binary_matrix, pearson_many, window_greys
from app.errors import AnalysisError

F64 = npt.NDArray[np.float64]
U8 = npt.NDArray[np.uint8]
MAX_GROUPS = 64
MIN_STD = 0.02  # a floor: a handful of near-identical healthy groups must not make any change a fault
# The median of n independent groups spreads sqrt(pi/2) times as much as their mean would.
MEDIAN_SPREAD = math.sqrt(math.pi / 2.0)


@dataclass(frozen=True)
class Range:
    """The normalization range of one axis: None for each window's own min and max (eq 6)."""

    low: float | None = None
    high: float | None = None


def centred(segments: F64) -> F64:
    """Each segment minus its own mean: the attitude's share of gravity is trim, not vibration."""
    out: F64 = segments - segments.mean(axis=-1, keepdims=True)
    return out


def greys(segments: F64, params: SdpParams, value_range: Range) -> F64:
    """Grey matrices (segments, px, px) as float, one per centred segment."""
    if not segments.shape[0]:
        return np.zeros((0, params.image_px, params.image_px))
    stacked = window_greys(centred(segments), params, value_range.low, value_range.high)
    return stacked.astype(np.float64)


def robust_range(segments: F64, percentile: float = 99.0) -> Range:
    """A symmetric range around zero holding ``percentile`` % of the centred baseline samples."""
    reach = float(np.percentile(np.abs(centred(segments)), percentile))
    return Range(-reach, reach)


def similarity(a: U8, b: U8) -> float:
    """Pearson r of two binary matrices, as a similarity in [0, 1]: anti-correlated is dissimilar."""
    return float(similarities(a[None], b)[0])


def similarities(stack: U8, reference: U8) -> F64:
    """``similarity`` of every binary matrix in ``stack`` against ``reference`` (one matrix, or one per
    matrix of the stack); the clip at 1 only absorbs rounding."""
    out: F64 = np.clip(pearson_many(stack, reference), 0.0, 1.0)
    return out


def pattern(grey_sum: F64, count: int | F64) -> U8:
    """Binary matrices of groups: OTSU of the mean grey of each group's ``count`` segments. Works on
    one sum (px, px) or a stack of them (groups, px, px)."""
    mean = np.round(np.asarray(grey_sum) / count).astype(np.uint8)
    return binary_matrices(mean[None])[0] if mean.ndim == 2 else binary_matrices(mean)


def sliding_sums(grey: F64, size: int) -> F64:
    """Sums of every run of ``size`` consecutive grey matrices: (len - size + 1, px, px)."""
    count = grey.shape[0] - size + 1
    out = np.empty((max(count, 0), *grey.shape[1:]), np.float64)
    if count <= 0:
        return out
    # each sum from the previous one: a cumulative sum along the first axis walks memory with a stride
    out[0] = grey[:size].sum(axis=0)
    for k in range(1, count):
        np.add(out[k - 1], grey[k + size - 1] - grey[k - 1], out=out[k])
    return out


@dataclass(frozen=True)
class AxisBaseline:
    reference: U8  # binary pattern of every healthy segment together
    reference_grey: U8
    value_range: Range
    group_size: int  # segments per scored group
    healthy: tuple[float, ...]  # each held-out contiguous group against a reference of the rest
    between_std: float  # flight-to-flight spread that no single flight shows: prior and measured, pooled
    k_fault: float
    k_suspect: float
    between_prior: float = 0.0
    between_measured: float | None = None  # leave-one-flight-out, with two or more baseline flights
    flights: int = 1
    between_floor: float = 0.0  # the least between-flight spread the prior stands for

    @property
    def healthy_mean(self) -> float:
        return float(np.mean(self.healthy))

    @property
    def healthy_std(self) -> float:
        return max(float(np.std(self.healthy, ddof=1)), MIN_STD)

    def flight_std(self, groups: float = 1.0) -> float:
        """Spread of a healthy flight's median over ``groups`` independent groups."""
        within = MEDIAN_SPREAD * self.healthy_std / math.sqrt(max(groups, 1.0))
        return math.hypot(within, self.between_std)

    def threshold(self, groups: float = 1.0) -> float:
        """Below this a flight of ``groups`` groups is as unlike the healthy ones as a fault."""
        return self.healthy_mean - self.k_fault * self.flight_std(groups)

    def suspect_below(self, groups: float = 1.0) -> float:
        return self.healthy_mean - self.k_suspect * self.flight_std(groups)

    def group_similarities(self, grey: F64) -> list[float]:
        """Similarity to the reference of the runs of ``group_size`` consecutive segments: every run,
        or every k-th one when there are more than MAX_GROUPS (neighbouring runs share all but one
        segment, so they add work, not information)."""
        sums = sliding_sums(grey, self.group_size)
        sums = sums[:: max(1, math.ceil(len(sums) / MAX_GROUPS))]
        return [float(v) for v in similarities(pattern(sums, self.group_size), self.reference)]


def pooled_between(prior: float, measured: float | None, held_out: int, prior_weight: float) -> float:
    """The between-flight spread: the one measured on ``held_out`` flights (one degree of freedom fewer,
    at least one) pooled with the prior, which counts as ``prior_weight`` degrees of freedom."""
    if measured is None or held_out < 1:
        return prior
    dof = max(held_out - 1, 1)
    return math.sqrt((prior_weight * prior**2 + dof * measured**2) / (prior_weight + dof))


def _leave_flight_out(grey: F64, flights: Sequence[int], group_size: int, healthy_mean: float,
                      within_std: float) -> tuple[float | None, int]:
    """Between-flight std from each baseline flight scored against a reference of the others: its
    median's distance to the healthy mean, less what the flight's own group spread explains."""
    total, count = grey.sum(axis=0), grey.shape[0]
    excess: list[float] = []
    start = 0
    for size in flights:
        own = grey[start : start + size]
        start += size
        if size < group_size or count - size < group_size:
            continue
        reference = pattern(total - own.sum(axis=0), count - size)
        sums = sliding_sums(own, group_size)
        sums = sums[:: max(1, math.ceil(len(sums) / MAX_GROUPS))]
        median = float(np.median(similarities(pattern(sums, group_size), reference)))
        within = MEDIAN_SPREAD * within_std / math.sqrt(size / group_size)
        excess.append((healthy_mean - median) ** 2 - within**2)
    if not excess:
        return None, 0
    return math.sqrt(max(float(np.mean(excess)), 0.0)), len(excess)


def build_axis(
    segments: F64,
    params: SdpParams,
    value_range: Range,
    *,
    group_size: int,
    between_ratio: float,
    between_floor: float = 0.0,
    k_fault: float,
    k_suspect: float,
    flights: Sequence[int] | None = None,
    prior_weight: float = 2.0,
) -> AxisBaseline:
    """Reference, held-out spread and between-flight spread; at least two groups' worth of segments are
    needed. ``flights`` gives each baseline flight's number of segments, in order (one flight when None);
    the prior for the between-flight spread is ``between_ratio`` times the within-flight group std (a
    ratio carries over between image sizes and sample rates, where similarities have other scales), and
    never less than ``between_floor``."""
    count = segments.shape[0]
    if group_size < 1 or count < 2 * group_size:
        raise AnalysisError(
            f"a baseline needs at least {2 * max(group_size, 1)} hover segments per axis, got {count}"
        )
    grey = greys(segments, params, value_range)
    total = grey.sum(axis=0)
    # Every contiguous group once, wrapping at the end so each segment is held out equally often.
    wrapped = np.concatenate([grey, grey[: group_size - 1]])
    held = sliding_sums(wrapped, group_size)
    rest = pattern(total[None] - held, count - group_size)
    mine = pattern(held, group_size)
    healthy = tuple(similarities(mine, rest).tolist())
    reference_grey = np.round(total / count).astype(np.uint8)
    sizes = list(flights) if flights is not None else [count]
    within = max(float(np.std(healthy, ddof=1)), MIN_STD)
    measured, held_out = (_leave_flight_out(grey, sizes, group_size, float(np.mean(healthy)), within)
                          if len(sizes) > 1 else (None, 0))
    prior = between_ratio * within
    pooled = pooled_between(max(prior, between_floor), measured, held_out, prior_weight)
    return AxisBaseline(binary_matrix(reference_grey), reference_grey, value_range, group_size,
                        healthy, pooled, k_fault, k_suspect, between_prior=prior,
                        between_measured=measured, flights=len(sizes), between_floor=between_floor)

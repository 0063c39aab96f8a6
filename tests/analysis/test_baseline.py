"""Baselines: grouped patterns, the held-out spread, thresholds, and what a changed amplitude does."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.analysis.baseline import (
    MEDIAN_SPREAD,
    MIN_STD,
    AxisBaseline,
    Range,
    build_axis,
    greys,
    pooled_between,
    robust_range,
    sliding_sums,
)
from app.analysis.sdp import SdpParams
from app.errors import AnalysisError

PARAMS = SdpParams(image_px=20)


def _noise(seed: int, count: int, n: int = 200, scale: float = 1.0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, scale, (count, n))


def _axis(segments: np.ndarray, value_range: Range, group_size: int = 2, between_ratio: float = 1.0,
          flights: list[int] | None = None, between_floor: float = 0.0) -> AxisBaseline:
    return build_axis(segments, PARAMS, value_range, group_size=group_size, between_ratio=between_ratio,
                      between_floor=between_floor, k_fault=3.0, k_suspect=2.0, flights=flights)


def test_identical_segments_are_perfectly_similar_and_the_spread_has_a_floor() -> None:
    same = np.repeat(_noise(1, 1), 6, axis=0)
    axis = _axis(same, Range(), group_size=3, between_ratio=0.0)
    assert axis.healthy == (1.0,) * 6  # every segment held out once, wrapping at the end
    assert axis.healthy_std == MIN_STD
    assert axis.threshold() == pytest.approx(1.0 - 3 * MEDIAN_SPREAD * MIN_STD)
    assert axis.suspect_below(4.0) == pytest.approx(1.0 - 2 * MEDIAN_SPREAD * MIN_STD / 2.0)
    assert axis.group_similarities(greys(same, PARAMS, Range())) == [1.0] * 4


def test_a_flight_of_more_groups_gets_a_tighter_threshold_down_to_the_between_flight_spread() -> None:
    axis = _axis(_noise(2, 12), robust_range(_noise(2, 12)), between_ratio=1.5)
    between = 1.5 * axis.healthy_std  # one flight: the prior alone, a multiple of the within spread
    assert axis.between_std == pytest.approx(between) and axis.between_measured is None
    spreads = [axis.flight_std(n) for n in (1, 2, 4, 16, 1e9)]
    assert spreads == sorted(spreads, reverse=True)
    assert spreads[0] == pytest.approx(math.hypot(MEDIAN_SPREAD * axis.healthy_std, between))
    assert spreads[-1] == pytest.approx(between, abs=1e-6)
    assert axis.threshold(4) < axis.suspect_below(4) < axis.healthy_mean


def test_the_prior_never_assumes_flights_differ_less_than_the_floor() -> None:
    segments = _noise(2, 12)
    ratio_only = _axis(segments, robust_range(segments), between_ratio=1.5)
    assert ratio_only.between_std == pytest.approx(1.5 * ratio_only.healthy_std)
    assert ratio_only.between_std < 0.5
    floored = _axis(segments, robust_range(segments), between_ratio=1.5, between_floor=0.5)
    assert floored.between_std == 0.5 and floored.between_floor == 0.5
    assert floored.between_prior == ratio_only.between_prior  # the ratio part is kept as measured
    assert floored.threshold(4) < ratio_only.threshold(4)
    low = _axis(segments, robust_range(segments), between_ratio=1.5, between_floor=0.001)
    assert low.between_std == ratio_only.between_std  # a floor below the ratio prior changes nothing


def test_the_measured_between_flight_spread_is_pooled_with_the_prior() -> None:
    assert pooled_between(0.1, None, 0, 2.0) == 0.1
    assert pooled_between(0.1, 0.4, 2, 2.0) == pytest.approx(math.sqrt((2 * 0.01 + 0.16) / 3))
    assert pooled_between(0.1, 0.0, 5, 2.0) == pytest.approx(math.sqrt(2 * 0.01 / 6))


def test_a_baseline_of_unlike_flights_measures_a_wider_between_flight_spread() -> None:
    alike = np.concatenate([_noise(7, 12), _noise(8, 12)])
    unlike = np.concatenate([_noise(7, 12), _noise(8, 12, scale=0.5)])  # the same range, half the amplitude
    value_range = robust_range(alike)
    same = _axis(alike, value_range, group_size=4, between_ratio=0.0, flights=[12, 12])
    differ = _axis(unlike, value_range, group_size=4, between_ratio=0.0, flights=[12, 12])
    assert same.flights == differ.flights == 2
    assert same.between_measured is not None and differ.between_measured is not None
    assert differ.between_measured > same.between_measured + 0.05
    assert differ.threshold(3) < same.threshold(3)


def test_too_few_segments_for_two_groups_is_an_analysis_error() -> None:
    with pytest.raises(AnalysisError, match="at least 6 hover segments per axis, got 5"):
        _axis(_noise(2, 5), Range(), group_size=3)


def test_sliding_sums_are_the_sums_of_each_run() -> None:
    grey = np.random.default_rng(3).uniform(0, 255, (7, 4, 4))
    sums = sliding_sums(grey, 3)
    assert sums.shape == (5, 4, 4)
    for i in range(5):
        np.testing.assert_allclose(sums[i], grey[i : i + 3].sum(axis=0))


def test_an_offset_is_trim_not_vibration_in_both_normalizations() -> None:
    segments = _noise(4, 3)
    value_range = robust_range(segments)
    assert value_range.low == pytest.approx(-value_range.high)  # type: ignore[operator]
    for rng in (Range(), value_range):
        np.testing.assert_array_equal(greys(segments + 2.5, PARAMS, rng), greys(segments, PARAMS, rng))


def test_with_the_baseline_range_a_smaller_amplitude_is_less_similar() -> None:
    healthy = _noise(5, 24)
    value_range = robust_range(healthy)
    axis = _axis(healthy, value_range, group_size=4)
    fresh = float(np.median(axis.group_similarities(greys(_noise(6, 12), PARAMS, value_range))))
    damped = float(np.median(axis.group_similarities(greys(_noise(7, 12, scale=0.5), PARAMS, value_range))))
    assert fresh > axis.suspect_below(3.0)
    assert damped < axis.threshold(3.0) < fresh


def test_with_the_paper_normalization_amplitude_is_invisible() -> None:
    healthy = _noise(5, 24)
    axis = _axis(healthy, Range(), group_size=4)
    damped = float(np.median(axis.group_similarities(greys(_noise(7, 12, scale=0.5), PARAMS, Range()))))
    assert damped > axis.suspect_below(3.0)

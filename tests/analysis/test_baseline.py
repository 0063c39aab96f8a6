"""Baselines: the leave-one-out spread, thresholds, and what a changed amplitude does."""

from __future__ import annotations

import numpy as np
import pytest

from app.analysis.baseline import MIN_STD, Range, build_axis, greys, robust_range, similarity
from app.analysis.sdp import SdpParams, binary_matrix
from app.errors import AnalysisError

PARAMS = SdpParams(image_px=32)


def _noise(seed: int, count: int, n: int = 400, scale: float = 1.0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, scale, (count, n))


def test_identical_segments_are_perfectly_similar_and_the_spread_has_a_floor() -> None:
    same = np.repeat(_noise(1, 1), 4, axis=0)
    axis = build_axis(same, PARAMS, Range(), k_fault=3.0, k_suspect=2.0)
    assert axis.healthy == (1.0, 1.0, 1.0, 1.0)
    assert axis.healthy_std == MIN_STD
    assert axis.threshold == pytest.approx(1.0 - 3 * MIN_STD)
    assert axis.suspect_below == pytest.approx(1.0 - 2 * MIN_STD)


def test_too_few_segments_is_an_analysis_error() -> None:
    with pytest.raises(AnalysisError, match="at least 3 hover segments"):
        build_axis(_noise(2, 2), PARAMS, Range(), 3.0, 2.0)


def test_with_the_baseline_range_a_smaller_amplitude_is_less_similar() -> None:
    healthy = _noise(3, 12)
    value_range = robust_range(healthy)
    axis = build_axis(healthy, PARAMS, value_range, 3.0, 2.0)
    fresh_healthy = greys(_noise(4, 4), PARAMS, value_range)
    damped = greys(_noise(5, 4, scale=0.4), PARAMS, value_range)

    def score(grey: np.ndarray) -> float:
        return float(np.median([similarity(binary_matrix(g.astype(np.uint8)), axis.reference) for g in grey]))

    assert score(damped) < score(fresh_healthy)
    assert score(fresh_healthy) > axis.threshold

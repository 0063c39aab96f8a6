"""The pipeline on real flights: a baseline flight scored against its own baseline is healthy."""

from __future__ import annotations

import pytest

from app.analysis.pipeline import AnalysisConfig, analyze_flight, build_baseline
from app.errors import AnalysisError
from app.logs import read_log
from tests.conftest import realdata_path


def test_baseline_flight_is_healthy_against_itself() -> None:
    log = read_log(realdata_path("propcut/good_prop_hover_1.BIN"))
    baseline = build_baseline([log])
    assert baseline.source == "IMU" and round(baseline.rate_hz) == 25
    result = analyze_flight(log, baseline)
    assert result.verdict == "healthy", result.reason
    for axis, score in result.axes.items():
        assert score.similarity >= baseline.axes[axis].suspect_below
        assert score.segments >= 3
        assert result.binaries[axis].shape == (baseline.config.sdp.image_px,) * 2


def test_no_hover_gives_unknown_and_no_baseline() -> None:
    no_hover = read_log(realdata_path("parser/erlebrain_APM_22.BIN"))  # flies in STABILIZE only
    with pytest.raises(AnalysisError, match="no hover segment"):
        build_baseline([no_hover])
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))], AnalysisConfig())
    result = analyze_flight(no_hover, baseline)
    assert result.verdict == "unknown" and result.reason == "no hover window"

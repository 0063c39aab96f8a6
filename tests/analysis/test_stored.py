"""A stored baseline scores exactly as the one it was made from."""

from __future__ import annotations

import json

import pytest

from app.analysis.pipeline import analyze_flight, build_baseline
from app.analysis.stored import baseline_from_dict, baseline_to_dict
from app.errors import AnalysisError
from app.logs import read_log
from tests.conftest import realdata_path


def test_a_baseline_survives_json_and_scores_the_same() -> None:
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])
    again = baseline_from_dict(json.loads(json.dumps(baseline_to_dict(baseline))))
    assert again.config == baseline.config and again.segment_samples == baseline.segment_samples
    flight = read_log(realdata_path("propcut/10_mm_cut_hover_1.BIN"))
    first, second = analyze_flight(flight, baseline), analyze_flight(flight, again)
    assert (first.verdict, first.reason) == (second.verdict, second.reason)
    for axis in first.axes:
        assert first.axes[axis] == second.axes[axis]


def test_a_baseline_of_another_engine_is_refused() -> None:
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])
    data = baseline_to_dict(baseline) | {"engine": "0.0"}
    with pytest.raises(AnalysisError, match="built by engine 0.0"):
        baseline_from_dict(data)

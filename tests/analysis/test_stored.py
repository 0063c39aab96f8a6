"""A stored baseline scores exactly as the one it was made from."""

from __future__ import annotations

import json

import pytest

from app.analysis.baseline import pooled_between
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


def test_an_engine_0_3_baseline_is_read_with_the_between_flight_floor() -> None:
    logs = [read_log(realdata_path(f"propcut/good_prop_hover_{n}.BIN")) for n in (1, 2)]
    current = build_baseline(logs)
    old = baseline_to_dict(current) | {"engine": "0.3"}
    # as engine 0.3 stored it: no floor in the config or the axes, the ratio prior alone pooled
    old["config"] = {k: v for k, v in old["config"].items() if k != "between_floor"}
    for axis in old["axes"].values():
        del axis["between_floor"]
        axis["between_std"] = pooled_between(axis["between_prior"], axis["between_measured"], 2, 2.0)
    assert any(old["axes"][a]["between_std"] < current.axes[a].between_std for a in old["axes"])  # it binds
    upgraded = baseline_from_dict(json.loads(json.dumps(old)))
    assert upgraded.config == current.config
    for name, axis in upgraded.axes.items():
        assert axis.between_floor == current.config.between_floor > 0
        assert axis.between_std == pytest.approx(current.axes[name].between_std)
        assert (axis.reference == current.axes[name].reference).all()
    flight = read_log(realdata_path("propcut/25_mm_cut_hover_1.BIN"))
    first, second = analyze_flight(flight, current), analyze_flight(flight, upgraded)
    assert (first.verdict, first.reason) == (second.verdict, second.reason)


def test_an_engine_0_4_baseline_scores_the_same_without_spectrum_or_fine_pictures() -> None:
    current = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])
    kept = baseline_to_dict(current)
    for axis, image in current.display.items():  # the pictures' densities come back exactly
        assert (baseline_from_dict(json.loads(json.dumps(kept))).display[axis] == image).all()
    old = kept | {"engine": "0.4"}
    del old["display"]
    old["rotors"] = {k: v for k, v in kept["rotors"].items() if k != "spectrum"}
    upgraded = baseline_from_dict(json.loads(json.dumps(old)))
    assert upgraded.display == {} and upgraded.rotors is not None and upgraded.rotors.spectrum is None
    flight = read_log(realdata_path("propcut/25_mm_cut_hover_1.BIN"))
    first, second = analyze_flight(flight, current), analyze_flight(flight, upgraded)
    assert first.axes == second.axes
    assert second.second is not None
    line = next(s for s in second.second.signals if s.name == "rotor_line")
    assert line.says == "no_data" and "build it again" in line.text
    broken = kept | {"display": {"z": "not a picture"}}
    assert "z" not in baseline_from_dict(broken).display  # the picture falls back to the grid


@pytest.mark.parametrize("kept", ["", "bm90IGEgcGljdHVyZQ==", "%%%"])
def test_a_kept_picture_that_does_not_decode_is_left_out(kept: str) -> None:
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])
    data = json.loads(json.dumps(baseline_to_dict(baseline)))
    data["display"]["z"] = kept
    again = baseline_from_dict(data)
    assert set(again.display) == {"x", "y"}

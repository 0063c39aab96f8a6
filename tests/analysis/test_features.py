"""A flight's kept features score it, and build a baseline, exactly as its log does, for a baseline
they fit; one they do not fit is refused, and stored bytes of another engine or format are not read."""

from __future__ import annotations

import io
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.analysis import ENGINE_VERSION
from app.analysis.features import extract, from_bytes, to_bytes
from app.analysis.hover import HoverConfig
from app.analysis.pipeline import (
    AnalysisConfig,
    analyze_flight,
    baseline_from_features,
    build_baseline,
    cut_of,
    features_for,
    score_features,
)
from app.analysis.stored import baseline_to_dict
from app.errors import AnalysisError
from app.logs import read_log
from app.sim.simulator import FlightOptions, simulate_flight
from tests.conftest import realdata_path


@pytest.mark.parametrize("flight", ["propcut/good_prop_hover_2.BIN", "propcut/25_mm_cut_hover_1.BIN",
                                    "parser/erlebrain_APM_22.BIN"])
def test_features_kept_before_any_baseline_score_as_the_log_does(flight: str) -> None:
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])
    log = read_log(realdata_path(flight))
    kept = from_bytes(to_bytes(features_for(log, None)))  # as the first analysis stores them
    assert kept.fits(baseline.source, baseline.segment_samples, cut_of(baseline.config))
    direct, stored = analyze_flight(log, baseline), score_features(kept, baseline)
    assert (stored.verdict, stored.reason, stored.stream, stored.windows) == (
        direct.verdict, direct.reason, direct.stream, direct.windows)
    assert stored.axes == direct.axes and stored.evidence == direct.evidence
    assert stored.second == direct.second
    for axis, binary in direct.binaries.items():
        assert np.array_equal(stored.binaries[axis], binary)
    if flight.startswith("propcut"):
        assert direct.axes, direct.reason  # a real score was compared, not two unknowns


def test_features_of_another_cut_do_not_fit_and_are_refused() -> None:
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])
    features = features_for(read_log(realdata_path("propcut/good_prop_hover_2.BIN")), None)
    cut = cut_of(baseline.config)
    assert not features.fits(baseline.source, baseline.segment_samples * 2, cut)
    assert not features.fits(baseline.source, baseline.segment_samples,
                             replace(cut, hover=HoverConfig(min_duration_s=8.0)))
    assert features.stream is not None
    other_kind = [s for s, _ in features.streams if s != features.stream[0]]
    assert all(not features.fits(kind, baseline.segment_samples, cut) for kind in other_kind)
    other = replace(baseline, config=AnalysisConfig(segment_s=4.0))
    with pytest.raises(ValueError, match="another baseline"):
        score_features(features, other)


def test_a_baseline_from_kept_features_is_the_baseline_from_the_logs() -> None:
    names = ["propcut/good_prop_hover_1.BIN", "propcut/good_prop_hover_2.BIN",
             "propcut/good_prop_straight_line_1.BIN"]
    logs = [read_log(realdata_path(name)) for name in names]
    kept = [from_bytes(to_bytes(features_for(log, None))) for log in logs]
    from_logs, from_kept = build_baseline(logs), baseline_from_features(kept)
    assert from_kept is not None
    assert baseline_to_dict(from_kept) == baseline_to_dict(from_logs)
    assert from_kept.flight_segments == from_logs.flight_segments and from_kept.rotors == from_logs.rotors


def test_kept_features_hold_every_segment_beyond_the_scoring_cap(tmp_path: Path) -> None:
    path = tmp_path / "long.bin"
    simulate_flight(path, FlightOptions(duration_s=330.0, seed=4))
    log = read_log(path)
    kept = from_bytes(to_bytes(features_for(log, None)))
    assert kept.segments is not None and len(kept.segments) > AnalysisConfig().max_scored_segments
    from_kept = baseline_from_features([kept])
    assert from_kept is not None and baseline_to_dict(from_kept) == baseline_to_dict(build_baseline([log]))
    scored = score_features(kept, from_kept)
    assert all(axis.segments == AnalysisConfig().max_scored_segments for axis in scored.axes.values())


def test_kept_features_cut_for_another_segment_length_give_no_baseline() -> None:
    logs = [read_log(realdata_path(name)) for name in ("propcut/good_prop_hover_1.BIN",
                                                       "propcut/good_prop_hover_2.BIN")]
    own = features_for(logs[0], None)
    other = extract(logs[1], cut_of(AnalysisConfig()), own.stream[0] if own.stream else None,
                    own.segment_samples * 2)
    assert baseline_from_features([own, other]) is None
    assert baseline_from_features([other, own]) is None  # the first flight's own length decides


def test_stored_features_of_another_engine_or_damaged_bytes_are_not_read() -> None:
    data = to_bytes(features_for(read_log(realdata_path("propcut/good_prop_hover_2.BIN")), None))
    with np.load(io.BytesIO(data)) as npz:
        arrays = {name: npz[name] for name in npz.files}
    meta = json.loads(arrays["meta"].tobytes())
    assert meta["engine"] == ENGINE_VERSION
    meta["engine"] = "0.1"
    out = io.BytesIO()
    np.savez_compressed(out, **{**arrays, "meta": np.frombuffer(json.dumps(meta).encode(), np.uint8)})
    with pytest.raises(AnalysisError, match="another engine"):
        from_bytes(out.getvalue())
    for broken in (data[: len(data) // 2], b"", b"not an npz at all"):
        with pytest.raises(AnalysisError, match="cannot be read"):
            from_bytes(broken)

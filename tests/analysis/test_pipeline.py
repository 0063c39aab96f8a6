"""The pipeline on real flights, and how hover becomes segments and groups."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.analysis.hover import HoverWindow, hover_windows
from app.analysis.pipeline import AnalysisConfig, analyze_flight, build_baseline
from app.analysis.segments import cut_segments, evenly, segment_length
from app.errors import AnalysisError
from app.logs import read_log
from app.logs.model import AccelStream
from tests.conftest import realdata_path


def test_baseline_flight_is_healthy_against_itself() -> None:
    log = read_log(realdata_path("propcut/good_prop_hover_1.BIN"))
    baseline = build_baseline([log])
    assert baseline.source == "IMU" and round(baseline.rate_hz) == 25
    assert baseline.segment_samples == 50 and baseline.group_size == 8  # 2 s segments, 16 s groups
    result = analyze_flight(log, baseline)
    assert result.verdict == "healthy", result.reason
    for axis, score in result.axes.items():
        assert score.similarity >= score.suspect_below > score.threshold
        assert score.segments >= 20
        assert len(score.group_similarities) == score.segments - baseline.group_size + 1
        assert result.binaries[axis].shape == (baseline.config.sdp.image_px,) * 2


def test_no_hover_gives_unknown_and_no_baseline() -> None:
    no_hover = read_log(realdata_path("parser/erlebrain_APM_22.BIN"))  # flies in STABILIZE only
    with pytest.raises(AnalysisError, match="no hover segment"):
        build_baseline([no_hover])
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))], AnalysisConfig())
    result = analyze_flight(no_hover, baseline)
    assert result.verdict == "unknown" and result.evidence is None
    assert result.reason == ("no steady flight found (most time was lost to: not flown in a mode that holds "
                             "altitude (POSHOLD, LOITER, ALT_HOLD...)); fly a 20 s hover in POSHOLD or "
                             "LOITER")


def test_a_hover_shorter_than_one_group_is_unknown_and_says_how_much_is_needed() -> None:
    healthy = [read_log(realdata_path(f"propcut/good_prop_hover_{n}.BIN")) for n in (1, 2)]
    baseline = build_baseline(healthy, replace(AnalysisConfig(), group_s=50.0))  # 104 s of segments
    short = read_log(realdata_path("propcut/20_mm_cut_hover_1.BIN"))  # 50 s of steady flight
    result = analyze_flight(short, baseline)
    assert result.verdict == "unknown" and not result.axes
    assert result.evidence is not None and result.evidence.segments == 24 and not result.evidence.enough
    assert result.reason == ("only 48 s of steady flight in 1 stretch(es); a verdict needs 50 s: fly a 54 s "
                             "hover in POSHOLD or LOITER")


def test_telemetry_and_short_logs_say_what_is_missing() -> None:
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])
    slow = analyze_flight(read_log(realdata_path("tlog/vtol.tlog")), baseline)
    assert slow.verdict == "unknown" and "logged at 4.2 Hz, too slow" in slow.reason
    tiny = analyze_flight(read_log(realdata_path("parser/backend_log_80k.bin")), baseline)
    assert tiny.verdict == "unknown" and tiny.reason.startswith("the log is only 0 s long")


def test_evidence_is_pooled_over_the_steady_stretches_of_a_flight() -> None:
    """The cut octo flight, flown by hand, has no steady stretch of 16 s, only shorter ones: together
    they make a score."""
    octo = read_log(realdata_path("octo/octo_cut35mm_07.BIN"))
    baseline = build_baseline([read_log(realdata_path("propcut/good_prop_hover_1.BIN"))])  # any 25 Hz one
    windows = hover_windows(octo, baseline.config.hover)
    assert max(w.duration_s for w in windows) < 16.0 < sum(w.duration_s for w in windows)
    result = analyze_flight(octo, baseline)
    assert result.evidence is not None and result.evidence.windows == len(windows) == 3
    assert result.evidence.used_s >= 16.0 and result.axes and result.verdict != "unknown"


def test_a_thin_baseline_reports_a_fault_as_suspect_and_says_why() -> None:
    """The cut octo flight is a fault by the numbers (x and y), but one healthy flight cannot confirm it."""
    baseline = build_baseline([read_log(realdata_path("octo/octo_healthy_02.BIN"))])
    assert baseline.thin and baseline.strength()["advice"].endswith("add two more healthy flights of "
                                                                    "this airframe to it")
    result = analyze_flight(read_log(realdata_path("octo/octo_cut35mm_07.BIN")), baseline)
    assert {result.axes["x"].verdict, result.axes["y"].verdict} == {"fault"}
    assert result.verdict == "suspect" and "too thin to confirm" in result.reason
    assert result.second is not None and result.second.suspect_rotor is None
    assert "no motor outputs" in result.second.rotor_text
    thick = replace(baseline, config=replace(baseline.config, thin_below_flights=1))
    assert analyze_flight(read_log(realdata_path("octo/octo_cut35mm_07.BIN")), thick).verdict == "fault"


def test_a_baseline_shorter_than_two_groups_says_how_much_hover_it_needs() -> None:
    log = read_log(realdata_path("propcut/good_prop_hover_1.BIN"))  # 23 segments of 2 s
    with pytest.raises(AnalysisError, match=r"46 s of hover segments; a baseline needs 2 groups of 40 s"):
        build_baseline([log], replace(AnalysisConfig(), group_s=40.0))


def _batched(batches: int, per_batch: int, rate: float, spacing_s: float) -> AccelStream:
    t = np.concatenate([b * spacing_s + np.arange(per_batch) / rate for b in range(batches)])
    accel = np.random.default_rng(1).normal(size=(t.size, 3)).astype(np.float32)
    return AccelStream(source="ISBD", instance=0, t_s=t, accel_mps2=accel)


def test_batched_streams_are_cut_into_whole_batches_never_across_a_gap() -> None:
    stream = _batched(batches=6, per_batch=1024, rate=2000.0, spacing_s=1.0)
    length = segment_length(stream, 2.0)
    assert length == 1024  # 2 s do not fit in a 0.51 s batch: a batch is a segment
    segs = cut_segments(stream, [HoverWindow(0.0, 10.0, "test")], length)
    assert len(segs) == 6
    for k, seg in enumerate(segs.axes["z"]):
        np.testing.assert_array_equal(seg, stream.accel_mps2[k * 1024 : (k + 1) * 1024, 2])


def test_continuous_streams_are_cut_to_the_asked_length_inside_the_windows() -> None:
    stream = _batched(batches=1, per_batch=1000, rate=25.0, spacing_s=0.0)
    length = segment_length(stream, 2.0)
    assert length == 50
    segs = cut_segments(stream, [HoverWindow(4.0, 15.0, "a"), HoverWindow(20.0, 24.1, "b")], length)
    assert len(segs) == 5 + 2
    np.testing.assert_array_equal(segs.axes["x"][0], stream.accel_mps2[100:150, 0])


def test_a_long_flight_is_scored_on_segments_spread_over_all_of_it() -> None:
    t = np.arange(0.0, 700.0, 1.0 / 25.0)
    accel = np.random.default_rng(2).normal(size=(t.size, 3)).astype(np.float32)
    stream = AccelStream(source="IMU", instance=0, t_s=t, accel_mps2=accel)
    segs = cut_segments(stream, [HoverWindow(0.0, 700.0, "test")], 50)
    assert len(segs) == 350
    kept = evenly(segs, 128)
    assert len(kept) == 128 and evenly(segs, 400) is segs
    np.testing.assert_array_equal(kept.axes["z"][0], segs.axes["z"][0])
    np.testing.assert_array_equal(kept.axes["z"][-1], segs.axes["z"][-1])

"""FlightLogs -> baseline -> scored flights, with every parameter recorded for later recomputation."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from app.analysis import ENGINE_VERSION
from app.analysis.baseline import AxisBaseline, Range, build_axis, greys, robust_range, similarity
from app.analysis.hover import HoverConfig, HoverWindow, hover_windows
from app.analysis.sdp import SdpParams, binary_matrix
from app.analysis.segments import AXES, Segments, cut_segments
from app.analysis.verdict import AxisScore, FlightVerdict, flight_verdict
from app.errors import AnalysisError
from app.logs.model import AccelStream, FlightLog

Mode = Literal["paper", "baseline"]
U8 = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class AnalysisConfig:
    mode: Mode = "baseline"
    segment_s: float = 8.0
    sdp: SdpParams = field(default_factory=SdpParams)
    hover: HoverConfig = field(default_factory=HoverConfig)
    k_fault: float = 3.0
    k_suspect: float = 2.0

    def as_dict(self) -> dict[str, Any]:
        return {"engine": ENGINE_VERSION, **asdict(self)}


@dataclass(frozen=True)
class Baseline:
    files: tuple[str, ...]
    source: str
    rate_hz: float
    config: AnalysisConfig
    axes: dict[str, AxisBaseline]


@dataclass(frozen=True)
class FlightResult:
    file: str
    windows: list[HoverWindow]
    verdict: FlightVerdict
    reason: str
    axes: dict[str, AxisScore]
    binaries: dict[str, U8]  # the snowflake of this flight's middle segment, per axis
    stream: str | None


def _stream_like(log: FlightLog, source: str | None) -> AccelStream | None:
    """The baseline's kind of stream when the flight has it, else the best one it has."""
    same = [a for a in log.accel if a.source == source]
    return min(same, key=lambda a: a.instance) if same else log.best_accel()


def _segments(
    log: FlightLog, cfg: AnalysisConfig, source: str | None
) -> tuple[list[HoverWindow], Segments | None]:
    windows = hover_windows(log, cfg.hover)
    stream = _stream_like(log, source)
    if stream is None or not windows:
        return windows, None
    return windows, cut_segments(stream, windows, cfg.segment_s)


def build_baseline(logs: list[FlightLog], cfg: AnalysisConfig = AnalysisConfig()) -> Baseline:
    """A baseline from healthy flights; AnalysisError when they hold too little hover."""
    parts: list[Segments] = []
    source: str | None = None
    for log in logs:
        _, segs = _segments(log, cfg, source)
        if segs is not None and len(segs):
            source = source or segs.source
            parts.append(segs)
    if not parts:
        raise AnalysisError("the baseline flights have no hover segment of "
                            f"{cfg.segment_s:g} s (hover windows need {cfg.hover.min_duration_s:g} s)")
    # flights logged at another rate give segments of another length: the first flight's rate rules
    parts = [p for p in parts if p.axes["z"].shape[1] == parts[0].axes["z"].shape[1]]
    axes = {}
    for axis in AXES:
        data = np.concatenate([p.axes[axis] for p in parts])
        value_range = robust_range(data) if cfg.mode == "baseline" else Range()
        axes[axis] = build_axis(data, cfg.sdp, value_range, cfg.k_fault, cfg.k_suspect)
    return Baseline(tuple(log.path for log in logs), parts[0].source, parts[0].rate_hz, cfg, axes)


def analyze_flight(log: FlightLog, baseline: Baseline) -> FlightResult:
    """Score every hover segment of one flight against the baseline, per axis, then the flight."""
    cfg = baseline.config
    windows, segs = _segments(log, cfg, baseline.source)
    if segs is None or not len(segs):
        why = "no hover window" if not windows else f"no hover segment of {cfg.segment_s:g} s"
        return FlightResult(log.path, windows, "unknown", why, {}, {}, None)
    scores: dict[str, AxisScore] = {}
    binaries: dict[str, U8] = {}
    for axis in AXES:
        ref = baseline.axes[axis]
        grey = greys(segs.axes[axis], cfg.sdp, ref.value_range)
        sims = [similarity(binary_matrix(g.astype(np.uint8)), ref.reference) for g in grey]
        scores[axis] = AxisScore(float(np.median(sims)), ref.threshold, ref.suspect_below, tuple(sims))
        binaries[axis] = binary_matrix(grey[len(grey) // 2].astype(np.uint8))
    verdict, reason = flight_verdict(scores)
    stream = f"{segs.source}[{segs.instance}] at {segs.rate_hz:.0f} Hz"
    if segs.source != baseline.source:
        reason += f"; scored on {segs.source}, the baseline was built on {baseline.source}"
    return FlightResult(log.path, windows, verdict, reason, scores, binaries, stream)

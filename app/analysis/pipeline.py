"""FlightLogs -> baseline -> scored flights, with every parameter recorded for later recomputation."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from app.analysis import ENGINE_VERSION
from app.analysis.baseline import AxisBaseline, Range, build_axis, greys, pattern, robust_range
from app.analysis.hover import HoverConfig, HoverWindow, hover_windows
from app.analysis.sdp import SdpParams
from app.analysis.segments import AXES, Segments, cut_segments, segment_length
from app.analysis.verdict import AxisScore, FlightVerdict, flight_verdict
from app.errors import AnalysisError
from app.logs.model import AccelStream, FlightLog

Mode = Literal["paper", "baseline"]
U8 = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class AnalysisConfig:
    """The defaults are chosen in docs/method.md from bench/detection.py and bench/detection_sim.py."""

    mode: Mode = "baseline"
    segment_s: float = 2.0
    group_s: float = 16.0  # consecutive segments drawn as one pattern
    sdp: SdpParams = field(default_factory=lambda: SdpParams(image_px=20))
    hover: HoverConfig = field(default_factory=HoverConfig)
    between_flight_std: float = 0.03
    k_fault: float = 3.0
    k_suspect: float = 2.0
    # Image size follows the dots one group draws, so every pixel gets about this many: 20 px for 16 s at
    # 25 Hz, finer at higher rates (up to max_image_px), where 20 px saturates. None: sdp.image_px as is.
    dots_per_pixel: float | None = 12.0
    max_image_px: int = 40

    def as_dict(self) -> dict[str, Any]:
        return {"engine": ENGINE_VERSION, **asdict(self)}


@dataclass(frozen=True)
class Baseline:
    files: tuple[str, ...]
    source: str
    rate_hz: float
    segment_samples: int
    config: AnalysisConfig
    axes: dict[str, AxisBaseline]

    @property
    def group_size(self) -> int:
        return next(iter(self.axes.values())).group_size


@dataclass(frozen=True)
class FlightResult:
    file: str
    windows: list[HoverWindow]
    verdict: FlightVerdict
    reason: str
    axes: dict[str, AxisScore]
    binaries: dict[str, U8]  # the snowflake of all this flight's hover segments, per axis
    stream: str | None


def _stream_like(log: FlightLog, source: str | None) -> AccelStream | None:
    """The baseline's kind of stream when the flight has it, else the best one it has."""
    same = [a for a in log.accel if a.source == source]
    return min(same, key=lambda a: a.instance) if same else log.best_accel()


def _group_size(cfg: AnalysisConfig, samples: int, rate_hz: float) -> int:
    return max(1, int(round(cfg.group_s * rate_hz / samples)))


def _sized(cfg: AnalysisConfig, samples: int, group: int) -> AnalysisConfig:
    """The config with the image size its data calls for (``dots_per_pixel``)."""
    if cfg.dots_per_pixel is None:
        return cfg
    dots = 2 * cfg.sdp.arms * max(samples - cfg.sdp.lag, 0) * group
    px = int(np.clip(round(math.sqrt(dots / cfg.dots_per_pixel)), 8, cfg.max_image_px))
    return replace(cfg, sdp=replace(cfg.sdp, image_px=px))


def build_baseline(logs: list[FlightLog], cfg: AnalysisConfig = AnalysisConfig()) -> Baseline:
    """A baseline from healthy flights; AnalysisError when they hold too little hover."""
    parts: list[Segments] = []
    source: str | None = None
    samples = 0
    for log in logs:
        windows = hover_windows(log, cfg.hover)
        stream = _stream_like(log, source)
        if stream is None or not windows:
            continue
        if not samples:
            samples = segment_length(stream, cfg.segment_s)
        segs = cut_segments(stream, windows, samples)
        if len(segs):
            source = source or segs.source
            parts.append(segs)
    if not parts:
        raise AnalysisError("the baseline flights have no hover segment of "
                            f"{cfg.segment_s:g} s (hover windows need {cfg.hover.min_duration_s:g} s)")
    rate = parts[0].rate_hz
    group = _group_size(cfg, samples, rate)
    cfg = _sized(cfg, samples, group)
    count = sum(len(p) for p in parts)
    if count < 2 * group:
        seconds = samples / rate
        raise AnalysisError(f"the baseline flights hold {count * seconds:.0f} s of hover segments; "
                            f"a baseline needs 2 groups of {group * seconds:.0f} s")
    axes = {}
    for axis in AXES:
        data = np.concatenate([p.axes[axis] for p in parts])
        value_range = robust_range(data) if cfg.mode == "baseline" else Range()
        axes[axis] = build_axis(data, cfg.sdp, value_range, group_size=group,
                                between_std=cfg.between_flight_std, k_fault=cfg.k_fault,
                                k_suspect=cfg.k_suspect)
    return Baseline(tuple(log.path for log in logs), parts[0].source, rate, samples, cfg, axes)


def analyze_flight(log: FlightLog, baseline: Baseline) -> FlightResult:
    """Score every run of consecutive hover segments against the baseline, per axis, then the flight."""
    cfg = baseline.config
    windows = hover_windows(log, cfg.hover)
    stream = _stream_like(log, baseline.source)
    if stream is None or not windows:
        return FlightResult(log.path, windows, "unknown", "no hover window", {}, {}, None)
    segs = cut_segments(stream, windows, baseline.segment_samples)
    group = baseline.group_size
    if len(segs) < group:
        seconds = baseline.segment_samples / baseline.rate_hz
        why = (f"{len(segs)} hover segment(s) of {seconds:.1f} s; a score needs {group} in a row "
               f"({cfg.group_s:g} s of steady hover)")
        return FlightResult(log.path, windows, "unknown", why, {}, {}, None)
    groups = len(segs) / group  # independent groups; the sliding ones overlap

    def score(axis: str) -> tuple[AxisScore, U8]:
        ref = baseline.axes[axis]
        grey = greys(segs.axes[axis], cfg.sdp, ref.value_range)
        sims = ref.group_similarities(grey)
        return (AxisScore(float(np.median(sims)), ref.threshold(groups), ref.suspect_below(groups),
                          tuple(sims), len(segs)), pattern(grey.sum(axis=0), len(grey)))

    # The axes are independent and numpy/OpenCV release the GIL in their loops: one thread each.
    with ThreadPoolExecutor(max_workers=len(AXES)) as pool:
        scored = dict(zip(AXES, pool.map(score, AXES), strict=True))
    scores = {axis: s for axis, (s, _) in scored.items()}
    binaries = {axis: b for axis, (_, b) in scored.items()}
    verdict, reason = flight_verdict(scores)
    stream_text = f"{segs.source}[{segs.instance}] at {segs.rate_hz:.0f} Hz"
    if segs.source != baseline.source:
        reason += f"; scored on {segs.source}, the baseline was built on {baseline.source}"
    return FlightResult(log.path, windows, verdict, reason, scores, binaries, stream_text)

"""FlightLogs -> baseline -> scored flights, with every parameter recorded for later recomputation."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from app.analysis import ENGINE_VERSION
from app.analysis.baseline import AxisBaseline, Range, build_axis, greys, pattern, robust_range
from app.analysis.display import density
from app.analysis.evidence import Evidence, unknown_reason
from app.analysis.features import Cut, FlightFeatures, extract
from app.analysis.hover import HoverConfig, HoverWindow
from app.analysis.prior import BETWEEN_FLIGHT_PRIOR, BETWEEN_FLOOR
from app.analysis.rotors import (
    RotorSummary,
    SecondOpinion,
    combine,
    raising_signals,
    second_opinion,
)
from app.analysis.sdp import SdpParams
from app.analysis.segments import AXES, Segments, evenly
from app.analysis.verdict import AxisScore, FlightVerdict, flight_verdict
from app.errors import AnalysisError
from app.logs.model import FlightLog

Mode = Literal["paper", "baseline"]
U8 = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class AnalysisConfig:
    """The defaults are chosen in docs/method.md from bench/evaluation.py and bench/prior.py."""

    mode: Mode = "baseline"
    segment_s: float = 2.0
    group_s: float = 16.0  # segments drawn as one pattern, from any of a flight's steady stretches
    sdp: SdpParams = field(default_factory=lambda: SdpParams(image_px=20))
    hover: HoverConfig = field(default_factory=HoverConfig)
    between_prior: tuple[float, float, float] = BETWEEN_FLIGHT_PRIOR  # x, y, z: times the within std
    between_floor: float = BETWEEN_FLOOR  # and never below this (similarity units)
    prior_weight: float = 2.0  # the prior counts as this many degrees of freedom of a measured spread
    thin_below_flights: int = 3  # a baseline of fewer flights can call a flight suspect, never fault
    # A flight is scored on at most this many segments (256 s of 2 s ones), evenly spread over its steady
    # flight: 16 independent groups settle a median, and a 10-minute hover stays within the speed budget.
    max_scored_segments: int = 128
    k_fault: float = 3.0
    k_suspect: float = 1.5  # with the prior's margin: chosen on the leave-flights-out grid (docs/method.md)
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
    flight_segments: tuple[int, ...] = ()  # each baseline flight's hover segments, in ``files`` order
    rotors: RotorSummary | None = None  # motor balance, VIBE and accel level of the healthy flights
    display: dict[str, U8] = field(default_factory=dict)  # per axis, for pictures (app.analysis.display)

    @property
    def group_size(self) -> int:
        return next(iter(self.axes.values())).group_size

    @property
    def flights(self) -> int:
        """Baseline flights that gave hover segments."""
        return sum(1 for n in self.flight_segments if n > 0) or 1

    @property
    def thin(self) -> bool:
        return self.flights < self.config.thin_below_flights

    def strength(self) -> dict[str, Any]:
        """How far the baseline can be trusted, and what would make it stronger."""
        more = self.config.thin_below_flights - self.flights
        words = {1: "one more healthy flight", 2: "two more healthy flights"}.get(
            more, f"{more} more healthy flights")
        measured = {a: b.between_measured for a, b in self.axes.items()}
        return {
            "flights": self.flights,
            "thin": self.thin,
            "between_flight_std": {a: round(b.between_std, 4) for a, b in self.axes.items()},
            "between_flight_measured": None if all(v is None for v in measured.values()) else
            {a: None if v is None else round(v, 4) for a, v in measured.items()},
            "advice": (f"the baseline is {self.flights} flight{'s' if self.flights > 1 else ''}: it can "
                       f"raise a suspicion but not confirm a fault; add {words} of this airframe to it"
                       if self.thin else None),
        }


@dataclass(frozen=True)
class FlightResult:
    file: str
    windows: list[HoverWindow]
    verdict: FlightVerdict
    reason: str
    axes: dict[str, AxisScore]
    binaries: dict[str, U8]  # the snowflake of all this flight's hover segments, per axis
    stream: str | None
    evidence: Evidence | None = None
    second: SecondOpinion | None = None
    display: dict[str, U8] = field(default_factory=dict)  # per axis, for pictures (app.analysis.display)


def _group_size(cfg: AnalysisConfig, samples: int, rate_hz: float) -> int:
    return max(1, int(round(cfg.group_s * rate_hz / samples)))


def _sized(cfg: AnalysisConfig, samples: int, group: int) -> AnalysisConfig:
    """The config with the image size its data calls for (``dots_per_pixel``)."""
    if cfg.dots_per_pixel is None:
        return cfg
    dots = 2 * cfg.sdp.arms * max(samples - cfg.sdp.lag, 0) * group
    px = int(np.clip(round(math.sqrt(dots / cfg.dots_per_pixel)), 8, cfg.max_image_px))
    return replace(cfg, sdp=replace(cfg.sdp, image_px=px))


class _Unfit(Exception):
    """Kept features cut for another stream or segment length than this baseline needs."""


def build_baseline(logs: Iterable[FlightLog], cfg: AnalysisConfig = AnalysisConfig()) -> Baseline:
    """A baseline from healthy flights; AnalysisError when they hold too little hover."""
    return read_baseline([_given(log) for log in logs], cfg)


def read_baseline(reads: Iterable[Callable[[], FlightLog]],
                  cfg: AnalysisConfig = AnalysisConfig()) -> Baseline:
    """``build_baseline`` from functions that each read one flight's log: only its features are kept, so
    one log at a time is held in memory."""
    cut = cut_of(cfg)

    def cutting(read: Callable[[], FlightLog]) -> Callable[[str | None, int], FlightFeatures]:
        return lambda source, samples: extract(read(), cut, source, samples or None)

    return _baseline((cutting(read) for read in reads), cfg)


def _given(log: FlightLog) -> Callable[[], FlightLog]:
    return lambda: log


def baseline_from_features(features: list[FlightFeatures],
                           cfg: AnalysisConfig = AnalysisConfig()) -> Baseline | None:
    """``build_baseline`` from the flights' kept features, the same to the last bit; None when one of
    them was cut for another stream or segment length than this baseline needs (read its log)."""
    cut = cut_of(cfg)

    def kept(found: FlightFeatures) -> Callable[[str | None, int], FlightFeatures]:
        def fitting(source: str | None, samples: int) -> FlightFeatures:
            if not found.fits(source, samples or found.own_samples, cut):
                raise _Unfit
            return found
        return fitting

    try:
        return _baseline((kept(f) for f in features), cfg)
    except _Unfit:
        return None


def _baseline(flights: Iterable[Callable[[str | None, int], FlightFeatures]],
              cfg: AnalysisConfig) -> Baseline:
    """The baseline of the flights, each ``flight(source, samples)`` giving one flight's features for the
    stream kind and segment length the flights before it chose (None, 0: not chosen yet)."""
    parts: list[Segments] = []
    summaries: list[RotorSummary] = []
    sizes: list[int] = []
    files: list[str] = []
    source: str | None = None
    samples = 0
    for flight in flights:
        features = flight(source, samples)
        files.append(features.file)
        segs = features.segments
        if segs is None:
            sizes.append(0)
            continue
        samples = samples or features.segment_samples
        sizes.append(len(segs))
        if len(segs):
            assert features.rotors is not None  # summarised wherever there are segments
            source = source or segs.source
            parts.append(segs)
            summaries.append(features.rotors)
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
    axes, display = {}, {}
    for axis, prior in zip(AXES, cfg.between_prior, strict=True):
        data = np.concatenate([p.axes[axis] for p in parts])
        value_range = robust_range(data) if cfg.mode == "baseline" else Range()
        axes[axis] = build_axis(data, cfg.sdp, value_range, group_size=group, between_ratio=prior,
                                between_floor=cfg.between_floor, k_fault=cfg.k_fault, k_suspect=cfg.k_suspect,
                                flights=[len(p) for p in parts], prior_weight=cfg.prior_weight)
        display[axis] = density(data, cfg.sdp, value_range)
    return Baseline(tuple(files), parts[0].source, rate, samples, cfg, axes, tuple(sizes), combine(summaries),
                    display)


def cut_of(cfg: AnalysisConfig) -> Cut:
    return Cut(cfg.hover, cfg.segment_s)


def features_for(log: FlightLog, baseline: Baseline | None) -> FlightFeatures:
    """What scoring the flight against ``baseline`` needs from the log (None: against none yet)."""
    if baseline is None:
        return extract(log, cut_of(AnalysisConfig()))
    return extract(log, cut_of(baseline.config), baseline.source, baseline.segment_samples)


def preview(features: FlightFeatures, cfg: AnalysisConfig = AnalysisConfig()) -> FlightResult:
    """A flight before its airframe has a baseline: its steady stretches and the evidence they hold, as a
    baseline of the default cut would count it. The reason is empty when a score would have enough;
    otherwise it names what is missing, as a scored flight's would."""
    report, rate, every = features.report, features.rate_hz, features.segments
    if every is None or rate is None:
        return FlightResult(features.file, report.windows, "unknown", unknown_reason(report, rate, None), {},
                            {}, None)
    segs = evenly(every, cfg.max_scored_segments)
    samples = features.segment_samples
    evidence = Evidence(report.steady_s, len(report.windows), len(segs), samples / rate,
                        _group_size(cfg, samples, rate))
    reason = "" if evidence.enough else unknown_reason(report, rate, evidence)
    return FlightResult(features.file, report.windows, "unknown", reason, {}, {}, None, evidence)


def analyze_flight(log: FlightLog, baseline: Baseline) -> FlightResult:
    """Score the flight's hover segments, from all its steady stretches together, against the baseline,
    per axis, then the flight."""
    return score_features(features_for(log, baseline), baseline)


def score_features(features: FlightFeatures, baseline: Baseline) -> FlightResult:
    """``analyze_flight`` from a flight's features; ValueError when they do not fit the baseline."""
    cfg = baseline.config
    if not features.fits(baseline.source, baseline.segment_samples, cut_of(cfg)):
        raise ValueError("the features were cut for another baseline")
    report, rate, every = features.report, features.rate_hz, features.segments
    windows = report.windows
    if every is None or rate is None:
        return FlightResult(features.file, windows, "unknown", unknown_reason(report, rate, None), {}, {},
                            None)
    segs = evenly(every, cfg.max_scored_segments)
    group = baseline.group_size
    evidence = Evidence(report.steady_s, len(windows), len(segs), baseline.segment_samples / rate, group)
    if not evidence.enough:
        return FlightResult(features.file, windows, "unknown", unknown_reason(report, rate, evidence), {}, {},
                            None, evidence)
    groups = len(segs) / group  # independent groups; the sliding ones overlap

    def score(axis: str) -> tuple[AxisScore, U8, U8]:
        ref = baseline.axes[axis]
        grey = greys(segs.axes[axis], cfg.sdp, ref.value_range)
        sims = ref.group_similarities(grey)
        return (AxisScore(float(np.median(sims)), ref.threshold(groups), ref.suspect_below(groups),
                          tuple(sims), len(segs)), pattern(grey.sum(axis=0), len(grey)),
                density(segs.axes[axis], cfg.sdp, ref.value_range))

    # the axes are independent and numpy/OpenCV release the GIL in their loops: one thread each
    with ThreadPoolExecutor(max_workers=len(AXES)) as pool:
        scored = dict(zip(AXES, pool.map(score, AXES), strict=True))
    scores = {axis: s for axis, (s, _, _) in scored.items()}
    binaries = {axis: b for axis, (_, b, _) in scored.items()}
    display = {axis: d for axis, (_, _, d) in scored.items()}
    assert features.rotors is not None  # summarised wherever there are segments
    second = second_opinion(features.rotors, baseline.rotors, features.motors)
    verdict, reason = with_second_opinion(*flight_verdict(scores, thin=baseline.thin), second)
    stream_text = f"{segs.source}[{segs.instance}] at {segs.rate_hz:.0f} Hz"
    if segs.source != baseline.source:
        reason += f"; scored on {segs.source}, the baseline was built on {baseline.source}"
    reason += "; " + agreement(verdict, second)
    return FlightResult(features.file, windows, verdict, reason, scores, binaries, stream_text, evidence,
                        second, display)


def with_second_opinion(verdict: FlightVerdict, reason: str,
                        second: SecondOpinion) -> tuple[FlightVerdict, str]:
    """The snowflake verdict, raised from healthy to suspect when a motor works far harder than in the
    baseline (a cut prop makes less thrust) or the spectrum holds a vibration line the baseline lacks;
    said in the reason. Nothing lowers a verdict."""
    raising = raising_signals(second)
    if verdict != "healthy" or not raising:
        return verdict, reason
    by = " and the ".join(_SIGNAL_WORDS[s.name] for s in raising)
    return "suspect", f"{reason}; raised to suspect by the {by} alone: " + "; ".join(s.text for s in raising)


def agreement(verdict: FlightVerdict, second: SecondOpinion) -> str:
    """Which of the other signals agree with the verdict; only a strong motor or spectrum signal raises it."""
    damaged = verdict in ("suspect", "fault")
    said = [s for s in second.signals if s.says != "no_data"]
    if not said:
        return "no other signal in the log to compare with"
    agree = [_SIGNAL_WORDS[s.name] for s in said if (s.says == "damage") == damaged]
    differ = [_SIGNAL_WORDS[s.name] for s in said if (s.says == "damage") != damaged]
    parts = ([f"agreeing: {', '.join(agree)}"] if agree else []) + (
        [f"disagreeing: {', '.join(differ)}"] if differ else [])
    return "second opinion " + "; ".join(parts)


_SIGNAL_WORDS = {"motor_outputs": "motor outputs", "rotor_line": "vibration spectrum", "vibe": "VIBE",
                 "accel_level": "accel level"}

"""What scoring a flight, or building a baseline from it, needs from its log: the hover report, every
steady segment of one accelerometer stream, and the rotors' summary.

They are kept when a flight is first analysed, so that a new baseline is built from them and scores
the flight again without reading its log. A baseline of another kind of stream or segment length, or
an engine with other hover rules, cannot use them: ``fits`` says so and the log is read again.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from app.analysis import ENGINE_VERSION
from app.analysis.evidence import MIN_RATE_HZ
from app.analysis.hover import HoverConfig, HoverReport, HoverWindow, hover_report
from app.analysis.rotors import RotorSummary, motor_count, summarize
from app.analysis.segments import AXES, Segments, cut_segments, segment_length
from app.errors import AnalysisError
from app.logs.model import AccelStream, FlightLog

FORMAT = 3  # of the stored bytes; bumped when they change


@dataclass(frozen=True)
class Cut:
    """How a flight is cut into segments: what a baseline and the stored features must share."""

    hover: HoverConfig
    segment_s: float


Stream = tuple[str, int]  # an accelerometer stream's source and instance


@dataclass(frozen=True)
class FlightFeatures:
    file: str
    cut: Cut
    report: HoverReport
    streams: tuple[Stream, ...]  # every accelerometer stream of the log
    best: Stream | None  # the one that resolves rotor vibration best
    stream: Stream | None  # the one cut below; None: the log has no accelerometer data
    rate_hz: float | None  # of ``stream``
    segment_samples: int  # asked for (the baseline's), or ``own_samples`` when there was no baseline
    own_samples: int  # the stream's own segment length (``segment_length``): a first baseline flight's
    segments: Segments | None  # every one of the windows; None: no stream fast enough, or no window
    rotors: RotorSummary | None
    motors: int | None

    def fits(self, source: str | None, segment_samples: int, cut: Cut) -> bool:
        """Whether these are the features the log gives for a baseline of this stream kind (None: the
        flight's best stream), segment length and cut."""
        same = sorted(s for s in self.streams if s[0] == source)
        wanted = same[0] if same else self.best
        return (cut == self.cut and self.stream == wanted
                and (self.segments is None or self.segment_samples == segment_samples))


def stream_like(log: FlightLog, source: str | None) -> AccelStream | None:
    """The baseline's kind of stream when the flight has it, else the best one it has."""
    same = [a for a in log.accel if a.source == source]
    return min(same, key=lambda a: a.instance) if same else log.best_accel()


def _key(stream: AccelStream | None) -> Stream | None:
    return None if stream is None else (stream.source, stream.instance)


def extract(log: FlightLog, cut: Cut, source: str | None = None,
            segment_samples: int | None = None) -> FlightFeatures:
    """The features of a flight for a baseline of ``source`` and ``segment_samples`` (None: no baseline
    yet, the best stream and its own segment length)."""
    report = hover_report(log, cut.hover)
    stream = stream_like(log, source)
    streams = tuple(sorted((a.source, a.instance) for a in log.accel))
    best = _key(log.best_accel()) if source is not None else _key(stream)
    rate = stream.rate_hz if stream is not None else None  # a median over every sample: once
    motors = motor_count(log)
    if stream is None or rate is None or rate < MIN_RATE_HZ or not report.windows:
        return FlightFeatures(log.path, cut, report, streams, best, _key(stream), rate, segment_samples or 0,
                              0, None, None, motors)
    own = segment_length(stream, cut.segment_s)
    samples = segment_samples or own
    segs = cut_segments(stream, report.windows, samples, rate)
    return FlightFeatures(log.path, cut, report, streams, best, _key(stream), rate, samples, own, segs,
                          summarize(log, report.windows, stream, segs), motors)


def to_bytes(features: FlightFeatures) -> bytes:
    """An .npz: the segments as the log held them (float32: nothing is lost), the rest JSON. Not
    compressed: accelerometer noise shrinks by about a tenth, for 0.3 s of a worker per 100 MB log and a
    slower load at every re-score (bench/features_store.py)."""
    meta: dict[str, Any] = {
        "format": FORMAT, "engine": ENGINE_VERSION, "file": features.file, "cut": asdict(features.cut),
        "report": {"windows": [asdict(w) for w in features.report.windows],
                   "rejected_s": features.report.rejected_s, "too_short_s": features.report.too_short_s,
                   "log_s": features.report.log_s},
        "streams": [list(k) for k in features.streams], "best": _listed(features.best),
        "stream": _listed(features.stream), "rate_hz": features.rate_hz,
        "segment_samples": features.segment_samples, "own_samples": features.own_samples,
        "motors": features.motors,
        "rotors": None if features.rotors is None else features.rotors.to_dict(),
        "segments": None if features.segments is None else
        {"source": features.segments.source, "instance": features.segments.instance,
         "rate_hz": features.segments.rate_hz},
    }
    arrays: dict[str, Any] = {} if features.segments is None else {
        axis: features.segments.axes[axis].astype(np.float32) for axis in AXES}
    out = io.BytesIO()
    np.savez(out, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), **arrays)
    return out.getvalue()


def _listed(stream: Stream | None) -> list[Any] | None:
    return None if stream is None else list(stream)


def _stream(item: list[Any]) -> Stream:
    return str(item[0]), int(item[1])


def _optional(item: list[Any] | None) -> Stream | None:
    return None if item is None else _stream(item)


def from_bytes(data: bytes) -> FlightFeatures:
    """Stored features; AnalysisError when they are unreadable or of another engine or format."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            meta = json.loads(npz["meta"].tobytes().decode())
            if meta.get("format") != FORMAT or meta.get("engine") != ENGINE_VERSION:
                raise AnalysisError("the stored features are of another engine")
            segs = meta["segments"]
            segments = None if segs is None else Segments(
                segs["source"], int(segs["instance"]), float(segs["rate_hz"]),
                {axis: npz[axis].astype(np.float64) for axis in AXES})
        cut = meta["cut"]
        report = meta["report"]
        return FlightFeatures(
            meta["file"], Cut(HoverConfig(**cut["hover"]), float(cut["segment_s"])),
            HoverReport([HoverWindow(**w) for w in report["windows"]], dict(report["rejected_s"]),
                        float(report["too_short_s"]), float(report["log_s"])),
            tuple(_stream(k) for k in meta["streams"]), _optional(meta["best"]), _optional(meta["stream"]),
            meta["rate_hz"], int(meta["segment_samples"]), int(meta["own_samples"]), segments,
            None if meta["rotors"] is None else RotorSummary.from_dict(meta["rotors"]), meta["motors"])
    except (OSError, EOFError, ValueError, KeyError, TypeError, zipfile.BadZipFile) as err:
        raise AnalysisError(f"the stored features cannot be read ({type(err).__name__})") from None

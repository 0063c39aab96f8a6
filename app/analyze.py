"""`propwatch analyze`: flights scored against a baseline, as the JSON of DESIGN.md or as text for people.

The document is built here from the shapes in ``app/analysis/document.py``, which the service uses
too; the REST API returns one flight of it, with its engine and baseline blocks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from app.analysis.document import baseline_dict, engine_dict, number, second_opinion_dict, suspect_rotor
from app.analysis.pipeline import AnalysisConfig, Baseline, FlightResult, analyze_flight, build_baseline
from app.errors import LogFormatError
from app.logs import read_log

AnalysisMode = Literal["paper", "baseline"]
Status = Literal["ok", "no_hover", "unreadable"]
MODES: tuple[AnalysisMode, ...] = ("paper", "baseline")


@dataclass(frozen=True)
class FlightOutcome:
    """One flight given on the command line: its result, or why it could not be read."""

    path: str
    result: FlightResult | None = None
    error: str | None = None

    @property
    def status(self) -> Status:
        if self.result is None:
            return "unreadable"
        return "ok" if self.result.axes else "no_hover"

    @property
    def reason(self) -> str:
        return self.result.reason if self.result is not None else self.error or "unreadable"


def load_baseline(paths: Sequence[str | Path], mode: AnalysisMode | None = None) -> Baseline:
    """A baseline from healthy logs: LogFormatError if one is unreadable, AnalysisError if too short."""
    logs = []
    for path in paths:
        try:
            logs.append(read_log(path))
        except LogFormatError as err:
            raise LogFormatError(f"baseline {Path(path).name}: {err}") from None
    return build_baseline(logs, AnalysisConfig() if mode is None else AnalysisConfig(mode=mode))


def score_flight(path: str | Path, baseline: Baseline) -> FlightOutcome:
    """Score one log; an unreadable one is an outcome too, so the other flights still get scored."""
    try:
        log = read_log(path)
    except LogFormatError as err:
        return FlightOutcome(str(path), error=str(err))
    return FlightOutcome(str(path), analyze_flight(log, baseline))


def flight_dict(outcome: FlightOutcome) -> dict[str, Any]:
    result = outcome.result
    windows = result.windows if result is not None else []
    scores = result.axes if result is not None else {}
    axes = {
        axis: {
            # Pearson r is clipped at 0 upstream; the clip at 1 only absorbs float rounding.
            "similarity": min(1.0, max(0.0, number(score.similarity, f"similarity ({axis})"))),
            "threshold": number(score.threshold, f"threshold ({axis})"),
            "verdict": score.verdict,
        }
        for axis, score in scores.items()
    }
    return {
        "file": Path(outcome.path).name,
        "status": outcome.status,
        "error": outcome.error,
        "hover_windows": [{"start_s": round(w.start_s, 3), "end_s": round(w.end_s, 3)} for w in windows],
        "axes": axes,
        "verdict": result.verdict if result is not None else "unknown",
        "reason": outcome.reason,
        "evidence": result.evidence.as_dict() if result is not None and result.evidence else None,
        "second_opinion": second_opinion_dict(result.second) if result is not None else None,
        "suspect_rotor": suspect_rotor(result) if result is not None else None,
    }


def analysis_report(baseline: Baseline, outcomes: Sequence[FlightOutcome]) -> dict[str, Any]:
    """The ``analyze --json`` document."""
    return {
        "engine": engine_dict(baseline.config),
        "baseline": baseline_dict(baseline),
        "flights": [flight_dict(o) for o in outcomes],
    }


def format_text(report: dict[str, Any], reasons: Sequence[str]) -> str:
    """One line per flight: verdict, file, similarity/threshold per axis, and the reason."""
    engine, base = report["engine"], report["baseline"]
    thresholds = "  ".join(f"{a} {v['threshold']:.3f}" for a, v in base["axes"].items())
    lines = [
        f"baseline {', '.join(base['files'])} (mode {engine['mode']}, engine {engine['version']})",
        f"  thresholds  {thresholds}  (for the shortest hover scored; a longer hover gets a tighter one)",
    ]
    if base["strength"]["advice"]:
        lines.append(f"  note: {base['strength']['advice']}")
    width = max((len(f["file"]) for f in report["flights"]), default=0)
    for flight, reason in zip(report["flights"], reasons, strict=True):
        if flight["status"] == "ok":
            scores = "  ".join(f"{a} {s['similarity']:.3f}/{s['threshold']:.3f}"
                               for a, s in flight["axes"].items())
            used = flight["evidence"]["used_s"]
            rotor = f"  inspect motor {flight['suspect_rotor']} first" if flight["suspect_rotor"] else ""
            detail = f"{scores}  ({used:.0f} s of steady flight){rotor}  {reason}"
        else:
            detail = f"{flight['status'].replace('_', ' ')}: {reason}"
        lines.append(f"{flight['verdict']:<8} {flight['file']:<{width}}  {detail}")
    return "\n".join(lines)

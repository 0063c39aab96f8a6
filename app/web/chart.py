"""The data of an airframe's similarity chart, drawn in the browser by static/history_chart.js (uPlot).

The flights shown (one page of the history), oldest first, evenly spaced: a month without flights does
not squash the days with many. Per flight its verdict, link, per-axis similarity and the threshold it
was judged by; each baseline sits at the newest flight it was made from.
"""

from __future__ import annotations

from typing import Any

from app.db.models import Baseline
from app.services.history import AirframeHistory, FlightEntry

AXES = ("x", "y", "z")


def _threshold(entry: FlightEntry, axis: str) -> float | None:
    if entry.analysis is None:
        return None
    return next((a.threshold for a in entry.analysis.axes if a.axis == axis), None)


def _at(baseline: Baseline, scored: list[FlightEntry]) -> float:
    """The index of the newest flight the baseline was made from: the flights up to there were the
    healthy ones (between two flights when none of its flights is shown)."""
    at = {f.log.id: i for i, f in enumerate(scored)}
    sources = [at[s.log_id] for s in baseline.sources if s.log_id in at]
    index = max(sources) if sources else sum(f.when <= baseline.created_at for f in scored) - 0.5
    return float(min(max(index, 0), len(scored) - 1))


def chart_data(history: AirframeHistory) -> dict[str, Any]:
    """JSON-ready: ``flights`` (oldest first) and ``baselines``; no flights when none is scored."""
    scored = [f for f in reversed(history.flights) if any(f.similarity(a) is not None for a in AXES)]
    flights = [{"href": f"/flights/{f.log.id}", "file": f.log.original_name,
                "when": f"{f.when:%Y-%m-%d %H:%M} UTC", "verdict": f.verdict,
                **{axis: f.similarity(axis) for axis in AXES},
                **{f"{axis}_threshold": _threshold(f, axis) for axis in AXES}} for f in scored]
    baselines = [{"at": _at(b, scored), "label": f"baseline {b.id}{' (active)' if b.active else ''}"}
                 for b in sorted(history.baselines, key=lambda b: (b.created_at, b.id))] if scored else []
    return {"flights": flights, "baselines": baselines}

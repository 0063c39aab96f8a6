"""The data of an airframe's similarity chart, drawn in the browser by static/history_chart.js (uPlot).

The flights shown (one page of the history), oldest first, evenly spaced: a month without flights does
not squash the days with many. Per flight its verdict, link, per-axis similarity and the threshold it
was judged by; each baseline sits at the newest flight it was made from.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from app.db.models import Baseline, MaintenanceEvent
from app.services import maintenance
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
    if sources:
        return float(max(sources))
    return _when(baseline.created_at, scored)


def _when(at: datetime, scored: list[FlightEntry]) -> float:
    """Between the flights flown before and after ``at``; outside the flights shown, at their edge."""
    index = sum(f.when <= at for f in scored) - 0.5
    return float(min(max(index, 0), len(scored) - 1))


def chart_data(history: AirframeHistory, events: list[MaintenanceEvent] | None = None,
               newest: bool = True) -> dict[str, Any]:
    """JSON-ready: ``flights`` (oldest first), ``baselines`` and maintenance ``events`` placed among
    them by date (on the ``newest`` page also those after its last flight, at its right edge);
    nothing when no flight is scored."""
    scored = [f for f in reversed(history.flights) if any(f.similarity(a) is not None for a in AXES)]
    flights = [{"href": f"/flights/{f.log.id}", "file": f.log.original_name,
                "when": f"{f.when:%Y-%m-%d %H:%M} UTC", "verdict": f.verdict,
                **{axis: f.similarity(axis) for axis in AXES},
                **{f"{axis}_threshold": _threshold(f, axis) for axis in AXES}} for f in scored]
    if not scored:
        return {"flights": [], "baselines": [], "events": []}
    baselines = [{"at": _at(b, scored), "label": f"baseline {b.id}{' (active)' if b.active else ''}"}
                 for b in sorted(history.baselines, key=lambda b: (b.created_at, b.id))
                 if b.state == "ready"]  # one being built, or that could not be, was never a baseline
    last = None if newest else scored[-1].when
    shown = [e for e in events or [] if scored[0].when <= e.done_at and (last is None or e.done_at <= last)]
    marks = [{"at": _when(e.done_at, scored), "label": maintenance.describe(e), "kind": e.kind}
             for e in sorted(shown, key=lambda e: (e.done_at, e.id))]
    return {"flights": flights, "baselines": baselines, "events": marks}

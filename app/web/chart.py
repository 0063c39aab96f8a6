"""The geometry of an airframe's similarity chart, computed here so the ``_chart.html`` macro only draws.

x is the flights in time order, y the per-axis similarity in [0, 1]; each axis has its similarity line
and a dashed line of the thresholds its flights were judged by; each baseline is a vertical line at the
newest flight it was made from.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.db.models import Baseline
from app.services.history import AirframeHistory, FlightEntry

AXES = ("x", "y", "z")
WIDTH, HEIGHT = 760, 260
LEFT, RIGHT, TOP, BOTTOM = 44, 16, 14, 34  # margins in px, room for the tick labels
PAD = 14  # between the plot's edge and the first and last flight
Y_TICKS = (0.0, 0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class Point:
    x: float
    y: float
    label: str  # the tooltip
    href: str


@dataclass(frozen=True)
class Series:
    axis: str
    points: list[Point]
    threshold_points: str  # an SVG ``points`` attribute

    @property
    def line(self) -> str:
        return " ".join(f"{p.x:.1f},{p.y:.1f}" for p in self.points)


@dataclass(frozen=True)
class Marker:
    x: float
    label: str
    anchor: str  # of its label: "start" or "end", so it stays inside the chart


@dataclass(frozen=True)
class Tick:
    pos: float
    label: str
    anchor: str


@dataclass(frozen=True)
class Chart:
    series: list[Series]
    baselines: list[Marker]
    x_ticks: list[Tick]
    y_ticks: list[Tick]
    width: int = WIDTH
    height: int = HEIGHT
    left: int = LEFT
    top: int = TOP
    right_edge: int = WIDTH - RIGHT
    bottom_edge: int = HEIGHT - BOTTOM

    @property
    def empty(self) -> bool:
        return not any(s.points for s in self.series)


def _y(similarity: float) -> float:
    clamped = min(max(similarity, 0.0), 1.0)
    return TOP + (1.0 - clamped) * (HEIGHT - TOP - BOTTOM)


def _x(index: float, count: int) -> float:
    """Flights evenly spaced in time order: a month without flights does not squash the days with many."""
    if count == 1:
        return (LEFT + WIDTH - RIGHT) / 2
    return LEFT + PAD + index / (count - 1) * (WIDTH - LEFT - RIGHT - 2 * PAD)


def _anchor(x: float) -> str:
    return "end" if x > WIDTH * 0.75 else "start"


def _threshold(entry: FlightEntry, axis: str) -> float | None:
    if entry.analysis is None:
        return None
    return next((a.threshold for a in entry.analysis.axes if a.axis == axis), None)


def _series(axis: str, scored: list[FlightEntry]) -> Series:
    points, thresholds = [], []
    for i, f in enumerate(scored):
        similarity, threshold = f.similarity(axis), _threshold(f, axis)
        if similarity is None:
            continue
        x = _x(i, len(scored))
        limit = f" (threshold {threshold:.3f})" if threshold is not None else ""
        points.append(Point(x, _y(similarity), f"{axis}: {similarity:.3f}{limit}, {f.verdict}, "
                            f"{f.log.original_name}, {f.when:%Y-%m-%d %H:%M} UTC", f"/flights/{f.log.id}"))
        if threshold is not None:
            thresholds.append(f"{x:.1f},{_y(threshold):.1f}")
    return Series(axis, points, " ".join(thresholds))


def _marker(baseline: Baseline, scored: list[FlightEntry]) -> Marker:
    """At the newest flight the baseline was made from: the flights up to there were the healthy ones."""
    at = {f.log.id: i for i, f in enumerate(scored)}
    sources = [at[s.log_id] for s in baseline.sources if s.log_id in at]
    index = max(sources) if sources else sum(f.when <= baseline.created_at for f in scored) - 0.5
    x = _x(min(max(index, 0), len(scored) - 1), len(scored))
    return Marker(x, f"baseline {baseline.id}{' (active)' if baseline.active else ''}", _anchor(x))


def similarity_chart(history: AirframeHistory) -> Chart:
    """Per-axis similarity and threshold of the scored flights shown (one page of them), oldest on the
    left."""
    scored = [f for f in reversed(history.flights) if any(f.similarity(a) is not None for a in AXES)]
    y_ticks = [Tick(_y(v), f"{v:.2f}", "end") for v in Y_TICKS]
    if not scored:
        return Chart([Series(a, [], "") for a in AXES], [], [], y_ticks)
    n = len(scored)
    picks = sorted({0, n // 2, n - 1}) if n > 2 else list(range(n))
    x_ticks = [Tick(_x(i, n), f"{scored[i].when:%Y-%m-%d}",
                    "middle" if n == 1 else "start" if i == 0 else "end" if i == n - 1 else "middle")
               for i in picks]
    markers = [_marker(b, scored) for b in sorted(history.baselines, key=lambda b: (b.created_at, b.id))]
    return Chart([_series(a, scored) for a in AXES], markers, x_ticks, y_ticks)

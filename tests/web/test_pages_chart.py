"""The geometry of the airframe page's similarity chart, from stored rows (no database, no server)."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from app.db.models import Airframe, Analysis, AxisResult, Baseline, BaselineLog, FlightLog
from app.services.history import AirframeHistory, FlightEntry
from app.web.chart import HEIGHT, LEFT, RIGHT, TOP, WIDTH, similarity_chart

START = datetime(2024, 5, 1, 9, 0, tzinfo=UTC)


def flight(log_id: int, day: int, z: float | None) -> FlightEntry:
    log = FlightLog(id=log_id, original_name=f"f{log_id}.bin", flight_start_utc=START + timedelta(days=day),
                    uploaded_at=START, flown_at=START + timedelta(days=day))
    if z is None:
        return FlightEntry(log, None, "queued")
    analysis = Analysis(id=log_id, verdict="fault" if z < 0.6 else "healthy")
    analysis.axes = [AxisResult(axis=a, similarity=s, threshold=0.6, verdict="healthy")
                     for a, s in (("x", 0.9), ("y", 0.8), ("z", z))]
    return FlightEntry(log, analysis, "done")


def baseline(baseline_id: int, sources: list[int], active: bool) -> Baseline:
    stored = Baseline(id=baseline_id, created_at=START + timedelta(days=400), active=active)
    stored.sources = [BaselineLog(log_id=i) for i in sources]
    return stored


def history(flights: list[FlightEntry], baselines: list[Baseline]) -> AirframeHistory:
    return AirframeHistory(Airframe(id=1, name="Quad"), sorted(flights, key=lambda f: f.when, reverse=True),
                           baselines)


def test_flights_are_spaced_evenly_in_time_order_and_unscored_ones_left_out() -> None:
    chart = similarity_chart(history([flight(1, 0, 0.9), flight(2, 1, 0.85), flight(3, 90, 0.5),
                                      flight(4, 91, None)], []))
    z = next(s for s in chart.series if s.axis == "z")
    xs = [p.x for p in z.points]
    assert xs == sorted(xs) and len(xs) == 3
    assert abs((xs[1] - xs[0]) - (xs[2] - xs[1])) < 1e-9  # a 90-day gap takes no more room than a day
    assert LEFT < xs[0] and xs[-1] < WIDTH - RIGHT
    assert [p.href for p in z.points] == ["/flights/1", "/flights/2", "/flights/3"]
    assert z.points[2].y > z.points[0].y  # lower similarity is lower on the chart
    assert "z: 0.500 (threshold 0.600), fault, f3.bin" in z.points[2].label
    assert len(z.threshold_points.split()) == 3
    assert [t.label for t in chart.x_ticks] == ["2024-05-01", "2024-05-02", "2024-07-30"]


def test_a_baseline_is_marked_at_the_newest_flight_it_was_made_from() -> None:
    flights = [flight(1, 0, 0.9), flight(2, 1, 0.9), flight(3, 2, 0.5)]
    chart = similarity_chart(history(flights, [baseline(2, [1, 2], True), baseline(1, [1], False)]))
    x_of = {p.href: p.x for p in chart.series[0].points}
    assert [(m.x, m.label) for m in chart.baselines] == [(x_of["/flights/1"], "baseline 1"),
                                                         (x_of["/flights/2"], "baseline 2 (active)")]


def test_one_flight_sits_in_the_middle_and_similarity_stays_in_the_plot() -> None:
    chart = similarity_chart(history([flight(1, 0, 1.7)], []))
    point = chart.series[2].points[0]
    assert point.x == (LEFT + WIDTH - RIGHT) / 2 and point.y == TOP
    assert len(chart.x_ticks) == 1 and chart.height == HEIGHT


def test_no_scored_flight_gives_an_empty_chart() -> None:
    assert similarity_chart(history([flight(1, 0, None)], [])).empty
    assert similarity_chart(history([], [])).empty

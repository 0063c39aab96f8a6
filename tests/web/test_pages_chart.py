"""The data of the airframe page's similarity chart, from stored rows (no database, no server); the
browser drawing it is in tests/web/test_layout.py."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from app.db.models import Airframe, Analysis, AxisResult, Baseline, BaselineLog, FlightLog
from app.services.history import AirframeHistory, FlightEntry
from app.web.chart import chart_data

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


def baseline(baseline_id: int, sources: list[int], active: bool, state: str = "ready") -> Baseline:
    stored = Baseline(id=baseline_id, created_at=START + timedelta(days=400), active=active, state=state)
    stored.sources = [BaselineLog(log_id=i) for i in sources]
    return stored


def history(flights: list[FlightEntry], baselines: list[Baseline]) -> AirframeHistory:
    return AirframeHistory(Airframe(id=1, name="Quad"), sorted(flights, key=lambda f: f.when, reverse=True),
                           baselines)


def test_scored_flights_come_oldest_first_with_their_verdict_link_and_thresholds() -> None:
    data = chart_data(history([flight(1, 0, 0.9), flight(2, 1, 0.85), flight(3, 90, 0.5),
                               flight(4, 91, None)], []))
    flights = data["flights"]
    assert [f["href"] for f in flights] == ["/flights/1", "/flights/2", "/flights/3"]  # unscored left out
    assert [f["verdict"] for f in flights] == ["healthy", "healthy", "fault"]
    assert flights[2] | {} == {"href": "/flights/3", "file": "f3.bin", "when": "2024-07-30 09:00 UTC",
                              "verdict": "fault", "x": 0.9, "y": 0.8, "z": 0.5, "x_threshold": 0.6,
                              "y_threshold": 0.6, "z_threshold": 0.6}


def test_a_baseline_sits_at_the_newest_flight_it_was_made_from() -> None:
    flights = [flight(1, 0, 0.9), flight(2, 1, 0.9), flight(3, 2, 0.5)]
    made = [baseline(2, [1, 2], True), baseline(1, [1], False), baseline(3, [9], False),
            baseline(4, [3], False, "building"), baseline(5, [3], False, "failed")]
    data = chart_data(history(flights, made))
    # baseline 3 was made from a flight not on this page: placed by its date, here after them all;
    # 4 and 5 were never made
    assert data["baselines"] == [{"at": 0.0, "label": "baseline 1"},
                                 {"at": 1.0, "label": "baseline 2 (active)"},
                                 {"at": 2.0, "label": "baseline 3"}]


def test_no_scored_flight_gives_no_chart() -> None:
    empty = {"flights": [], "baselines": [], "events": []}
    assert chart_data(history([flight(1, 0, None)], [baseline(1, [1], True)])) == empty
    assert chart_data(history([], [])) == empty

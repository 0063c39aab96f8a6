"""The maintenance log on SQLite and PostgreSQL: a propeller change retires the baseline, the flights
after it say why they are not judged, the new baseline must come from flights flown since, and the
flights before the change keep the verdicts they were given."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.models import Baseline, FlightLog
from app.errors import InputError, NotFoundError
from app.services import baselines, maintenance
from app.sim.simulator import FlightOptions, simulate_flight
from app.worker import run_worker
from tests.services.conftest import analyses_of, ingest_file

DAY = datetime(2026, 1, 1, 9, 0, tzinfo=UTC)


def _flight(folder: Path, name: str, day: int, **options: object) -> Path:
    path = folder / name
    simulate_flight(path, FlightOptions(start_utc=DAY + timedelta(days=day), **options))  # type: ignore[arg-type]
    return path


def test_a_propeller_change_asks_for_a_new_baseline_from_the_flights_flown_since(
        factory: sessionmaker[Session], settings: Settings, tmp_path: Path) -> None:
    before = ingest_file(factory, settings, _flight(tmp_path, "before.bin", 0, seed=1))
    damaged = ingest_file(factory, settings, _flight(tmp_path, "damaged.bin", 4, seed=3, imbalance_gmm=80.0,
                                                     rotor=3))
    assert run_worker(settings, idle_exit=True, factory=factory) == 2
    with factory() as session:
        airframe_id = session.get_one(FlightLog, before).airframe_id
        assert airframe_id is not None
        old = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                     log_ids=[before], note="", actor="tests").id
    assert run_worker(settings, idle_exit=True, factory=factory) == 2
    judged = analyses_of(factory, damaged)[-1]
    assert judged.baseline_id == old and judged.verdict in ("suspect", "fault")

    with factory() as session:
        event = maintenance.record(session=session, airframe_id=airframe_id, kind="propeller", rotor=3,
                                   note="chipped tip", done_at=DAY + timedelta(days=5), actor="crew")
        assert event.retired_baseline_id == old and not session.get_one(Baseline, old).active
        assert maintenance.describe(event) == "propeller changed on motor 3 on 2026-01-06"

    after = ingest_file(factory, settings, _flight(tmp_path, "after.bin", 7, seed=5))
    assert run_worker(settings, idle_exit=True, factory=factory) == 1
    waiting = analyses_of(factory, after)[-1]
    assert (waiting.status, waiting.verdict) == ("no_baseline", "unknown")
    assert waiting.reason.startswith("propeller changed on motor 3 on 2026-01-06: the old baseline no longer "
                                     "applies; mark healthy flights flown since as the new baseline")

    with factory() as session, pytest.raises(InputError, match="flown before the propeller changed"):
        baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                               log_ids=[before, after], note="", actor="tests")
    with factory() as session:
        new = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                     log_ids=[after], note="new props", actor="tests").id
    assert run_worker(settings, idle_exit=True, factory=factory) == 1  # only the flights flown since
    assert analyses_of(factory, after)[-1].baseline_id == new
    assert analyses_of(factory, damaged)[-1].id == judged.id  # flew the old props: its verdict stands


def test_events_are_checked_and_listed_a_page_at_a_time(factory: sessionmaker[Session], settings: Settings,
                                                        tmp_path: Path) -> None:
    log_id = ingest_file(factory, settings, _flight(tmp_path, "one.bin", 0, seed=1))
    run_worker(settings, idle_exit=True, factory=factory)
    with factory() as session:
        airframe_id = session.get_one(FlightLog, log_id).airframe_id
        assert airframe_id is not None
        refused = [{"kind": "repainted"}, {"kind": "motor", "rotor": 13},
                   {"kind": "other", "note": "x" * 2001},
                   {"kind": "other", "done_at": datetime.now(UTC) + timedelta(days=1)},
                   {"kind": "other", "done_at": datetime(2026, 1, 1)}]
        for fields in refused:
            with pytest.raises(InputError):
                maintenance.record(session=session, airframe_id=airframe_id, **{  # type: ignore[arg-type]
                    "rotor": None, "note": "", "done_at": None, "actor": "crew", **fields})
            session.rollback()
        with pytest.raises(NotFoundError):
            maintenance.record(session=session, airframe_id=999, kind="other", rotor=None, note="",
                               done_at=None, actor="crew")
        session.rollback()
        made = [maintenance.record(session=session, airframe_id=airframe_id, kind="inspection", rotor=None,
                                   note=f"check {n}", done_at=None, actor="crew").id for n in range(5)]
        first = maintenance.events(session=session, airframe_id=airframe_id, limit=2)
        second = maintenance.events(session=session, airframe_id=airframe_id, before=first[-1].id, limit=2)
        third = maintenance.events(session=session, airframe_id=airframe_id, before=second[-1].id, limit=2)
        assert [e.id for e in first + second + third] == sorted(made, reverse=True)
        assert maintenance.last_change(session=session, airframe_id=airframe_id) is None  # inspections only

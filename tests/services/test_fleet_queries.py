"""The fleet (page and GET /api/v1/airframes) is read in the same number of SQL statements whatever the
fleet holds, and says for each airframe what its flights say: count, newest flight, its verdict and job
state, the trend of the newest eight. On SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import Engine, select
from sqlalchemy.orm import Session, sessionmaker

from app.db.models import Airframe, Analysis, FlightLog, Job
from app.services import history
from tests.statements import counted

START = datetime(2026, 6, 1, tzinfo=UTC)
VERDICTS = ["healthy", "suspect", "fault", "healthy", "unknown"]


def _seed(factory: sessionmaker[Session], airframes: int, flights: int, offset: int) -> dict[str, Any]:
    """``airframes`` x ``flights`` logs, each re-scored once (two analyses, the later one counts) and
    with a job; returns what the fleet must show per airframe name."""
    expected: dict[str, Any] = {}
    with factory() as session:
        for a in range(airframes):
            frame = Airframe(name=f"frame-{offset + a}")
            session.add(frame)
            session.flush()
            flown = []
            for f in range(flights):
                # flight times out of upload order; every fourth log has no flight time (upload time counts)
                when = START + timedelta(days=(f * 7) % flights, hours=a)
                log = FlightLog(sha256=f"{offset + a:08d}{f:08d}".ljust(64, "0"), original_name=f"{f}.bin",
                                size_bytes=1, format="dataflash-bin", airframe_id=frame.id,
                                uploaded_at=when if f % 4 == 0 else START,
                                flight_start_utc=None if f % 4 == 0 else when, flown_at=when)
                session.add(log)
                session.flush()
                verdict = VERDICTS[(a + f) % len(VERDICTS)]
                for v in ("healthy", verdict):
                    session.add(Analysis(log_id=log.id, engine_version="0.4", params={}, status="ok",
                                         verdict=v, reason="", hover_windows=[]))
                session.add(Job(kind="analyze", log_id=log.id, status="done" if f else "queued"))
                flown.append((when, log.id, verdict, "done" if f else "queued"))
            flown.sort(reverse=True)
            newest = flown[0]
            expected[frame.name] = {"flights": flights, "last": newest[1], "verdict": newest[2],
                                    "status": newest[3], "trend": [v for _, _, v, _ in reversed(flown[:8])]}
        session.commit()
    return expected


def _statements(engine: Engine, factory: sessionmaker[Session]) -> tuple[int, list[tuple[Any, ...]]]:
    with counted(engine) as seen, factory() as session:
        rows = history.fleet(session=session)
        shown = [(r.airframe.name, r.flights, r.last.log.id if r.last else None, r.verdict,
                  r.last.status if r.last else None, r.trend) for r in rows]
    return len(seen), shown


def test_the_fleet_costs_the_same_statements_for_any_number_of_flights(
        engine: Engine, factory: sessionmaker[Session]) -> None:
    expected = _seed(factory, airframes=2, flights=3, offset=0)
    small, shown_small = _statements(engine, factory)
    expected |= _seed(factory, airframes=6, flights=25, offset=100)
    with factory() as session:
        session.add(Airframe(name="never-flown"))
        session.commit()
    large, shown_large = _statements(engine, factory)
    assert small == large <= 7
    assert len(shown_small) == 2
    by_name = {name: (flights, last, verdict, status, trend)
               for name, flights, last, verdict, status, trend in shown_large}
    assert by_name.pop("never-flown") == (0, None, "unknown", None, [])
    for name, want in expected.items():
        assert by_name[name] == tuple(want[k] for k in ("flights", "last", "verdict", "status", "trend"))
    severities = [history.SEVERITY[verdict] for _, _, _, verdict, _, _ in shown_large]
    assert severities == sorted(severities, reverse=True)  # worst first


def test_one_airframe_costs_the_same_statements_as_the_fleet_does(engine: Engine,
                                                                 factory: sessionmaker[Session]) -> None:
    expected = _seed(factory, airframes=3, flights=12, offset=0)
    with factory() as session:
        ids = {a.name: a.id for a in session.scalars(select(Airframe))}
    with counted(engine) as seen, factory() as session:
        one = history.summary(session=session, airframe_id=ids["frame-1"])
    want = expected["frame-1"]
    assert (one.flights, one.last.log.id if one.last else None, one.verdict, one.trend) == (
        want["flights"], want["last"], want["verdict"], want["trend"])
    assert len(seen) <= 7


def test_an_airframe_history_costs_the_same_statements_for_any_number_of_flights(
        engine: Engine, factory: sessionmaker[Session]) -> None:
    counts = []
    for flights, offset in ((3, 0), (30, 100)):
        _seed(factory, airframes=1, flights=flights, offset=offset)
        with factory() as session:
            frame_id = session.scalars(select(Airframe.id).where(Airframe.name == f"frame-{offset}")).one()
        with counted(engine) as seen, factory() as session:
            record = history.history(session=session, airframe_id=frame_id)
            verdicts = [f.verdict for f in record.flights]
            axes = [f.similarity("z") for f in record.flights]
        assert len(verdicts) == flights and axes == [None] * flights
        counts.append(len(seen))
    assert counts[0] == counts[1]


def test_the_fleet_page_lists_the_newest_logs_without_an_airframe_and_counts_them(
        factory: sessionmaker[Session]) -> None:
    with factory() as session:
        for n in range(history.UNASSIGNED_SHOWN + 7):
            session.add(FlightLog(sha256=f"{n:064d}", original_name=f"{n}.bin", size_bytes=1,
                                  format="dataflash-bin", flown_at=START + timedelta(minutes=n)))
        session.commit()
        shown = history.unassigned(session=session)
    assert shown.total == history.UNASSIGNED_SHOWN + 7
    assert [e.log.original_name for e in shown.newest] == [
        f"{n}.bin" for n in reversed(range(7, history.UNASSIGNED_SHOWN + 7))]


def test_the_queue_header_counts_waiting_and_running_jobs_only(factory: sessionmaker[Session]) -> None:
    with factory() as session:
        for n, status in enumerate(["queued", "queued", "running", "done", "done", "failed"]):
            log = FlightLog(sha256=f"{n:064d}", original_name=f"{n}.bin", size_bytes=1,
                            format="dataflash-bin")
            session.add(log)
            session.flush()
            session.add(Job(kind="analyze", log_id=log.id, status=status))
        session.commit()
        assert history.counts(session=session) == {"queued": 2, "running": 1}

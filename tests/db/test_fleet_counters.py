"""The counters the database keeps for the fleet page (revision f8b0c2d4e6a7): each airframe's number of
logs and each log's latest analysis, backfilled by the migration and kept by triggers through every kind
of write the services make (ORM inserts and deletes with their cascades, a bulk move when airframes
merge, an airframe deleted). On SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import UTC, datetime

from alembic.script import ScriptDirectory
from sqlalchemy import Connection, Engine, delete, func, inspect, select, text, update
from sqlalchemy.orm import Session

from app.db.migrate import alembic_config, downgrade, upgrade
from app.db.models import Airframe, Analysis, FlightLog

COUNTERS = "f8b0c2d4e6a7"


def _kept(conn: Connection) -> tuple[dict[int, int], dict[int, tuple[int | None, str | None]]]:
    flights = dict(conn.execute(select(Airframe.id, Airframe.flights)).all())
    latest = {i: (a, v) for i, a, v in conn.execute(
        select(FlightLog.id, FlightLog.latest_analysis_id, FlightLog.latest_verdict))}
    return flights, latest


def _counted(conn: Connection) -> tuple[dict[int, int], dict[int, tuple[int | None, str | None]]]:
    """The same, counted and searched the slow way."""
    per_frame = dict(conn.execute(select(FlightLog.airframe_id, func.count())
                                  .group_by(FlightLog.airframe_id)).all())
    flights = {i: per_frame.get(i, 0) for i in conn.scalars(select(Airframe.id))}
    newest = dict(conn.execute(select(Analysis.log_id, func.max(Analysis.id))
                               .group_by(Analysis.log_id)).all())
    verdicts = dict(conn.execute(select(Analysis.id, Analysis.verdict)).all())
    latest: dict[int, tuple[int | None, str | None]] = {}
    for log_id in conn.scalars(select(FlightLog.id)):
        analysis = newest.get(log_id)
        latest[log_id] = (analysis, None if analysis is None else verdicts[analysis])
    return flights, latest


def _agree(engine: Engine) -> tuple[dict[int, int], dict[int, tuple[int | None, str | None]]]:
    with engine.connect() as conn:
        kept = _kept(conn)
        assert kept == _counted(conn)
        return kept


def _log(n: int, airframe_id: int | None) -> FlightLog:
    return FlightLog(sha256=f"{n:064d}", original_name=f"{n}.bin", size_bytes=1, format="dataflash-bin",
                     airframe_id=airframe_id)


def _analysis(log_id: int, verdict: str) -> Analysis:
    return Analysis(log_id=log_id, engine_version="0.5", params={}, status="ok", verdict=verdict, reason="",
                    hover_windows=[])


def test_the_migration_backfills_the_counters_and_its_downgrade_removes_them(empty_engine: Engine) -> None:
    before = ScriptDirectory.from_config(alembic_config("sqlite://")).get_revision(COUNTERS).down_revision
    assert isinstance(before, str)
    upgrade(empty_engine, before)
    now = datetime.now(UTC)
    with empty_engine.begin() as conn:  # rows as the release before stored them
        conn.execute(text("INSERT INTO airframes (id, name, notes, created_at) VALUES (1, 'A', '', :t), "
                          "(2, 'B', '', :t), (3, 'C', '', :t)"), {"t": now})
        for log_id, frame in ((1, 1), (2, 1), (3, 2), (4, None)):
            conn.execute(text("INSERT INTO flight_logs (id, sha256, original_name, size_bytes, format, "
                              "uploaded_at, flown_at, airframe_id) VALUES (:id, :sha, 'a.bin', 1, "
                              "'dataflash-bin', :t, :t, :frame)"),
                         {"id": log_id, "sha": f"{log_id:064d}", "t": now, "frame": frame})
        for analysis_id, log_id, verdict in ((1, 1, "healthy"), (2, 1, "fault"), (3, 3, "suspect")):
            conn.execute(text("INSERT INTO analyses (id, log_id, engine_version, params, status, verdict, "
                              "reason, hover_windows, details, created_at) VALUES (:id, :log, '0.5', '{}', "
                              "'ok', :v, '', '[]', '{}', :t)"),
                         {"id": analysis_id, "log": log_id, "v": verdict, "t": now})
    upgrade(empty_engine)
    flights, latest = _agree(empty_engine)
    assert flights == {1: 2, 2: 1, 3: 0}
    assert latest == {1: (2, "fault"), 2: (None, None), 3: (3, "suspect"), 4: (None, None)}

    downgrade(empty_engine, before)
    assert "flights" not in {c["name"] for c in inspect(empty_engine).get_columns("airframes")}
    with empty_engine.begin() as conn:  # the triggers went with their columns: writes still work
        conn.execute(text("DELETE FROM analyses WHERE id = 2"))
        conn.execute(text("DELETE FROM flight_logs WHERE id = 2"))
    upgrade(empty_engine)  # backfilled again, and kept again
    assert _agree(empty_engine)[1] == {1: (1, "healthy"), 3: (3, "suspect"), 4: (None, None)}
    with Session(empty_engine) as session:
        later = _analysis(4, "healthy")
        later.id = 10  # the rows above were stored with their ids: PostgreSQL's sequence did not move
        session.add(later)
        session.commit()
    assert _agree(empty_engine)[1][4] == (10, "healthy")


def test_the_counters_follow_every_kind_of_write(empty_engine: Engine) -> None:
    upgrade(empty_engine)
    with Session(empty_engine) as session:
        a, b = Airframe(name="A"), Airframe(name="B")
        session.add_all([a, b])
        session.flush()
        logs = [_log(n, a.id if n < 4 else b.id) for n in range(6)] + [_log(6, None)]
        session.add_all(logs)
        session.commit()
        assert _agree(empty_engine)[0] == {a.id: 4, b.id: 2}

        session.add_all([_analysis(logs[0].id, "healthy"), _analysis(logs[0].id, "fault"),
                         _analysis(logs[4].id, "suspect")])
        session.commit()
        assert _agree(empty_engine)[1][logs[0].id][1] == "fault"

        newest = session.scalar(select(func.max(Analysis.id)).where(Analysis.log_id == logs[0].id))
        session.execute(delete(Analysis).where(Analysis.id == newest))  # its latest goes: the one before
        session.commit()
        assert _agree(empty_engine)[1][logs[0].id][1] == "healthy"

        session.delete(session.get_one(FlightLog, logs[4].id))  # the ORM deletes its analyses first
        logs[1].airframe_id = b.id  # moved by hand
        logs[6].airframe_id = a.id  # an unassigned log given an airframe
        session.commit()
        assert _agree(empty_engine)[0] == {a.id: 4, b.id: 2}

        session.execute(update(FlightLog).where(FlightLog.airframe_id == b.id).values(airframe_id=a.id))
        session.delete(session.get_one(Airframe, b.id))  # two airframes merged
        session.commit()
        assert _agree(empty_engine)[0] == {a.id: 6}

        session.execute(delete(Airframe))  # its logs stay, without an airframe
        session.commit()
        assert _agree(empty_engine)[0] == {}
        assert session.scalar(select(func.count()).select_from(FlightLog)) == 6

"""Merging airframes on SQLite and PostgreSQL: the moved flights are scored again, each once."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.db.models import Airframe, Baseline, Job
from app.services import airframes, jobs, maintenance
from tests.services.conftest import make_log


def test_a_merge_queues_each_moved_flight_once(factory: sessionmaker[Session]) -> None:
    with factory() as session:
        keep, drop = Airframe(name="Quad A"), Airframe(name="Quad B")
        session.add_all([keep, drop])
        session.flush()
        session.add(Baseline(airframe_id=keep.id, engine_version="1", params={}, stats={}, reference={}))
        waiting, scored = make_log(session, "waiting.bin"), make_log(session, "scored.bin")
        waiting.airframe_id = scored.airframe_id = drop.id
        jobs.enqueue(session=session, log_id=waiting.id, max_attempts=3, priority=jobs.NEW_FLIGHT)  # not run
        done = jobs.enqueue(session=session, log_id=scored.id, max_attempts=3, priority=jobs.NEW_FLIGHT)
        done.status = "done"
        session.commit()
        airframes.merge(session=session, keep_id=keep.id, drop_id=drop.id, actor="tests")
        session.commit()
        queued = session.scalars(select(Job.log_id).where(Job.status == "queued").order_by(Job.log_id)).all()
    assert queued == [waiting.id, scored.id]  # the waiting job scores it against Quad A's baseline


def test_a_merge_keeps_the_maintenance_log_of_the_merged_airframe(factory: sessionmaker[Session]) -> None:
    with factory() as session:
        keep, drop = Airframe(name="Quad A"), Airframe(name="Quad B")
        session.add_all([keep, drop])
        session.commit()
        maintenance.record(session=session, airframe_id=drop.id, kind="motor", rotor=4, note="new motor",
                           done_at=None, actor="crew")
        airframes.merge(session=session, keep_id=keep.id, drop_id=drop.id, actor="tests")
        session.commit()
        kept = maintenance.events(session=session, airframe_id=keep.id)
    assert [(e.kind, e.rotor, e.note) for e in kept] == [("motor", 4, "new motor")]

"""Setting a baseline on SQLite and PostgreSQL: built at once from kept features, else by a worker that
reads the logs while other requests change the database."""

from __future__ import annotations

import threading
import time
from datetime import timedelta

import pytest
from sqlalchemy import Engine, select, text, update
from sqlalchemy.orm import Session, sessionmaker

from app.analysis.document import baseline_dict
from app.analysis.pipeline import build_baseline
from app.config import Settings
from app.db.engine import begin_write
from app.db.models import Baseline, FlightLog, Job, MaintenanceEvent, utcnow
from app.errors import ConflictError
from app.logs import read_log
from app.services import airframes, baselines, jobs, maintenance, removal
from app.store import blob_key, features_key
from app.worker import run_worker
from tests.conftest import realdata_path
from tests.services.conftest import CUT, GOOD, analysed_flights, block_blob, feed_pipe, wait_for

GOOD_2 = "propcut/good_prop_hover_1.BIN"
pytestmark = pytest.mark.realdata


def _forget_features(settings: Settings, *log_ids: int) -> None:
    for log_id in log_ids:
        (settings.data_dir / features_key(log_id)).unlink()


def _set(factory: sessionmaker[Session], settings: Settings, airframe_id: int,
         log_ids: list[int]) -> Baseline:
    with factory() as session:
        return baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                      log_ids=log_ids, note="new props", actor="tests")


def _queued(factory: sessionmaker[Session]) -> list[tuple[str, int | None, int | None, int]]:
    with factory() as session:
        return [(j.kind, j.log_id, j.baseline_id, j.priority) for j in
                session.scalars(select(Job).where(Job.status == "queued").order_by(Job.id))]


def _states(factory: sessionmaker[Session]) -> list[tuple[int, str, bool, str | None]]:
    with factory() as session:
        return [(b.id, b.state, b.active, b.error)
                for b in session.scalars(select(Baseline).order_by(Baseline.id))]


def test_kept_features_make_the_baseline_at_once_and_a_worker_builds_it_from_the_logs_otherwise(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (good, good_2, cut), airframe_id = analysed_flights(factory, settings, GOOD, GOOD_2, CUT)
    first = _set(factory, settings, airframe_id, [good])
    assert (first.state, first.active, first.details["strength"]["flights"]) == ("ready", True, 1)
    assert {(kind, log_id) for kind, log_id, _, _ in _queued(factory)} == {
        ("analyze", good), ("analyze", good_2), ("analyze", cut)}
    assert run_worker(settings, idle_exit=True, factory=factory) == 3

    _forget_features(settings, good, good_2)
    second = _set(factory, settings, airframe_id, [good, good_2])
    # nothing is read in the request: the build is queued, as urgent as a new flight, and nothing is
    # scored again until it is built
    assert (second.state, second.active, second.stats) == ("building", False, {})
    assert _queued(factory) == [("baseline", None, second.id, jobs.NEW_FLIGHT)]
    assert [(i, s, a) for i, s, a, _ in _states(factory)] == [(first.id, "ready", True),
                                                            (second.id, "building", False)]
    with factory() as session, pytest.raises(ConflictError, match=f"baseline {second.id} is being built"):
        removal.delete_log(session=session, settings=settings, log_id=good_2, actor="tests")

    assert run_worker(settings, max_jobs=1, idle_exit=True, factory=factory) == 1
    assert [(i, s, a) for i, s, a, _ in _states(factory)] == [(first.id, "ready", False),
                                                            (second.id, "ready", True)]
    expected = baseline_dict(build_baseline([read_log(realdata_path(GOOD)), read_log(realdata_path(GOOD_2))]))
    with factory() as session:
        built = session.get_one(Baseline, second.id)
        assert built.stats == expected["axes"] and built.details == {"strength": expected["strength"]}
    assert {(kind, log_id, priority) for kind, log_id, _, priority in _queued(factory)} == {
        ("analyze", good, jobs.RESCORE), ("analyze", good_2, jobs.RESCORE), ("analyze", cut, jobs.RESCORE)}
    assert run_worker(settings, idle_exit=True, factory=factory) == 3


def test_the_worker_reads_without_holding_a_transaction_and_checks_the_flights_again_before_the_write(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (first, second), airframe_id = analysed_flights(factory, settings, GOOD, GOOD_2)
    _forget_features(settings, first, second)
    _flown_a_day_ago(factory)
    building = _set(factory, settings, airframe_id, [first, second])
    saved = block_blob(settings, factory, second)  # the flights are read in id order: this one last
    worker = _one_job_in_a_thread(settings, factory)
    try:
        wait_for(lambda: any(j.status == "running" for j in _jobs(factory)))
        # while the worker reads, a crew records a propeller change: a write that a transaction held
        # by the worker would block on SQLite
        with factory() as session:
            maintenance.record(session=session, airframe_id=airframe_id, kind="propeller", rotor=None,
                               note="", done_at=None, actor="tests")
    finally:
        feed_pipe(saved, saved.read_bytes())
        worker.join(60)
    assert not worker.is_alive()
    ((baseline_id, state, active, error),) = _states(factory)
    assert (baseline_id, state, active) == (building.id, "failed", False)
    assert error is not None and error.startswith(f"log {first} was flown before the propeller change")
    assert _queued(factory) == []  # nothing is scored against a baseline that was not made


def _flown_a_day_ago(factory: sessionmaker[Session]) -> None:
    with factory() as session:
        for row in session.scalars(select(FlightLog)):
            row.flown_at = utcnow() - timedelta(days=1)
        session.commit()


def _one_job_in_a_thread(settings: Settings, factory: sessionmaker[Session]) -> threading.Thread:
    worker = threading.Thread(target=run_worker, args=(settings,),
                              kwargs={"max_jobs": 1, "idle_exit": True, "factory": factory})
    worker.start()
    return worker


def _jobs(factory: sessionmaker[Session]) -> list[Job]:
    with factory() as session:
        return list(session.scalars(select(Job)))


def test_an_unreadable_log_fails_the_build_at_once_and_the_active_baseline_stays(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (good, good_2), airframe_id = analysed_flights(factory, settings, GOOD, GOOD_2)
    active = _set(factory, settings, airframe_id, [good])
    assert run_worker(settings, idle_exit=True, factory=factory) == 2
    _forget_features(settings, good_2)
    with factory() as session:
        (settings.data_dir / blob_key(session.get_one(FlightLog, good_2).sha256)).write_bytes(b"\x00" * 4096)
    broken = _set(factory, settings, airframe_id, [good, good_2])
    assert run_worker(settings, idle_exit=True, factory=factory) == 1  # not retried: it cannot succeed
    (_, _, _, error), = (s for s in _states(factory) if s[0] == broken.id)
    assert [(i, s, a) for i, s, a, _ in _states(factory)] == [(active.id, "ready", True),
                                                            (broken.id, "failed", False)]
    assert error is not None and error.startswith(f"log {good_2} cannot be a baseline: ")
    with factory() as session:
        assert session.scalars(select(Job.status).where(Job.baseline_id == broken.id)).all() == ["failed"]
    with factory() as session:  # a baseline that was never made does not hold its flights
        removal.delete_log(session=session, settings=settings, log_id=good_2, actor="tests")
        session.commit()


def test_a_merge_fails_a_baseline_still_being_built_on_the_airframe_it_removes(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (good,), drop_id = analysed_flights(factory, settings, GOOD)
    with factory() as session:
        keep = airframes.by_name(session=session, name="the same drone", create=True)
        assert keep is not None
        keep_id = keep.id
        session.commit()
    _forget_features(settings, good)
    building = _set(factory, settings, drop_id, [good])
    with factory() as session:
        airframes.merge(session=session, keep_id=keep_id, drop_id=drop_id, actor="tests")
        session.commit()
    ((_, state, active, error),) = _states(factory)
    assert (state, active) == ("failed", False)
    assert error == ("its airframe was merged into 'the same drone' before it was built; set the baseline "
                     "again there")
    assert run_worker(settings, idle_exit=True, factory=factory) == 1  # the job finds nothing to build
    assert _states(factory) == [(building.id, "failed", False, error)]
    with factory() as session:  # it moved with its flight, as every baseline of the merged airframe does
        assert session.get_one(Baseline, building.id).airframe_id == keep_id
        assert session.get_one(FlightLog, good).airframe_id == keep_id


def test_a_build_whose_worker_stopped_on_its_last_attempt_fails_its_baseline(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (good,), airframe_id = analysed_flights(factory, settings, GOOD)
    _forget_features(settings, good)
    building = _set(factory, settings, airframe_id, [good])
    with factory() as session:  # a worker takes its one attempt and dies: its lease runs out
        session.execute(update(Job).where(Job.baseline_id == building.id).values(max_attempts=1))
        session.commit()
        claimed = jobs.claim(session=session, worker="gone", lease_s=0.01)
        assert claimed is not None and claimed.baseline_id == building.id
    time.sleep(0.05)
    assert run_worker(settings, idle_exit=True, factory=factory) == 0
    assert _states(factory) == [(building.id, "failed", False, jobs.GAVE_UP)]


def test_a_newer_baseline_fails_one_still_being_built(factory: sessionmaker[Session],
                                                      settings: Settings) -> None:
    (good, good_2), airframe_id = analysed_flights(factory, settings, GOOD, GOOD_2)
    _forget_features(settings, good)
    older = _set(factory, settings, airframe_id, [good])
    newer = _set(factory, settings, airframe_id, [good_2])  # its features are kept: made at once
    assert (newer.state, newer.active) == ("ready", True)
    assert _states(factory)[0] == (older.id, "failed", False,
                                   f"replaced by baseline {newer.id} before it was built")
    run_worker(settings, idle_exit=True, factory=factory)
    assert [(i, s, a) for i, s, a, _ in _states(factory)] == [(older.id, "failed", False),
                                                            (newer.id, "ready", True)]


def test_a_propeller_change_being_recorded_when_the_build_ends_is_waited_for(
        engine: Engine, factory: sessionmaker[Session], settings: Settings) -> None:
    (first, second), airframe_id = analysed_flights(factory, settings, GOOD, GOOD_2)
    _forget_features(settings, first, second)
    _flown_a_day_ago(factory)
    building = _set(factory, settings, airframe_id, [first, second])
    saved = block_blob(settings, factory, second)
    worker = _one_job_in_a_thread(settings, factory)
    crew = factory()
    try:
        wait_for(lambda: any(j.status == "running" for j in _jobs(factory)))
        # a propeller change is being written, the airframe's row taken first as the service does,
        # when the worker comes to store what it built
        begin_write(crew)
        airframes.get(session=crew, airframe_id=airframe_id, lock=True)
        crew.add(MaintenanceEvent(airframe_id=airframe_id, kind="propeller", note="", created_by="tests"))
        crew.flush()
        feed_pipe(saved, saved.read_bytes())
        if engine.dialect.name == "postgresql":  # the worker waits for the row
            wait_for(lambda: _waiting_on_a_lock(engine))
        else:  # the worker waits for the write lock (busy timeout 10 s); the build takes about 1 s
            time.sleep(3)
        crew.commit()
    finally:
        crew.close()
        worker.join(60)
    assert not worker.is_alive()
    ((baseline_id, state, active, error),) = _states(factory)
    assert (baseline_id, state, active) == (building.id, "failed", False)
    assert error is not None and "was flown before the propeller change" in error


def _waiting_on_a_lock(engine: Engine) -> bool:
    with engine.connect() as conn:
        return bool(conn.execute(text("SELECT count(*) FROM pg_stat_activity WHERE wait_event_type = 'Lock' "
                                      "AND datname = current_database()")).scalar())

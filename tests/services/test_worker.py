"""The worker in-process, on SQLite and PostgreSQL: real logs through ingest, analysis and baselines;
unreadable logs, retries, lease renewal and stopping mid-job."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy.orm import Session, sessionmaker

from app.analysis import ENGINE_VERSION
from app.config import Settings
from app.db.models import Baseline, FlightLog, Job, utcnow
from app.services import baselines
from app.sim.simulator import FlightOptions, simulate_flight
from app.store import blob_key, features_key
from app.worker import run_worker
from tests.conftest import PROPCUT_BINARIES, realdata_path
from tests.services.conftest import (
    CUT,
    GOOD,
    analysed_flights,
    analyses_of,
    block_blob,
    feed_pipe,
    ingest_bytes,
    ingest_file,
    latest_job,
    make_settings,
    wait_for,
)


def test_real_logs_are_analysed_and_a_cut_prop_is_flagged_once_there_is_a_baseline(
        factory: sessionmaker[Session], settings: Settings) -> None:
    good = ingest_file(factory, settings, realdata_path(GOOD), airframe="propcut rig")
    cut = ingest_file(factory, settings, realdata_path(CUT), airframe="propcut rig")
    assert run_worker(settings, idle_exit=True, factory=factory) == 2
    for log_id in (good, cut):
        assert latest_job(factory, log_id).status == "done"
        (first,) = analyses_of(factory, log_id)
        assert (first.status, first.verdict, first.axes) == ("no_baseline", "unknown", [])
    with factory() as session:
        airframe_id = session.get_one(FlightLog, cut).airframe_id
        assert airframe_id is not None and session.get_one(FlightLog, good).airframe_id == airframe_id
        baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id, log_ids=[good],
                               note="healthy props", actor="tests")
    assert run_worker(settings, idle_exit=True, factory=factory) == 2  # both flights scored again
    latest = analyses_of(factory, cut)[-1]
    assert latest.status == "ok" and latest.verdict in {"suspect", "fault"}, latest.reason
    assert [a.axis for a in latest.axes] == ["x", "y", "z"]
    for axis in latest.axes:
        assert axis.image_path is not None
        assert (settings.data_dir / axis.image_path).read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    assert analyses_of(factory, good)[-1].verdict == "healthy"


def test_three_workers_share_the_queue_and_do_each_job_once(factory: sessionmaker[Session],
                                                            settings: Settings) -> None:
    log_ids = [ingest_file(factory, settings, realdata_path(name), airframe="propcut rig")
               for name in PROPCUT_BINARIES]
    with ThreadPoolExecutor(3) as pool:
        claimed = list(pool.map(lambda n: run_worker(settings, name=f"w{n}", idle_exit=True, factory=factory),
                                range(3)))
    assert sum(claimed) == len(log_ids)
    for log_id in log_ids:
        job = latest_job(factory, log_id)
        assert (job.status, job.attempts) == ("done", 1)
        assert len(analyses_of(factory, log_id)) == 1


def test_an_unreadable_log_fails_at_once_with_its_reason(factory: sessionmaker[Session],
                                                         settings: Settings) -> None:
    head = realdata_path(GOOD).read_bytes()[:4096]  # FMT records only: passes the magic-byte check
    log_id = ingest_bytes(factory, settings, head, "truncated.bin")
    assert settings.job_max_attempts > 1
    assert run_worker(settings, idle_exit=True, factory=factory) == 1
    job = latest_job(factory, log_id)
    assert (job.status, job.attempts) == ("failed", 1)
    assert job.last_error == "no DataFlash data messages found (the log holds only FMT definitions)"
    assert analyses_of(factory, log_id) == []


def test_a_missing_file_is_retried_with_backoff_then_failed(factory: sessionmaker[Session],
                                                            settings: Settings) -> None:
    log_id = ingest_file(factory, settings, realdata_path(GOOD))
    next(settings.blobs_dir.iterdir()).unlink()  # e.g. the data dir is not mounted on this machine
    backing_off = make_settings(settings.data_dir, settings.db_url, job_retry_base_s=60.0)
    assert run_worker(backing_off, idle_exit=True, factory=factory) == 1  # the retry is not due yet
    job = latest_job(factory, log_id)
    assert (job.status, job.attempts) == ("queued", 1)
    assert job.last_error == "the log's file is missing from the data dir"
    assert job.run_after > utcnow() + timedelta(seconds=55)
    with factory() as session:  # due now: the remaining attempts run, then the job fails for good
        session.get_one(Job, job.id).run_after = utcnow()
        session.commit()
    assert run_worker(settings, idle_exit=True, factory=factory) == settings.job_max_attempts - 1
    job = latest_job(factory, log_id)
    assert (job.status, job.attempts) == ("failed", settings.job_max_attempts)
    assert job.last_error == "the log's file is missing from the data dir"


def start_worker(settings: Settings, factory: sessionmaker[Session], grace_s: float,
                 stop: threading.Event) -> threading.Thread:
    thread = threading.Thread(target=run_worker, args=(settings,),
                              kwargs={"name": "w", "stop": stop, "grace_s": grace_s, "factory": factory})
    thread.start()
    return thread


def test_a_long_job_keeps_its_lease_and_is_released_when_stopped_past_the_grace_period(
        factory: sessionmaker[Session], settings: Settings) -> None:
    short = make_settings(settings.data_dir, settings.db_url, job_lease_s=0.6)
    log_id = ingest_file(factory, short, realdata_path(GOOD))
    saved = block_blob(short, factory, log_id)
    stop = threading.Event()
    worker = start_worker(short, factory, 0.3, stop)
    try:
        wait_for(lambda: latest_job(factory, log_id).status == "running")
        time.sleep(1.5)  # over twice the lease: renewed meanwhile
        job = latest_job(factory, log_id)
        assert (job.status, job.worker, job.attempts) == ("running", "w", 1)
        assert job.lease_until is not None and job.lease_until > utcnow()
    finally:
        stop.set()
        worker.join(5)
    assert not worker.is_alive()
    job = latest_job(factory, log_id)
    assert (job.status, job.worker, job.attempts) == ("queued", None, 0)
    feed_pipe(saved, b"")  # the abandoned attempt reads an empty file and ends; nothing records it
    assert run_worker(short, idle_exit=True, factory=factory) == 1
    job = latest_job(factory, log_id)
    assert (job.status, job.attempts) == ("done", 1)
    assert len(analyses_of(factory, log_id)) == 1


def test_a_job_running_when_the_stop_comes_may_finish_within_the_grace_period(
        factory: sessionmaker[Session], settings: Settings) -> None:
    log_id = ingest_file(factory, settings, realdata_path(GOOD))
    saved = block_blob(settings, factory, log_id)
    stop = threading.Event()
    worker = start_worker(settings, factory, 20.0, stop)
    wait_for(lambda: latest_job(factory, log_id).status == "running")
    stop.set()
    time.sleep(0.5)
    assert worker.is_alive()  # still waiting on its job
    feed_pipe(saved, saved.read_bytes()[:64 * 1024])  # the format check reads this much
    worker.join(10)
    assert not worker.is_alive()
    job = latest_job(factory, log_id)
    assert (job.status, job.attempts) == ("done", 1)
    assert len(analyses_of(factory, log_id)) == 1


def simulated(folder: Path, name: str, **options: Any) -> Path:
    """A simulated DataFlash log of the default airframe (one board for every flight)."""
    path = folder / name
    simulate_flight(path, FlightOptions(**options))
    return path


def test_an_analysis_keeps_what_its_verdict_rests_on_and_a_baseline_its_strength(
        factory: sessionmaker[Session], settings: Settings, tmp_path: Path) -> None:
    good = ingest_file(factory, settings, simulated(tmp_path, "good.bin"))
    short = ingest_file(factory, settings, simulated(tmp_path, "short.bin", seed=4, duration_s=49.0))
    assert run_worker(settings, idle_exit=True, factory=factory) == 2
    before = [analyses_of(factory, i)[0] for i in (good, short)]
    # no baseline yet: no scores, but the steady flight each holds, and what the short one lacks
    assert [(a.status, a.axes, a.details["second_opinion"], a.details["suspect_rotor"]) for a in before] == [
        ("no_baseline", [], None, None)] * 2
    assert before[0].hover_windows and before[0].details["evidence"]["used_s"] >= 16.0
    assert "no baseline yet" in before[0].reason
    assert "s of steady flight, enough to be one" in before[0].reason
    assert before[1].details["evidence"]["used_s"] < before[1].details["evidence"]["needed_s"]
    assert before[1].reason.startswith("only ") and "fly a" in before[1].reason
    with factory() as session:
        airframe_id = session.get_one(FlightLog, good).airframe_id
        assert airframe_id is not None
        stored = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                        log_ids=[good], note="", actor="tests")
        assert set(stored.details) == {"strength"}
        strength = stored.details["strength"]
        assert (strength["flights"], strength["thin"]) == (1, True) and "two more" in strength["advice"]
    assert run_worker(settings, idle_exit=True, factory=factory) == 2

    scored = analyses_of(factory, good)[-1]
    assert (scored.status, scored.verdict) == ("ok", "healthy")
    assert set(scored.details) == {"evidence", "second_opinion", "suspect_rotor"}
    evidence = scored.details["evidence"]
    assert evidence["used_s"] >= evidence["needed_s"] and evidence["windows"] == 1
    second = scored.details["second_opinion"]
    assert [s["name"] for s in second["signals"]] == ["motor_outputs", "rotor_line", "vibe", "accel_level"]
    assert {s["says"] for s in second["signals"]} == {"healthy"}  # the baseline's own flight
    assert scored.details["suspect_rotor"] is None  # a rotor is named only for a suspect or a fault

    unscored = analyses_of(factory, short)[-1]
    assert (unscored.status, unscored.verdict, unscored.axes) == ("no_hover", "unknown", [])
    assert unscored.details["evidence"]["used_s"] < unscored.details["evidence"]["needed_s"]
    assert unscored.details["second_opinion"] is None and unscored.details["suspect_rotor"] is None


def test_a_baseline_of_another_engine_fails_its_jobs_at_once_with_what_to_do(
        factory: sessionmaker[Session], settings: Settings, tmp_path: Path) -> None:
    good = ingest_file(factory, settings, simulated(tmp_path, "good.bin"))
    assert run_worker(settings, idle_exit=True, factory=factory) == 1
    with factory() as session:
        airframe_id = session.get_one(FlightLog, good).airframe_id
        assert airframe_id is not None
        stored = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                        log_ids=[good], note="", actor="tests")
        stored.reference = {**stored.reference, "engine": "0.2"}  # as an engine 0.2 release stored it
        session.commit()
        baseline_id = stored.id
    later = ingest_file(factory, settings, simulated(tmp_path, "later.bin", seed=2))
    assert settings.job_max_attempts > 1
    assert run_worker(settings, idle_exit=True, factory=factory) == 2  # one attempt each
    for log_id in (good, later):
        job = latest_job(factory, log_id)
        assert (job.status, job.attempts) == ("failed", 1)
        assert job.last_error == (
            f"baseline {baseline_id} of this airframe cannot be used: the baseline was built by engine 0.2, "
            f"this is engine {ENGINE_VERSION}: build it again from its flights; set it again on the "
            "airframe's page (the same healthy flights will do), and every flight of the airframe is "
            "scored again")
    with factory() as session:  # the flight still found its airframe, where the baseline is set again
        assert session.get_one(FlightLog, later).airframe_id == airframe_id
    assert len(analyses_of(factory, later)) == 0 and not list(settings.images_dir.glob("*/*.png"))


def test_a_flight_uploaded_during_a_rescore_is_analysed_before_the_rescored_ones(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (good, cut), airframe_id = analysed_flights(factory, settings, GOOD, CUT)
    with factory() as session:
        baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id, log_ids=[good],
                               note="", actor="tests")
    new = ingest_file(factory, settings, realdata_path("propcut/10_mm_cut_hover_1.BIN"),
                      airframe="propcut rig")
    assert run_worker(settings, max_jobs=1, factory=factory) == 1
    assert latest_job(factory, new).status == "done"
    assert [latest_job(factory, log_id).status for log_id in (good, cut)] == ["queued", "queued"]
    assert run_worker(settings, idle_exit=True, factory=factory) == 2


def test_a_new_baseline_rescores_from_the_kept_features_without_reading_the_logs(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (good, cut), airframe_id = analysed_flights(factory, settings, GOOD, CUT)
    kept = {log_id: settings.data_dir / features_key(log_id) for log_id in (good, cut)}
    assert all(path.is_file() for path in kept.values())
    with factory() as session:
        baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id, log_ids=[good],
                               note="", actor="tests")
        blob = settings.data_dir / blob_key(session.get_one(FlightLog, cut).sha256)
    hidden = blob.with_name("hidden")
    blob.rename(hidden)  # the cut flight's log cannot be read: only its features can score it
    kept[good].write_bytes(b"damaged")  # the healthy one's features are unreadable: its log is read again
    assert run_worker(settings, idle_exit=True, factory=factory) == 2
    assert latest_job(factory, cut).status == "done" and latest_job(factory, good).status == "done"
    from_features = analyses_of(factory, cut)[-1]
    assert from_features.status == "ok" and from_features.verdict in {"suspect", "fault"}
    assert analyses_of(factory, good)[-1].verdict == "healthy"
    assert kept[good].read_bytes() != b"damaged"  # written again from the log

    hidden.rename(blob)
    kept[cut].unlink()
    with factory() as session:
        session.add(Job(kind="analyze", log_id=cut, status="queued", max_attempts=3, run_after=utcnow()))
        session.commit()
    assert run_worker(settings, idle_exit=True, factory=factory) == 1
    from_log = analyses_of(factory, cut)[-1]
    assert (from_log.verdict, from_log.reason) == (from_features.verdict, from_features.reason)
    assert [(a.axis, a.similarity, a.threshold) for a in from_log.axes] == [
        (a.axis, a.similarity, a.threshold) for a in from_features.axes]


def test_a_baseline_is_built_from_kept_features_without_reading_the_logs(
        factory: sessionmaker[Session], settings: Settings) -> None:
    (good, cut), airframe_id = analysed_flights(factory, settings, GOOD, CUT)
    with factory() as session:
        blobs = [settings.data_dir / blob_key(session.get_one(FlightLog, i).sha256) for i in (good, cut)]
    for blob in blobs:  # neither log can be read: only their kept features can make the baseline
        blob.rename(blob.with_name(blob.name + ".hidden"))
    with factory() as session:
        stored = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                        log_ids=[good], note="", actor="tests")
        assert stored.details["strength"]["flights"] == 1
    assert run_worker(settings, idle_exit=True, factory=factory) == 2
    assert analyses_of(factory, cut)[-1].verdict in {"suspect", "fault"}
    (settings.data_dir / features_key(good)).unlink()
    with factory() as session:  # no features: a worker is to read the log, which is not there either
        again = baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id,
                                       log_ids=[good], note="", actor="tests")
    assert (again.state, again.active) == ("building", False)
    assert run_worker(settings, idle_exit=True, factory=factory) == settings.job_max_attempts
    with factory() as session:
        failed, kept = session.get_one(Baseline, again.id), session.get_one(Baseline, stored.id)
        assert (failed.state, failed.active) == ("failed", False)
        assert failed.error is not None and "the log's file is missing from" in failed.error
        assert (kept.state, kept.active) == ("ready", True)  # the airframe keeps the baseline it had


@pytest.mark.realdata
def test_a_log_cut_off_early_says_so_with_or_without_a_baseline(factory: sessionmaker[Session],
                                                                 settings: Settings) -> None:
    whole = realdata_path(CUT).read_bytes()
    early = ingest_bytes(factory, settings, whole[:30_000], "cut_off.BIN")  # formats and parameters only
    assert run_worker(settings, idle_exit=True, factory=factory) == 1
    (first,) = analyses_of(factory, early)
    assert first.status == "no_baseline" and first.details["evidence"] is None
    # not "no board": what the flight lacks comes first, in words a crew acts on
    assert first.reason == ("the log ends 0 s in and holds no accelerometer data: it looks cut off; upload "
                            "the whole log of the flight")
    (good, _), airframe_id = analysed_flights(factory, settings, GOOD, CUT)
    with factory() as session:
        session.get_one(FlightLog, early).airframe_id = airframe_id
        session.commit()
        baselines.set_baseline(session=session, settings=settings, airframe_id=airframe_id, log_ids=[good],
                               note="", actor="tests")
    run_worker(settings, idle_exit=True, factory=factory)
    scored = analyses_of(factory, early)[-1]
    assert (scored.status, scored.verdict, scored.reason) == ("no_hover", "unknown", first.reason)

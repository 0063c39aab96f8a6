"""The job queue on SQLite and PostgreSQL: exclusive claims under concurrency, leases, retries."""

from __future__ import annotations

import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from datetime import timedelta

from sqlalchemy.orm import Session, sessionmaker

from app.db.models import Job, utcnow
from app.services import jobs
from tests.services.conftest import make_log


def queue(factory: sessionmaker[Session], count: int = 1, max_attempts: int = 3) -> list[int]:
    with factory() as session:
        queued = [jobs.enqueue(session=session, log_id=make_log(session, f"{n}.bin").id,
                               max_attempts=max_attempts, priority=jobs.NEW_FLIGHT) for n in range(count)]
        session.commit()
        return [job.id for job in queued]


def claim(factory: sessionmaker[Session], worker: str, lease_s: float = 60.0,
          later_s: float = 0.0) -> int | None:
    """Claim as ``worker``, ``later_s`` seconds from now; the claimed job's id."""
    with factory() as session:
        job = jobs.claim(session=session, worker=worker, lease_s=lease_s,
                         now=utcnow() + timedelta(seconds=later_s))
        return None if job is None else job.id


def load(factory: sessionmaker[Session], job_id: int) -> Job:
    with factory() as session:
        job = session.get(Job, job_id)
        assert job is not None
        return job


def test_two_racing_claims_of_one_job_have_exactly_one_winner(factory: sessionmaker[Session]) -> None:
    start = threading.Barrier(2)

    def race(worker: str) -> int | None:
        start.wait()
        return claim(factory, worker)

    for _ in range(5):
        (job_id,) = queue(factory)
        with ThreadPoolExecutor(2) as pool:
            won = [r for r in pool.map(race, ["a", "b"]) if r is not None]
        assert won == [job_id]
        job = load(factory, job_id)
        assert job.status == "running" and job.attempts == 1 and job.worker in {"a", "b"}
        with factory() as session:
            assert jobs.finish(session=session, job_id=job_id, worker=job.worker or "")
            session.commit()


def test_four_claimers_take_each_of_twenty_jobs_exactly_once(factory: sessionmaker[Session]) -> None:
    ids = queue(factory, 20)
    start = threading.Barrier(4)

    def drain(worker: str) -> list[int]:
        start.wait()
        taken = []
        while (job_id := claim(factory, worker)) is not None:
            taken.append(job_id)
        return taken

    with ThreadPoolExecutor(4) as pool:
        runs = list(pool.map(drain, ["w1", "w2", "w3", "w4"]))
    counts = Counter(job_id for run in runs for job_id in run)
    assert sorted(counts) == sorted(ids) and set(counts.values()) == {1}
    for worker, run in zip(["w1", "w2", "w3", "w4"], runs, strict=True):
        assert all(load(factory, job_id).worker == worker for job_id in run)


def test_an_expired_lease_is_claimed_again_and_the_old_owner_can_no_longer_finish(
        factory: sessionmaker[Session]) -> None:
    (job_id,) = queue(factory)
    assert claim(factory, "a", lease_s=10) == job_id
    assert claim(factory, "b", later_s=5) is None  # the lease still holds
    assert claim(factory, "b", later_s=11) == job_id
    job = load(factory, job_id)
    assert (job.status, job.worker, job.attempts) == ("running", "b", 2)
    with factory() as session:
        assert not jobs.renew(session=session, job_id=job_id, worker="a", lease_s=60)
        assert not jobs.finish(session=session, job_id=job_id, worker="a")
        session.rollback()
        assert jobs.finish(session=session, job_id=job_id, worker="b")
        session.commit()
    job = load(factory, job_id)
    assert job.status == "done" and job.finished_at is not None and job.lease_until is None


def test_renew_extends_the_lease_of_its_owner(factory: sessionmaker[Session]) -> None:
    (job_id,) = queue(factory)
    claim(factory, "a", lease_s=1)
    with factory() as session:
        assert jobs.renew(session=session, job_id=job_id, worker="a", lease_s=100)
    lease = load(factory, job_id).lease_until
    assert lease is not None and lease > utcnow() + timedelta(seconds=90)


def test_a_failed_attempt_is_retried_after_a_backoff_then_failed_for_good(
        factory: sessionmaker[Session]) -> None:
    (job_id,) = queue(factory, max_attempts=2)
    claim(factory, "a")
    with factory() as session:
        assert jobs.fail(session=session, job_id=job_id, worker="b", error="not mine",
                         retry_base_s=60) is None
        assert jobs.fail(session=session, job_id=job_id, worker="a", error="disk hiccup",
                         retry_base_s=60) == "queued"
    job = load(factory, job_id)
    assert job.last_error == "disk hiccup" and job.worker == "a" and job.lease_until is None
    assert utcnow() + timedelta(seconds=55) < job.run_after < utcnow() + timedelta(seconds=61)
    assert claim(factory, "b") is None  # backing off
    assert claim(factory, "b", later_s=61) == job_id
    with factory() as session:
        assert jobs.fail(session=session, job_id=job_id, worker="b", error="disk hiccup again",
                         retry_base_s=60) == "failed"
    job = load(factory, job_id)
    assert (job.status, job.attempts, job.last_error) == ("failed", 2, "disk hiccup again")
    assert job.finished_at is not None
    assert claim(factory, "c", later_s=3600) is None


def test_a_final_failure_is_not_retried(factory: sessionmaker[Session]) -> None:
    (job_id,) = queue(factory, max_attempts=3)
    claim(factory, "a")
    with factory() as session:
        assert jobs.fail(session=session, job_id=job_id, worker="a", error="unreadable", retry_base_s=0,
                         final=True) == "failed"
    job = load(factory, job_id)
    assert (job.status, job.attempts, job.last_error) == ("failed", 1, "unreadable")


def test_a_released_job_is_queued_again_without_counting_the_attempt(factory: sessionmaker[Session]) -> None:
    (job_id,) = queue(factory)
    claim(factory, "a")
    with factory() as session:
        assert not jobs.release(session=session, job_id=job_id, worker="b")
        assert jobs.release(session=session, job_id=job_id, worker="a")
    job = load(factory, job_id)
    assert (job.status, job.worker, job.attempts, job.lease_until) == ("queued", None, 0, None)
    assert claim(factory, "b") == job_id
    assert load(factory, job_id).attempts == 1


def test_an_expired_last_attempt_is_given_up(factory: sessionmaker[Session]) -> None:
    last, spare = queue(factory, 2, max_attempts=1)
    with factory() as session:
        session.get_one(Job, spare).max_attempts = 2
        session.commit()
    assert claim(factory, "a", lease_s=10) == last
    assert claim(factory, "a", lease_s=10) == spare
    with factory() as session:
        assert jobs.give_up_expired(session=session, now=utcnow() + timedelta(seconds=5)) == 0
        assert jobs.give_up_expired(session=session, now=utcnow() + timedelta(seconds=11)) == 1
        session.commit()
    job = load(factory, last)
    assert job.status == "failed" and job.last_error and "stopped responding" in job.last_error
    assert load(factory, spare).status == "running"  # one attempt left: claimed again instead
    assert claim(factory, "b", later_s=12) == spare
    assert claim(factory, "b", later_s=12) is None


def test_concurrent_failures_are_all_recorded(factory: sessionmaker[Session]) -> None:
    """fail reads, then writes: on SQLite that once raised "database is locked" when another worker
    committed in between (about 1 in 5 calls with four busy workers)."""
    ids = queue(factory, 20, max_attempts=1000)
    start = threading.Barrier(4)

    def churn(worker: str) -> int:
        start.wait()
        failed, deadline = 0, time.monotonic() + 30
        while failed < 40:
            assert time.monotonic() < deadline
            with factory() as session:
                job = jobs.claim(session=session, worker=worker, lease_s=60)
                if job is None:  # a claim that waited for the lock: the jobs it saw were queued later
                    continue
                assert jobs.fail(session=session, job_id=job.id, worker=worker, error="again",
                                 retry_base_s=0) == "queued"
                failed += 1
        return failed

    with ThreadPoolExecutor(4) as pool:
        failed = sum(pool.map(churn, ["w1", "w2", "w3", "w4"]))
    assert failed == 160
    assert sum(load(factory, job_id).attempts for job_id in ids) == 160


def test_a_new_flight_is_claimed_before_the_rescores_queued_ahead_of_it(
        factory: sessionmaker[Session]) -> None:
    with factory() as session:
        rescores = [jobs.enqueue(session=session, log_id=make_log(session, f"old{n}.bin").id, max_attempts=3,
                                 priority=jobs.RESCORE) for n in range(5)]
        session.commit()
        new = jobs.enqueue(session=session, log_id=make_log(session, "new.bin").id, max_attempts=3,
                           priority=jobs.NEW_FLIGHT)
        session.commit()
        order = [new.id] + [job.id for job in rescores]
    assert [claim(factory, "w") for _ in order] == order
    assert claim(factory, "w") is None

"""The job queue in the database: atomic claims with a lease, renewals, retries with backoff.

A worker that dies holds its job only until the lease runs out; then any worker claims it again.
Results are committed together with the job's completion, and only while the worker still owns the
job (``finish``), so a job whose lease was lost and taken over is never completed twice.
"""

from __future__ import annotations

from datetime import datetime, timedelta
from typing import Any, cast

from sqlalchemy import ColumnElement, CursorResult, and_, or_, select, update
from sqlalchemy.orm import Session

from app.db.engine import begin_write
from app.db.models import Job, utcnow
from app.services import wakeup

ANALYZE = "analyze"
BUILD_BASELINE = "baseline"  # a baseline whose flights' logs must be read: the web server never reads logs
# Claims take the lowest priority first: a flight just uploaded is never stuck behind the re-scoring of
# a whole airframe that a new baseline or a merge queued.
NEW_FLIGHT = 0
RESCORE = 10


def enqueue(*, session: Session, log_id: int, max_attempts: int, priority: int) -> Job:
    """Queue a log's analysis in the caller's transaction; idle workers are woken when it commits."""
    return _queued(session, Job(kind=ANALYZE, log_id=log_id, priority=priority, max_attempts=max_attempts))


def enqueue_build(*, session: Session, baseline_id: int, max_attempts: int) -> Job:
    """Queue the building of a baseline, as urgent as a new flight: a maintainer waits for it."""
    return _queued(session, Job(kind=BUILD_BASELINE, baseline_id=baseline_id, priority=NEW_FLIGHT,
                                max_attempts=max_attempts))


def _queued(session: Session, job: Job) -> Job:
    job.status, job.run_after = "queued", utcnow()
    session.add(job)
    wakeup.request(session)
    return job


def _claimable(now: datetime) -> ColumnElement[bool]:
    return or_(
        and_(Job.status == "queued", Job.run_after <= now),
        and_(Job.status == "running", Job.lease_until < now, Job.attempts < Job.max_attempts),
    )


def _rows(result: Any) -> int:
    return int(cast(CursorResult[Any], result).rowcount)


def claim(*, session: Session, worker: str, lease_s: float, now: datetime | None = None) -> Job | None:
    """Take the most urgent job, oldest first, that is queued and due, or whose lease ran out; commits
    at once.

    One UPDATE decides: on PostgreSQL the candidate row is locked with SKIP LOCKED, so concurrent
    workers pick different jobs; SQLite runs one writer at a time, and the UPDATE re-checks the
    condition, so two workers can never both win the same row.
    """
    now = now or utcnow()
    candidate = (
        select(Job.id).where(_claimable(now)).order_by(Job.priority, Job.run_after, Job.id).limit(1)
        .with_for_update(skip_locked=True).scalar_subquery()
    )
    claimed = session.execute(
        update(Job)
        .where(Job.id == candidate, _claimable(now))
        .values(status="running", worker=worker, lease_until=now + timedelta(seconds=lease_s),
                attempts=Job.attempts + 1, started_at=now)
        .returning(Job.id)
        .execution_options(synchronize_session=False)
    ).scalar_one_or_none()
    session.commit()
    return None if claimed is None else session.get(Job, claimed, populate_existing=True)


def renew(*, session: Session, job_id: int, worker: str, lease_s: float) -> bool:
    """Extend the lease of a job this worker still owns; False when it was lost to another worker."""
    now = utcnow()
    result = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.worker == worker, Job.status == "running")
        .values(lease_until=now + timedelta(seconds=lease_s))
        .execution_options(synchronize_session=False)
    )
    session.commit()
    return _rows(result) > 0


def finish(*, session: Session, job_id: int, worker: str) -> bool:
    """Mark the job done inside the caller's transaction, only if this worker still owns it.

    The caller adds its results to the same transaction and rolls back when this returns False.
    """
    result = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.worker == worker, Job.status == "running")
        .values(status="done", finished_at=utcnow(), lease_until=None, last_error=None)
        .execution_options(synchronize_session=False)
    )
    return _rows(result) > 0


def fail(*, session: Session, job_id: int, worker: str, error: str, retry_base_s: float,
         final: bool = False) -> str | None:
    """Record a failed attempt: queue it again after a backoff, or fail it for good after the last
    attempt (or at once when ``final``: retrying cannot help). Returns the new status, or None when
    the job was no longer this worker's."""
    # it reads, then writes: SQLite's write lock is taken first, PostgreSQL's row lock keeps a worker
    # that took the job over meanwhile from being overwritten
    begin_write(session)
    job = session.get(Job, job_id, populate_existing=True, with_for_update=True)
    if job is None or job.worker != worker or job.status != "running":
        session.rollback()
        return None
    job.last_error = error[:2000]
    job.lease_until = None
    if final or job.attempts >= job.max_attempts:
        job.status, job.finished_at = "failed", utcnow()
    else:
        job.status = "queued"
        job.run_after = utcnow() + timedelta(seconds=retry_base_s * 2 ** (job.attempts - 1))
    session.commit()
    return job.status


def release(*, session: Session, job_id: int, worker: str) -> bool:
    """Give a job back unfinished (the worker is stopping): queued again, the attempt not counted."""
    result = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.worker == worker, Job.status == "running")
        .values(status="queued", worker=None, lease_until=None, attempts=Job.attempts - 1,
                run_after=utcnow())
        .execution_options(synchronize_session=False)
    )
    session.commit()
    return _rows(result) > 0


GAVE_UP = "the worker stopped responding on the last attempt"


def give_up_expired(*, session: Session, now: datetime | None = None) -> int:
    """Fail jobs whose lease ran out after their last allowed attempt, so they stop being claimed, in
    the caller's transaction; how many."""
    now = now or utcnow()
    result = session.execute(
        update(Job)
        .where(Job.status == "running", Job.lease_until < now, Job.attempts >= Job.max_attempts)
        .values(status="failed", finished_at=now, lease_until=None, last_error=GAVE_UP)
        .execution_options(synchronize_session=False)
    )
    return _rows(result)

"""The worker: claims jobs from the database (a log to analyse, a baseline to build) and runs them, one
at a time.

A job runs in a thread of its own while the calling thread renews the job's lease every lease/3 s and
watches for a stop request. After a stop, the job may finish within a grace period; otherwise it is
released, queued again for any worker. A worker that dies holds its job only until the lease runs out.
"""

from __future__ import annotations

import logging
import os
import secrets
import signal
import socket
import threading
import time
from types import FrameType

from sqlalchemy import Engine
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.engine import make_engine, session_factory
from app.db.models import Job
from app.errors import PropwatchError
from app.services import analyses, baseline_builds, baselines, jobs, wakeup, webhooks

log = logging.getLogger(__name__)
GRACE_S = 30.0  # after a stop request, how long the current job may still run before it is released
_TICK_S = 0.2  # how often the supervising thread looks at the job, the stop flag and the lease


def worker_name() -> str:
    """host:pid:random: unique across machines, and recognisable in the jobs table."""
    return f"{socket.gethostname()[:80]}:{os.getpid()}:{secrets.token_hex(3)}"


def stop_on_signals(stop: threading.Event) -> None:
    """SIGTERM and SIGINT ask the worker to stop (the CLI's entry only; library callers pass ``stop``)."""

    def handle(signum: int, _frame: FrameType | None) -> None:
        log.info("%s: stopping after the current job", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGTERM, handle)
    signal.signal(signal.SIGINT, handle)


def user_error(err: Exception) -> str:
    """The text users see for a failed attempt; details beyond it go to the worker's log."""
    if isinstance(err, PropwatchError | analyses.PermanentJobError):
        return str(err)
    if isinstance(err, FileNotFoundError) and err.filename is None:  # ours: the text names the store
        return str(err.strerror)
    if isinstance(err, OSError):
        return f"cannot use the data dir: {err.strerror or err}"
    return f"internal error ({type(err).__name__}); the worker's log has the details"


_RUNS = {jobs.ANALYZE: analyses.run_job, jobs.BUILD_BASELINE: baseline_builds.run_job}


class _Attempt(threading.Thread):
    """One run of the job kind's ``run_job``; its outcome is read by the supervising thread."""

    def __init__(self, factory: sessionmaker[Session], settings: Settings, job_id: int, kind: str,
                 worker: str) -> None:
        # a daemon: a job released after the grace period must not keep the process alive
        super().__init__(name=f"job-{job_id}", daemon=True)
        self._args = (factory, settings, job_id, worker)
        self._kind = kind
        self.stored = False
        self.error: Exception | None = None

    def run(self) -> None:
        factory, settings, job_id, worker = self._args
        try:
            run = _RUNS.get(self._kind)
            if run is None:
                raise analyses.PermanentJobError(f"this worker does not run {self._kind!r} jobs")
            self.stored = run(factory=factory, settings=settings, job_id=job_id, worker=worker)
        except Exception as err:  # recorded on the job by the supervising thread
            self.error = err


def _supervise(attempt: _Attempt, factory: sessionmaker[Session], settings: Settings, job_id: int,
               worker: str, stop: threading.Event, grace_s: float) -> bool:
    """Wait for the attempt while renewing its lease; False when a stop's grace period ran out first."""
    every = settings.job_lease_s / 3
    tick = min(_TICK_S, every)
    next_renewal, deadline, owned = time.monotonic() + every, None, True
    while True:
        attempt.join(tick)
        if not attempt.is_alive():
            return True
        now = time.monotonic()
        if stop.is_set():
            deadline = deadline if deadline is not None else now + grace_s
            if now >= deadline:
                return False
        if owned and now >= next_renewal:
            try:
                with factory() as session:
                    owned = jobs.renew(session=session, job_id=job_id, worker=worker,
                                       lease_s=settings.job_lease_s)
            except SQLAlchemyError as err:  # try again soon; the lease covers a short outage
                log.warning("job %d: cannot renew the lease (%s)", job_id, type(err).__name__)
                next_renewal = now + min(every, 1.0)
                continue
            next_renewal = now + every
            if not owned:  # run_job's finish will refuse: nothing is stored twice
                log.warning("job %d: the lease was lost to another worker", job_id)


def _record(attempt: _Attempt, factory: sessionmaker[Session], settings: Settings, job_id: int,
            worker: str) -> str:
    """Store the outcome of a finished attempt on the job; returns it in words for the log line."""
    err = attempt.error
    if err is None:
        return "done" if attempt.stored else "taken over by another worker, nothing stored"
    final = isinstance(err, analyses.PermanentJobError)
    if not final:
        log.error("job %d: attempt failed", job_id, exc_info=err)
    try:
        with factory() as session:
            status = jobs.fail(session=session, job_id=job_id, worker=worker, error=user_error(err),
                               retry_base_s=settings.job_retry_base_s, final=final)
            if status == "failed":
                _tell_failed(session, settings, job_id, user_error(err))
    except SQLAlchemyError as db_err:  # the lease runs out and the job is claimed again
        return f"failed ({user_error(err)}), and not recorded: {type(db_err).__name__}"
    if status is None:
        return f"failed ({user_error(err)}) after it was taken over by another worker"
    return f"{'failed' if status == 'failed' else 'to be retried'}: {user_error(err)}"


def _send_webhooks(factory: sessionmaker[Session], settings: Settings) -> None:
    """The due webhook deliveries, between jobs: a database that is down only delays them."""
    try:
        webhooks.deliver_due(factory=factory, settings=settings)
    except SQLAlchemyError as err:
        log.warning("webhook deliveries wait: the database is unavailable (%s)", type(err).__name__)


def _tell_failed(session: Session, settings: Settings, job_id: int, error: str) -> None:
    """A log's failed analysis is told to webhooks (a failed build fails its baseline: fail_unfinished)."""
    job = session.get(Job, job_id)
    if job is not None and job.log is not None:
        webhooks.queue(session=session, settings=settings, log=job.log, event="job_failed",
                       detail={"error": error, "attempts": job.attempts})
        session.commit()


def _run_one(factory: sessionmaker[Session], settings: Settings, job_id: int, kind: str, target: str,
             attempts: int, worker: str, stop: threading.Event, grace_s: float) -> bool:
    """Run one claimed job to its end; False when it was released because the worker is stopping."""
    started = time.monotonic()
    attempt = _Attempt(factory, settings, job_id, kind, worker)
    attempt.start()
    finished = _supervise(attempt, factory, settings, job_id, worker, stop, grace_s)
    if finished:
        outcome = _record(attempt, factory, settings, job_id, worker)
    else:
        try:
            with factory() as session:
                released = jobs.release(session=session, job_id=job_id, worker=worker)
            outcome = "released, queued again" if released else "ended or taken over while being released"
        except SQLAlchemyError as err:
            outcome = f"not released ({type(err).__name__}): claimed again after its lease"
    log.info("job %d %s attempt %d: %s in %.2f s", job_id, target, attempts, outcome,
             time.monotonic() - started)
    return finished


def _target(job: Job) -> str:
    return f"log {job.log_id}" if job.log_id is not None else f"baseline {job.baseline_id}"


def _idle(waiter: wakeup.Waiter | None, stop: threading.Event, poll_s: float) -> None:
    """Wait for a wake-up, the stop request or the poll interval, whichever comes first."""
    deadline = time.monotonic() + poll_s
    while not stop.is_set():
        left = deadline - time.monotonic()
        if left <= 0:
            return
        if waiter is None:
            stop.wait(left)
            return
        if waiter.wait(min(left, _TICK_S)):
            return


def run_worker(settings: Settings, *, name: str | None = None, stop: threading.Event | None = None,
               max_jobs: int | None = None, idle_exit: bool = False, grace_s: float = GRACE_S,
               factory: sessionmaker[Session] | None = None) -> int:
    """Claim and run jobs until ``stop`` is set, ``max_jobs`` were run or, with ``idle_exit``, no job is
    due. Returns how many jobs were claimed. The schema must already be at head. An idle worker is woken
    by a new job (app.services.wakeup) and polls every ``worker_poll_s`` besides.

    A job released after the grace period may still run on in its daemon thread; its results are refused.
    """
    name = name or worker_name()
    stop = stop or threading.Event()
    engine = None
    if factory is None:
        engine = make_engine(settings.db_url)
        factory = session_factory(engine)
    bind = factory.kw.get("bind")
    waiter = wakeup.waiter_for(bind) if isinstance(bind, Engine) else None
    claimed = 0
    log.info("worker %s: started", name)
    try:
        while not stop.is_set() and (max_jobs is None or claimed < max_jobs):
            try:
                with factory() as session:
                    expired = jobs.give_up_expired(session=session)
                    baselines.fail_unfinished(session=session)  # with the job that failed to build them
                    session.commit()
                    job = jobs.claim(session=session, worker=name, lease_s=settings.job_lease_s)
                    ids = None if job is None else (job.id, job.kind, _target(job), job.attempts)
            except SQLAlchemyError as err:  # e.g. the database restarting: wait, then try again
                log.warning("worker %s: the database is unavailable (%s)", name, type(err).__name__)
                stop.wait(settings.worker_poll_s)
                continue
            if expired:
                log.info("gave up %d job(s) whose worker stopped responding on the last attempt", expired)
            if ids is None:
                _send_webhooks(factory, settings)
                if idle_exit:
                    break
                _idle(waiter, stop, settings.worker_poll_s)
                continue
            claimed += 1
            if not _run_one(factory, settings, *ids, name, stop, grace_s):
                break
            _send_webhooks(factory, settings)
    finally:
        if waiter is not None:
            waiter.close()
        if engine is not None:
            engine.dispose()
    log.info("worker %s: stopped after %d job(s)", name, claimed)
    return claimed

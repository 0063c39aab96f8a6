"""Idle workers are woken by a new job (NOTIFY on PostgreSQL, the FIFO beside a SQLite file) instead of
finding it at their next poll; a worker that cannot be woken still polls."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import Engine
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.models import Job
from app.services import jobs, wakeup
from app.worker import run_worker
from tests.services.conftest import make_log, make_settings, wait_for

POLL_S = 120.0  # far longer than any wait below: only a wake-up can start the job in time


@contextmanager
def idle_worker(settings: Settings, factory: sessionmaker[Session]) -> Iterator[None]:
    stop = threading.Event()
    thread = threading.Thread(target=run_worker, args=(settings,), daemon=True,
                              kwargs={"name": "idle", "stop": stop, "factory": factory})
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(10)
        assert not thread.is_alive(), "the worker did not stop"


def queue_one(factory: sessionmaker[Session]) -> int:
    """A job without a file behind it: its one attempt fails at once, which shows it was claimed."""
    with factory() as session:
        job = jobs.enqueue(session=session, log_id=make_log(session).id, max_attempts=1,
                           priority=jobs.NEW_FLIGHT)
        session.commit()
        return job.id


def status(factory: sessionmaker[Session], job_id: int) -> str:
    with factory() as session:
        return session.get_one(Job, job_id).status


def test_an_idle_worker_takes_a_new_job_at_once_not_at_its_next_poll(
        tmp_path: Path, engine: Engine, factory: sessionmaker[Session]) -> None:
    settings = make_settings(tmp_path / "data", engine.url.render_as_string(hide_password=False),
                             worker_poll_s=POLL_S)
    with idle_worker(settings, factory):
        for _ in range(3):  # the worker is woken again after each job, not only the first time
            time.sleep(0.5)  # the worker has looked at the queue and waits
            job_id = queue_one(factory)
            wait_for(lambda: status(factory, job_id) == "failed", timeout_s=10)  # noqa: B023 - called at once


def test_a_rolled_back_job_wakes_no_one(tmp_path: Path, engine: Engine,
                                       factory: sessionmaker[Session]) -> None:
    if engine.dialect.name != "sqlite":
        return  # PostgreSQL drops the NOTIFY of a rolled-back transaction itself
    path = wakeup.fifo_path(engine.url)
    assert path is not None
    waiter = wakeup.FifoWaiter(path)
    try:
        with factory() as session:
            jobs.enqueue(session=session, log_id=make_log(session).id, max_attempts=3,
                         priority=jobs.NEW_FLIGHT)
            session.rollback()
            session.commit()
        assert not waiter.wait(0.2)
        queue_one(factory)
        assert waiter.wait(2.0)
    finally:
        waiter.close()


def test_only_a_sqlite_file_has_a_fifo(tmp_path: Path) -> None:
    assert wakeup.fifo_path(make_url(f"sqlite:///{tmp_path / 'a.db'}")) == tmp_path / "a.db.wake"
    assert wakeup.fifo_path(make_url("sqlite://")) is None
    assert wakeup.fifo_path(make_url("postgresql+psycopg://u@h/db")) is None


def test_a_worker_whose_fifo_cannot_be_made_still_polls(tmp_path: Path, engine: Engine,
                                                        factory: sessionmaker[Session]) -> None:
    if engine.dialect.name != "sqlite":
        return
    path = wakeup.fifo_path(engine.url)
    assert path is not None
    path.write_text("not a fifo")
    assert wakeup.waiter_for(engine) is None
    job_id = queue_one(factory)
    settings = make_settings(tmp_path / "data", engine.url.render_as_string(hide_password=False),
                             worker_poll_s=0.05)
    with idle_worker(settings, factory):
        wait_for(lambda: status(factory, job_id) == "failed", timeout_s=10)
    assert path.read_text() == "not a fifo"

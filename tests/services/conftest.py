"""Service and worker tests: a fresh database of each kind per test (a SQLite file, a PostgreSQL
database) with the schema at head, settings on a temporary data dir, and plain factory functions."""

from __future__ import annotations

import os
import secrets
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session, selectinload, sessionmaker

from app.config import Settings
from app.db.engine import session_factory
from app.db.migrate import upgrade
from app.db.models import Analysis, FlightLog, Job
from app.services.ingest import ingest_upload
from app.store import blob_key
from app.worker import run_worker
from tests.conftest import realdata_path
from tests.db.conftest import empty_engine  # noqa: F401 - the engine fixture over sqlite and postgresql

GOOD = "propcut/good_prop_hover_2.BIN"
CUT = "propcut/25_mm_cut_hover_1.BIN"


def wait_for(condition: Callable[[], bool], timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def db_url(engine: Engine) -> str:
    return engine.url.render_as_string(hide_password=False)


def make_settings(data_dir: Path, url: str, **overrides: Any) -> Settings:
    """Settings for tests: a short poll, retries at once unless asked otherwise."""
    values: dict[str, Any] = {"worker_poll_s": 0.05, "job_retry_base_s": 0.0, **overrides}
    return Settings(data_dir=data_dir, database_url=url, **values)


@pytest.fixture
def engine(empty_engine: Engine) -> Engine:  # noqa: F811 - the imported fixture, upgraded
    upgrade(empty_engine)
    return empty_engine


@pytest.fixture
def factory(engine: Engine) -> sessionmaker[Session]:
    return session_factory(engine)


@pytest.fixture
def settings(tmp_path: Path, engine: Engine) -> Settings:
    return make_settings(tmp_path / "data", db_url(engine))


def make_log(session: Session, name: str = "flight.bin") -> FlightLog:
    """A flight log row without a file behind it: enough for the job queue."""
    row = FlightLog(sha256=secrets.token_hex(32), original_name=name, size_bytes=1, format="dataflash-bin")
    session.add(row)
    session.flush()
    return row


def ingest_file(factory: sessionmaker[Session], settings: Settings, path: Path,
                airframe: str | None = None) -> int:
    """Upload a file through the real ingest path; the new log's id."""
    with factory() as session:
        return ingest_upload(session=session, settings=settings, chunks=[path.read_bytes()],
                             filename=path.name, airframe_name=airframe, uploader="tests").log.id


def analysed_flights(factory: sessionmaker[Session], settings: Settings,
                     *names: str) -> tuple[list[int], int]:
    """Real logs of one airframe uploaded and analysed once, without a baseline: their ids and the
    airframe's."""
    ids = [ingest_file(factory, settings, realdata_path(name), airframe="propcut rig") for name in names]
    assert run_worker(settings, idle_exit=True, factory=factory) == len(ids)
    with factory() as session:
        airframe_id = session.get_one(FlightLog, ids[0]).airframe_id
    assert airframe_id is not None
    return ids, airframe_id


def ingest_bytes(factory: sessionmaker[Session], settings: Settings, data: bytes, name: str) -> int:
    with factory() as session:
        return ingest_upload(session=session, settings=settings, chunks=[data], filename=name,
                             airframe_name=None, uploader="tests").log.id


def latest_job(factory: sessionmaker[Session], log_id: int) -> Job:
    with factory() as session:
        job = session.scalars(select(Job).where(Job.log_id == log_id).order_by(Job.id.desc())).first()
        assert job is not None
        return job


def analyses_of(factory: sessionmaker[Session], log_id: int) -> list[Analysis]:
    with factory() as session:
        query = (select(Analysis).where(Analysis.log_id == log_id).order_by(Analysis.id)
                 .options(selectinload(Analysis.axes)))
        return list(session.scalars(query))


def block_blob(settings: Settings, factory: sessionmaker[Session], log_id: int) -> Path:
    """Swap a log's blob for a named pipe: a worker opening it waits until someone opens the other end,
    as on a data dir that hangs. Returns where the real bytes are kept meanwhile, for ``feed_pipe``."""
    with factory() as session:
        blob = settings.data_dir / blob_key(session.get_one(FlightLog, log_id).sha256)
    saved = blob.with_name(blob.name + ".saved")
    shutil.move(blob, saved)
    os.mkfifo(blob)
    return saved


def restore_blob(saved: Path) -> Path:
    """Put the real file back in place of the pipe; the blob's path."""
    blob = saved.with_name(saved.name.removesuffix(".saved"))
    os.replace(saved, blob)
    return blob


def feed_pipe(saved: Path, data: bytes) -> None:
    """Give the reader waiting on the pipe ``data``, and put the real file back for every later open."""
    fd = os.open(saved.with_name(saved.name.removesuffix(".saved")), os.O_WRONLY)  # waits for the reader
    try:
        restore_blob(saved)
        os.write(fd, data)
    finally:
        os.close(fd)

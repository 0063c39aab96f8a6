"""Deleting a log while its bytes are uploaded again, at the same moment, from two sessions: whichever
wins, a stored log row always has its file; and re-uploading a log whose file went missing restores it.
On SQLite and PostgreSQL."""

from __future__ import annotations

import threading
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.db.engine import begin_write
from app.db.models import AuditEvent, FlightLog, Job
from app.errors import NotFoundError
from app.services.ingest import ingest_upload
from app.services.removal import delete_log
from app.store import blob_key
from tests.conftest import realdata_path
from tests.services.conftest import GOOD


def _upload(factory: sessionmaker[Session], settings: Settings, data: bytes) -> int:
    with factory() as session:
        return ingest_upload(session=session, settings=settings, chunks=[data], filename="a.bin",
                             airframe_name=None, uploader="tests").log.id


def _delete(factory: sessionmaker[Session], settings: Settings, log_id: int) -> None:
    with factory() as session:
        begin_write(session)
        try:
            delete_log(session=session, settings=settings, log_id=log_id, actor="tests")
        except NotFoundError:
            pass  # the other thread's upload came first and this id is gone: fine


def test_delete_and_upload_of_the_same_bytes_at_once_never_leave_a_row_without_its_file(
        factory: sessionmaker[Session], settings: Settings) -> None:
    data = Path(realdata_path(GOOD)).read_bytes()[:2_000_000]
    log_id = _upload(factory, settings, data)
    for _ in range(60):
        start = threading.Barrier(2)

        def delete(target: int = log_id, start: threading.Barrier = start) -> None:
            start.wait()
            _delete(factory, settings, target)

        def upload(start: threading.Barrier = start) -> None:
            start.wait()
            _upload(factory, settings, data)

        threads = [threading.Thread(target=delete), threading.Thread(target=upload)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        with factory() as session:
            rows = list(session.scalars(select(FlightLog)))
        for row in rows:
            assert (settings.data_dir / blob_key(row.sha256)).exists(), f"log {row.id} has no file"
        log_id = rows[0].id if rows else _upload(factory, settings, data)
    assert not list(settings.tmp_dir.iterdir())  # nothing left behind in tmp/


def test_the_same_bytes_restore_a_log_whose_file_went_missing(factory: sessionmaker[Session],
                                                              settings: Settings) -> None:
    data = Path(realdata_path(GOOD)).read_bytes()[:2_000_000]
    log_id = _upload(factory, settings, data)
    with factory() as session:
        sha = session.get_one(FlightLog, log_id).sha256
    (settings.data_dir / blob_key(sha)).unlink()
    assert _upload(factory, settings, data) == log_id  # still the same log
    assert (settings.data_dir / blob_key(sha)).read_bytes() == data
    with factory() as session:
        actions = list(session.scalars(select(AuditEvent.action).where(AuditEvent.target == f"log {log_id}")))
        queued = session.scalars(select(Job.status).where(Job.log_id == log_id).order_by(Job.id)).all()
    assert "restore_file" in actions
    assert len(queued) == 2 and queued[-1] == "queued"  # analysed again, now that the file is back

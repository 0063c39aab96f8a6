"""Ingesting uploads on SQLite and PostgreSQL: what it leaves behind for the other writers."""

from __future__ import annotations

from sqlalchemy.orm import Session, sessionmaker

from app.config import Settings
from app.services import audit
from app.services.ingest import ingest_upload
from tests.services.conftest import ingest_bytes

LOOKS_LIKE_DATAFLASH = (b"\xa3\x95\x80" + bytes(86)) * 2 + b"\x01" * 64  # kept; its analysis would fail


def test_the_same_bytes_again_leave_the_database_free_for_other_writers(
        factory: sessionmaker[Session], settings: Settings) -> None:
    # the upload page ingests several files in one request, one session: a known file must not keep
    # SQLite's write lock while the next file is staged, or workers wait (and give up) meanwhile
    first = ingest_bytes(factory, settings, LOOKS_LIKE_DATAFLASH, "a.bin")
    with factory() as request:
        again = ingest_upload(session=request, settings=settings, chunks=[LOOKS_LIKE_DATAFLASH],
                              filename="b.bin", airframe_name=None, uploader="tests")
        assert not again.created and again.log.id == first
        with factory() as worker:
            if worker.get_bind().dialect.name == "sqlite":
                worker.connection().exec_driver_sql("PRAGMA busy_timeout=500")
            audit.record(session=worker, actor="worker", action="analyze", target=f"log {first}")
            worker.commit()

"""SQLite is set up for a web server and workers sharing one file."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from sqlalchemy import text
from sqlalchemy.exc import IntegrityError

from app.db.engine import SQLITE_BUSY_TIMEOUT_MS, SQLITE_MMAP_BYTES, begin_write, make_engine, session_factory
from app.db.migrate import upgrade
from app.db.models import Airframe, FlightLog


def test_every_sqlite_connection_has_wal_a_busy_timeout_foreign_keys_and_mapped_reads(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'p.db'}")
    for _ in range(2):  # a new connection each time, not only the first
        with engine.connect() as conn:
            assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
            assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == SQLITE_BUSY_TIMEOUT_MS
            assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
            assert conn.exec_driver_sql("PRAGMA mmap_size").scalar() == SQLITE_MMAP_BYTES
        engine.dispose()


def test_a_row_pointing_at_nothing_is_refused(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'p.db'}")
    upgrade(engine)
    with session_factory(engine)() as session:
        session.add(FlightLog(sha256="0" * 64, original_name="a.bin", size_bytes=1, format="ulog",
                              airframe_id=999))
        with pytest.raises(IntegrityError):
            session.commit()


def test_writers_that_read_first_wait_for_each_other_instead_of_failing(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'p.db'}")
    upgrade(engine)
    factory = session_factory(engine)
    errors: list[BaseException] = []

    def add(k: int) -> None:
        try:
            for i in range(15):
                with factory() as session:
                    begin_write(session)
                    count = session.execute(text("SELECT count(*) FROM airframes")).scalar_one()
                    session.add(Airframe(name=f"w{k}-{i}-{count}"))
                    session.commit()
        except BaseException as err:  # collected for the main thread
            errors.append(err)

    threads = [threading.Thread(target=add, args=(k,)) for k in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    with factory() as session:
        assert session.execute(text("SELECT count(*) FROM airframes")).scalar_one() == 60

"""Engines and sessions. SQLite is set up for a web server and workers sharing one file."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from sqlalchemy import Connection, Engine, create_engine, event, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 10_000
# reads map the file instead of copying pages into each connection's cache, which SQLite empties whenever
# another connection commits: under uploads and workers' writes that made every page read again
# (bench/scale.py, load phase)
SQLITE_MMAP_BYTES = 256 * 1024 * 1024
IMMEDIATE = "propwatch_sqlite_immediate"  # execution option: this transaction will write


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    # pysqlite's own transaction handling is switched off; SQLAlchemy's "begin" event below emits BEGIN,
    # so SAVEPOINTs and the transaction boundaries are the ones the code asks for
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")  # readers never block the one writer
    cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA synchronous=NORMAL")  # safe with WAL; a power cut loses at most the last commit
    cursor.execute(f"PRAGMA mmap_size={SQLITE_MMAP_BYTES}")
    cursor.close()


def _sqlite_begin(conn: Connection) -> None:
    # In WAL mode a transaction that read first and then writes after another writer committed fails at
    # once with "database is locked" (its snapshot is stale; the busy timeout does not apply). A writing
    # transaction that reads first therefore takes the write lock up front, waiting for it if need be.
    conn.exec_driver_sql("BEGIN IMMEDIATE" if conn.get_execution_options().get(IMMEDIATE) else "BEGIN")


def begin_write(session: Session) -> None:
    """Start ``session``'s next transaction as a writing one (BEGIN IMMEDIATE on SQLite; nothing changes
    elsewhere). Commits what the session holds first, so call it where the caller's work is committed
    anyway."""
    session.commit()
    session.connection(execution_options={IMMEDIATE: True})


def make_engine(url: str) -> Engine:
    """An engine for ``url``; SQLite gets WAL, a busy timeout, foreign keys and mapped reads on every
    connection,
    PostgreSQL no JIT."""
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 10})
        event.listen(engine, "connect", _sqlite_pragmas)
        event.listen(engine, "begin", _sqlite_begin)
        return engine
    # no JIT: it compiles a keyset page's plan when the planner's costs are high (a filter over 100,000
    # logs), which takes longer than the page itself runs (bench/log_list.py)
    return create_engine(url, pool_pre_ping=True, connect_args={"options": "-c jit=off"})


def session_factory(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


@contextmanager
def session_scope(factory: sessionmaker[Session]) -> Iterator[Session]:
    """One unit of work for the worker and the CLI: commit on success, roll back on error."""
    session = factory()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def lock_blob(session: Session, sha256: str) -> None:
    """Hold the lock of one log's bytes until the transaction ends, so that an upload of them and the
    deletion of their log take turns: a PostgreSQL advisory lock keyed by the digest (SQLite's writers
    take turns already: ``begin_write``)."""
    if session.get_bind().dialect.name == "postgresql":
        key = int(sha256[:15], 16)  # 60 bits: a bigint, collisions only make two logs wait for each other
        session.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": key})


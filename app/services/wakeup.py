"""Waking idle workers when a job is queued, instead of leaving the job to their next poll.

PostgreSQL: a NOTIFY in the transaction that queues the job (delivered only if it commits), and a
LISTEN in every worker, on any machine. SQLite: a FIFO beside the database file, which the web server
and the workers share anyway; a byte written after the commit wakes the idle workers. Polling stays as
the fallback: a lost wake-up delays a job by one poll interval, never more.
"""

from __future__ import annotations

import logging
import os
import select
import stat
import time
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from sqlalchemy import Engine, event, text
from sqlalchemy.engine import URL
from sqlalchemy.orm import Session

if TYPE_CHECKING:
    import psycopg

log = logging.getLogger(__name__)
CHANNEL = "propwatch_jobs"
_FLAG = "propwatch_wake"
_RECONNECT_S = 5.0  # a lost LISTEN connection is tried again this often; polling covers the gap


def request(session: Session) -> None:
    """Wake the workers when ``session``'s transaction commits."""
    session.info[_FLAG] = True


def fifo_path(url: URL) -> Path | None:
    """The SQLite database's wake-up FIFO; None for PostgreSQL and in-memory databases."""
    database = url.database
    if url.get_backend_name() != "sqlite" or not database or database == ":memory:" or \
            database.startswith("file:"):
        return None
    return Path(os.path.abspath(database + ".wake"))


@event.listens_for(Session, "before_commit")
def _notify(session: Session) -> None:
    if session.info.get(_FLAG) and session.get_bind().dialect.name == "postgresql":
        session.execute(text(f"NOTIFY {CHANNEL}"))


@event.listens_for(Session, "after_commit")
def _poke(session: Session) -> None:
    if not session.info.pop(_FLAG, False):
        return
    path = fifo_path(session.get_bind().engine.url)
    if path is None:
        return
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
    except OSError:  # no FIFO yet (no worker ever ran here), or no worker has it open
        return
    try:
        if stat.S_ISFIFO(os.fstat(fd).st_mode):
            os.write(fd, b"\0")
    except BlockingIOError:  # the FIFO is full of wake-ups nobody has read yet: one more adds nothing
        pass
    finally:
        os.close(fd)


@event.listens_for(Session, "after_rollback")
def _forget(session: Session) -> None:
    session.info.pop(_FLAG, None)


class Waiter(Protocol):
    def wait(self, timeout_s: float) -> bool:
        """Block until a wake-up (True) or ``timeout_s`` (False)."""

    def close(self) -> None: ...


class FifoWaiter:
    """Wake-ups written to the SQLite database's FIFO."""

    def __init__(self, path: Path) -> None:
        try:
            os.mkfifo(path, 0o600)
        except FileExistsError:
            pass
        # opened for writing too, so the FIFO never reads as closed when the last writer goes away
        self._fd = os.open(path, os.O_RDWR | os.O_NONBLOCK)
        if not stat.S_ISFIFO(os.fstat(self._fd).st_mode):
            os.close(self._fd)
            raise OSError(f"{path} is not a FIFO")

    def wait(self, timeout_s: float) -> bool:
        ready, _, _ = select.select([self._fd], [], [], timeout_s)
        if not ready:
            return False
        try:
            while os.read(self._fd, 4096):
                pass
        except BlockingIOError:
            pass
        return True

    def close(self) -> None:
        os.close(self._fd)


class ListenWaiter:
    """NOTIFYs on the queue's channel, over a connection of its own; reconnects after an outage."""

    def __init__(self, url: URL) -> None:
        self._conninfo = url.set(drivername="postgresql").render_as_string(hide_password=False)
        self._conn: psycopg.Connection[object] | None = None
        self._retry_at = 0.0
        self._connection()  # listening before the worker's first claim: no job falls in between

    def _connection(self) -> psycopg.Connection[object] | None:
        if self._conn is not None or time.monotonic() < self._retry_at:
            return self._conn
        import psycopg  # only workers on PostgreSQL need it

        try:
            conn = psycopg.connect(self._conninfo, autocommit=True, connect_timeout=5)
            conn.execute(f"LISTEN {CHANNEL}")
        except psycopg.Error as err:
            log.warning("cannot listen for new jobs (%s); polling until it works", type(err).__name__)
            self._retry_at = time.monotonic() + _RECONNECT_S
            return None
        self._conn = conn
        return conn

    def wait(self, timeout_s: float) -> bool:
        conn = self._connection()
        if conn is None:
            time.sleep(timeout_s)
            return False
        import psycopg

        try:
            return any(True for _ in conn.notifies(timeout=timeout_s, stop_after=1))
        except psycopg.Error as err:
            log.warning("lost the connection that listens for new jobs (%s)", type(err).__name__)
            self.close()
            self._retry_at = time.monotonic() + _RECONNECT_S
            return False

    def close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None


def waiter_for(engine: Engine) -> Waiter | None:
    """How a worker on ``engine`` is woken; None: it polls only."""
    if engine.dialect.name == "postgresql":
        return ListenWaiter(engine.url)
    path = fifo_path(engine.url)
    if path is None:
        return None
    try:
        return FifoWaiter(path)
    except OSError as err:
        log.warning("no wake-ups through %s (%s); polling only", path, err)
        return None

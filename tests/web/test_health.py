"""The server answers over real HTTP; /healthz needs no login and checks the database."""

from __future__ import annotations

import sqlite3
import time
from concurrent.futures import ThreadPoolExecutor

from tests.web.conftest import Server


def test_healthz_is_open_and_checks_the_database(any_server: Server) -> None:
    with any_server.client() as client:
        answer = client.get("/healthz")
    assert answer.status_code == 200 and answer.json() == {"status": "ok"}


def test_healthz_says_unavailable_when_the_database_is_gone(server: Server) -> None:
    server.engine.dispose()
    (server.settings.data_dir.parent / "propwatch.db").unlink()
    (server.settings.data_dir.parent / "propwatch.db").mkdir()  # a folder where the file was: cannot open
    with server.client() as client:
        answer = client.get("/healthz")
    assert answer.status_code == 503 and answer.json()["status"] == "unavailable"


def test_a_request_waiting_for_a_database_lock_does_not_hold_up_the_others(server: Server) -> None:
    # a token's request stamps its last use (a write): on a SQLite file another writer holds, it waits
    # for the lock, and it must wait in a thread of the pool, not in the event loop every request needs
    token = server.token("viewer")
    holder = sqlite3.connect(server.settings.data_dir.parent / "propwatch.db", isolation_level=None)
    holder.execute("BEGIN IMMEDIATE")  # another writer, e.g. a worker committing a result
    try:
        with ThreadPoolExecutor(1) as pool, server.client(token) as script, server.client() as probe:
            waiting = pool.submit(script.get, "/api/v1/airframes")
            time.sleep(0.3)  # the script's request is now waiting for the lock
            started = time.monotonic()
            assert probe.get("/healthz").status_code == 200
            assert time.monotonic() - started < 5.0  # blocked, it would wait out the 10 s busy timeout
            time.sleep(1.0)
            holder.execute("ROLLBACK")
            assert waiting.result(timeout=15).status_code == 200
    finally:
        holder.close()


def test_requests_when_the_database_is_gone_are_503_with_a_reason(server: Server) -> None:
    token = server.token("viewer")
    server.engine.dispose()
    (server.settings.data_dir.parent / "propwatch.db").unlink()
    (server.settings.data_dir.parent / "propwatch.db").mkdir()  # a folder where the file was: cannot open
    with server.client(token) as script:
        answer = script.get("/api/v1/airframes")
        page = script.get("/", headers={"Accept": "text/html"})
    assert answer.status_code == 503
    assert answer.json() == {"detail": "the database is unavailable or busy; try again shortly"}
    assert page.status_code == 503 and 'data-status="503"' in page.text
    assert page.headers["content-security-policy"].startswith("default-src 'self'")

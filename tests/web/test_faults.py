"""Faults the service must ride out: a database that refuses writes (a full disk) still serves reads, and
the writes it refuses are a 507 {detail}."""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Iterator
from typing import Any

import pytest
from sqlalchemy import event

from tests.web.api_support import problem
from tests.web.conftest import Server

WRITES = ("INSERT", "UPDATE", "DELETE")


class RefuseWrites:
    """A hook in the server's own engine: while ``on``, every INSERT, UPDATE and DELETE fails as SQLite
    fails on a full disk."""

    def __init__(self) -> None:
        self.on = threading.Event()
        self.refused = 0

    def __call__(self, _conn: Any, _cursor: Any, statement: str, *_args: Any) -> None:
        if self.on.is_set() and statement.lstrip().upper().startswith(WRITES):
            self.refused += 1
            raise sqlite3.OperationalError("database or disk is full")


@pytest.fixture
def refuse_writes(server: Server) -> Iterator[RefuseWrites]:
    hook = RefuseWrites()
    event.listen(server.engine, "before_cursor_execute", hook)
    yield hook
    event.remove(server.engine, "before_cursor_execute", hook)


def test_reads_with_a_token_work_while_the_database_refuses_writes(server: Server,
                                                                   refuse_writes: RefuseWrites) -> None:
    viewer, admin = server.token("viewer"), server.token("admin")
    refuse_writes.on.set()
    with server.client(viewer) as client:
        for _ in range(3):
            answer = client.get("/api/v1/airframes")
            assert answer.status_code == 200, answer.text
            assert answer.json() == []
    assert refuse_writes.refused >= 1  # the token's last_used_at was tried, and refused
    with server.client(admin) as client:
        assert client.get("/api/v1/tokens").status_code == 200
        created = client.post("/api/v1/tokens", json={"name": "new-one", "role": "viewer"})
    assert "disk is full" in problem(created, 507)
    refuse_writes.on.clear()
    with server.client(admin) as client:  # and once writes work again, so does everything
        assert client.post("/api/v1/tokens", json={"name": "new-one", "role": "viewer"}).status_code == 201
        names = {row["name"] for row in client.get("/api/v1/tokens").json()}
    assert "new-one" in names

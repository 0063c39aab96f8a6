"""The server answers over real HTTP; /healthz needs no login and checks the database."""

from __future__ import annotations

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

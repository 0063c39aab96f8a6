"""Who may call the API: credentials, roles, tokens (stored only as hashes) and users, over real HTTP."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from datetime import timedelta
from pathlib import Path

import pytest
from sqlalchemy import event, select

from app.db.models import ApiToken, FlightLog
from tests.web.api_support import problem, upload
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, logged_in, page_csrf


@pytest.mark.parametrize(("method", "path"), [
    ("GET", "/api/v1/airframes"), ("GET", "/api/v1/logs/1"), ("POST", "/api/v1/logs"),
    ("GET", "/api/v1/tokens"), ("DELETE", "/api/v1/tokens/1")])
def test_no_credentials_is_401(server: Server, method: str, path: str) -> None:
    with server.client() as client:
        answer = client.request(method, path)
    assert "log in" in problem(answer, 401)
    assert answer.headers["www-authenticate"] == "Bearer"


def test_a_wrong_token_is_401(server: Server) -> None:
    with server.client("pw_not-a-token") as client:
        assert "not valid" in problem(client.get("/api/v1/airframes"), 401)


def test_a_viewer_reads_but_cannot_upload(server: Server) -> None:
    with server.client(server.token("viewer")) as client:
        assert client.get("/api/v1/airframes").json() == []
        detail = problem(upload(client, b"FMT,not important"), 403)
    assert "maintainer" in detail
    assert list(server.settings.blobs_dir.glob("*")) == []


def test_a_maintainer_cannot_manage_tokens_or_users(server: Server) -> None:
    with server.client(server.token("maintainer")) as client:
        problem(client.get("/api/v1/tokens"), 403)
        problem(client.post("/api/v1/users", json={"name": "eve", "role": "admin"}), 403)


def test_a_token_made_by_the_api_works_until_revoked(server: Server) -> None:
    with server.client(server.token("admin")) as admin:
        made = admin.post("/api/v1/tokens", json={"name": "ci-fleet", "role": "maintainer"})
        assert made.status_code == 201, made.text
        token = made.json()
        assert token["role"] == "maintainer" and token["revoked_at"] is None
        assert token["token"].startswith(token["prefix"])
        with server.client(token["token"]) as ci:
            assert ci.get("/api/v1/airframes").status_code == 200
            assert admin.delete(f"/api/v1/tokens/{token['id']}").status_code == 204
            assert "not valid" in problem(ci.get("/api/v1/airframes"), 401)
        listed = {t["id"]: t for t in admin.get("/api/v1/tokens").json()}
        assert listed[token["id"]]["revoked_at"] is not None
        assert listed[token["id"]]["last_used_at"] is not None
        assert all("token" not in t for t in listed.values())  # shown once, at creation only
        problem(admin.delete("/api/v1/tokens/9999"), 404)


def test_tokens_are_stored_as_hashes_only(server: Server) -> None:
    with server.client(server.token("admin")) as admin:
        plain = admin.post("/api/v1/tokens", json={"name": "script", "role": "viewer"}).json()["token"]
    with server.factory() as session:
        rows = session.scalars(select(ApiToken)).all()
        values = [str(getattr(row, c.key)) for row in rows for c in ApiToken.__table__.columns]
    assert hashlib.sha256(plain.encode()).hexdigest() in values
    assert not any(plain in value for value in values)
    server.engine.dispose()  # the whole database file, write-ahead log included, holds no plain token
    db = server.settings.data_dir.parent / "propwatch.db"
    for path in (db, db.with_name("propwatch.db-wal")):
        if path.exists():
            assert plain.encode() not in path.read_bytes()


def test_token_requests_are_validated(server: Server) -> None:
    with server.client(server.token("admin")) as admin:
        assert "role" in problem(admin.post("/api/v1/tokens", json={"name": "x", "role": "root"}), 422)
        assert "name" in problem(admin.post("/api/v1/tokens", json={"name": "a b/c", "role": "viewer"}), 400)
        problem(admin.post("/api/v1/tokens", json={"name": "x", "role": "viewer", "extra": 1}), 422)
        problem(admin.post("/api/v1/tokens", content=b"{not json",
                           headers={"content-type": "application/json"}), 422)


def test_admin_creates_and_lists_users(server: Server) -> None:
    with server.client(server.token("admin")) as admin:
        made = admin.post("/api/v1/users", json={"name": "mechanic", "role": "maintainer",
                                                 "password": "long enough password"})
        assert made.status_code == 201, made.text
        assert made.json()["name"] == "mechanic" and made.json()["role"] == "maintainer"
        assert "password" not in made.json()
        assert "already" in problem(admin.post("/api/v1/users", json={"name": "mechanic",
                                                                      "role": "viewer"}), 409)
        assert "password" in problem(admin.post("/api/v1/users", json={"name": "bob", "role": "viewer",
                                                                       "password": "short"}), 400)
        names = [u["name"] for u in admin.get("/api/v1/users").json()]
    assert names == ["mechanic"]


def test_a_logged_in_browser_uses_the_api_with_its_csrf_token(server: Server, browsers: Browsers,
                                                              sim_log: Callable[..., Path]) -> None:
    # the upload page's script posts to the API with the session cookie: only with the page's token
    client = logged_in(server, browsers, "maintainer")
    assert client.get("/api/v1/airframes").status_code == 200
    data = sim_log(duration_s=49.0, imu_rate_hz=25)
    assert "expired" in problem(upload(client, data), 403)
    assert list(server.settings.blobs_dir.glob("*")) == []
    client.headers["X-CSRF-Token"] = page_csrf(client)
    answer = upload(client, data)
    assert answer.status_code == 202, answer.text
    with server.factory() as session:
        assert session.scalar(select(FlightLog.uploader)) == "maintainer1"


def test_a_token_is_stamped_once_a_minute_not_on_every_request(server: Server) -> None:
    token = server.token("viewer")
    stamps: list[str] = []

    def count(_conn: object, _cursor: object, statement: str, *_args: object) -> None:
        if statement.lstrip().upper().startswith("UPDATE API_TOKENS"):
            stamps.append(statement)

    event.listen(server.engine, "before_cursor_execute", count)
    try:
        with server.client(token) as client:
            for _ in range(5):
                assert client.get("/api/v1/airframes").status_code == 200
            assert len(stamps) == 1  # a script's reads do not each take the write lock
            with server.factory() as session:
                row = session.scalars(select(ApiToken).where(ApiToken.name == "viewer-token")).one()
                assert row.last_used_at is not None
                row.last_used_at -= timedelta(minutes=2)
                session.commit()
            stamps.clear()  # this test's own update
            assert client.get("/api/v1/airframes").status_code == 200
            assert len(stamps) == 1
    finally:
        event.remove(server.engine, "before_cursor_execute", count)

"""Logging in and out of the HTML pages, the CSRF checks on their forms, the ``next`` redirect, roles, and
the admin pages for users and tokens; over real HTTP."""

from __future__ import annotations

import json
from base64 import b64encode
from contextlib import contextmanager
from pathlib import Path

import pytest
from itsdangerous import TimestampSigner

from app.config import Settings
from app.db.engine import make_engine
from app.web.app import SESSION_COOKIE
from tests.web.conftest import PASSWORD, Server, _serve
from tests.web.pages_support import Browsers, csrf_of, log_in, logged_in, one, page_csrf, soup, text


def test_login_and_logout_need_the_forms_csrf_token(server: Server, browsers: Browsers) -> None:
    server.user("ana", "viewer")
    client = browsers()
    form = one(soup(client.get("/login")), "#login-form")
    assert {i["name"] for i in form.select("input")} == {"csrf_token", "next", "name", "password"}
    assert one(form, "input[name=password]")["type"] == "password"

    refused = client.post("/login", data={"name": "ana", "password": PASSWORD, "next": "/"})
    assert refused.status_code == 403
    assert text(soup(refused), ".error h1").startswith("403")
    assert client.get("/").status_code == 303  # still logged out

    forged = client.post("/login", data={"name": "ana", "password": PASSWORD, "csrf_token": "x" * 43})
    assert forged.status_code == 403

    answer = client.post("/login", data={"name": "ana", "password": PASSWORD, "csrf_token": csrf_of(form)})
    assert answer.status_code == 303 and answer.headers["location"] == "/"
    fleet = soup(client.get("/"))
    assert text(fleet, "header .who .user") == "ana" and text(fleet, "header .who .role") == "viewer"

    assert client.post("/logout").status_code == 403  # no token: a page of another site cannot log us out
    assert client.get("/").status_code == 200
    logout = one(fleet, "form[action='/logout']")
    gone = client.post("/logout", data={"csrf_token": csrf_of(logout)})
    assert gone.status_code == 303 and gone.headers["location"] == "/login"
    assert "ana logged out" in text(soup(client.get("/login")), ".flash-ok")
    assert client.get("/").headers["location"] == "/login?next=/"


def test_a_new_session_starts_at_login(server: Server, browsers: Browsers) -> None:
    server.user("ana", "viewer")
    client = browsers()
    before = page_csrf(client, "/login")
    assert log_in(client, "ana").status_code == 303
    assert page_csrf(client, "/") != before  # a token planted before login is worthless after it


def test_a_wrong_password_shows_the_form_again(server: Server, browsers: Browsers) -> None:
    server.user("ana", "viewer")
    client = browsers()
    answer = log_in(client, "ana", password="not the password", next_="/upload")
    assert answer.status_code == 401
    page = soup(answer)
    assert text(page, ".flash-error") == "wrong name or password"
    assert one(page, "#login-form input[name=name]")["value"] == "ana"
    assert one(page, "#login-form input[name=next]")["value"] == "/upload"
    assert client.get("/").status_code == 303


@pytest.mark.parametrize("path", ["/", "/airframes/1", "/flights/1", "/upload", "/uploads?ids=1",
                                  "/admin/users", "/admin/tokens", "/admin/webhooks"])
def test_logged_out_browsers_are_sent_to_login(server: Server, browsers: Browsers, path: str) -> None:
    with browsers() as client:
        answer = client.get(path)
    assert answer.status_code == 303
    assert answer.headers["location"] == f"/login?next={path.replace('?', '%3F').replace('=', '%3D')}"


def test_unknown_pages_are_an_error_page_for_browsers_and_detail_for_scripts(server: Server,
                                                                            browsers: Browsers) -> None:
    client = logged_in(server, browsers, "viewer")
    answer = client.get("/no/such/page")
    assert answer.status_code == 404 and "there is nothing at /no/such/page" in text(soup(answer), "main")
    # the page repeats what was asked for: it gets the headers every page has (no framing, no scripts)
    assert "frame-ancestors 'none'" in answer.headers["content-security-policy"]
    assert answer.headers["x-content-type-options"] == "nosniff"
    with server.client(server.token("viewer")) as script:
        missing = script.get("/api/v1/nothing")
    assert missing.status_code == 404 and missing.json() == {"detail": "there is nothing at /api/v1/nothing"}


@pytest.mark.parametrize(("role", "links"), [("viewer", ["/"]), ("maintainer", ["/", "/upload"]),
                                           ("admin", ["/", "/upload", "/admin/users", "/admin/tokens",
                                                     "/admin/webhooks"])])
def test_an_error_page_keeps_the_navigation_of_who_is_logged_in(server: Server, browsers: Browsers, role: str,
                                                                links: list[str]) -> None:
    client = logged_in(server, browsers, role)
    for path in ("/no/such/page", "/flights/999999", "/airframes/999999"):
        page = soup(client.get(path))
        assert [a["href"] for a in page.select("nav[aria-label=main] a")] == links, path
        assert text(page, ".who .role") == role
        assert page.select(".who form[action='/logout']")


def test_login_returns_to_the_page_asked_for(server: Server, browsers: Browsers) -> None:
    server.user("mo", "maintainer")
    client = browsers()
    form = one(soup(client.get("/login", params={"next": "/upload"})), "#login-form")
    assert one(form, "input[name=next]")["value"] == "/upload"
    answer = log_in(client, "mo", next_="/upload")
    assert answer.status_code == 303 and answer.headers["location"] == "/upload"


@pytest.mark.parametrize("target", ["https://evil.example/", "//evil.example/x", "/\\evil.example",
                                    "\\\\evil.example", "/\t/evil.example", "javascript:alert(1)",
                                    "http:/evil.example", "evil.example", ""])
def test_next_cannot_lead_off_the_site(server: Server, browsers: Browsers, target: str) -> None:
    server.user("ana", "viewer")
    client = browsers()
    form = one(soup(client.get("/login", params={"next": target})), "#login-form")
    assert one(form, "input[name=next]")["value"] == "/"
    answer = client.post("/login", data={"name": "ana", "password": PASSWORD, "csrf_token": csrf_of(form),
                                         "next": target})
    assert answer.status_code == 303 and answer.headers["location"] == "/"


def test_a_viewer_sees_no_admin_or_maintainer_pages(server: Server, browsers: Browsers) -> None:
    client = logged_in(server, browsers, "viewer")
    nav = {a.get_text(strip=True) for a in soup(client.get("/")).select("header nav a")}
    assert nav == {"Fleet"}
    for path in ("/admin/users", "/admin/tokens", "/upload"):
        answer = client.get(path)
        assert answer.status_code == 403, path
        error = one(soup(answer), ".error")
        assert error["data-status"] == "403" and "viewer" in text(error, ".detail")
    csrf = page_csrf(client)
    for path, form in (("/airframes/1/baseline", {"log_ids": "1", "note": "x"}),
                       ("/airframes/1/rename", {"name": "x"}),
                       ("/admin/tokens", {"name": "t", "role": "admin"}),
                       ("/admin/users", {"name": "u", "role": "admin", "password": "p" * 12})):
        answer = client.post(path, data={**form, "csrf_token": csrf})
        assert answer.status_code == 403, path
        assert one(soup(answer), ".error")["data-status"] == "403"


def test_a_maintainer_may_not_manage_users_or_tokens(server: Server, browsers: Browsers) -> None:
    client = logged_in(server, browsers, "maintainer")
    nav = {a.get_text(strip=True) for a in soup(client.get("/")).select("header nav a")}
    assert nav == {"Fleet", "Upload"}
    assert client.get("/upload").status_code == 200
    assert client.get("/admin/users").status_code == 403
    assert client.get("/admin/tokens").status_code == 403


def test_an_admin_creates_a_user_who_can_log_in(server: Server, browsers: Browsers) -> None:
    admin = logged_in(server, browsers, "admin")
    page = soup(admin.get("/admin/users"))
    form = one(page, "#user-form")
    created = admin.post("/admin/users", data={"name": "crew.chief", "role": "maintainer",
                                               "password": "a long password", "csrf_token": csrf_of(form)})
    assert created.status_code == 303 and created.headers["location"] == "/admin/users"
    page = soup(admin.get("/admin/users"))
    assert text(page, ".flash-ok") == "user crew.chief created as maintainer"
    assert text(page, "tr[data-user='crew.chief'] .role") == "maintainer"

    again = admin.post("/admin/users", data={"name": "crew.chief", "role": "viewer",
                                             "password": "another password", "csrf_token": csrf_of(form)})
    assert again.status_code == 303
    assert "already a user" in text(soup(admin.get("/admin/users")), ".flash-error")
    short = admin.post("/admin/users", data={"name": "shorty", "role": "viewer", "password": "short",
                                             "csrf_token": csrf_of(form)})
    assert short.status_code == 303
    assert "at least 10 characters" in text(soup(admin.get("/admin/users")), ".flash-error")

    crew = browsers()
    assert log_in(crew, "crew.chief", password="a long password").status_code == 303
    assert text(soup(crew.get("/")), "header .who .role") == "maintainer"


def test_a_token_is_shown_once_and_works_until_revoked(server: Server, browsers: Browsers) -> None:
    admin = logged_in(server, browsers, "admin")
    form = one(soup(admin.get("/admin/tokens")), "#token-form")
    created = admin.post("/admin/tokens", data={"name": "fleet-ci", "role": "viewer",
                                                "csrf_token": csrf_of(form)})
    assert created.status_code == 200 and created.headers["cache-control"] == "no-store"
    plain = text(soup(created), "#new-token")
    assert plain.startswith("pw_")

    listing = admin.get("/admin/tokens")
    assert plain not in listing.text
    row = one(soup(listing), "#tokens tr.live")
    assert row.select("code")[0].get_text().startswith(plain[:10])
    assert text(row, ".role") == "viewer"

    with server.client(plain) as script:
        assert script.get("/", headers={"Accept": "text/html"}).status_code == 200
        revoke = one(row, "form")
        assert admin.post(str(revoke["action"]), data={"csrf_token": csrf_of(revoke)}).status_code == 303
        page = soup(admin.get("/admin/tokens"))
        assert "revoked" in text(page, ".flash-ok")
        assert one(page, "#tokens tr.revoked")["data-token-id"] == row["data-token-id"]
        assert script.get("/").status_code == 401


def test_pages_answer_a_missing_thing_with_the_error_page(server: Server, browsers: Browsers) -> None:
    client = logged_in(server, browsers, "viewer")
    for path in ("/flights/999", "/airframes/999"):
        answer = client.get(path)
        assert answer.status_code == 404
        page = soup(answer)
        assert one(page, ".error")["data-status"] == "404"
        assert "999" in text(page, ".error .detail")
        assert one(page, "form[action='/logout']")  # still logged in, and the nav says so


def test_a_demo_server_accepts_no_session_it_did_not_sign(tmp_path: Path) -> None:
    # demo mode runs without a configured secret; a key everyone can read in the source would let anyone
    # who reaches the server sign {"user_id": 1} and act as the demo admin
    url = f"sqlite:///{tmp_path / 'propwatch.db'}"
    settings = Settings(data_dir=tmp_path / "data", database_url=url, demo=True)
    with contextmanager(_serve)(settings, make_engine(url)) as demo:
        demo.user("demo", "admin")
        payload = b64encode(json.dumps({"user_id": 1}).encode())
        for key in ("propwatch-demo-secret-do-not-use-in-production", ""):
            with demo.client() as forger:
                forger.headers["Accept"] = "text/html"
                forger.cookies.set(SESSION_COOKIE, TimestampSigner(key).sign(payload).decode())
                answer = forger.get("/admin/users")
                assert answer.status_code == 303 and answer.headers["location"].startswith("/login")
        with demo.client() as browser:
            assert log_in(browser, "demo").status_code == 303  # its own sessions work
            assert browser.get("/admin/users").status_code == 200

"""A login ends when it should: logout, a password change or reset, a disabled user, an admin's "end all
sessions", its age; a new role applies at once. Checked with the old cookie, as an attacker holding it
would use it, against a real server on SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import timedelta

import httpx
from sqlalchemy import select, update

from app.db.models import AuditEvent, User, UserSession, utcnow
from app.web.app import SESSION_COOKIE
from tests.web.api_support import problem
from tests.web.conftest import PASSWORD, Server
from tests.web.pages_support import Browsers, log_in, logged_in, one, page_csrf, soup, text

NEW_PASSWORD = "another long password"


def _replay(browsers: Browsers, cookie: str) -> httpx.Client:
    """A new browser holding a copy of a session cookie."""
    client = browsers()
    client.cookies.set(SESSION_COOKIE, cookie, domain="127.0.0.1")
    return client


def _cookie(client: httpx.Client) -> str:
    value = client.cookies.get(SESSION_COOKIE)
    assert value
    return value


def _ended(client: httpx.Client) -> None:
    """The cookie no longer logs anyone in: pages go to the login, the API answers 401."""
    answer = client.get("/")
    assert answer.status_code == 303 and answer.headers["location"].startswith("/login"), answer.text
    assert "log in" in problem(client.get("/api/v1/airframes", headers={"Accept": "application/json"}), 401)


def _user_id(server: Server, name: str) -> int:
    with server.factory() as session:
        found = session.scalar(select(User.id).where(User.name == name))
    assert found is not None
    return found


def test_logout_ends_that_login_only(any_server: Server, browsers: Browsers) -> None:
    phone = logged_in(any_server, browsers, "viewer", "crew")
    desk = browsers()
    assert log_in(desk, "crew").status_code == 303
    copied = _replay(browsers, _cookie(phone))
    assert copied.get("/").status_code == 200  # the copy works while the login lasts
    assert phone.post("/logout", data={"csrf_token": page_csrf(phone)}).status_code == 303
    _ended(copied)
    assert desk.get("/").status_code == 200  # the other device's login stays


def test_a_password_change_ends_the_other_logins_and_keeps_this_one(any_server: Server,
                                                                     browsers: Browsers) -> None:
    mine = logged_in(any_server, browsers, "maintainer", "chief")
    other = browsers()
    assert log_in(other, "chief").status_code == 303
    form = one(soup(mine.get("/account")), "#password-form")
    wrong = mine.post("/account/password", data={"csrf_token": page_csrf(mine, "/account"),
                                                  "current": "not it at all", "new": NEW_PASSWORD})
    assert wrong.status_code == 303
    assert "the current password is wrong" in text(soup(mine.get("/account")), ".flash-error")
    assert form["action"] == "/account/password"
    answer = mine.post("/account/password", data={"csrf_token": page_csrf(mine, "/account"),
                                                   "current": PASSWORD, "new": NEW_PASSWORD})
    assert answer.status_code == 303
    assert "your other logins ended" in text(soup(mine.get("/account")), ".flash")
    _ended(other)
    assert mine.get("/").status_code == 200
    assert log_in(browsers(), "chief").status_code == 401  # the old password
    assert log_in(browsers(), "chief", NEW_PASSWORD).status_code == 303


def test_an_admin_disables_a_user_and_their_logins_end(any_server: Server, browsers: Browsers) -> None:
    admin = logged_in(any_server, browsers, "admin", "boss")
    crew = logged_in(any_server, browsers, "maintainer", "crew")
    crew_id = _user_id(any_server, "crew")
    csrf = page_csrf(admin, "/admin/users")
    answer = admin.post(f"/admin/users/{crew_id}/disabled", data={"csrf_token": csrf, "disabled": "true"})
    assert answer.status_code == 303
    users_page = soup(admin.get("/admin/users"))
    assert "crew disabled" in text(users_page, ".flash")
    assert text(users_page, "tr[data-user=crew] .state") == "disabled"
    _ended(crew)
    assert log_in(browsers(), "crew").status_code == 401
    admin.post(f"/admin/users/{crew_id}/disabled", data={"csrf_token": csrf, "disabled": "false"})
    assert log_in(browsers(), "crew").status_code == 303
    with any_server.factory() as session:
        actions = list(session.scalars(select(AuditEvent.action).where(AuditEvent.target == "user crew")))
    assert "disable_user" in actions and "enable_user" in actions


def test_an_admin_ends_every_login_of_a_user(any_server: Server, browsers: Browsers) -> None:
    admin = logged_in(any_server, browsers, "admin", "boss")
    crew = [logged_in(any_server, browsers, "viewer", "crew")]
    crew.append(browsers())
    assert log_in(crew[1], "crew").status_code == 303
    crew_id = _user_id(any_server, "crew")
    assert text(soup(admin.get("/admin/users")), "tr[data-user=crew] .logins") == "2 open"
    admin.post(f"/admin/users/{crew_id}/sessions/end", data={"csrf_token": page_csrf(admin, "/admin/users")})
    users_page = soup(admin.get("/admin/users"))
    assert "2 logins of crew ended" in text(users_page, ".flash")
    assert text(users_page, "tr[data-user=crew] .logins") == "0 open"
    for client in crew:
        _ended(client)
    assert log_in(crew[0], "crew").status_code == 303  # a new login works


def test_a_new_role_applies_to_the_next_request(server: Server, browsers: Browsers) -> None:
    admin = logged_in(server, browsers, "admin", "boss")
    crew = logged_in(server, browsers, "maintainer", "crew")
    assert crew.get("/upload").status_code == 200
    admin.post(f"/admin/users/{_user_id(server, 'crew')}/role",
               data={"csrf_token": page_csrf(admin, "/admin/users"), "role": "viewer"})
    assert "crew is now a viewer" in text(soup(admin.get("/admin/users")), ".flash")
    answer = crew.get("/upload")
    assert answer.status_code == 403 and "needs the maintainer role" in answer.text


def test_a_login_ends_at_its_age_however_often_it_was_used(server: Server, browsers: Browsers) -> None:
    crew = logged_in(server, browsers, "viewer", "crew")
    assert crew.get("/").status_code == 200
    with server.factory() as session:  # as if it had begun a day past the limit
        session.execute(update(UserSession).values(
            created_at=utcnow() - timedelta(seconds=server.settings.session_max_age_s + 86400)))
        session.commit()
    _ended(crew)


def test_the_api_changes_users_and_ends_their_logins(any_server: Server, browsers: Browsers) -> None:
    crew = logged_in(any_server, browsers, "maintainer", "crew")
    crew_id = _user_id(any_server, "crew")
    with any_server.client(any_server.token("admin")) as admin, \
            any_server.client(any_server.token("maintainer")) as maintainer:
        refused = maintainer.patch(f"/api/v1/users/{crew_id}", json={"role": "viewer"})
        assert "needs the admin role" in problem(refused, 403)
        assert "needs the admin role" in problem(maintainer.delete(f"/api/v1/users/{crew_id}/sessions"), 403)
        assert crew.get("/").status_code == 200  # refused changes changed nothing

        changed = admin.patch(f"/api/v1/users/{crew_id}", json={"role": "viewer"})
        assert changed.status_code == 200 and changed.json()["role"] == "viewer"
        assert crew.get("/").status_code == 200  # a role change keeps the login
        short = admin.patch(f"/api/v1/users/{crew_id}", json={"password": "short"})
        assert "10 characters" in problem(short, 400)
        assert admin.patch(f"/api/v1/users/{crew_id}", json={"password": NEW_PASSWORD}).status_code == 200
        _ended(crew)
        assert log_in(crew, "crew", NEW_PASSWORD).status_code == 303
        assert admin.delete(f"/api/v1/users/{crew_id}/sessions").json() == {"ended": 1}
        _ended(crew)
        assert "no user 999" in problem(admin.delete("/api/v1/users/999/sessions"), 404)
        assert "no user 999" in problem(admin.patch("/api/v1/users/999", json={"disabled": True}), 404)
        assert "not permitted" in problem(admin.patch(f"/api/v1/users/{crew_id}", json={"name": "x"}), 422)


def test_the_last_active_admin_can_be_neither_demoted_nor_disabled(server: Server) -> None:
    server.user("boss", "admin")
    boss = _user_id(server, "boss")
    with server.client(server.token("admin")) as admin:
        for change in ({"role": "maintainer"}, {"disabled": True}):
            assert "last active admin" in problem(admin.patch(f"/api/v1/users/{boss}", json=change), 409)
        server.user("deputy", "admin")
        answer = admin.patch(f"/api/v1/users/{boss}", json={"role": "maintainer"})
    assert answer.json()["role"] == "maintainer"

"""Every route the app serves, asked by every kind of caller: nobody, a made-up token, a made-up session
cookie, and a viewer, maintainer and admin each by API token and by logged-in session. The routes come
from the app itself, so a new one without an entry in REQUIRED fails this test until someone says who
may call it. Against a real server on SQLite and PostgreSQL."""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

import httpx
from fastapi.routing import APIRoute

from app.services.users import RANK
from app.web.app import SESSION_COOKIE, create_app
from tests.web.conftest import Server
from tests.web.pages_support import Browsers, log_in, page_csrf

PUBLIC, ANYONE, SESSION = "public", "anyone logged in", "a logged-in user (not a token)"
# who may call each route: a role (and every role above it), or one of the three above
REQUIRED: dict[tuple[str, str], str] = {
    ("GET", "/healthz"): PUBLIC, ("GET", "/login"): PUBLIC, ("POST", "/login"): PUBLIC,
    ("POST", "/logout"): ANYONE, ("GET", "/account"): ANYONE, ("POST", "/account/password"): SESSION,
    ("GET", "/"): "viewer", ("GET", "/airframes/{airframe_id}"): "viewer",
    ("GET", "/flights/{log_id}"): "viewer", ("GET", "/uploads"): "viewer", ("GET", "/docs"): "viewer",
    ("GET", "/openapi.json"): "viewer", ("GET", "/api/v1/airframes"): "viewer",
    ("GET", "/api/v1/airframes/{airframe_id}"): "viewer",
    ("GET", "/api/v1/airframes/{airframe_id}/history"): "viewer", ("GET", "/api/v1/logs/{log_id}"): "viewer",
    ("GET", "/api/v1/logs/{log_id}/file"): "viewer",
    ("GET", "/api/v1/logs/{log_id}/snowflakes/{axis}.png"): "viewer",
    ("GET", "/api/v1/logs/{log_id}/plots"): "viewer", ("GET", "/api/v1/logs"): "viewer",
    ("PUT", "/api/v1/logs/{log_id}/airframe"): "maintainer",
    ("GET", "/upload"): "maintainer", ("POST", "/upload"): "maintainer",
    ("POST", "/api/v1/logs"): "maintainer", ("POST", "/api/v1/logs/raw"): "maintainer",
    ("DELETE", "/api/v1/logs/{log_id}"): "maintainer", ("POST", "/flights/{log_id}/delete"): "maintainer",
    ("POST", "/airframes/{airframe_id}/baseline"): "maintainer",
    ("POST", "/airframes/{airframe_id}/rename"): "maintainer",
    ("POST", "/airframes/{airframe_id}/merge"): "maintainer",
    ("POST", "/api/v1/airframes/{airframe_id}/baselines"): "maintainer",
    ("GET", "/api/v1/airframes/{airframe_id}/baselines/{baseline_id}"): "viewer",
    ("POST", "/api/v1/airframes/{airframe_id}/events"): "maintainer",
    ("GET", "/api/v1/airframes/{airframe_id}/events"): "viewer",
    ("POST", "/airframes/{airframe_id}/events"): "maintainer",
    ("POST", "/flights/{log_id}/airframe"): "maintainer",
    ("PATCH", "/api/v1/airframes/{airframe_id}"): "maintainer",
    ("POST", "/api/v1/airframes/{airframe_id}/merge"): "maintainer",
    ("GET", "/admin/users"): "admin", ("POST", "/admin/users"): "admin",
    ("POST", "/admin/users/{user_id}/role"): "admin", ("POST", "/admin/users/{user_id}/disabled"): "admin",
    ("POST", "/admin/users/{user_id}/password"): "admin",
    ("POST", "/admin/users/{user_id}/sessions/end"): "admin", ("GET", "/admin/tokens"): "admin",
    ("POST", "/admin/tokens"): "admin", ("POST", "/admin/tokens/{token_id}/revoke"): "admin",
    ("GET", "/api/v1/users"): "admin", ("POST", "/api/v1/users"): "admin",
    ("PATCH", "/api/v1/users/{user_id}"): "admin", ("DELETE", "/api/v1/users/{user_id}/sessions"): "admin",
    ("GET", "/api/v1/tokens"): "admin", ("POST", "/api/v1/tokens"): "admin",
    ("DELETE", "/api/v1/tokens/{token_id}"): "admin", ("GET", "/api/v1/webhooks"): "admin",
    ("POST", "/api/v1/webhooks"): "admin", ("DELETE", "/api/v1/webhooks/{webhook_id}"): "admin",
    ("GET", "/api/v1/webhooks/{webhook_id}/deliveries"): "admin", ("GET", "/admin/webhooks"): "admin",
    ("POST", "/admin/webhooks"): "admin", ("POST", "/admin/webhooks/{webhook_id}/delete"): "admin",
}
PARAMETER = re.compile(r"\{(\w+)\}")


def _routes(routes: list[Any], prefix: str = "") -> Iterator[tuple[str, str]]:
    """(method, path) of every route, through included routers."""
    for route in routes:
        if isinstance(route, APIRoute):
            for method in route.methods:
                yield method, prefix + route.path
        elif hasattr(route, "original_router"):  # a router included in another
            yield from _routes(route.original_router.routes, prefix + (route.include_context.prefix or ""))
        elif hasattr(route, "routes") and not hasattr(route, "app"):
            yield from _routes(route.routes, prefix)


def _callers(server: Server, browsers: Browsers) -> dict[str, tuple[httpx.Client, str | None, bool]]:
    """Each kind of caller: its client, its role (None: nobody), and whether it is a browser login."""
    out: dict[str, tuple[httpx.Client, str | None, bool]] = {"nobody": (browsers(), None, False)}
    out["made-up token"] = (server.client("pw_made-up-token"), None, False)
    forged = browsers()
    forged.cookies.set(SESSION_COOKIE, "eyJsb2dpbiI6ICJ4In0=.made.up", domain="127.0.0.1")
    out["made-up cookie"] = (forged, None, True)
    for role in RANK:
        out[f"{role} token"] = (server.client(server.token(role)), role, False)
        server.user(f"{role}-user", role)
        browser = browsers()
        assert log_in(browser, f"{role}-user").status_code == 303
        browser.headers["X-CSRF-Token"] = page_csrf(browser)
        out[f"{role} session"] = (browser, role, True)
    return out


def _expected(required: str, role: str | None, is_session: bool) -> str:
    if required == PUBLIC:
        return "allowed"
    if role is None:
        return "unauthenticated"
    if required == ANYONE:
        return "allowed"
    if required == SESSION:
        return "allowed" if is_session else "forbidden"
    return "allowed" if RANK[role] >= RANK[required] else "forbidden"


def _outcome(answer: httpx.Response, path: str) -> str:
    if answer.status_code == 401 or (answer.status_code == 303 and not path.startswith("/api/")
                                     and answer.headers.get("location", "").startswith("/login?next=")):
        return "unauthenticated"  # a page sends the browser to the login, and back after it
    if answer.status_code == 403:
        return "forbidden"
    assert answer.status_code < 500, (path, answer.status_code, answer.text[:200])
    return "allowed"


def test_every_route_lets_in_exactly_the_callers_it_should(any_server: Server, browsers: Browsers) -> None:
    app_routes = set(_routes(create_app(any_server.settings, any_server.engine).routes))
    assert app_routes == set(REQUIRED), {"without an entry": app_routes - set(REQUIRED),
                                         "gone": set(REQUIRED) - app_routes}
    callers = _callers(any_server, browsers)
    # logging out ends the session the later rows need: last
    order = sorted(REQUIRED, key=lambda route: route == ("POST", "/logout"))
    wrong = []
    for method, template in order:
        path = PARAMETER.sub(lambda m: "z" if m.group(1) == "axis" else "999999", template)
        for name, (client, role, is_session) in callers.items():
            json_body = {} if method in ("POST", "PATCH") and path.startswith("/api/") else None
            answer = client.request(method, path, json=json_body)
            got, want = _outcome(answer, template), _expected(REQUIRED[(method, template)], role, is_session)
            if got != want:
                wrong.append(f"{method} {template} by {name}: {got} ({answer.status_code}), should be {want}")
    for client, _, _ in callers.values():
        client.close()
    assert not wrong, "\n".join(wrong)


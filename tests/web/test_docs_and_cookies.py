"""/docs works offline (Swagger UI's files come from this server) under a Content-Security-Policy, and
the session cookie is Secure when the request came over HTTPS or the setting says so."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import sync_playwright

from app.db.engine import make_engine
from app.web.app import SESSION_COOKIE
from tests.web.conftest import PASSWORD, Server, _serve, _settings
from tests.web.pages_support import Browsers, csrf_of, logged_in, one, soup
from tests.web.test_browser import WAIT_MS, chromium


def test_docs_load_nothing_from_elsewhere_and_stay_behind_the_login(server: Server,
                                                                    browsers: Browsers) -> None:
    assert browsers().get("/docs").status_code == 303  # not logged in: the login page
    client = logged_in(server, browsers, "viewer")
    answer = client.get("/docs")
    assert answer.status_code == 200
    page = soup(answer)
    assets = [str(s["src"]) for s in page.select("script[src]")] + \
        [str(link["href"]) for link in page.select("link[rel=stylesheet]")]
    assert len(assets) == 2 and all(a.startswith("/") and not a.startswith("//") for a in assets), assets
    assert "http://" not in answer.text and "https://" not in answer.text
    for asset in assets:
        fetched = client.get(asset)
        assert fetched.status_code == 200 and len(fetched.content) > 10_000, asset
    policy = answer.headers["content-security-policy"]
    assert "default-src 'self'" in policy and "script-src 'self' 'sha256-" in policy
    assert "unsafe-inline" not in policy and "frame-ancestors 'none'" in policy


def test_docs_render_in_a_browser_under_their_policy(server: Server) -> None:
    server.user("reader", "viewer")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium())
        try:
            tab = browser.new_page()
            refused: list[str] = []
            tab.on("console",
                   lambda m: refused.append(m.text) if "Content Security Policy" in m.text else None)
            outside: list[str] = []
            tab.on("request", lambda r: outside.append(r.url) if not r.url.startswith(server.url) else None)
            tab.goto(f"{server.url}/login?next=/docs")
            tab.fill("input[name=name]", "reader")
            tab.fill("input[name=password]", PASSWORD)
            tab.click("#login-form button[type=submit]")
            tab.wait_for_selector(".swagger-ui .opblock", timeout=WAIT_MS)  # the operations are listed
            assert tab.locator(".swagger-ui .opblock").count() > 10
        finally:
            browser.close()
    assert refused == [] and outside == []


@contextmanager
def _server(tmp_path: Path, **settings: object) -> Iterator[Server]:
    url = f"sqlite:///{tmp_path / 'propwatch.db'}"
    with contextmanager(_serve)(_settings(tmp_path / "data", url, **settings), make_engine(url)) as server:
        yield server


def _session_cookie(answer: httpx.Response) -> str:
    cookies = [c for c in answer.headers.get_list("set-cookie") if c.startswith(f"{SESSION_COOKIE}=")]
    assert len(cookies) == 1, cookies
    return cookies[0]


def _cookies_of_a_login(server: Server, headers: dict[str, str]) -> list[str]:
    """The session cookie set with the login form's CSRF token, and the one set at login."""
    server.user("pilot", "viewer")
    with server.client() as client:
        client.headers["Accept"] = "text/html"
        shown = client.get("/login", headers=headers)
        form = one(soup(shown), "#login-form")
        client.cookies.clear()  # the jar keeps a Secure cookie from an http:// URL to itself: sent by hand
        value = _session_cookie(shown).split(";")[0]
        answer = client.post("/login", headers={**headers, "Cookie": value},
                             data={"name": "pilot", "password": PASSWORD, "csrf_token": csrf_of(form)})
    assert answer.status_code == 303, answer.text
    return [_session_cookie(shown).lower(), _session_cookie(answer).lower()]


@pytest.mark.parametrize(("secure_setting", "headers", "secure"), [
    (False, {}, False),
    (False, {"X-Forwarded-Proto": "https"}, True),  # from 127.0.0.1, the proxy uvicorn trusts by default
    (True, {}, True),
    (True, {"X-Forwarded-Proto": "https"}, True),
])
def test_the_session_cookie_is_secure_over_https_or_when_set(tmp_path: Path, secure_setting: bool,
                                                             headers: dict[str, str], secure: bool) -> None:
    with _server(tmp_path, secure_cookies=secure_setting) as server:
        cookies = _cookies_of_a_login(server, headers)
    for cookie in cookies:
        flags = [part.strip() for part in cookie.split(";")]
        assert ("secure" in flags) == secure and flags.count("secure") <= 1, cookie
        assert "httponly" in flags and "samesite=lax" in flags


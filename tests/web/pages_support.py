"""What the page tests share: a browser-like client that logs in through the login form, parsing pages,
finding a form's CSRF token, and running the queued jobs."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import httpx
from bs4 import BeautifulSoup, Tag

from app.worker import run_worker
from tests.web.conftest import PASSWORD, Server

Browsers = Callable[[], httpx.Client]  # the ``browsers`` fixture: a new browser-like client per call
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def soup(answer: httpx.Response) -> BeautifulSoup:
    assert answer.headers["content-type"].startswith("text/html"), answer.headers["content-type"]
    return BeautifulSoup(answer.text, "html.parser")


def one(doc: BeautifulSoup | Tag, selector: str) -> Tag:
    """The single element matching ``selector``."""
    found = doc.select(selector)
    assert len(found) == 1, f"{len(found)} elements match {selector!r}"
    return found[0]


def foreign_scripts(doc: BeautifulSoup | Tag) -> list[Tag]:
    """Scripts that are not the app's own files: inline ones, or from anywhere but /static/."""
    return [s for s in doc.select("script") if not str(s.get("src", "")).startswith("/static/") or s.string]


def text(doc: BeautifulSoup | Tag, selector: str) -> str:
    return " ".join(one(doc, selector).get_text(" ", strip=True).split())


def csrf_of(doc: BeautifulSoup | Tag) -> str:
    """The CSRF token of the first form in ``doc`` (one per session: every form carries the same)."""
    field = doc.select_one("input[name=csrf_token]")
    assert field is not None, "no form with a CSRF token"
    token = field.get("value")
    assert isinstance(token, str) and token
    return token


def log_in(client: httpx.Client, name: str, password: str = PASSWORD, next_: str = "/") -> httpx.Response:
    form = one(soup(client.get("/login")), "#login-form")
    return client.post("/login", data={"name": name, "password": password, "csrf_token": csrf_of(form),
                                       "next": next_})


def logged_in(server: Server, browsers: Browsers, role: str, name: str | None = None) -> httpx.Client:
    """A browser-like client with a new user of ``role`` logged in through the form."""
    name = name or f"{role}1"
    server.user(name, role)
    client = browsers()
    answer = log_in(client, name)
    assert answer.status_code == 303, answer.text
    return client


def page_csrf(client: httpx.Client, path: str = "/") -> str:
    return csrf_of(soup(client.get(path)))


def upload_form(client: httpx.Client, *files: tuple[str, bytes | Path], airframe: str = "") -> httpx.Response:
    """The upload page's form as a browser without JavaScript posts it."""
    parts = [("files", (name, data.read_bytes() if isinstance(data, Path) else data)) for name, data in files]
    return client.post("/upload", files=parts,
                       data={"csrf_token": page_csrf(client, "/upload"), "airframe": airframe})


def run_jobs(server: Server) -> int:
    """Run every job that is due, in this thread, as a worker would."""
    return run_worker(server.settings, name="page-tests", idle_exit=True, factory=server.factory)

"""An error page for a logged-in browser names who is logged in when the database can say, and is still
the error page (not a 500) when it cannot."""

from __future__ import annotations

import logging
from pathlib import Path
from types import SimpleNamespace

import pytest
from sqlalchemy import create_engine
from sqlalchemy.orm import sessionmaker
from starlette.requests import Request

from app.web.deps import LOGIN_KEY
from app.web.errors import _page_principal


def _request(factory: sessionmaker, session: dict[str, object]) -> Request:  # type: ignore[type-arg]
    app = SimpleNamespace(state=SimpleNamespace(session_factory=factory,
                                                settings=SimpleNamespace(session_max_age_s=3600.0)))
    return Request({"type": "http", "method": "GET", "path": "/nowhere", "headers": [], "query_string": b"",
                    "app": app, "session": session})


def test_a_database_without_its_tables_leaves_the_page_without_a_user(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    engine = create_engine(f"sqlite:///{tmp_path / 'empty.db'}")  # a real database, but not migrated
    factory = sessionmaker(engine)
    with caplog.at_level(logging.WARNING, logger="app.web.errors"):
        assert _page_principal(_request(factory, {LOGIN_KEY: "some-login"}), 404) is None
    assert "could not be looked up" in caplog.text
    assert _page_principal(_request(factory, {}), 404) is None  # no login: the database is not asked
    assert _page_principal(_request(factory, {LOGIN_KEY: "some-login"}), 503) is None
    engine.dispose()

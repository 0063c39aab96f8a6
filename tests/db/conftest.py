"""Fresh databases for database tests: a SQLite file per test and a PostgreSQL database per test."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import Engine

from app.db.engine import make_engine
from tests.pg import fresh_postgres_url


@pytest.fixture(params=["sqlite", "postgresql"])
def empty_engine(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Engine]:
    """An engine on an empty database of each kind the service supports."""
    if request.param == "sqlite":
        engine = make_engine(f"sqlite:///{tmp_path / 'propwatch.db'}")
        yield engine
        engine.dispose()
        return
    with fresh_postgres_url() as url:
        engine = make_engine(url)
        yield engine
        engine.dispose()

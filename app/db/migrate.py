"""Schema upgrades with Alembic, from code: `propwatch migrate`, `propwatch serve` and the tests."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import Connection, Engine

ROOT = Path(__file__).resolve().parents[2]


def alembic_config(url: str) -> Config:
    config = Config(str(ROOT / "alembic.ini"))
    config.set_main_option("script_location", str(ROOT / "migrations"))
    config.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return config


def upgrade(engine: Engine, revision: str = "head") -> None:
    """Bring the schema of ``engine``'s database to ``revision`` (head: the models of this release)."""
    config = alembic_config(engine.url.render_as_string(hide_password=False))
    with engine.connect() as connection, _foreign_keys_off(connection):
        with connection.begin():
            config.attributes["connection"] = connection
            command.upgrade(config, revision)


def downgrade(engine: Engine, revision: str) -> None:
    """Take the schema of ``engine``'s database back to ``revision`` (rolling a release back)."""
    config = alembic_config(engine.url.render_as_string(hide_password=False))
    with engine.connect() as connection, _foreign_keys_off(connection):
        with connection.begin():
            config.attributes["connection"] = connection
            command.downgrade(config, revision)


@contextmanager
def _foreign_keys_off(connection: Connection) -> Iterator[None]:
    """SQLite alters a table by copying it and dropping the old one: with foreign keys on, the drop would
    delete every row that references it (ON DELETE CASCADE). They are off while the schema changes, and
    the references are checked before they are on again. The pragma only works outside a transaction."""
    if connection.dialect.name != "sqlite":
        yield
        return
    raw = connection.connection.dbapi_connection
    assert raw is not None
    raw.execute("PRAGMA foreign_keys=OFF")
    try:
        yield
        broken = raw.execute("PRAGMA foreign_key_check").fetchall()
        if broken:
            raise RuntimeError(f"the migration left {len(broken)} broken reference(s), first {broken[0]}")
    finally:
        raw.execute("PRAGMA foreign_keys=ON")

"""Migrations: one linear chain, and `upgrade head` on an empty database gives exactly the models."""

from __future__ import annotations

from datetime import UTC, datetime

from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine, inspect, text
from sqlalchemy.orm import Session

from app.db.migrate import alembic_config, downgrade, upgrade
from app.db.models import Analysis, Base, Baseline, FlightLog, Job


def test_the_revision_chain_is_linear() -> None:
    scripts = ScriptDirectory.from_config(alembic_config("sqlite://"))
    heads = scripts.get_heads()
    assert len(heads) == 1
    revisions = list(scripts.walk_revisions())
    assert [r for r in revisions if r.down_revision is None] == [revisions[-1]]
    for revision in revisions:
        assert not isinstance(revision.down_revision, tuple), f"{revision.revision} is a merge"
        assert len(scripts.get_revision(revision.revision).nextrev) <= 1


def test_upgrade_head_on_an_empty_database_matches_the_models(empty_engine: Engine) -> None:
    upgrade(empty_engine)
    with empty_engine.connect() as conn:
        context = MigrationContext.configure(conn, opts={"compare_type": True})
        assert compare_metadata(context, Base.metadata) == []
        assert context.get_current_revision() == ScriptDirectory.from_config(
            alembic_config("sqlite://")).get_current_head()
    assert set(inspect(empty_engine).get_table_names()) == set(Base.metadata.tables) | {"alembic_version"}


def test_upgrading_twice_changes_nothing(empty_engine: Engine) -> None:
    upgrade(empty_engine)
    upgrade(empty_engine)
    with empty_engine.connect() as conn:
        assert MigrationContext.configure(conn).get_current_revision() is not None


DETAILS = "f6cc73350ec0"  # analyses.details and baselines.details


def _columns(engine: Engine, table: str) -> set[str]:
    return {c["name"] for c in inspect(engine).get_columns(table)}


def test_the_details_columns_give_rows_stored_before_them_an_empty_dict(empty_engine: Engine) -> None:
    before = ScriptDirectory.from_config(alembic_config("sqlite://")).get_revision(DETAILS).down_revision
    assert isinstance(before, str)
    upgrade(empty_engine, before)
    now = datetime.now(UTC)
    with empty_engine.begin() as conn:  # rows as the release before stored them
        conn.execute(text("INSERT INTO airframes (id, name, notes, created_at) VALUES (1, 'Quad', '', :t)"),
                     {"t": now})
        conn.execute(text("INSERT INTO flight_logs (id, sha256, original_name, size_bytes, format, "
                          "uploaded_at) VALUES (1, :sha, 'a.bin', 1, 'dataflash-bin', :t)"),
                     {"sha": "0" * 64, "t": now})
        conn.execute(text("INSERT INTO baselines (id, airframe_id, note, created_at, active, engine_version, "
                          "params, stats, reference) VALUES (1, 1, '', :t, :yes, '0.2', '{}', '{}', '{}')"),
                     {"t": now, "yes": True})
        conn.execute(text("INSERT INTO analyses (id, log_id, baseline_id, engine_version, params, status, "
                          "verdict, reason, hover_windows, created_at) VALUES (1, 1, 1, '0.2', '{}', 'ok', "
                          "'healthy', 'fine', '[]', :t)"), {"t": now})
    upgrade(empty_engine)
    with Session(empty_engine) as session:
        assert session.get_one(Analysis, 1).details == {}
        assert session.get_one(Baseline, 1).details == {}

    config = alembic_config(empty_engine.url.render_as_string(hide_password=False))
    with empty_engine.begin() as conn:
        config.attributes["connection"] = conn
        command.downgrade(config, before)
    assert "details" not in _columns(empty_engine, "analyses") | _columns(empty_engine, "baselines")
    assert "reason" in _columns(empty_engine, "analyses")


def test_the_user_sessions_table_comes_and_goes_with_its_revision(empty_engine: Engine) -> None:
    upgrade(empty_engine)
    assert {"key_hash", "user_id", "created_at", "ended_at"} <= _columns(empty_engine, "user_sessions")
    config = alembic_config(empty_engine.url.render_as_string(hide_password=False))
    with empty_engine.begin() as conn:
        config.attributes["connection"] = conn
        command.downgrade(config, DETAILS)
    assert "user_sessions" not in inspect(empty_engine).get_table_names()
    assert "details" in _columns(empty_engine, "analyses")


ORDER = "c3d5e7f9a1b2"  # jobs.priority, flight_logs.flown_at and the indexes that read them


def test_flown_at_is_backfilled_and_queued_jobs_keep_their_place(empty_engine: Engine) -> None:
    before = ScriptDirectory.from_config(alembic_config("sqlite://")).get_revision(ORDER).down_revision
    assert isinstance(before, str)
    upgrade(empty_engine, before)
    uploaded, flew = datetime(2026, 12, 1, tzinfo=UTC), datetime(2026, 11, 3, 9, 30, tzinfo=UTC)
    with empty_engine.begin() as conn:
        insert = text("INSERT INTO flight_logs (id, sha256, original_name, size_bytes, format, uploaded_at, "
                      "flight_start_utc) VALUES (:id, :sha, 'a.bin', 1, 'dataflash-bin', :up, :flew)")
        conn.execute(insert, {"id": 1, "sha": "1" * 64, "up": uploaded, "flew": flew})
        conn.execute(insert, {"id": 2, "sha": "2" * 64, "up": uploaded, "flew": None})
        conn.execute(text("INSERT INTO jobs (id, kind, log_id, status, attempts, max_attempts, run_after, "
                          "created_at) VALUES (1, 'analyze', 1, 'queued', 0, 3, :t, :t)"), {"t": uploaded})
    upgrade(empty_engine)
    with Session(empty_engine) as session:
        assert session.get_one(FlightLog, 1).flown_at == flew
        assert session.get_one(FlightLog, 2).flown_at == uploaded
        assert session.get_one(Job, 1).priority == 0
    indexes = {i["name"] for i in inspect(empty_engine).get_indexes("flight_logs")}
    assert "ix_flight_logs_airframe_flown" in indexes

    config = alembic_config(empty_engine.url.render_as_string(hide_password=False))
    with empty_engine.begin() as conn:
        config.attributes["connection"] = conn
        command.downgrade(config, before)
    assert "flown_at" not in _columns(empty_engine, "flight_logs")
    assert "priority" not in _columns(empty_engine, "jobs")


BUILDS = "a7c9e1f3b5d7"  # baselines.state and .error, jobs.baseline_id


def test_baselines_stored_before_builds_are_ready_and_the_downgrade_drops_those_not_built(
        empty_engine: Engine) -> None:
    before = ScriptDirectory.from_config(alembic_config("sqlite://")).get_revision(BUILDS).down_revision
    assert isinstance(before, str)
    upgrade(empty_engine, before)
    now = datetime(2026, 12, 1, tzinfo=UTC)
    with empty_engine.begin() as conn:
        conn.execute(text("INSERT INTO airframes (id, name, notes, created_at) VALUES (1, 'quad', '', :t)"),
                     {"t": now})
        conn.execute(text("INSERT INTO flight_logs (id, sha256, original_name, size_bytes, format, "
                          "uploaded_at, flown_at, airframe_id) VALUES (1, :sha, 'a.bin', 1, 'dataflash-bin', "
                          ":t, :t, 1)"),
                     {"sha": "1" * 64, "t": now})
        conn.execute(text("INSERT INTO baselines (id, airframe_id, note, created_at, active, engine_version, "
                          "params, stats, reference, details) VALUES (1, 1, '', :t, true, '0.5', '{}', '{}', "
                          "'{}', '{}')"), {"t": now})
        conn.execute(text("INSERT INTO baseline_logs (baseline_id, log_id) VALUES (1, 1)"))
    upgrade(empty_engine)
    with Session(empty_engine) as session:
        assert (session.get_one(Baseline, 1).state, session.get_one(Baseline, 1).error) == ("ready", None)
        building = Baseline(id=2, airframe_id=1, note="", active=False, state="building",
                            engine_version="0.5", params={}, stats={}, reference={})
        session.add(building)
        session.flush()
        session.execute(text("INSERT INTO baseline_logs (baseline_id, log_id) VALUES (:b, 1)"),
                        {"b": building.id})
        session.add_all([Job(kind="baseline", baseline_id=building.id, status="queued", max_attempts=3),
                         Job(kind="analyze", log_id=1, status="queued", max_attempts=3)])
        session.commit()
    downgrade(empty_engine, before)
    with empty_engine.connect() as conn:
        assert conn.execute(text("SELECT id FROM baselines")).scalars().all() == [1]
        assert conn.execute(text("SELECT baseline_id FROM baseline_logs")).scalars().all() == [1]
        assert conn.execute(text("SELECT kind FROM jobs")).scalars().all() == ["analyze"]
    assert "state" not in _columns(empty_engine, "baselines")
    assert "baseline_id" not in _columns(empty_engine, "jobs")
    upgrade(empty_engine)

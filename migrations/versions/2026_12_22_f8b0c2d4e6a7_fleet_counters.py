"""fleet counters

The fleet page's rows read what the database keeps up to date on every write, instead of counting and
searching at every read: ``airframes.flights`` (its logs) and each log's ``latest_analysis_id`` and
``latest_verdict``. Triggers keep them, so no code path (a bulk move of logs when airframes merge, a
cascade, a restore) can forget; both are backfilled here.

SQLite drops a table's triggers when a batch migration recreates the table: a later migration that
recreates flight_logs or analyses must create them again (tests/db/test_fleet_counters.py
writes through them at head).

Revision ID: f8b0c2d4e6a7
Revises: e5f7a9b1c3d4
Create Date: 2026-12-22 09:00:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = 'f8b0c2d4e6a7'
down_revision: str | None = 'e5f7a9b1c3d4'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_LATEST = ("UPDATE flight_logs SET latest_analysis_id = (SELECT max(id) FROM analyses WHERE log_id = {log}), "
           "latest_verdict = (SELECT verdict FROM analyses WHERE log_id = {log} ORDER BY id DESC LIMIT 1) "
           "WHERE id = {log}")

SQLITE = [
    """CREATE TRIGGER flight_logs_count_insert AFTER INSERT ON flight_logs
       WHEN NEW.airframe_id IS NOT NULL
       BEGIN UPDATE airframes SET flights = flights + 1 WHERE id = NEW.airframe_id; END""",
    """CREATE TRIGGER flight_logs_count_delete AFTER DELETE ON flight_logs
       WHEN OLD.airframe_id IS NOT NULL
       BEGIN UPDATE airframes SET flights = flights - 1 WHERE id = OLD.airframe_id; END""",
    """CREATE TRIGGER flight_logs_count_move AFTER UPDATE OF airframe_id ON flight_logs
       WHEN OLD.airframe_id IS NOT NEW.airframe_id
       BEGIN
         UPDATE airframes SET flights = flights - 1 WHERE id = OLD.airframe_id;
         UPDATE airframes SET flights = flights + 1 WHERE id = NEW.airframe_id;
       END""",
    """CREATE TRIGGER analyses_latest_insert AFTER INSERT ON analyses
       BEGIN UPDATE flight_logs SET latest_analysis_id = NEW.id, latest_verdict = NEW.verdict
             WHERE id = NEW.log_id AND (latest_analysis_id IS NULL OR latest_analysis_id < NEW.id); END""",
    f"""CREATE TRIGGER analyses_latest_delete AFTER DELETE ON analyses
       WHEN OLD.id = (SELECT latest_analysis_id FROM flight_logs WHERE id = OLD.log_id)
       BEGIN {_LATEST.format(log="OLD.log_id")}; END""",
]
SQLITE_DROP = ["flight_logs_count_insert", "flight_logs_count_delete", "flight_logs_count_move",
               "analyses_latest_insert", "analyses_latest_delete"]

POSTGRESQL = [
    """CREATE FUNCTION propwatch_count_flights() RETURNS trigger LANGUAGE plpgsql AS $$
       BEGIN
         IF TG_OP = 'UPDATE' AND OLD.airframe_id IS NOT DISTINCT FROM NEW.airframe_id THEN
           RETURN NULL;
         END IF;
         IF TG_OP IN ('DELETE', 'UPDATE') AND OLD.airframe_id IS NOT NULL THEN
           UPDATE airframes SET flights = flights - 1 WHERE id = OLD.airframe_id;
         END IF;
         IF TG_OP IN ('INSERT', 'UPDATE') AND NEW.airframe_id IS NOT NULL THEN
           UPDATE airframes SET flights = flights + 1 WHERE id = NEW.airframe_id;
         END IF;
         RETURN NULL;
       END $$""",
    """CREATE TRIGGER flight_logs_count AFTER INSERT OR DELETE OR UPDATE OF airframe_id ON flight_logs
       FOR EACH ROW EXECUTE FUNCTION propwatch_count_flights()""",
    f"""CREATE FUNCTION propwatch_latest_analysis() RETURNS trigger LANGUAGE plpgsql AS $$
       BEGIN
         IF TG_OP = 'INSERT' THEN
           UPDATE flight_logs SET latest_analysis_id = NEW.id, latest_verdict = NEW.verdict
           WHERE id = NEW.log_id AND (latest_analysis_id IS NULL OR latest_analysis_id < NEW.id);
         ELSE
           {_LATEST.format(log="OLD.log_id")} AND latest_analysis_id = OLD.id;
         END IF;
         RETURN NULL;
       END $$""",
    """CREATE TRIGGER analyses_latest AFTER INSERT OR DELETE ON analyses
       FOR EACH ROW EXECUTE FUNCTION propwatch_latest_analysis()""",
]
POSTGRESQL_DROP = ["DROP TRIGGER IF EXISTS analyses_latest ON analyses",
                   "DROP TRIGGER IF EXISTS flight_logs_count ON flight_logs",
                   "DROP FUNCTION IF EXISTS propwatch_latest_analysis()",
                   "DROP FUNCTION IF EXISTS propwatch_count_flights()"]


def upgrade() -> None:
    with op.batch_alter_table('airframes', schema=None) as batch_op:
        batch_op.add_column(sa.Column('flights', sa.Integer(), server_default=sa.text('0'), nullable=False))
    with op.batch_alter_table('flight_logs', schema=None) as batch_op:
        batch_op.add_column(sa.Column('latest_analysis_id', sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column('latest_verdict', sa.String(length=16), nullable=True))
    op.execute("UPDATE airframes SET flights = (SELECT count(*) FROM flight_logs "
               "WHERE flight_logs.airframe_id = airframes.id)")
    op.execute("UPDATE flight_logs SET latest_analysis_id = (SELECT max(a.id) FROM analyses a "
               "WHERE a.log_id = flight_logs.id), latest_verdict = (SELECT a.verdict FROM analyses a "
               "WHERE a.log_id = flight_logs.id ORDER BY a.id DESC LIMIT 1)")
    statements = POSTGRESQL if op.get_bind().dialect.name == "postgresql" else SQLITE
    for statement in statements:
        op.execute(statement)


def downgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        for statement in POSTGRESQL_DROP:
            op.execute(statement)
    else:
        for name in SQLITE_DROP:
            op.execute(f"DROP TRIGGER IF EXISTS {name}")
    with op.batch_alter_table('flight_logs', schema=None) as batch_op:
        batch_op.drop_column('latest_verdict')
        batch_op.drop_column('latest_analysis_id')
    with op.batch_alter_table('airframes', schema=None) as batch_op:
        batch_op.drop_column('flights')

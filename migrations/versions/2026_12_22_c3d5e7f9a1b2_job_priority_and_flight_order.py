"""job priority and flight order

Jobs get a priority, so a new upload is claimed before the re-scoring a new baseline queued; a log gets
``flown_at`` (when it flew, else when it was uploaded), backfilled here, so an airframe's history is
read newest first from an index instead of sorting every flight of it. A log's latest analysis and job
are found from (log_id, id) indexes, which replace the log_id ones.

Revision ID: c3d5e7f9a1b2
Revises: 9b1e4c7d2a61
Create Date: 2026-12-22 02:10:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

import app.db.models

revision: str = 'c3d5e7f9a1b2'
down_revision: str | None = '9b1e4c7d2a61'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table('jobs', schema=None) as batch_op:
        batch_op.add_column(sa.Column('priority', sa.Integer(), server_default=sa.text('0'), nullable=False))
        batch_op.drop_index('ix_jobs_claim')
        batch_op.drop_index('ix_jobs_log_id')
        batch_op.create_index('ix_jobs_claim', ['status', 'priority', 'run_after'], unique=False)
        batch_op.create_index('ix_jobs_log_latest', ['log_id', 'id'], unique=False)

    with op.batch_alter_table('analyses', schema=None) as batch_op:
        batch_op.drop_index('ix_analyses_log_id')
        batch_op.create_index('ix_analyses_log_latest', ['log_id', 'id'], unique=False)

    with op.batch_alter_table('flight_logs', schema=None) as batch_op:
        batch_op.add_column(sa.Column('flown_at', app.db.models.UtcDateTime(timezone=True), nullable=True))
    op.execute("UPDATE flight_logs SET flown_at = COALESCE(flight_start_utc, uploaded_at)")
    with op.batch_alter_table('flight_logs', schema=None) as batch_op:
        batch_op.alter_column('flown_at', existing_type=app.db.models.UtcDateTime(timezone=True),
                              nullable=False)
        batch_op.drop_index('ix_flight_logs_airframe_id')
        batch_op.create_index('ix_flight_logs_airframe_flown', ['airframe_id', 'flown_at', 'id'], unique=False)


def downgrade() -> None:
    with op.batch_alter_table('flight_logs', schema=None) as batch_op:
        batch_op.drop_index('ix_flight_logs_airframe_flown')
        batch_op.create_index('ix_flight_logs_airframe_id', ['airframe_id'], unique=False)
        batch_op.drop_column('flown_at')

    with op.batch_alter_table('analyses', schema=None) as batch_op:
        batch_op.drop_index('ix_analyses_log_latest')
        batch_op.create_index('ix_analyses_log_id', ['log_id'], unique=False)

    with op.batch_alter_table('jobs', schema=None) as batch_op:
        batch_op.drop_index('ix_jobs_log_latest')
        batch_op.drop_index('ix_jobs_claim')
        batch_op.create_index('ix_jobs_log_id', ['log_id'], unique=False)
        batch_op.create_index('ix_jobs_claim', ['status', 'run_after'], unique=False)
        batch_op.drop_column('priority')

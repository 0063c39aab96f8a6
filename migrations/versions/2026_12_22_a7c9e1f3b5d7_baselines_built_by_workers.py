"""baselines built by workers

A baseline whose flights' kept features cannot make it is built by a worker, which reads their logs:
baselines get a ``state`` (ready, building, failed) and the ``error`` of a failed build, and a job either
analyses a log or builds a baseline (``log_id`` or ``baseline_id``).

Revision ID: a7c9e1f3b5d7
Revises: f8b0c2d4e6a7
Create Date: 2026-12-22 12:00:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = 'a7c9e1f3b5d7'
down_revision: str | None = 'f8b0c2d4e6a7'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table('baselines', schema=None) as batch_op:
        batch_op.add_column(sa.Column('state', sa.String(length=16), server_default=sa.text("'ready'"),
                                      nullable=False))
        batch_op.add_column(sa.Column('error', sa.Text(), nullable=True))
    with op.batch_alter_table('jobs', schema=None) as batch_op:
        batch_op.alter_column('log_id', existing_type=sa.Integer(), nullable=True)
        batch_op.add_column(sa.Column('baseline_id', sa.Integer(), nullable=True))
        batch_op.create_index('ix_jobs_baseline_id', ['baseline_id'], unique=False)
        batch_op.create_foreign_key('fk_jobs_baseline_id_baselines', 'baselines', ['baseline_id'], ['id'],
                                    ondelete='CASCADE')


def downgrade() -> None:
    # the older schema knows neither: a baseline not built yet is dropped, as is its job (foreign keys are
    # off on SQLite while the schema changes, so nothing cascades)
    op.execute("DELETE FROM jobs WHERE log_id IS NULL")
    op.execute("DELETE FROM baseline_logs WHERE baseline_id IN "
               "(SELECT id FROM baselines WHERE state <> 'ready')")
    op.execute("DELETE FROM baselines WHERE state <> 'ready'")
    with op.batch_alter_table('jobs', schema=None) as batch_op:
        batch_op.drop_constraint('fk_jobs_baseline_id_baselines', type_='foreignkey')
        batch_op.drop_index('ix_jobs_baseline_id')
        batch_op.drop_column('baseline_id')
        batch_op.alter_column('log_id', existing_type=sa.Integer(), nullable=False)
    with op.batch_alter_table('baselines', schema=None) as batch_op:
        batch_op.drop_column('error')
        batch_op.drop_column('state')

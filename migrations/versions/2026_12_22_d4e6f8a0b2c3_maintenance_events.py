"""maintenance events

What a crew did to an airframe (a propeller or motor changed, an inspection), newest first per airframe
from an index; a propeller or motor change records the baseline it retired.

Revision ID: d4e6f8a0b2c3
Revises: c3d5e7f9a1b2
Create Date: 2026-12-22 05:10:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

import app.db.models

revision: str = 'd4e6f8a0b2c3'
down_revision: str | None = 'c3d5e7f9a1b2'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        'maintenance_events',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('airframe_id', sa.Integer(), nullable=False),
        sa.Column('kind', sa.String(length=16), nullable=False),
        sa.Column('rotor', sa.Integer(), nullable=True),
        sa.Column('note', sa.Text(), nullable=False),
        sa.Column('done_at', app.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column('created_by', sa.String(length=64), nullable=True),
        sa.Column('created_at', app.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column('retired_baseline_id', sa.Integer(), nullable=True),
        sa.ForeignKeyConstraint(['airframe_id'], ['airframes.id'], ondelete='CASCADE'),
        sa.ForeignKeyConstraint(['retired_baseline_id'], ['baselines.id'], ondelete='SET NULL'),
        sa.PrimaryKeyConstraint('id'),
    )
    op.create_index('ix_maintenance_airframe_done', 'maintenance_events', ['airframe_id', 'done_at', 'id'],
                    unique=False)


def downgrade() -> None:
    op.drop_index('ix_maintenance_airframe_done', table_name='maintenance_events')
    op.drop_table('maintenance_events')

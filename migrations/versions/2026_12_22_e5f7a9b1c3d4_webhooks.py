"""webhooks

Webhooks (a URL and a signing secret, per airframe or for the fleet) and their deliveries: a queue the
workers send from, with attempts and backoff, and the delivery log admins read.

Revision ID: e5f7a9b1c3d4
Revises: d4e6f8a0b2c3
Create Date: 2026-12-22 07:50:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

import app.db.models

revision: str = 'e5f7a9b1c3d4'
down_revision: str | None = 'd4e6f8a0b2c3'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        'webhooks',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('name', sa.String(length=128), nullable=False),
        sa.Column('url', sa.String(length=2000), nullable=False),
        sa.Column('secret', sa.String(length=256), nullable=False),
        sa.Column('airframe_id', sa.Integer(), nullable=True),
        sa.Column('created_by', sa.String(length=64), nullable=True),
        sa.Column('created_at', app.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(['airframe_id'], ['airframes.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
    )
    op.create_table(
        'webhook_deliveries',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('webhook_id', sa.Integer(), nullable=False),
        sa.Column('event', sa.String(length=32), nullable=False),
        sa.Column('log_id', sa.Integer(), nullable=True),
        sa.Column('body', sa.Text(), nullable=False),
        sa.Column('status', sa.String(length=16), nullable=False),
        sa.Column('attempts', sa.Integer(), nullable=False),
        sa.Column('max_attempts', sa.Integer(), nullable=False),
        sa.Column('run_after', app.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column('lease_until', app.db.models.UtcDateTime(timezone=True), nullable=True),
        sa.Column('last_status', sa.Integer(), nullable=True),
        sa.Column('last_error', sa.Text(), nullable=True),
        sa.Column('created_at', app.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column('delivered_at', app.db.models.UtcDateTime(timezone=True), nullable=True),
        sa.ForeignKeyConstraint(['log_id'], ['flight_logs.id'], ondelete='SET NULL'),
        sa.ForeignKeyConstraint(['webhook_id'], ['webhooks.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
    )
    op.create_index('ix_deliveries_due', 'webhook_deliveries', ['status', 'run_after'], unique=False)
    op.create_index('ix_deliveries_webhook', 'webhook_deliveries', ['webhook_id', 'id'], unique=False)


def downgrade() -> None:
    op.drop_index('ix_deliveries_webhook', table_name='webhook_deliveries')
    op.drop_index('ix_deliveries_due', table_name='webhook_deliveries')
    op.drop_table('webhook_deliveries')
    op.drop_table('webhooks')

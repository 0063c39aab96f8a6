"""user sessions

A browser's login becomes a row the server can end: logout, a password change or reset, a disabled
user and an admin's "end all sessions" end it, where a signed cookie alone stayed valid until it
expired. Sessions signed before this revision name no row, so their browsers log in again.

Revision ID: 9b1e4c7d2a61
Revises: f6cc73350ec0
Create Date: 2026-12-22 00:15:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

import app.db.models

revision: str = '9b1e4c7d2a61'
down_revision: str | None = 'f6cc73350ec0'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        'user_sessions',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('key_hash', sa.String(length=64), nullable=False),
        sa.Column('user_id', sa.Integer(), nullable=False),
        sa.Column('created_at', app.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column('ended_at', app.db.models.UtcDateTime(timezone=True), nullable=True),
        sa.ForeignKeyConstraint(['user_id'], ['users.id'], ondelete='CASCADE'),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('key_hash'),
    )
    op.create_index(op.f('ix_user_sessions_user_id'), 'user_sessions', ['user_id'], unique=False)


def downgrade() -> None:
    op.drop_index(op.f('ix_user_sessions_user_id'), table_name='user_sessions')
    op.drop_table('user_sessions')

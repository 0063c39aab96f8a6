"""analysis and baseline details

Engine 0.3 says more of each flight (the steady flight the score rests on, the second opinion from motor
outputs, VIBE and accel level, the rotor to inspect first) and of each baseline (its strength). Both are
kept as JSON in a ``details`` column; rows stored before it get ``{}``.

Revision ID: f6cc73350ec0
Revises: 41def38ec2e3
Create Date: 2026-12-17 07:28:57.261211
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = 'f6cc73350ec0'
down_revision: str | None = '41def38ec2e3'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table('analyses', schema=None) as batch_op:
        batch_op.add_column(sa.Column('details', sa.JSON(), server_default=sa.text("'{}'"), nullable=False))

    with op.batch_alter_table('baselines', schema=None) as batch_op:
        batch_op.add_column(sa.Column('details', sa.JSON(), server_default=sa.text("'{}'"), nullable=False))


def downgrade() -> None:
    with op.batch_alter_table('baselines', schema=None) as batch_op:
        batch_op.drop_column('details')

    with op.batch_alter_table('analyses', schema=None) as batch_op:
        batch_op.drop_column('details')

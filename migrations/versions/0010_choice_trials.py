"""trials: choice trials (two clips, the order shown) and adaptive procedures (the value x)

Revision ID: 0010
Revises: 0009
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("trials") as batch:
        batch.add_column(sa.Column("order", sa.String(2), nullable=True))
        batch.add_column(sa.Column("alternatives", sa.JSON(), nullable=True))
        batch.add_column(sa.Column("procedure", sa.String(64), nullable=True))
        batch.add_column(sa.Column("x", sa.Float(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("trials") as batch:
        batch.drop_column("x")
        batch.drop_column("procedure")
        batch.drop_column("alternatives")
        batch.drop_column("order")

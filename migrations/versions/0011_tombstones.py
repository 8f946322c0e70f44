"""tombstones: a keyed hash of each identity that withdrew from or was erased from an experiment
(so it cannot start it again), and a keyed hash of each participant's address (places per address)

Revision ID: 0011
Revises: 0010
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0011"
down_revision: str | None = "0010"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "tombstones",
        sa.Column("key", sa.String(64), primary_key=True),
        sa.Column("experiment", sa.String(64), nullable=False),
        sa.Column("reason", sa.String(32), nullable=False),
        sa.Column("at", sa.DateTime(timezone=True), nullable=False),
    )
    with op.batch_alter_table("participants") as batch:
        batch.add_column(sa.Column("address", sa.String(32), nullable=False, server_default=""))


def downgrade() -> None:
    with op.batch_alter_table("participants") as batch:
        batch.drop_column("address")
    op.drop_table("tombstones")

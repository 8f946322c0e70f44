"""experiment_versions: the clips a version pins by content (design file → SHA-256 prefix) and
the folder they were found in when it was created

Revision ID: 0012
Revises: 0011
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0012"
down_revision: str | None = "0011"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("experiment_versions") as batch:
        batch.add_column(sa.Column("clip_dir", sa.Text(), nullable=True))
        batch.add_column(sa.Column("clip_pins", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("experiment_versions") as batch:
        batch.drop_column("clip_pins")
        batch.drop_column("clip_dir")

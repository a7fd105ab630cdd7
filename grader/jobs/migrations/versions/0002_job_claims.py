"""A replica's claim on a whole job, with its lease (what the store added by ALTER TABLE).

Revision ID: 0002
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"


def upgrade() -> None:
    op.add_column("batch_jobs", sa.Column("owner", sa.String(128), nullable=True))
    op.add_column("batch_jobs", sa.Column("lease_until", sa.DateTime(timezone=True), nullable=True))

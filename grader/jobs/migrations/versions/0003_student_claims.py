"""Claims move from jobs to their students, so that several replicas grade one class together.

A claim a replica of an earlier version held on a job is dropped: every replica of an earlier
version is to be stopped before the first of this version starts.

Revision ID: 0003
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"


def upgrade() -> None:
    op.add_column("batch_students", sa.Column("owner", sa.String(128), nullable=True))
    op.add_column("batch_students", sa.Column("lease_until", sa.DateTime(timezone=True), nullable=True))
    # SQLite has dropped columns in place since 3.35 (Debian 12 has 3.40).
    op.drop_column("batch_jobs", "lease_until")
    op.drop_column("batch_jobs", "owner")

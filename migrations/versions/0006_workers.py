"""workers: one row per worker process, rewritten as it heartbeats

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-18

Who is alive is read from ``last_beat``: the API lists the live workers, readiness names a
queue nobody serves, and a queued job says when no worker could take it. Downgrading drops
the table; workers of the older code never wrote it.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "workers",
        sa.Column("name", sa.String(length=255), nullable=False),
        sa.Column("host", sa.String(length=255), nullable=False),
        sa.Column("pid", sa.Integer(), nullable=False),
        sa.Column("queues", sa.JSON(), nullable=False),
        sa.Column("concurrency", sa.Integer(), nullable=False),
        sa.Column("current_job", sa.Uuid(), nullable=True),
        sa.Column("running_jobs", sa.JSON(), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("last_beat", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("name", name=op.f("pk_workers")),
    )
    op.create_index(op.f("ix_workers_last_beat"), "workers", ["last_beat"])


def downgrade() -> None:
    op.drop_index(op.f("ix_workers_last_beat"), table_name="workers")
    op.drop_table("workers")

"""bodies: users' own bodies, declared once and named by id in jobs

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-24

One row per ``POST /bodies``: the declaration as given (the MJCF text with it) and the
checker's description of it. A job names a stored body by id and the API puts the
declaration in the job's params, so no job row points here. Downgrading drops the table.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "bodies",
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("name", sa.String(length=64), nullable=False),
        sa.Column("declaration", sa.JSON(), nullable=False),
        sa.Column("description", sa.JSON(), nullable=False),
        sa.Column("submitted_by", sa.String(length=64), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_bodies")),
    )
    op.create_index("ix_bodies_created_id", "bodies", ["created_at", "id"])


def downgrade() -> None:
    op.drop_index("ix_bodies_created_id", table_name="bodies")
    op.drop_table("bodies")

"""a sweep's chunk job stores one generalization per cell

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-17

A sweep's cells run in chunk jobs, each searching its cells in one batched core call and
storing every cell's generalization as it ends: ``generalizations.job_id`` is no longer
unique, only indexed. Downgrading restores the unique constraint and deletes the cells of
the jobs that hold several (their sweeps keep the maps).
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("generalizations") as batch:
        batch.drop_constraint("uq_generalizations_job_id", type_="unique")
        batch.create_index("ix_generalizations_job_id", ["job_id"])


def downgrade() -> None:
    # The chunk jobs' cells go (as 0002's downgrade drops the API keys): the sweeps keep
    # their maps, each cell's torques and hand paths are lost.
    t = sa.table("generalizations", sa.column("job_id", sa.Uuid()))
    bind = op.get_bind()
    shared = sa.select(t.c.job_id).group_by(t.c.job_id).having(sa.func.count() > 1)
    bind.execute(t.delete().where(t.c.job_id.in_(shared)))
    with op.batch_alter_table("generalizations") as batch:
        batch.drop_index("ix_generalizations_job_id")
        batch.create_unique_constraint("uq_generalizations_job_id", ["job_id"])

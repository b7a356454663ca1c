"""policies: a train job's weights along its run, beside its result

Revision ID: 0009
Revises: 0008
Create Date: 2026-12-24

A train job asked for snapshots (``TrainParams.snapshot_every``, an experiment's candidates
along each run) stores one policy per snapshot beside its result: ``policies.job_id`` is
no longer unique, ``(job_id, snapshot_steps)`` is, and ``snapshot_steps`` is 0 for the run's
result (every policy stored before). Downgrading deletes the snapshots (an evaluation of one
keeps its numbers, its policy unset) and restores the unique ``job_id``.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = "0009"
down_revision: str | None = "0008"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("policies") as batch:
        batch.add_column(sa.Column("snapshot_steps", sa.Integer(), nullable=False, server_default="0"))
        batch.drop_constraint("uq_policies_job_id", type_="unique")
        batch.create_index("ix_policies_job_id", ["job_id"])
        batch.create_unique_constraint("uq_policies_job_id_snapshot_steps", ["job_id", "snapshot_steps"])


def downgrade() -> None:
    t = sa.table("policies", sa.column("id", sa.Uuid()), sa.column("snapshot_steps", sa.Integer()))
    ev = sa.table("evaluations", sa.column("policy_id", sa.Uuid()))
    snapshots = sa.select(t.c.id).where(t.c.snapshot_steps != 0)
    bind = op.get_bind()
    bind.execute(ev.update().where(ev.c.policy_id.in_(snapshots)).values(policy_id=None))  # an evaluation keeps its numbers
    bind.execute(t.delete().where(t.c.snapshot_steps != 0))
    with op.batch_alter_table("policies") as batch:
        batch.drop_constraint("uq_policies_job_id_snapshot_steps", type_="unique")
        batch.drop_index("ix_policies_job_id")
        batch.create_unique_constraint("uq_policies_job_id", ["job_id"])
        batch.drop_column("snapshot_steps")

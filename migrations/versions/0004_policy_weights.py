"""policies keep their weights, not the SB3 zip

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-17

A policy is stored as its network's ``state_dict`` (torch.save, read back with
``weights_only=True``) beside the JSON config that rebuilds the model; the SB3 zip, whose
other entries are pickles, is made on demand for a download. Upgrading takes each stored
zip's ``policy.pth`` entry; downgrading makes the zips again from the weights.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = '0004'
down_revision: str | None = '0003'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

WEIGHTS_ENTRY = "policy.pth"  # synergy_core.results.WEIGHTS_ENTRY, as of this revision


def upgrade() -> None:
    with op.batch_alter_table('policies') as batch:
        batch.add_column(sa.Column('weights', sa.LargeBinary(), nullable=True))
        batch.add_column(sa.Column('download_bytes', sa.Integer(), nullable=True))
    bind = op.get_bind()
    policies = sa.table('policies', sa.column('id', sa.Uuid()), sa.column('config', sa.JSON()), sa.column('policy_zip', sa.LargeBinary()),
                        sa.column('weights', sa.LargeBinary()), sa.column('download_bytes', sa.Integer()))
    rows = bind.execute(sa.select(policies.c.id, policies.c.config, policies.c.policy_zip)).all()
    if rows:
        from synergy_core.training.policy import sb3_zip

        for pid, config, blob in rows:
            with zipfile.ZipFile(io.BytesIO(blob)) as z:
                weights = z.read(WEIGHTS_ENTRY)
            bind.execute(policies.update().where(policies.c.id == pid).values(weights=weights, download_bytes=len(sb3_zip(weights, config))))
    with op.batch_alter_table('policies') as batch:
        batch.alter_column('weights', existing_type=sa.LargeBinary(), nullable=False)
        batch.alter_column('download_bytes', existing_type=sa.Integer(), nullable=False)
        batch.drop_column('policy_zip')


def downgrade() -> None:
    with op.batch_alter_table('policies') as batch:
        batch.add_column(sa.Column('policy_zip', sa.LargeBinary(), nullable=True))
    bind = op.get_bind()
    policies = sa.table('policies', sa.column('id', sa.Uuid()), sa.column('config', sa.JSON()), sa.column('policy_zip', sa.LargeBinary()),
                        sa.column('weights', sa.LargeBinary()))
    rows = bind.execute(sa.select(policies.c.id, policies.c.config, policies.c.weights)).all()
    if rows:
        from synergy_core.training.policy import sb3_zip

        for pid, config, weights in rows:
            bind.execute(policies.update().where(policies.c.id == pid).values(policy_zip=sb3_zip(weights, config)))
    with op.batch_alter_table('policies') as batch:
        batch.alter_column('policy_zip', existing_type=sa.LargeBinary(), nullable=False)
        batch.drop_column('weights')
        batch.drop_column('download_bytes')

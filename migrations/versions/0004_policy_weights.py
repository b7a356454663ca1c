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


revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

WEIGHTS_ENTRY = "policy.pth"  # synergy_core.results.WEIGHTS_ENTRY, as of this revision


def _zip_of(weights: bytes, config: dict | None) -> bytes:
    """The SB3 zip of a stored policy; for a row whose weights or config build no network
    (a placeholder), a zip holding only the weights, all the code before 0004 read of it."""
    from synergy_core.training.policy import sb3_zip

    try:
        return sb3_zip(weights, config or {})
    except Exception:  # noqa: BLE001  (whatever a placeholder makes torch or SB3 raise)
        out = io.BytesIO()
        with zipfile.ZipFile(out, "w") as z:
            z.writestr(WEIGHTS_ENTRY, weights)
        return out.getvalue()


def _zip_size(weights: bytes, config: dict | None) -> int:
    return len(_zip_of(weights, config)) if weights else 0


def upgrade() -> None:
    with op.batch_alter_table("policies") as batch:
        batch.add_column(sa.Column("weights", sa.LargeBinary(), nullable=True))
        batch.add_column(sa.Column("download_bytes", sa.Integer(), nullable=True))
    bind = op.get_bind()
    policies = sa.table(
        "policies",
        sa.column("id", sa.Uuid()),
        sa.column("config", sa.JSON()),
        sa.column("policy_zip", sa.LargeBinary()),
        sa.column("weights", sa.LargeBinary()),
        sa.column("download_bytes", sa.Integer()),
    )
    for pid, config, blob in bind.execute(sa.select(policies.c.id, policies.c.config, policies.c.policy_zip)).all():
        try:
            with zipfile.ZipFile(io.BytesIO(blob)) as z:
                weights = z.read(WEIGHTS_ENTRY)
        except (zipfile.BadZipFile, KeyError):  # a placeholder that holds no policy: nothing to load, as before
            weights = b""
        bind.execute(policies.update().where(policies.c.id == pid).values(weights=weights, download_bytes=_zip_size(weights, config)))
    with op.batch_alter_table("policies") as batch:
        batch.alter_column("weights", existing_type=sa.LargeBinary(), nullable=False)
        batch.alter_column("download_bytes", existing_type=sa.Integer(), nullable=False)
        batch.drop_column("policy_zip")


def downgrade() -> None:
    with op.batch_alter_table("policies") as batch:
        batch.add_column(sa.Column("policy_zip", sa.LargeBinary(), nullable=True))
    bind = op.get_bind()
    policies = sa.table("policies", sa.column("id", sa.Uuid()), sa.column("config", sa.JSON()), sa.column("policy_zip", sa.LargeBinary()), sa.column("weights", sa.LargeBinary()))
    for pid, config, weights in bind.execute(sa.select(policies.c.id, policies.c.config, policies.c.weights)).all():
        bind.execute(policies.update().where(policies.c.id == pid).values(policy_zip=_zip_of(weights, config)))
    with op.batch_alter_table("policies") as batch:
        batch.alter_column("policy_zip", existing_type=sa.LargeBinary(), nullable=False)
        batch.drop_column("weights")
        batch.drop_column("download_bytes")

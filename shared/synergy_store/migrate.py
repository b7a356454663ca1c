"""Apply the Alembic migrations (``migrations/``, installed as ``synergy_migrations``)
programmatically: ``synergy db upgrade``, and the embedded default on start."""

from __future__ import annotations

from importlib import resources

from alembic import command
from alembic.config import Config


def alembic_config(url: str) -> Config:
    # The migrations are package data (``synergy_migrations``), found wherever they are
    # installed; no alembic.ini is read: callers own logging.
    cfg = Config()
    cfg.set_main_option("script_location", str(resources.files("synergy_migrations")))
    cfg.attributes["url"] = url
    cfg.attributes["configure_logging"] = False
    return cfg


def upgrade(url: str, revision: str = "head") -> None:
    command.upgrade(alembic_config(url), revision)


def downgrade(url: str, revision: str) -> None:
    command.downgrade(alembic_config(url), revision)


def current(url: str) -> str | None:
    from alembic.runtime.migration import MigrationContext

    from .db import get_engine

    with get_engine(url).connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()

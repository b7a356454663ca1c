"""Apply the Alembic migrations in ``migrations/`` programmatically (``synergy db upgrade``,
and the embedded default on start)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config

def _root() -> Path:
    """The project folder holding migrations/ (an editable install or the current folder)."""
    here = Path(__file__).resolve().parents[2]
    for root in (here, Path.cwd()):
        if (root / "migrations" / "env.py").exists():
            return root
    raise FileNotFoundError("migrations/ not found beside the package or in the current folder")


def alembic_config(url: str) -> Config:
    root = _root()
    cfg = Config(str(root / "alembic.ini"))
    cfg.set_main_option("script_location", str(root / "migrations"))
    cfg.attributes["url"] = url
    # Callers own logging; alembic's fileConfig would reset the root logger of a server.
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

"""The store's Alembic migrations, installed as package data (``synergy_migrations``) so
``synergy db upgrade`` works from any folder."""

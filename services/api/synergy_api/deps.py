"""Dependencies, as ``Annotated`` aliases. The app keeps its settings, session makers and
Celery client on ``app.state`` so tests build an app per temporary database."""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Annotated

from fastapi import Depends, Request
from sqlalchemy.orm import Session, sessionmaker

from synergy_store.settings import Settings

if TYPE_CHECKING:
    from celery import Celery


def _settings(request: Request) -> Settings:
    return request.app.state.settings


def _read_session(request: Request) -> Iterator[Session]:
    factory: sessionmaker[Session] = request.app.state.read_sessions
    with factory() as s:
        yield s


def _writer(request: Request) -> sessionmaker[Session]:
    return request.app.state.write_sessions


def _celery(request: Request) -> "Celery":
    return request.app.state.celery


SettingsDep = Annotated[Settings, Depends(_settings)]
ReadSession = Annotated[Session, Depends(_read_session)]
WriteSessions = Annotated[sessionmaker[Session], Depends(_writer)]
CeleryDep = Annotated["Celery", Depends(_celery)]

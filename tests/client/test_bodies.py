"""The client and bodies: ``upload_body`` takes a declaration, an MJCF text or an MJCF
file, and answers a typed ``Body``; ``body`` and ``bodies`` read them back; a refused
model raises ``InvalidRequest`` with the service's message; the async client agrees.
The real app in-process (the check runs in its child process)."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import httpx
import pytest

from synergy_client import AsyncClient, Body, BodySummary, Client, InvalidRequest

from .conftest import BASE, FAST_RETRY
from .test_openapi import TWO_LINK


def test_an_mjcf_file_uploads_typed_and_reads_back(api: Client, tmp_path: Path) -> None:
    path = tmp_path / "two-link.xml"
    path.write_text(TWO_LINK)
    body = api.upload_body(path, effector="tip")
    assert isinstance(body, Body) and body.name == "two-link" and body.control == "signed"
    assert body.actuators == ["shoulder", "elbow"] and body.joints == ["shoulder", "elbow"] and body.effector == "tip"
    assert body.home_point == pytest.approx([0.55, 0.0, 0.0]) and body.declaration.mjcf == TWO_LINK
    assert api.body(body.id) == body == api.body(body)
    text = api.upload_body(TWO_LINK, name="from-text", effector="tip", home=[0.3, 0.2])
    assert text.home == [0.3, 0.2]
    listed = list(api.bodies(limit=1))
    assert [b.id for b in listed] == [text.id, body.id] and all(isinstance(b, BodySummary) for b in listed)
    job = api.submit("train", {"preset": "smoke", "arm": {"body": str(body.id)}})
    assert job.params["arm"]["body"]["mjcf"] == TWO_LINK


def test_a_refused_model_raises_with_the_services_message(api: Client) -> None:
    with pytest.raises(InvalidRequest) as e:
        api.upload_body({"name": "two-link", "mjcf": TWO_LINK, "effector": "hand"})
    assert "body.effector: 'hand' is neither a site nor a body of the model" in str(e.value)
    assert list(api.bodies()) == []


def test_the_async_client_agrees(api: Client, app: Any) -> None:
    made = api.upload_body({"name": "two-link", "mjcf": TWO_LINK, "effector": "tip"})

    async def read() -> tuple[Body, list[BodySummary], Body]:
        async with AsyncClient(BASE, transport=httpx.ASGITransport(app=app), retry=FAST_RETRY) as c:
            again = await c.upload_body(TWO_LINK, name="again", effector="tip")
            return await c.body(made.id), [b async for b in c.bodies()], again

    got, listed, again = asyncio.run(read())
    assert got == made and [b.id for b in listed] == [again.id, made.id]

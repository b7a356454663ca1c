"""The load bench's baseline: a bare ASGI app answering one constant JSON (about the size
of a job's answer) to every request, served by uvicorn exactly as ``synergy serve`` serves
the API (``uvicorn.run`` with the same workers, host, port and log level; uvloop and
httptools when installed). What it costs is the floor set by the server, the client and
the machine; ``load_api.py`` reports the API against it.

    python bench/baseline_app.py PORT WORKERS
"""

from __future__ import annotations

import json
import sys
from typing import Any

BODY = json.dumps(
    {
        "id": "00000000-0000-0000-0000-000000000000",
        "kind": "experiment",
        "status": "running",
        "progress": 0.5,
        "message": "x" * 64,
        "params": {"preset": "smoke"},
        "children": [],
        "outputs": [],
        "metrics": {"reach_cm": 1.0},
        "pad": "x" * 600,
    }
).encode()
HEADERS = [(b"content-type", b"application/json"), (b"content-length", str(len(BODY)).encode())]


async def app(scope: dict[str, Any], receive: Any, send: Any) -> None:
    if scope["type"] != "http":
        return
    await send({"type": "http.response.start", "status": 200, "headers": HEADERS})
    await send({"type": "http.response.body", "body": BODY})


def main() -> None:
    import uvicorn

    port, workers = int(sys.argv[1]), int(sys.argv[2])
    if workers > 1:
        uvicorn.run("baseline_app:app", workers=workers, host="127.0.0.1", port=port, log_level="warning")
    else:
        uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning")


if __name__ == "__main__":
    main()

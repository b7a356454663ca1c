"""``synergy``: one command for every step of the method, and for the job service.

It sits above everything else: the science sub-commands (``synergy_cli.science``) call
``synergy_core``; ``serve``, ``worker``, ``db`` and ``keys`` belong to the services
(``synergy_cli.service``) and ``jobs`` to the Python client (``synergy_client``). Each
side is imported only when asked for, so science commands start without web, queue or
client code.
"""

from __future__ import annotations

import sys

from pydantic import ValidationError

SERVICE_COMMANDS = ("serve", "worker", "db", "keys")
CLIENT_COMMANDS = ("jobs",)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in SERVICE_COMMANDS:
        from synergy_cli.service import main as service_main

        return int(service_main(argv) or 0)
    if argv and argv[0] in CLIENT_COMMANDS:
        from synergy_client.cli import main as client_main

        return client_main(argv, prog="synergy")
    from synergy_cli.science import build_parser

    args = build_parser().parse_args(argv)
    try:
        args.fn(args)
    except ValidationError as e:
        for err in e.errors():
            loc = ".".join(str(x) for x in err["loc"])
            print(f"synergy: invalid parameter {loc}: {err['msg']}", file=sys.stderr)
        return 2
    return 0

"""``synergy serve | worker | db | keys``: the service side of the one front door.

``synergy_cli.main`` hands these sub-commands here lazily, so science commands never
import web or queue code. Each command says where it listens and which store and broker
it uses (passwords redacted).
"""

from __future__ import annotations

import argparse
import gc
import os
import signal
import sys
from collections.abc import Sequence

from synergy_store.kinds import QUEUES
from synergy_store.settings import Settings, get_settings, redact

from .supervise import EmbeddedWorker


def _settings(args: argparse.Namespace) -> Settings:
    overrides = {k: v for k, v in (("host", getattr(args, "host", None)), ("port", getattr(args, "port", None))) if v is not None}
    base = get_settings()
    return base.model_copy(update=overrides) if overrides else base


def _describe(settings: Settings) -> str:
    return f"store: {redact(settings.database_url)}\nbroker: {redact(settings.broker_url)}"


def cmd_db(args: argparse.Namespace) -> int:
    from synergy_store import migrate

    settings = _settings(args)
    settings.ensure_dirs()
    if args.action == "upgrade":
        migrate.upgrade(settings.database_url, args.revision)
        if not settings.embedded_broker:  # the embedded broker is set up by `synergy serve`
            _declare_queues(settings, "synergy db upgrade")
    elif args.action == "downgrade":
        migrate.downgrade(settings.database_url, args.revision)
    print(f"{_describe(settings)}\nrevision: {migrate.current(settings.database_url) or '(empty)'}", flush=True)
    return 0


def _declare_queues(settings: Settings, who: str) -> bool:
    """Every queue declared before this process (or the one it starts) publishes or
    consumes (see synergy_store.broker.declare_queues). A server broker that is not up yet
    is not fatal: the first worker declares them again."""
    from synergy_store.broker import declare_queues, make_celery

    try:
        declare_queues(make_celery(settings))
    except Exception as e:
        print(f"{who}: could not declare the queues {','.join(QUEUES)} on {redact(settings.broker_url)}: {type(e).__name__}: {e}", file=sys.stderr, flush=True)
        return False
    return True


def cmd_worker(args: argparse.Namespace) -> int:
    from synergy_worker import app as worker

    settings = _settings(args)
    settings.ensure_dirs()
    worker.configure(settings)
    if settings.worker_nice:
        # Jobs are batch work; an API on the same machine answers people. The pool processes
        # inherit this.
        os.nice(settings.worker_nice)
    queues = args.queues or ",".join(QUEUES)
    concurrency = args.concurrency or settings.worker_concurrency
    _declare_queues(settings, "synergy worker")
    print(f"synergy worker: queues {queues}, concurrency {concurrency}\n{_describe(settings)}", flush=True)
    argv = ["worker", "-Q", queues, "--concurrency", str(concurrency), "--loglevel", args.loglevel, "-n", f"synergy-{os.getpid()}@%h"]
    if args.pool:
        argv += ["-P", args.pool]
    worker.app.worker_main(argv)
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from synergy_store import migrate

    from synergy_api.main import create_app

    settings = _settings(args)
    try:
        settings.check_auth()
    except ValueError as e:
        print(f"synergy serve: {e}", file=sys.stderr)
        return 2
    settings.ensure_dirs()
    if settings.is_sqlite:
        migrate.upgrade(settings.database_url)  # the embedded default sets itself up
    elif migrate.current(settings.database_url) is None:
        print("synergy serve: the database has no schema; run `synergy db upgrade` first", file=sys.stderr)
        return 2
    # Before the worker starts and before the API can publish: two first declarations of a
    # queue at once is the race that kills a worker on the SQLite broker.
    if not _declare_queues(settings, "synergy serve") and settings.embedded_broker:
        return 2
    embedded = None
    if settings.runs_embedded_worker and not args.no_worker:
        # Readiness then needs a live worker on every queue: this one, or its successor.
        settings = settings.model_copy(update={"require_workers": True})
        os.environ["SYNERGY_REQUIRE_WORKERS"] = "true"  # for the API processes of --workers N
        cmd = [sys.executable, "-m", "synergy_cli", "worker", "--concurrency", str(settings.worker_concurrency)]
        embedded = EmbeddedWorker(cmd, settings, on_give_up=lambda _why: os.kill(os.getpid(), signal.SIGTERM), preexec=_die_with_parent)
        embedded.start()

    def stop(signum: int, _frame: object) -> None:
        # uvicorn re-raises the signal once it has shut down; end here so `finally` runs.
        raise SystemExit(1 if embedded is not None and embedded.gave_up else 128 + signum)

    signal.signal(signal.SIGTERM, stop)
    where = f"http://{settings.host}:{settings.port}"
    print(f"synergy API listening on {where} (OpenAPI at {where}/docs)\n{_describe(settings)}", flush=True)
    print(f"worker: {'embedded, pid ' + str(embedded.pid) if embedded else 'external (start one with `synergy worker`)'}", flush=True)
    print(settings.auth_description(), flush=True)
    workers = args.workers or settings.api_workers
    try:
        if workers > 1:
            # Each uvicorn process builds its own app from the environment, so the flags go
            # there; the processes share the listening socket and nothing else.
            os.environ.update(SYNERGY_HOST=settings.host, SYNERGY_PORT=str(settings.port))
            print(f"API processes: {workers}", flush=True)
            uvicorn.run("synergy_api.main:serve_app", factory=True, workers=workers, host=settings.host, port=settings.port, log_level=args.loglevel.lower())
        else:
            app = create_app(settings)
            gc.collect()
            gc.freeze()  # see main.serve_app
            uvicorn.run(app, host=settings.host, port=settings.port, log_level=args.loglevel.lower())
    finally:
        if embedded is not None:
            embedded.stop()  # warm shutdown: a running task is re-queued (acks_late)
            if embedded.gave_up:
                print(f"synergy serve: stopped: {embedded.gave_up}", file=sys.stderr, flush=True)
    return 0


def _die_with_parent() -> None:
    """The embedded worker gets SIGTERM if `synergy serve` dies, even by SIGKILL (Linux)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:  # not Linux: the `finally` in cmd_serve still stops it on a clean exit
        pass


def _ready_store(settings: Settings) -> bool:
    """The embedded SQLite store migrates itself; a server store must have been upgraded."""
    from synergy_store import migrate

    if settings.is_sqlite:
        migrate.upgrade(settings.database_url)
        return True
    if migrate.current(settings.database_url) is None:
        print("synergy: the database has no schema; run `synergy db upgrade` first", file=sys.stderr)
        return False
    return True


def cmd_keys(args: argparse.Namespace) -> int:
    from synergy_store import keys
    from synergy_store.db import session_scope

    settings = _settings(args)
    settings.ensure_dirs()
    if not _ready_store(settings):
        return 2
    url = settings.database_url
    if args.action == "create":
        try:
            with session_scope(url) as s:
                row, key = keys.create_key(s, args.scope or [], args.name)
                ident, prefix, scopes = row.id, row.prefix, ",".join(row.scopes)
        except ValueError as e:
            print(f"synergy keys create: {e}", file=sys.stderr)
            return 2
        print(f"created API key {prefix} (id {ident}, scopes {scopes}{', name ' + args.name if args.name else ''})")
        print(f"store: {redact(url)}")
        print("the key is shown once, on the next line; send it as `Authorization: Bearer <key>`", flush=True)
        print(key, flush=True)
        return 0
    if args.action == "list":
        with session_scope(url, write=False) as s:
            rows = keys.list_keys(s)
            print(f"{'id':36}  {'prefix':8}  {'scopes':18}  {'created':20}  {'revoked':20}  name")
            for r in rows:
                when = r.created_at.strftime("%Y-%m-%dT%H:%M:%SZ")
                gone = r.revoked_at.strftime("%Y-%m-%dT%H:%M:%SZ") if r.revoked_at else "-"
                print(f"{r.id!s:36}  {r.prefix:8}  {','.join(r.scopes):18}  {when:20}  {gone:20}  {r.name or ''}")
        return 0
    # revoke
    if not args.key:
        print("synergy keys revoke: name the key (its id or prefix)", file=sys.stderr)
        return 2
    with session_scope(url) as s:
        row = keys.revoke_key(s, args.key)
        found = None if row is None else (row.prefix, row.id)
    if found is None:
        print(f"synergy keys revoke: no key with id or prefix {args.key!r}", file=sys.stderr)
        return 1
    print(f"revoked API key {found[0]} (id {found[1]})")
    return 0


def add_service_commands(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = sub.add_parser("serve", help="Start the HTTP API (and, on the embedded default, a worker).")
    p.add_argument("--host", default=None, help="default: SYNERGY_HOST or 127.0.0.1")
    p.add_argument("--port", type=int, default=None, help="default: SYNERGY_PORT or 8000")
    p.add_argument("--no-worker", action="store_true", help="do not start the embedded worker")
    p.add_argument("--workers", type=int, default=None, help="API processes (uvicorn workers); default: SYNERGY_API_WORKERS or 1")
    p.add_argument("--loglevel", default="INFO")
    p.set_defaults(fn=cmd_serve)

    p = sub.add_parser("worker", help="Start a Celery worker on the configured broker.")
    p.add_argument("--queues", default=None, help=f"comma-separated, default: {','.join(QUEUES)}")
    p.add_argument("--concurrency", type=int, default=None, help="processes; default: SYNERGY_WORKER_CONCURRENCY or 1")
    p.add_argument("--pool", default=None, choices=["prefork", "solo", "threads"], help="Celery pool (default prefork)")
    p.add_argument("--loglevel", default="INFO")
    p.set_defaults(fn=cmd_worker)

    p = sub.add_parser("db", help="Apply (or roll back) the database migrations.")
    p.add_argument("action", choices=["upgrade", "downgrade", "current"])
    p.add_argument("revision", nargs="?", default=None, help="upgrade: default head; downgrade: required (e.g. base)")
    p.set_defaults(fn=cmd_db)

    p = sub.add_parser("keys", help="Create, list and revoke API keys (bearer tokens).")
    p.add_argument("action", choices=["create", "list", "revoke"])
    p.add_argument("key", nargs="?", default=None, help="revoke: the key's id or prefix")
    p.add_argument("--scope", action="append", choices=["read", "submit", "admin"], help="create: repeat for several (admin implies all)")
    p.add_argument("--name", default=None, help="create: a label for the key")
    p.set_defaults(fn=cmd_keys)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="synergy", description="The synergy job service.")
    add_service_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if getattr(args, "action", None) == "upgrade" and args.revision is None:
        args.revision = "head"
    if getattr(args, "action", None) == "downgrade" and args.revision is None:
        parser.error("db downgrade needs a revision (e.g. base)")
    return int(args.fn(args) or 0)

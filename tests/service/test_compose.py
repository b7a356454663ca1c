"""docker-compose.yml and the Dockerfile, kept right by test (no Docker engine here):
services, commands, ports, healthchecks, volumes, and every SYNERGY_* variable a setting."""

from __future__ import annotations

import argparse
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest
import yaml

from synergy_cli.service import add_service_commands
from synergy_store.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    return yaml.safe_load((ROOT / "docker-compose.yml").read_text())


def _parse(command: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="synergy")
    add_service_commands(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(command)


def test_the_stack_has_its_services(compose: dict) -> None:
    assert set(compose["services"]) == {"postgres", "redis", "migrate", "api", "worker"}
    assert set(compose["volumes"]) >= {"pgdata", "redisdata"}


def test_commands_are_real_synergy_commands(compose: dict) -> None:
    s = compose["services"]
    for name, sub in (("migrate", "db"), ("api", "serve"), ("worker", "worker")):
        cmd = s[name]["command"]
        assert cmd[0] == "synergy" and cmd[1] == sub
        args = _parse(cmd[1:])
        assert args.command == sub
    assert _parse(s["api"]["command"][1:]).host == "0.0.0.0"
    assert set(_parse(s["worker"]["command"][1:]).queues.split(",")) == {"train", "compute"}


def test_environment_names_are_settings(compose: dict) -> None:
    fields = {f"SYNERGY_{name.upper()}" for name in Settings.model_fields}
    for name in ("migrate", "api", "worker"):
        env = compose["services"][name]["environment"]
        unknown = {k for k in env if k.startswith("SYNERGY_")} - fields
        assert not unknown, f"{name}: {unknown} are not settings"
        assert env["SYNERGY_DATABASE_URL"].startswith("postgresql+psycopg://") and "@postgres:5432/" in env["SYNERGY_DATABASE_URL"]
        assert env["SYNERGY_BROKER_URL"].startswith("redis://:") and "@redis:6379" in env["SYNERGY_BROKER_URL"]  # with its password
        Settings(**{k.removeprefix("SYNERGY_").lower(): v for k, v in env.items()})  # the values validate too


def test_ports_healthchecks_and_order(compose: dict) -> None:
    s = compose["services"]
    port = int(s["api"]["environment"]["SYNERGY_PORT"])
    assert s["api"]["ports"] == [f"{port}:{port}"] and str(port) in s["api"]["healthcheck"]["test"][-1]
    assert "/readyz" in s["api"]["healthcheck"]["test"][-1] and s["api"]["environment"]["SYNERGY_EMBEDDED_WORKER"] == "false"
    for name in ("postgres", "redis", "api", "worker"):
        assert "test" in s[name]["healthcheck"]
    for name in ("api", "worker"):
        assert s[name]["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
        assert s[name]["depends_on"]["redis"]["condition"] == "service_healthy"
    assert s["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy" and s["migrate"]["restart"] == "no"


def test_workers_scale(compose: dict) -> None:
    w = compose["services"]["worker"]
    assert "container_name" not in w and "ports" not in w  # --scale worker=N needs neither
    vt = int(w["environment"]["SYNERGY_VISIBILITY_TIMEOUT"])
    assert vt >= 24 * 3600


def test_dockerfile_builds_what_compose_runs(compose: dict) -> None:
    build = compose["services"]["api"]["build"]
    dockerfile = (ROOT / build["context"] / build["dockerfile"]).read_text()
    pins = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    torch_pin = next(p for p in pins if p.startswith("torch=="))
    assert f"pip install {torch_pin} --index-url https://download.pytorch.org/whl/cpu" in dockerfile
    for path in re.findall(r"^COPY (\S+)", dockerfile, flags=re.M):
        assert (ROOT / path).exists(), path
    assert "pip install . --no-deps" in dockerfile and "EXPOSE 8000" in dockerfile  # not editable: assets are package data


def test_docs_list_every_setting() -> None:
    doc = (ROOT / "docs" / "service.md").read_text()
    missing = [f"SYNERGY_{n.upper()}" for n in Settings.model_fields if f"`SYNERGY_{n.upper()}`" not in doc]
    assert not missing, f"docs/service.md lacks {missing}"


def test_credentials_come_from_env_and_images_are_pinned(compose: dict) -> None:
    import re

    s = compose["services"]
    for name in ("postgres", "redis"):
        assert re.fullmatch(r"[a-z]+:\d+\.\d+(\.\d+)?-\w+", s[name]["image"]), s[name]["image"]  # an exact tag
    assert s["postgres"]["environment"]["POSTGRES_PASSWORD"].startswith("${POSTGRES_PASSWORD:?")
    assert "--requirepass" in " ".join(s["redis"]["command"]) and "REDIS_PASSWORD" in s["redis"]["environment"]
    assert "synergy:synergy@" not in (ROOT / "docker-compose.yml").read_text()
    example = dict(line.split("=", 1) for line in (ROOT / ".env.example").read_text().splitlines() if line and not line.startswith("#"))
    assert set(example) == {"POSTGRES_USER", "POSTGRES_PASSWORD", "POSTGRES_DB", "REDIS_PASSWORD"}
    assert ".env" in (ROOT / ".gitignore").read_text().splitlines()
    assert re.search(r"^FROM python:\d+\.\d+\.\d+-slim-\w+$", (ROOT / "services/Dockerfile").read_text(), re.M)


def test_the_lock_pins_every_dependency_with_hashes_and_the_builds_use_it() -> None:
    import re

    lock = (ROOT / "requirements.lock").read_text()
    pins = dict(re.findall(r"^([a-z0-9._-]+)==(\S+) \\$", lock, re.M))
    assert pins["cma"] == "4.6.0" and "torch" not in pins and not any(p.startswith("nvidia-") for p in pins)
    blocks = [b for b in re.split(r"\n(?=[a-z0-9._-]+==)", lock.split("\n", 2)[2]) if "==" in b]
    assert blocks and all("--hash=sha256:" in b for b in blocks)
    make = (ROOT / "Makefile").read_text()
    assert "--require-hashes --no-deps -r requirements.lock" in make
    assert "pip install --require-hashes --no-deps -r requirements.lock" in (ROOT / "services/Dockerfile").read_text()

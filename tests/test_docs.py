"""The docs site's reference pages are the code's: scripts/gen_docs.py writes them from the
parsers, the OpenAPI, the client's docstrings, the pydantic models, the settings and the
kind registry, and the committed pages must be what it writes now (`make docs-gen`)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def gen_docs():
    spec = importlib.util.spec_from_file_location("gen_docs", ROOT / "scripts" / "gen_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def gen():
    return gen_docs()


def test_the_committed_reference_pages_are_what_the_code_writes(gen):
    pages = gen.generate()
    stale = [name for name, text in pages.items() if (gen.OUT / name).read_text() != text]
    assert not stale, f"docs/reference out of date, run `make docs-gen`: {stale}"
    assert set(pages) == {p.name for p in gen.OUT.glob("*.md")} - {"index.md"}


def test_a_fields_description_bounds_and_default_reach_its_row(gen):
    """What a model declares is what its table row says: the rows are read from the
    model's JSON schema, nothing typed in by hand."""
    from typing import Annotated

    from pydantic import BaseModel, Field

    class Probe(BaseModel):
        steps: Annotated[int, Field(ge=1_000, le=50_000)] = Field(default=2_000, description="Steps of a probe.")
        points: Annotated[list[float], Field(min_length=1, max_length=4)] | None = None

    table = gen.fields_table(Probe.model_json_schema())
    assert "| `steps` | integer | ≥ 1000, ≤ 50000 | `2000` | Steps of a probe. |" in table
    assert "| `points` | list of number or null | items ≥ 1, items ≤ 4 | `null` |  |" in table


def test_every_flag_route_setting_and_kind_is_on_its_page(gen):
    from synergy_store.kinds import KINDS
    from synergy_store.settings import Settings

    cli, http = (gen.OUT / "cli.md").read_text(), (gen.OUT / "http.md").read_text()
    config, kinds = (gen.OUT / "configuration.md").read_text(), (gen.OUT / "kinds.md").read_text()
    for flag in ("--target-set", "--repertory", "--grid-max", "--params", "--queues", "--scope"):
        assert flag in cli
    for path in gen.openapi()["paths"]:
        assert f" {path}`" in http
    for name in Settings.model_fields:
        assert f"`SYNERGY_{name.upper()}`" in config
    for name in KINDS:
        assert f"| `{name}` |" in kinds


def test_the_readme_reaches_targets_parameters_http_and_client_in_two_clicks():
    """From the README, one link to a docs page and at most one more reach each of them."""
    readme = (ROOT / "README.md").read_text()
    first = {m for m in re.findall(r"\]\((docs/[^)#]+\.md)", readme)}
    reached = set(first)
    for page in first:
        text = (ROOT / page).read_text()
        for link in re.findall(r"\]\(([^)#:]+\.md)", text):
            reached.add(str((ROOT / page).parent.joinpath(link).resolve().relative_to(ROOT)))
    for goal in ("docs/how-to/own_targets.md", "docs/reference/parameters.md", "docs/reference/http.md", "docs/reference/client.md"):
        assert goal in reached, goal

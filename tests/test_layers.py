"""The arrows point down: the command line on top, then the API and the worker, then the
store, then the science core, which imports none of the others, not even lazily inside a
function. Read from the source (every ``import`` statement, at any depth), so an import
hidden behind a branch that no test takes is found too; and checked at run time, where
importing every module of the core loads nothing of the layers above."""

from __future__ import annotations

import ast
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "synergy_cli": ROOT / "cli" / "synergy_cli",
    "synergy_api": ROOT / "services" / "api" / "synergy_api",
    "synergy_worker": ROOT / "services" / "worker" / "synergy_worker",
    "synergy_store": ROOT / "shared" / "synergy_store",
    "synergy_core": ROOT / "shared" / "synergy_core",
    "synergy_client": ROOT / "clients" / "python" / "synergy_client",
}
# What each package may import of ours (besides itself and its data packages).
ALLOWED = {
    "synergy_cli": {"synergy_api", "synergy_worker", "synergy_store", "synergy_core", "synergy_client"},
    "synergy_api": {"synergy_store", "synergy_core"},
    "synergy_worker": {"synergy_store", "synergy_core"},
    "synergy_store": {"synergy_core", "synergy_migrations"},
    "synergy_core": {"synergy_assets"},
    "synergy_client": set(),
}
OURS = set(PACKAGES) | {"synergy_assets", "synergy_migrations"}


def imported_packages(folder: Path) -> dict[str, set[str]]:
    """Our top-level packages each source file imports, at any depth of the file (keyed by
    the file's path under ``folder``)."""
    found: dict[str, set[str]] = {}
    for path in sorted(folder.rglob("*.py")):
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
            elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in ("import_module", "__import__"):
                names |= {a.value.split(".")[0] for a in node.args[:1] if isinstance(a, ast.Constant) and isinstance(a.value, str)}
        found[str(path.relative_to(folder))] = names & OURS
    return found


@pytest.mark.parametrize("package", sorted(PACKAGES))
def test_each_package_imports_only_the_layers_below_it(package: str) -> None:
    wrong = {f: sorted(names - ALLOWED[package] - {package}) for f, names in imported_packages(PACKAGES[package]).items()}
    assert not {f: n for f, n in wrong.items() if n}, wrong


def test_the_walk_sees_imports_inside_functions(tmp_path: Path) -> None:
    (tmp_path / "m.py").write_text(
        "import json\n"
        "def f():\n    from synergy_api.main import create_app\n    import synergy_worker.app\n"
        "def g():\n    importlib.import_module('synergy_store.jobs')\n"
    )
    assert imported_packages(tmp_path) == {"m.py": {"synergy_api", "synergy_worker", "synergy_store"}}


def test_importing_all_of_the_core_loads_no_layer_above_it() -> None:
    modules = sorted(m.name for m in pkgutil.walk_packages([str(PACKAGES["synergy_core"])], prefix="synergy_core."))
    probe = (
        "import importlib, json, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))"
    )
    loaded = set(json.loads(subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd="/").stdout))
    assert len(modules) > 20
    assert loaded & OURS <= {"synergy_core", "synergy_assets"}, loaded & OURS


SQL_BUILDERS = {"select", "update", "insert", "delete", "text", "exists", "literal", "bindparam", "union_all", "func", "and_", "or_"}


@pytest.mark.parametrize("package", ["synergy_api", "synergy_worker", "synergy_cli"])
def test_all_sql_lives_in_the_store(package: str) -> None:
    """The services call the store's repository functions; none builds a statement."""
    found: dict[str, list[str]] = {}
    for path in sorted(PACKAGES[package].rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            names: list[str] = []
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "sqlalchemy":
                names = [a.name for a in node.names if a.name in SQL_BUILDERS]
            elif isinstance(node, ast.Attribute) and node.attr == "query" and isinstance(node.ctx, ast.Load):
                names = ["Session.query"]
            if names:
                found.setdefault(str(path.relative_to(ROOT)), []).extend(names)
    assert not found, found

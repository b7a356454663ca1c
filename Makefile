# Two commands on a fresh machine: `make demo` and `make test` (what .ci/run calls).
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
STAMP := $(VENV)/.installed

.PHONY: venv demo test test-core test-service bench docs docs-gen clean

# torch first and pinned: left to the resolver it would pull a multi-GB CUDA build. Then
# everything else exactly as requirements.lock pins it, each file checked against its
# sha256 (scripts/lock.sh regenerates the lock), and the project itself. The Python client
# is its own distribution (clients/python), installed beside the service; its few
# dependencies are the service's too, so the lock holds them.
$(STAMP): pyproject.toml clients/python/pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet torch==2.13.0
	$(PIP) install --quiet --require-hashes --no-deps -r requirements.lock
	$(PIP) install --quiet --no-deps -e .
	$(PIP) install --quiet --no-deps -e clients/python
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) scripts/demo.py

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --quiet
	$(PY) -m pytest -q

test-core: $(STAMP)
	$(PY) -m pytest -q tests --ignore=tests/service --ignore=tests/integration

# The docs site (mkdocs.yml): served with live reload; docs/reference/ is written from the
# code by scripts/gen_docs.py (tests/test_docs.py fails when it is out of date).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs serve

docs-gen: $(STAMP)
	$(PY) scripts/gen_docs.py

bench: $(STAMP)
	$(PY) bench/run_bench.py

clean:
	rm -rf $(VENV) .pytest_cache

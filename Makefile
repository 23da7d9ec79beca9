# sensemap-bench: every target that needs the virtual environment creates it first.
PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
HOST   ?= 127.0.0.1
PORT   ?= 5000
STORE  ?= sqlite:///$(CURDIR)/mlflow.db
UI_OPTS ?=
SERVER_DIR ?= $(CURDIR)/.mlflow-server
PG_PORT ?= 5433
SERVER_OPTS ?=
export MLFLOW_DISABLE_TELEMETRY := true
# Bytecode caches on, whatever the shell says: with PYTHONDONTWRITEBYTECODE set (some images do), every
# pytest worker re-rewrites all test modules' asserts and every app process recompiles the package (measured:
# collection 38 s -> 28 s on a 2-core machine)
export PYTHONDONTWRITEBYTECODE :=

.PHONY: install deps lint test test-fast demo report readme-figures ui server bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

## System packages the tests and `make ui`/`make server` need (chromium, chromium-driver, postgresql):
## installed with apt-get when root on Debian, else the exact command is printed and make stops.
deps:
	@$(PYTHON) sensemap_bench/sysdeps.py install

## Tests run in parallel over the cores (pytest-xdist); the slowest are listed at the end.
PYTEST_OPTS ?= -n auto --dist load --durations=15

## The whole test suite, slow and real-data tests included (what CI runs: .ci/run).
test: deps $(STAMP)
	$(PY) -m pytest -q $(PYTEST_OPTS)

## ruff over the tree: the lint rules plus docstrings on the public API (pyproject's [tool.ruff.lint]).
lint: $(STAMP)
	$(VENV)/bin/ruff check .

## Fast unit tests only.
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow" $(PYTEST_OPTS)

## The whole study at demo scale on the embedded store: dataset, training, exploration, report.
demo: $(STAMP)
	$(PY) -m sensemap_bench.demo

report: $(STAMP)
	$(PY) -m sensemap_bench task=report

## The README's pictures (docs/demo_*.png) from the demo's report (after make demo).
readme-figures: $(STAMP)
	$(PY) -m sensemap_bench.report.readme_figures

## The MLflow UI over the project's store, on loopback.
ui: $(STAMP)
	$(VENV)/bin/mlflow ui --backend-store-uri $(STORE) --default-artifact-root $(CURDIR)/mlartifacts --host $(HOST) --port $(PORT) $(UI_OPTS)

## A shared tracking server: mlflow server over a private PostgreSQL cluster (loopback, password in
## $(SERVER_DIR)/pgpass), artifacts proxied to $(SERVER_DIR)/artifacts. Ctrl-C stops both.
## Jobs use it with: python -m sensemap_bench tracking=server (SENSEMAP_TRACKING_SERVER=http://host:port).
server: $(STAMP)
	@$(PYTHON) sensemap_bench/sysdeps.py install postgresql
	$(PY) -m sensemap_bench.tracking.server --root $(SERVER_DIR) --host $(HOST) --port $(PORT) --pg-port $(PG_PORT) $(SERVER_OPTS)

bench: $(STAMP)
	@set -e; for b in benchmarks/*.py; do echo "== $$b"; $(PY) $$b; done

clean:
	rm -rf outputs multirun lightning_logs .pytest_cache reports/bench
	find . -name __pycache__ -type d -prune -not -path './$(VENV)/*' -exec rm -rf {} +

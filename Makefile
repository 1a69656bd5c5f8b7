# Vantage: `make demo` runs the main job on a small default, `make test` runs lint and the tests.
# Each target installs what it needs first (system packages, .venv, torch, the package); a second run skips it.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
# torch + torchvision go first, in their own pip call: these builds come from the local wheel cache,
# and letting the resolver pick torch for the other packages would download gigabytes.
TORCH  := torch==2.14.1 torchvision==0.29.1
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: setup test test-e2e test-fast test-all lint docs demo bench clean-venv

setup: $(VENV)/.vantage-installed

$(VENV)/.system-packages: scripts/install_system_packages.sh
	@bash scripts/install_system_packages.sh "$(PYTHON)"
	@$(PYTHON) -m venv $(VENV)
	@touch $@

$(VENV)/.torch-installed: $(VENV)/.system-packages
	$(BIN)/pip install --disable-pip-version-check -q $(TORCH)
	@touch $@

$(VENV)/.vantage-installed: $(VENV)/.torch-installed pyproject.toml
	$(BIN)/pip install --disable-pip-version-check -q -e '.[dev]'
	@touch $@

lint: setup
	$(BIN)/ruff check src tests benchmarks experiments docs/hooks
	$(BIN)/ruff format --check src tests benchmarks experiments docs/hooks

# the documentation site (mkdocs.yml, docs/): every link and page checked, warnings are errors
docs: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

# two pytest workers, each test file on one of them (module fixtures are made once); `test-all` adds the
# tests marked long (the policies' memorization checks, minutes each)
test: lint docs
	$(BIN)/python -m pytest -n 2 --dist loadfile --durations=15 -m "not e2e"

# the end-to-end checks of 10 s or more each (marked e2e); CI runs them after `make test`
test-e2e: setup
	$(BIN)/python -m pytest -n 2 --dist loadfile --durations=15 -m e2e

# the fast lane: what runs without the simulator (no test using the shared simulator fixtures, none marked
# slow); about 2 minutes on 2 cores
test-fast: lint docs
	$(BIN)/python -m pytest -n 2 --dist loadfile -m "not sim and not slow"

test-all: lint docs
	$(BIN)/python -m pytest -n 2 --dist loadfile --long

DEMO := out/quickstart
demo: setup
	$(BIN)/vantage run configs/quickstart.yaml --out $(DEMO) --resume
	@echo "demo: open $(DEMO)/report/report.html (results in $(DEMO)/results.json)"

bench: setup
	$(BIN)/python benchmarks/render.py
	$(BIN)/python benchmarks/data.py

clean-venv:
	rm -rf $(VENV)

# Two entry points for a fresh clone: `make leaderboard` (the main job: the quick leaderboard) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup leaderboard leaderboard-full demo test lint clean

setup: $(VENV)/.installed

# torch==2.13.0 first: it is the CPU build this machine has on disk; any other torch request would
# download a multi-GB CUDA build when stable-baselines3 pulls torch in. Then `gmmcd compile` puts the numba
# kernels into numba's cache, as installing a package builds its C extensions: the first run would pay it otherwise.
$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e ".[dev,rl,minari,ray]"
	$(BIN)/gmmcd compile
	touch $@

leaderboard: setup
	$(BIN)/gmmcd leaderboard --quick --out out/leaderboard-quick

leaderboard-full: setup
	$(BIN)/gmmcd leaderboard --out out/leaderboard

demo: setup
	$(BIN)/gmmcd demo

# The layers contract first (import-linter, pyproject.toml), then every test on every core (pytest-xdist; the
# tests of a costly shared fixture grouped on one worker, see tests/detectors/conftest.py).
test: setup
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q -n auto --dist loadgroup

lint: setup
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache out

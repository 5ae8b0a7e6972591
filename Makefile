# Quick start:  make demo   (the main job)   |   make test   (lint, type check, the test suite)
# Both create or refresh .venv by themselves; nothing is reinstalled when
# pyproject.toml and constraints.txt have not changed.

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.patrolnav-installed
export MUJOCO_GL ?= egl

.PHONY: demo test venv lint format bench videos readme-images clean constraints clone-check

$(STAMP): pyproject.toml constraints.txt
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "patrolnav needs Python >= 3.11 (set PYTHON=...)")'
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev]'
	@touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/patrolnav demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m mypy
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m mypy

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

bench: $(STAMP)
	$(BIN)/python -m bench

videos: $(STAMP)
	for k in 1 2 3 4; do $(BIN)/patrolnav render paper-fig$$k -o videos/paper-fig$$k.mp4 -q || exit 1; done

# The pictures at the top of README.md: the four paper scenarios side by side and a still of the demo video.
readme-images: $(STAMP)
	$(BIN)/python -m patrolnav_mj.figures.readme docs/img

# Clone HEAD into a temporary folder and run both quick-start commands there from nothing.
clone-check:
	tools/fresh_clone_check.sh

constraints: $(STAMP)
	$(BIN)/python -m pip freeze --exclude-editable | sed '1i # Tested versions: every install (make, CI) uses these as constraints so runs are reproducible.\n# Refresh with: make constraints' > constraints.txt

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache .ruff_cache

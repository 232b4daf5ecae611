# Two entry points for a fresh clone (see README): `make run` and `make test`.
# Each creates the virtual environment in .venv on first use and reinstalls when pyproject.toml changes.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
OUT ?= out
# pytest-xdist workers of `make test`: one per core (auto); `make test TEST_WORKERS=0` runs the suite in one process.
# --dist loadfile keeps each test file on one worker, so that its module fixtures are built once.
TEST_WORKERS ?= auto

.PHONY: run test setup clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/tribodyn run --out $(OUT)

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile

clean:
	rm -rf $(VENV) $(OUT) *.egg-info

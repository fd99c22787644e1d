# seater-bench: `make reproduce-tables` runs the main job, `make test` runs the tests.
# Both create .venv and install the package (with its extras) on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv test lint clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/pytest -q

lint: $(STAMP)
	$(BIN)/ruff check seater_bench tests
	$(BIN)/ruff format --check seater_bench tests

clean:
	rm -rf $(VENV) .pytest_cache

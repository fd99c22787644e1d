# seater-bench: `make reproduce-tables` runs the main job, `make test` runs the tests.
# Both create .venv and install the package (with its extras) on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SB := $(BIN)/seater-bench
WORKERS ?= 2
EXTRAS := dev,peers

.PHONY: venv test lint reproduce-tables bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[$(EXTRAS)]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/pytest -q

lint: $(STAMP)
	$(BIN)/ruff check seater_bench tests benchmarks
	$(BIN)/ruff format --check seater_bench tests benchmarks

# The paper's Tables 1-2 (and the Fig. 1 runs), from fresh or cached sweeps, with plots.
reproduce-tables: $(STAMP)
	$(SB) sweep configs/table1.yaml --workers $(WORKERS)
	$(SB) sweep configs/obstacles.yaml --workers $(WORKERS)
	$(SB) sweep configs/obstacles-escape.yaml --workers $(WORKERS)
	$(SB) sweep configs/obstacles-fig1.yaml --workers $(WORKERS)
	$(SB) table results/table1 --format md --output results/table1.md
	$(SB) table results/table1 --format csv --output results/table1.csv
	$(SB) table results/obstacles --format md --output results/table2.md
	$(SB) table results/obstacles --format csv --output results/table2.csv
	$(SB) table results/obstacles-escape --format md --output results/table2-escape.md
	$(SB) table results/obstacles-escape --format csv --output results/table2-escape.csv
	$(SB) plot results/table1
	$(SB) plot results/obstacles
	$(SB) plot results/obstacles-escape
	$(SB) plot results/obstacles-fig1

# Solver variants side by side on replayed states, the do-mpc peer, sweep throughput and its
# profile -> results/bench.md (takes several minutes; not part of `make test`).
bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py --output results/bench.md

clean:
	rm -rf $(VENV) .pytest_cache

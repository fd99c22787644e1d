# seater-bench: `make reproduce-tables` runs the main job, `make test` runs the tests.
# Both create .venv and install the package (with its extras) on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SB := $(BIN)/seater-bench
WORKERS ?= 2
EXTRAS := dev,physics,dask,peers

.PHONY: venv test lint typecheck docs reproduce-tables regress regress-baseline bench clean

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

# Static types (mypy, configured in pyproject.toml): every function of seater_bench is annotated.
typecheck: $(STAMP)
	$(BIN)/mypy seater_bench

# docs/scenario-reference.md from the schema (a test fails when it is stale).
docs: $(STAMP)
	$(BIN)/python -c "from seater_bench.schema_reference import scenario_reference as r; print(r(), end='')" > docs/scenario-reference.md

# The paper's Tables 1-4 (and the Fig. 1 and Fig. 3 runs), from fresh or cached sweeps, with plots.
# Tables 3-4 on two plants: kinematic (results/table3.md) and MuJoCo (results/table3-mujoco.md).
WAYPOINT_SWEEPS := waypoints waypoints-obstacle waypoints-mujoco waypoints-obstacle-mujoco

reproduce-tables: $(STAMP)
	$(SB) sweep configs/table1.yaml --workers $(WORKERS)
	$(SB) sweep configs/obstacles.yaml --workers $(WORKERS)
	$(SB) sweep configs/obstacles-escape.yaml --workers $(WORKERS)
	$(SB) sweep configs/obstacles-fig1.yaml --workers $(WORKERS)
	for name in $(WAYPOINT_SWEEPS); do $(SB) sweep configs/$$name.yaml --workers $(WORKERS) || exit 1; done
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
	$(SB) table results/waypoints --format md --output results/table3.md
	$(SB) table results/waypoints --format csv --output results/table3.csv
	$(SB) table results/waypoints-obstacle --format md --output results/table4.md
	$(SB) table results/waypoints-obstacle --format csv --output results/table4.csv
	$(SB) table results/waypoints-mujoco --format md --output results/table3-mujoco.md
	$(SB) table results/waypoints-mujoco --format csv --output results/table3-mujoco.csv
	$(SB) table results/waypoints-obstacle-mujoco --format md --output results/table4-mujoco.md
	$(SB) table results/waypoints-obstacle-mujoco --format csv --output results/table4-mujoco.csv
	for name in $(WAYPOINT_SWEEPS); do $(SB) plot results/$$name || exit 1; done
	$(BIN)/python benchmarks/step_response.py --output results/step-response.md
	$(SB) report results/table1 results/obstacles results/obstacles-escape results/obstacles-fig1 $(addprefix results/,$(WAYPOINT_SWEEPS)) --compare results/obstacles:results/obstacles-escape --output results/index.html

# The metrics regression gate: a fresh CI sweep (never reused from cache: the code may have
# changed) checked against the committed baseline. Update it with `make regress-baseline`.
regress: $(STAMP)
	$(SB) sweep configs/ci.yaml --out results/ci --force --workers $(WORKERS)
	$(SB) check results/ci --baseline results/baseline/ci.csv --report results/ci/regression.md

regress-baseline: $(STAMP)
	$(SB) sweep configs/ci.yaml --out results/ci --force --workers $(WORKERS)
	$(SB) check results/ci --baseline results/baseline/ci.csv --update-baseline

# Solver variants side by side on replayed states, the do-mpc peer, sweep throughput and its
# profile -> results/bench.md (takes several minutes; not part of `make test`).
bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py --output results/bench.md

clean:
	rm -rf $(VENV) .pytest_cache

# --- report: the browser the HTML report's test renders in (Debian's chromium + its driver) ---
.PHONY: browser-deps
browser-deps:
	command -v chromium >/dev/null && command -v chromedriver >/dev/null || \
		{ apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium chromium-driver fonts-dejavu-core; }

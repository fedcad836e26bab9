# hsg: build, run the main job, test, benchmark.
#
#   make run     build, then segment the shipped demos (demos/waypoints) into out/
#   make test    every test: unit, integration, CLI (cli-tests/)
#   make bench   criterion benchmarks, and hsg against sklearn-based TSC on the same files
#
# The cargo target directory and the Python environment (benchmarks and fixtures only) are
# cached outside the clone, so a fresh clone on a machine that built before starts warm.

CACHE            ?= $(HOME)/.cache/hsg
export CARGO_TARGET_DIR ?= $(CACHE)/target
HSG              := $(CARGO_TARGET_DIR)/release/hsg
VENV             := $(CACHE)/venv
PYTHON           := $(VENV)/bin/python
OUT              ?= out

.PHONY: all build run test bench fixtures clean

all: build

build:
	cargo build --release --locked

run: build
	$(HSG) extract demos/waypoints/demo_*.csv --features x,y,has_key -o $(OUT)/features
	$(HSG) segment $(OUT)/features/demo_*.csv --factors $(OUT)/features/factors.json -o $(OUT)/subgoals.json
	@echo "subgoals: $(OUT)/subgoals.json (features and factors.json in $(OUT)/features/)"

test:
	cargo test --release --locked

# The Python side of the benchmarks and fixtures: numpy + scikit-learn in a cached venv.
$(PYTHON):
	python3 -m venv $(VENV)
	$(PYTHON) -m pip install --quiet "numpy==2.4.6" "scikit-learn==1.9.1"

bench: build $(PYTHON)
	cargo bench --locked --bench segment
	$(PYTHON) scripts/bench_segment.py --hsg $(HSG) --work $(CACHE)/bench

fixtures: $(PYTHON)
	$(PYTHON) scripts/dpgmm_fixture.py

clean:
	rm -rf $(OUT)

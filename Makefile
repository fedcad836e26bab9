# hsg: build, run the main job, test, benchmark.
#
#   make run     build, then segment the shipped room demos (demos/room) and draw them into out/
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

.PHONY: all build run run-waypoints test bench fixtures clean

all: build

build:
	cargo build --release --locked

run: build
	$(HSG) extract demos/room/demo_*.csv --features x,y,has_key -o $(OUT)/room/features
	$(HSG) segment $(OUT)/room/features/demo_*.csv --factors $(OUT)/room/features/factors.json --copies 10 -o $(OUT)/room/subgoals.json
	$(HSG) render --env room demos/room/demo_*.csv --subgoals $(OUT)/room/subgoals.json -o $(OUT)/room/room.png
	@echo "room: subgoals in $(OUT)/room/subgoals.json, picture in $(OUT)/room/room.png (features, factors.json in $(OUT)/room/features/)"

run-waypoints: build
	$(HSG) extract demos/waypoints/demo_*.csv --features x,y,has_key -o $(OUT)/waypoints/features
	$(HSG) segment $(OUT)/waypoints/features/demo_*.csv --factors $(OUT)/waypoints/features/factors.json -o $(OUT)/waypoints/subgoals.json
	@echo "waypoints: subgoals in $(OUT)/waypoints/subgoals.json"

test:
	cargo test --release --locked

# The Python side of the benchmarks and fixtures: numpy + scikit-learn in a cached venv.
$(PYTHON):
	python3 -m venv $(VENV)
	$(PYTHON) -m pip install --quiet "numpy==2.4.6" "scikit-learn==1.9.1"

bench: build $(PYTHON)
	cargo bench --locked --bench segment --bench room
	$(PYTHON) scripts/bench_segment.py --hsg $(HSG) --work $(CACHE)/bench

fixtures: $(PYTHON)
	$(PYTHON) scripts/dpgmm_fixture.py

clean:
	rm -rf $(OUT)

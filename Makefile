# hsg: build, run the main job, test, benchmark.
#
#   make run     build, then the room pipeline on the shipped demos (demos/room): segment, draw, build the
#                abstract MDP (out/room/), train the hierarchical agent (configs/room-fixed.toml, 2M steps)
#                and evaluate it over 100 episodes (runs/room-fixed/); and the maze's abstract MDP
#                (out/antmaze/, what configs/ant*.toml train on)
#   make test    every test: unit, integration, CLI (cli-tests/), the Python package's (pytest); then
#                `make lint` (rustfmt, clippy, rustdoc)
#   make python  the Python package (python/: PyO3), installed editable into the project's venv
#                (~/.cache/hsg/venv) with numpy, gymnasium, tensorboard and pytest; a wheel for
#                another environment: `maturin build --release -m python/Cargo.toml`
#   make run-antmaze  segment the shipped ant demos (demos/antmaze), draw them, build the abstract MDP (out/antmaze/);
#                then `hsg train --config configs/ant.toml` trains PPO options on it
#   make bench   criterion benchmarks, hsg against sklearn-based TSC on the same files, MuJoCo's Ant,
#                a Python + PyTorch DQN and CleanRL's PPO (the learner alone, and end to end on Ant-v5),
#                the room stepped from Python (single and vectorised) against ale_py's game
#   make reproduce  every table and figure of docs/results.md (scripts/reproduce.sh): the room, the
#                real game (when hsg is built with `ale`; skipped with a message otherwise) and the
#                maze (REPRO_EXPERIMENTS), each config x seeds 0-4 (REPRO_SEEDS) at its budget
#                (REPRO_STEPS overrides), REPRO_JOBS at a time, through hsg sweep and hsg report into
#                docs/results/EXPERIMENT/; resumable (run it again to go on); prints its wall-time
#                estimate first (the room about an hour on the 2-core machine, the maze about 12).
#   make rom     fetch Montezuma's Revenge's ROM from the ale-py wheel into ~/.cache/hsg/roms/
#   make test-ale  build with feature `ale` (the real game) and compare it with the built-in room
#   make ale-room-amdp  the real game's abstract MDP from its shipped demos (demos/ale-room) into
#                out/ale-room/, what configs/ale-room*.toml train on (feature `ale` and the ROM)
#
#   make build-torch / test-torch  the libtorch backend of the option learners (feature `torch`,
#                `backend = "torch"` in a config: CUDA): fetches a CPU libtorch from PyPI's torch
#                wheel into ~/.cache/hsg/ (scripts/get-libtorch.sh). The default build needs none.
#
# The cargo target directory and the Python environment (benchmarks and fixtures only) are
# cached outside the clone, so a fresh clone on a machine that built before starts warm.
# `make run` and `make test` share one release build (`--release` for both, and resolver 1 in
# Cargo.toml so that the tests' dev-dependencies do not change the features of hsg's own).

CACHE            ?= $(HOME)/.cache/hsg
export CARGO_TARGET_DIR ?= $(CACHE)/target
LIBTORCH_DIR     := $(CACHE)/libtorch-2.11.0
export LIBTORCH  := $(LIBTORCH_DIR)
HSG              := $(CARGO_TARGET_DIR)/release/hsg
VENV             := $(CACHE)/venv
PYTHON           := $(VENV)/bin/python
OUT              ?= out

.PHONY: all build build-torch run room-amdp chain-amdp run-waypoints run-antmaze test test-python python lint test-torch bench fixtures rom build-ale ale-room-amdp test-ale reproduce clean

all: build

build:
	cargo build --release --locked

build-torch: $(LIBTORCH_DIR)/.complete
	cargo build --release --locked --features torch

run: room-amdp run-antmaze chain-amdp python
	$(HSG) train --config configs/room-fixed.toml --force
	$(HSG) eval runs/room-fixed --episodes 100
	$(HSG) eval runs/room-fixed --episodes 100 --best-eval
	@echo "room: subgoals in $(OUT)/room/subgoals.json, picture in $(OUT)/room/room.png, abstract MDP in $(OUT)/room/amdp.json, run in runs/room-fixed/"

# segment, render and build on the shipped room demos: the amdp.json configs/room*.toml train on.
room-amdp: build
	$(HSG) extract demos/room/demo_*.csv --features x,y,has_key -o $(OUT)/room/features
	$(HSG) segment $(OUT)/room/features/demo_*.csv --factors $(OUT)/room/features/factors.json -o $(OUT)/room/subgoals.json
	$(HSG) render --env room demos/room/demo_*.csv --subgoals $(OUT)/room/subgoals.json -o $(OUT)/room/room.png
	$(HSG) build $(OUT)/room/subgoals.json --env room -o $(OUT)/room/amdp.json

# h-DQN's chain (configs/chain-hdqn.toml): its subgoals are every state, as their paper gives them.
chain-amdp: build
	$(HSG) build demos/chain/subgoals.json --env chain -o $(OUT)/chain/amdp.json

run-waypoints: build
	$(HSG) extract demos/waypoints/demo_*.csv --features x,y,has_key -o $(OUT)/waypoints/features
	$(HSG) segment $(OUT)/waypoints/features/demo_*.csv --factors $(OUT)/waypoints/features/factors.json -o $(OUT)/waypoints/subgoals.json
	@echo "waypoints: subgoals in $(OUT)/waypoints/subgoals.json"

run-antmaze: build
	$(HSG) extract demos/antmaze/demo_*.csv --features x,y -o $(OUT)/antmaze/features
	$(HSG) segment $(OUT)/antmaze/features/demo_*.csv --factors $(OUT)/antmaze/features/factors.json -o $(OUT)/antmaze/subgoals.json
	$(HSG) render --env antmaze demos/antmaze/demo_*.csv --subgoals $(OUT)/antmaze/subgoals.json -o $(OUT)/antmaze/maze.png
	$(HSG) build $(OUT)/antmaze/subgoals.json --env antmaze -o $(OUT)/antmaze/amdp.json
	@echo "antmaze: subgoals in $(OUT)/antmaze/subgoals.json, picture in $(OUT)/antmaze/maze.png, abstract MDP in $(OUT)/antmaze/amdp.json"

test:
	cargo test --release --locked
	$(MAKE) test-python
	$(MAKE) lint

# The Python package: the extension module built by cargo (the same release build the rest
# shares; `maturin develop` would rebuild every crate with its own flags) and placed in
# python/hsg/, and python/ put on the venv's path (what an editable install does).
python: build $(VENV)/.python
	PYO3_PYTHON=$(PYTHON) cargo build --release --locked -p hsg-python
	cp $(CARGO_TARGET_DIR)/release/lib_hsg.so python/hsg/_hsg$$($(PYTHON) -c 'import sysconfig; print(sysconfig.get_config_var("EXT_SUFFIX"))')
	echo "$(CURDIR)/python" > $$($(PYTHON) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/hsg-dev.pth

test-python: python
	cd python && HSG=$(HSG) $(PYTHON) -m pytest -q tests

# Formatting, and clippy's and rustdoc's warnings as errors (part of `make test`).
lint:
	cargo fmt --all --check
	PYO3_PYTHON=$(PYTHON) cargo clippy --release --locked --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc --release --locked --no-deps --lib

# The same suite with the libtorch backend compiled in: its passes checked against the plain ones.
test-torch: $(LIBTORCH_DIR)/.complete
	cargo test --release --locked --features torch

# Every experiment of docs/results.md through sweep and report (scripts/reproduce.sh says how).
REPRO_EXPERIMENTS ?= room game maze chain
REPRO_SEEDS       ?= 0-4
REPRO_STEPS       ?=
REPRO_JOBS        ?= 2
REPRO_RUNS        ?= runs/reproduce
reproduce: room-amdp run-antmaze chain-amdp
	HSG=$(HSG) EXPERIMENTS="$(REPRO_EXPERIMENTS)" SEEDS=$(REPRO_SEEDS) STEPS=$(REPRO_STEPS) JOBS=$(REPRO_JOBS) \
	  RUNS=$(REPRO_RUNS) REPORT=docs/results RESULTS=docs/results.md scripts/reproduce.sh

# Python tools in a cached venv: numpy + scikit-learn (benchmark, fixtures), gymnasium +
# MuJoCo (the ant benchmark), the Python package's dependencies and tests (numpy, gymnasium,
# tensorboard, pytest; ale-py for its benchmark against the real game), PyTorch (the DQN benchmark), cmake < 4 (the vendored ALE's CMakeLists predate CMake 4).
$(PYTHON):
	python3 -m venv $(VENV)

$(VENV)/.sklearn: $(PYTHON)
	$(PYTHON) -m pip install --quiet "numpy==2.4.6" "scikit-learn==1.9.1"
	touch $@

$(VENV)/.mujoco: $(PYTHON)
	$(PYTHON) -m pip install --quiet "gymnasium[mujoco]==1.2.2"
	touch $@

$(VENV)/.python: $(PYTHON)
	$(PYTHON) -m pip install --quiet "numpy==2.4.6" "gymnasium==1.2.2" "tensorboard==2.20.0" "pytest==8.4.2" "ale-py==0.12.1"
	touch $@

$(VENV)/.cmake: $(PYTHON)
	$(PYTHON) -m pip install --quiet "cmake>=3.20,<4"
	touch $@

$(VENV)/.torch: $(PYTHON)
	$(PYTHON) -m pip install --quiet "torch==2.11.0"
	touch $@

bench: room-amdp python $(VENV)/.sklearn $(VENV)/.mujoco $(VENV)/.torch
	cargo bench --locked --bench segment --bench room --bench antmaze --bench dqn
	$(PYTHON) scripts/bench_segment.py --hsg $(HSG) --work $(CACHE)/bench --shipped demos/waypoints
	$(PYTHON) scripts/bench_ant_mujoco.py
	$(PYTHON) scripts/bench_dqn_torch.py --hsg $(HSG)
	cargo build --release --locked --example ppo_standin
	$(PYTHON) scripts/bench_ppo_torch.py --hsg $(HSG) --standin $(CARGO_TARGET_DIR)/release/examples/ppo_standin
	$(PYTHON) scripts/bench_python_env.py

fixtures: $(VENV)/.sklearn
	$(PYTHON) scripts/dpgmm_fixture.py

# The ROM ships inside the ale-py wheel on PyPI; only that member is kept, and never committed.
ROM := $(CACHE)/roms/montezuma_revenge.bin
rom: $(ROM)
$(ROM):
	mkdir -p $(CACHE)/roms/wheel
	python3 -m pip download --quiet --no-deps "ale-py==0.12.1" -d $(CACHE)/roms/wheel
	cd $(CACHE)/roms && python3 -m zipfile -e wheel/ale_py-*.whl wheel/unzipped
	cp $(CACHE)/roms/wheel/unzipped/ale_py/roms/montezuma_revenge.bin $@
	rm -rf $(CACHE)/roms/wheel
	echo "3347a6dd59049b15a38394aa2dafa585  $@" | md5sum -c

# libtorch for tch (feature `torch`): CPU libraries out of PyPI's torch 2.11.0 wheel.
$(LIBTORCH_DIR)/.complete:
	scripts/get-libtorch.sh $(LIBTORCH_DIR)

build-ale: $(VENV)/.cmake
	PATH="$(VENV)/bin:$$PATH" cargo build --release --locked --features ale

# The real game's pipeline on its shipped demos (demos/ale-room): the amdp.json configs/ale-room*.toml train on.
ale-room-amdp: build-ale $(ROM)
	$(HSG) extract demos/ale-room/demo_*.csv --features x,y,has_key -o $(OUT)/ale-room/features
	$(HSG) segment $(OUT)/ale-room/features/demo_*.csv --factors $(OUT)/ale-room/features/factors.json -o $(OUT)/ale-room/subgoals.json
	$(HSG) render --env ale:montezuma_revenge demos/ale-room/demo_*.csv --subgoals $(OUT)/ale-room/subgoals.json -o $(OUT)/ale-room/room.png
	$(HSG) build $(OUT)/ale-room/subgoals.json --env ale:montezuma_revenge -o $(OUT)/ale-room/amdp.json

test-ale: build-ale $(ROM)
	PATH="$(VENV)/bin:$$PATH" HSG_ROM=$(ROM) cargo test --release --locked --features ale --test ale_fidelity --test ale_train --test ale_demos -- --nocapture

clean:
	rm -rf $(OUT)

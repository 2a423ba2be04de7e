# gimbalctl: `make test` and `make reproduce` do all set-up themselves (a .venv with the Python
# dependencies and a release build of the extension), then run. Both are idempotent: set-up steps
# are skipped when nothing they depend on changed.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
PYTHON_SYSTEM ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMPS := .stamps
RUST_SOURCES := Cargo.toml $(wildcard Cargo.lock) $(shell find crates -name '*.rs' -o -name 'Cargo.toml' -o -name 'README.md')
PY_DEPENDENCIES := "maturin>=1.9,<2" "numpy>=1.24" "matplotlib>=3.7" "scipy>=1.15" "cma>=4" "tomli-w>=1.0" "tomli>=2; python_version < '3.11'" "pytest>=8" "mypy>=1.10" "ruff>=0.5" "dask[distributed]>=2024.1" "control>=0.10" "pandas>=2"

.PHONY: all setup test test-rust test-firmware test-python test-wheel lint reproduce tune vehicle beyond front bench firmware soak mutants coverage clean

all: test

$(BIN)/python:
	$(PYTHON_SYSTEM) -m venv $(VENV)

$(STAMPS)/python-deps: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet $(PY_DEPENDENCIES)
	@mkdir -p $(STAMPS) && touch $@

# Editable install of the package with the extension built in release mode (PIP_QUIET: pip's
# errors only, no chatter). A per-interpreter build left by an older checkout would shadow the
# stable-ABI one, so it goes first.
$(STAMPS)/extension: $(STAMPS)/python-deps $(RUST_SOURCES) pyproject.toml
	rm -f python/gimbalctl/_core.cpython-*.so
	PIP_QUIET=1 VIRTUAL_ENV=$(abspath $(VENV)) $(BIN)/maturin develop --release --quiet
	@touch $@

setup: $(STAMPS)/extension

lint: setup
	cargo fmt --all --check
	cargo fmt --manifest-path benches/firmware/Cargo.toml --check
	cargo clippy --workspace --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc -p gimbalctl-core --no-deps --quiet
	$(BIN)/ruff check python tests benches
	$(BIN)/mypy python/gimbalctl

test-rust:
	cargo test --workspace
	@# The core builds and passes its tests as no_std, and without default features no
	@# dependency enables std.
	cargo test -p gimbalctl-core --no-default-features
	@# The core packages as a crate (publishing is one command away).
	cargo package -p gimbalctl-core --allow-dirty --quiet
	@if cargo tree -p gimbalctl-core --no-default-features -e normal,features --prefix none \
	    | grep -F 'feature "std"'; then echo "a dependency of the core enables std" >&2; exit 1; fi

test-python: setup
	$(BIN)/python -m mypy.stubtest gimbalctl._core
	@# The Dask test fails here instead of skipping when dask is missing.
	GIMBALCTL_REQUIRE_DASK=1 MPLBACKEND=Agg $(BIN)/python -m pytest -q

# The wheel users get: built, installed into fresh venvs of the oldest and newest CPython that
# pyenv has, and run from outside the checkout (.ci/test-wheel).
test-wheel: setup
	rm -rf target/wheel-test
	$(BIN)/maturin build --release --quiet --out target/wheel-test/dist
	bash .ci/test-wheel target/wheel-test

# The core on a firmware target: benches/firmware built for thumbv7em-none-eabihf, linted, and
# run on QEMU's Cortex-M4F, whose exit status says whether every update succeeded within the
# torque limit. Needs the Rust target and qemu-system-arm: skipped with a message without them,
# unless GIMBALCTL_REQUIRE_FIRMWARE is set (.ci/run installs both and sets it).
FIRMWARE_TOOLS := command -v qemu-system-arm >/dev/null && rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf
test-firmware:
	@if $(FIRMWARE_TOOLS); then \
	    cd benches/firmware && cargo clippy --release --quiet --all-features -- -D warnings && \
	    cargo run --release --quiet --all-features; \
	elif [ -n "$${GIMBALCTL_REQUIRE_FIRMWARE:-}" ]; then \
	    echo "test-firmware: needs qemu-system-arm and the Rust target thumbv7em-none-eabihf" >&2; exit 1; \
	else \
	    echo "test-firmware: skipped (install qemu-system-arm and run rustup target add thumbv7em-none-eabihf)"; \
	fi

test: lint test-rust test-firmware test-wheel test-python

reproduce: setup
	MPLBACKEND=Agg $(BIN)/gimbalctl reproduce --out report

# The shipped tuned gains (python/gimbalctl/scenarios/sine_tracking_tuned.toml): every controller
# of sine_tracking.toml tuned by the one procedure, with a larger polish than the command's
# default, restart 0 warm-started from the gains shipped before (target/previous_tuned.toml).
TUNE_OPTIONS := --budget 400 --polish-budget 1000 --restarts 5 --seed 1
TUNED := python/gimbalctl/scenarios/sine_tracking_tuned.toml
tune: setup
	mkdir -p target && cp $(TUNED) target/previous_tuned.toml
	MPLBACKEND=Agg $(BIN)/gimbalctl tune scenarios/sine_tracking.toml $(TUNE_OPTIONS) --out tune \
	    --warm-start target/previous_tuned.toml --scenario-out $(TUNED)
	cp tune/*_convergence.png docs/
	$(MAKE) vehicle

# The held-out vehicle scenario (python/gimbalctl/scenarios/vehicle_base_motion.toml): the tuned
# controllers on the rigid chain, on a swaying base, with the sensors of gimbalctl.vehicle.
vehicle: setup
	$(BIN)/python -c "from gimbalctl import load, vehicle; from gimbalctl.scenario import \
	    bundled_dir; vehicle.write_scenario(load('$(TUNED)'), bundled_dir() / vehicle.SHIPPED_FILE)"

# The laws beyond the paper (gimbalctl.beyond): GFTSMC-ESO, NNFTSMC-ESO, STSMC and LADRC in sine
# tracking, tuned by the one procedure (restart 0 warm-started from the gains shipped before, or
# the search's own start), then their fronts. At the budgets of `make tune` the three with 15-18
# gains did not converge (restarts 7-121 % apart), so these are 2.5 times those.
BEYOND_OPTIONS := --budget 1000 --polish-budget 2500 --restarts 5 --seed 1
BEYOND_TUNED := python/gimbalctl/scenarios/beyond_paper_tuned.toml
beyond: setup
	mkdir -p target
	$(BIN)/python -c "from gimbalctl import beyond, load; from gimbalctl.scenario import \
	    bundled_dir; beyond.write_tuning_scenario(load(bundled_dir() / 'sine_tracking.toml'), \
	    'target/beyond_paper.toml')"
	if [ -f $(BEYOND_TUNED) ]; then cp $(BEYOND_TUNED) target/previous_beyond.toml; \
	else cp target/beyond_paper.toml target/previous_beyond.toml; fi
	MPLBACKEND=Agg $(BIN)/gimbalctl tune target/beyond_paper.toml $(BEYOND_OPTIONS) --out tune-beyond \
	    --warm-start target/previous_beyond.toml --scenario-out $(BEYOND_TUNED)
	MPLBACKEND=Agg $(BIN)/gimbalctl front $(BEYOND_TUNED) --seed 1 --out docs/beyond
	cp docs/beyond/front.csv python/gimbalctl/scenarios/beyond_paper_front.csv

# The fronts of the shipped tuned controllers (docs/front.{csv,md,png}): best error against the
# torque-variation budget, with and without sensor noise; the CSV also beside the tuned scenario,
# where the report reads it.
front: setup
	MPLBACKEND=Agg $(BIN)/gimbalctl front $(TUNED) --seed 1 --out docs
	cp docs/front.csv python/gimbalctl/scenarios/sine_tracking_front.csv

# One simulated hour of NNFTSMC under three adaptive laws: peak memory against a one-minute run,
# and the drift of the network weights (tests/soak.py).
soak: setup
	$(BIN)/python tests/soak.py --duration 3600 --json target/soak.json

bench: setup
	cargo bench -p gimbalctl-benches
	cargo build --release --quiet -p gimbalctl-benches --example profile_run
	$(BIN)/python benches/instructions.py
	MPLBACKEND=Agg $(BIN)/python benches/python_vs_numpy.py
	$(BIN)/python benches/callback_cost.py
	$(BIN)/python benches/hardware_cost.py
	$(MAKE) firmware

# The f32 update of NNFTSMC and of each law beyond the paper, each built alone for a Cortex-M4F and
# counted under QEMU (benches/firmware; the default build, NNFTSMC alone, is left in place). Needs
# the Rust target (`rustup target add thumbv7em-none-eabihf`) and QEMU (Debian's qemu-system-arm).
firmware:
	@$(FIRMWARE_TOOLS) || { echo "make firmware: needs qemu-system-arm (Debian: apt-get install qemu-system-arm) and rustup target add thumbv7em-none-eabihf" >&2; exit 1; }
	python3 benches/firmware/count.py --each-law --json benches/results/firmware.json
	cd benches/firmware && cargo build --release --quiet

# Mutation testing of the core with cargo-mutants (docs/testing.md; `cargo install --locked
# cargo-mutants`). Long, so not part of `make test`: one build and test at a time, at low priority,
# one or more files per run, optionally one shard of them (k/n, k from 0) and only some test
# targets (cargo test arguments; all of the core's tests by default), e.g.
#   make mutants MUTANTS_FILES=crates/gimbalctl-core/src/plant/mod.rs MUTANTS_SHARD=0/2 \
#       MUTANTS_TESTS="--lib --test friction --test stick_slip"
# Results go to target/mutants/<first file's path under src/, `/` as `-`>/mutants.out. After
# writing tests, MUTANTS_ITERATE (any non-empty value) runs again only what that directory's last
# run did not catch (cargo-mutants' --iterate: the caught and unviable mutants are skipped, the
# results accumulate); MUTANTS_RE keeps only the mutants whose names match a regex, e.g.
# MUTANTS_RE='derivative_bound|validate' (single-quoted here, so no `'` in it; `$` as `$$`).
MUTANTS_FILES ?= $(wildcard crates/gimbalctl-core/src/*.rs crates/gimbalctl-core/src/*/*.rs)
MUTANTS_SHARD ?= 0/1
MUTANTS_TESTS ?=
MUTANTS_ITERATE ?=
MUTANTS_RE ?=
MUTANTS_OUT ?= target/mutants/$(subst /,-,$(patsubst crates/gimbalctl-core/src/%.rs,%,$(firstword $(MUTANTS_FILES))))
mutants:
	mkdir -p $(MUTANTS_OUT)
	nice -n 15 cargo mutants -p gimbalctl-core --profile mutants --jobs 1 --timeout 300 \
	    --gitignore true $(foreach f,$(MUTANTS_FILES),--file $(f)) --shard $(MUTANTS_SHARD) \
	    $(if $(MUTANTS_ITERATE),--iterate) $(if $(MUTANTS_RE),--re '$(MUTANTS_RE)') \
	    $(foreach a,$(MUTANTS_TESTS),--cargo-test-arg=$(a)) \
	    --output $(MUTANTS_OUT)

# Coverage (docs/testing.md), not part of `make test`. The core: line coverage from its own tests
# only (cargo-tarpaulin, `cargo install --locked cargo-tarpaulin`; metrics.rs is exercised from
# Python, so it counts as uncovered here). The Python package: lines and branches under pytest,
# the CLI's subprocesses included (coverage.py, installed into the venv by this target;
# .coveragerc). Reports in target/coverage/{core,python}.
COVERAGE_OUT := target/coverage
$(STAMPS)/coverage-py: $(STAMPS)/python-deps
	$(BIN)/python -m pip install --quiet "coverage>=7.10"
	@touch $@

coverage: setup $(STAMPS)/coverage-py
	mkdir -p $(COVERAGE_OUT)/core $(COVERAGE_OUT)/python
	nice -n 10 cargo tarpaulin -p gimbalctl-core --engine llvm --target-dir target/tarpaulin \
	    --skip-clean --timeout 900 --include-files 'crates/gimbalctl-core/src/*' \
	    --include-files 'crates/gimbalctl-core/src/*/*' --out Html --out Json \
	    --output-dir $(COVERAGE_OUT)/core
	rm -f $(COVERAGE_OUT)/python/.coverage*
	COVERAGE_FILE=$(abspath $(COVERAGE_OUT)/python/.coverage) GIMBALCTL_REQUIRE_DASK=1 \
	    MPLBACKEND=Agg nice -n 10 $(BIN)/python -m coverage run -m pytest -q
	COVERAGE_FILE=$(abspath $(COVERAGE_OUT)/python/.coverage) $(BIN)/python -m coverage combine -q
	COVERAGE_FILE=$(abspath $(COVERAGE_OUT)/python/.coverage) $(BIN)/python -m coverage report
	COVERAGE_FILE=$(abspath $(COVERAGE_OUT)/python/.coverage) $(BIN)/python -m coverage html \
	    -q -d $(COVERAGE_OUT)/python

clean:
	rm -rf $(STAMPS) report tune tune-beyond target $(VENV)

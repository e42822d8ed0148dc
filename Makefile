# Laptop / CI entry points. Everything installs itself: `make demo`, `make test`.
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c
.DEFAULT_GOAL := build

VENV      := .venv
WS        := ros2_ws
PY        := $(VENV)/bin/python
VENV_OK   := $(VENV)/.installed
BUILT     := $(WS)/install/.built
# Every folder at the root with a package.xml is a ROS 2 package of the stack.
PACKAGES  := $(patsubst %/package.xml,%,$(wildcard */package.xml))
# Anything whose change needs colcon to run again (python sources are symlinked).
BUILD_INPUTS := $(shell find $(PACKAGES) -type f \( -name package.xml -o -name setup.py \
                  -o -name setup.cfg -o -name CMakeLists.txt -o -name '*.msg' -o -name '*.srv' \
                  -o -name '*.action' -o -path '*/config/*' \) 2>/dev/null) requirements.lock
ENV       := . $(WS)/setup.sh &&
PYTEST_ARGS ?=

.PHONY: build demo test colcon-test bench bench-compare lint format clean system-deps

system-deps:
	@bash tools/system_deps.sh

$(VENV_OK): requirements.lock tools/pick_python.sh tools/fix_wheel_cmake.py
	@bash tools/system_deps.sh
	@py=$$(sh tools/pick_python.sh) || exit 1; \
	  echo "build: creating $(VENV) with $$py ($$($$py --version 2>&1))"; \
	  rm -rf $(VENV) && $$py -m venv $(VENV)
	@echo "build: pip install -r requirements.lock"
	@$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.lock 2>&1 \
	  | { grep -v '^WARNING: Location .* is ignored' || true; }
	$(PY) tools/fix_wheel_cmake.py $(VENV)
	@touch $@

$(BUILT): $(VENV_OK) $(BUILD_INPUTS)
	@echo "build: colcon build into $(WS)/"
	@bash tools/colcon_build.sh
	@touch $@

build: $(BUILT)

demo: build
	@$(ENV) bash tools/demo.sh

# The integration tests in tests/ and every package's unit tests in <pkg>/test/
# (what `colcon test` runs on the robot PC), in one pytest session.
TEST_DIRS := tests $(wildcard $(addsuffix /test,$(PACKAGES)))

test: build
	@$(ENV) python -m pytest $(TEST_DIRS) $(PYTEST_ARGS)

# One package's unit tests the way the robot PC runs them: `make colcon-test PKG=snake_gait`.
colcon-test: build
	@bash tools/colcon_test.sh $(PKG)

bench: build
	@$(ENV) python benchmarks/run_all.py

# Same-run comparison against another revision: `make bench-compare BASE=8231605 BENCH=driver`
# (builds BASE in its own worktree, alternates base/head runs; benchmarks/compare.py).
ROUNDS ?= 2
bench-compare: build
	@test -n "$(BASE)" || { echo "usage: make bench-compare BASE=<rev> [BENCH='driver gait'] [ROUNDS=2]" >&2; exit 2; }
	@$(ENV) python benchmarks/compare.py $(BASE) $(BENCH) --rounds $(ROUNDS)

lint: build
	@$(VENV)/bin/ruff check . && $(VENV)/bin/ruff format --check .

format: build
	@$(VENV)/bin/ruff format . && $(VENV)/bin/ruff check --fix .

clean:
	rm -rf $(VENV) $(WS)/build $(WS)/install $(WS)/log .pytest_cache .ruff_cache

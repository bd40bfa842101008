# armweight — the commands a newcomer needs. Each sets up .venv on first use.
#   make demo       the main job: both papers' experiments on virtual participants, one report
#   make test       the whole test suite except the slow statistical checks
#   make test-slow  the slow statistical checks (hundreds of seeds)
#   make bench      benchmarks, as ratios to a baseline measured in the same run
#   make lint       ruff check and format check

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# uv from PATH, else the one pip installs into the interpreter (`python3 -m uv`).
UV     := $(shell command -v uv 2>/dev/null || echo "$(PYTHON) -m uv")
STAMP  := $(VENV)/.synced
DEMO   := out/demo
# The native core: a change to it rebuilds the extension on the next command.
NATIVE := CMakeLists.txt $(shell find cpp examples -type f 2>/dev/null)

.PHONY: demo test test-slow bench lint format clean

$(STAMP): pyproject.toml uv.lock $(NATIVE)
	@command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || \
		command -v clang++ >/dev/null 2>&1 || { echo "armweight builds a native core and needs a \
	C++17 compiler: install g++ or clang++ (Debian/Ubuntu: apt install g++), then run make again"; \
		exit 1; }
	@command -v uv >/dev/null 2>&1 || $(PYTHON) -m uv --version >/dev/null 2>&1 || \
		$(PYTHON) -m pip install --quiet uv
	$(UV) sync --frozen --python $(PYTHON) --compile-bytecode --reinstall-package armweight
	@touch $@

demo: $(STAMP)
	$(BIN)/armweight study --quick --out $(DEMO)

test: $(STAMP)
	$(BIN)/pytest -m "not slow" -q

test-slow: $(STAMP)
	$(BIN)/pytest -m slow -q

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

clean:
	rm -rf $(VENV) out build .pytest_cache .ruff_cache

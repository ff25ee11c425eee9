# sim2real-transfer: one command to install and run the main job, one to install and test.
# Both install from requirements.lock, the exact versions the test suite passed with.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
LOCK := requirements.lock
# the lock resolves as the registry stood on this day, so `make lock` gives the same file
# until the date is moved: `make lock LOCK_DATE=$$(date +%F)`
LOCK_DATE ?= 2026-12-16
# where torch's CPU wheel lies (pip also reads PIP_FIND_LINKS / PIP_EXTRA_INDEX_URL,
# e.g. https://download.pytorch.org/whl/cpu on a machine without the local wheel)
TORCH_WHEELS ?= /opt/wheels
UV_COMPILE = $(BIN)/uv pip compile pyproject.toml lock.in --extra dev --extra robots --extra export --extra slurm --extra ray --extra optuna --extra bench \
	--python-version 3.11 --python-platform x86_64-manylinux_2_28 --exclude-newer $(LOCK_DATE) \
	--find-links $(TORCH_WHEELS) --custom-compile-command "make lock" --no-progress --quiet

.PHONY: demo test test-slow test-all check lock lock-check install clean

$(STAMP): $(LOCK) pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q $$(grep -E '^pip==' $(LOCK))
	$(BIN)/python -m pip install -q --no-deps -r $(LOCK)
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	$(BIN)/python -m pip check
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/s2r demo

# the tests run in parallel, one worker per core (pytest-xdist; a module's tests share a worker
# and its fixtures); `make test` leaves out the end-to-end runs marked slow, CI runs both
PYTEST = $(BIN)/python -m pytest -q -n $(or $(TEST_WORKERS),auto) --dist loadscope
test: $(STAMP)
	$(PYTEST) -m "not slow" tests

test-slow: $(STAMP)
	$(PYTEST) -m slow tests

test-all: $(STAMP)
	$(PYTEST) tests

# lint, types, and the contracts: imports run down the layers, every imported package is declared
check: $(STAMP)
	$(BIN)/ruff check robots transfer policies sysid tests benchmarks
	$(BIN)/mypy
	$(BIN)/python -m pytest -q tests/test_layering.py tests/test_dependencies.py

# regenerate requirements.lock (then `make test` and commit both)
lock: $(STAMP)
	$(UV_COMPILE) -o $(LOCK)

# the lock is what `make lock` makes from pyproject.toml and lock.in
lock-check: $(STAMP)
	$(UV_COMPILE) -o $(VENV)/lock.check
	diff -u $(LOCK) $(VENV)/lock.check && echo "requirements.lock is up to date"

clean:
	rm -rf outputs multirun .pytest_cache .mypy_cache .ruff_cache

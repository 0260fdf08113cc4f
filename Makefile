# Two commands do all set-up: `make all` and `make test`. The virtual environment is built from
# requirements.lock (fully pinned) the first time it is needed, and again when the lock changes.
SHELL   := /bin/bash
PYTHON  ?= python3.11
VENV    ?= .venv
DATASET ?= datasets/lasa_sine
OUT     ?= outputs
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.lfd-installed

.PHONY: all run test bench status view lock clean lasa-all pictures lock-datasets verify fuzz

all: run

$(STAMP): requirements.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
	@touch $@

run: $(STAMP)
	$(BIN)/lfd run $(DATASET) --out $(OUT)

status: $(STAMP)
	$(BIN)/lfd status $(DATASET) --out $(OUT)

view: $(STAMP)
	$(BIN)/lfd view $(DATASET) --out $(OUT)

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

# The fuzzers at 10,000 examples each (make test runs 25): every reader's files mutated byte-wise, dataset.toml
# with one hostile key.
fuzz: $(STAMP)
	FUZZ_EXAMPLES=10000 $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_fuzz_readers.py tests/test_fuzz_config.py

bench: $(STAMP)
	$(BIN)/python -m bench --out $(OUT)/bench

# All 30 LASA handwriting shapes, one dataset folder each, in one process.
lasa-all: $(STAMP)
	$(BIN)/lfd run datasets/lasa/*/ --out $(OUT)

# Every shipped dataset's lfd.lock (after a change that moves any stage's key or outputs), and their check:
# each recomputed from nothing and compared bit for bit (what .ci/run does after the tests).
SHIPPED := $(wildcard datasets/*/dataset.toml) $(wildcard datasets/lasa/*/dataset.toml)
lock-datasets: $(STAMP)
	@for d in $(dir $(SHIPPED)); do $(BIN)/lfd lock $$d --out $(OUT) 2>&1 | tail -1; \
	  test $${PIPESTATUS[0]} -eq 0 || exit 1; done

verify: $(STAMP)
	@for d in $(dir $(SHIPPED)); do $(BIN)/lfd verify $$d --out $(OUT) 2>&1 | tail -3; \
	  test $${PIPESTATUS[0]} -eq 0 || exit 1; done

# The README's pictures, rendered by `lfd preview` (headless: needs xvfb-run and mesa-vulkan-drivers here).
pictures: $(STAMP)
	$(BIN)/python docs/pictures.py $(OUT)

# Regenerate the lock file (needs uv: `pip install uv`).
lock:
	uv pip compile pyproject.toml --extra test --extra bench --python-version 3.11 --no-header -o requirements.lock

clean:
	rm -rf $(OUT)

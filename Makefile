# Bolas — one-command set-up, tests, SITL, benchmarks, lint.
# `make test` and `make sitl` set up first: a fresh machine needs only Python >= 3.11 and make.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-setup
BENCH_STAMP := $(VENV)/.installed-bench
OUT    ?= out/sitl
PYTEST_ARGS ?=

.PHONY: setup setup-bench test-deps test sitl bench lint hil arm-check clean

setup: $(STAMP)

# Re-installs only when pyproject.toml changes (or the venv is missing).
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[sim,ground,dev,yamcs]'
	touch $@

# Java (Yamcs) and headless Chromium + its driver (the Yamcs web UI test) for `make test`;
# `make sitl` needs none of them.
test-deps:
	command -v java >/dev/null && command -v chromium >/dev/null && command -v chromedriver >/dev/null || \
	  (apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
	    openjdk-17-jre-headless chromium chromium-driver)

setup-bench: $(BENCH_STAMP)

$(BENCH_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[sim,ground,dev,yamcs,bench]'
	touch $@

# two workers on the two cores; then the HIL tests alone: they run the bench and the flight
# software on the wall clock, and a clean link must stay clean (no timeout) as on a bench
test: setup test-deps
	$(BIN)/python -m pytest -q -n 2 --dist worksteal --ignore=tests/hil $(PYTEST_ARGS)
	$(BIN)/python -m pytest -q tests/hil $(PYTEST_ARGS)

# writes $(OUT)/report.html (open it in a browser), summary.json, PNGs, bolas.log
sitl: setup
	$(BIN)/bolas sitl --out $(OUT)

bench: setup-bench
	$(BIN)/bolas bench all --json --out benchmarks/results

# Hardware-in-the-loop: bench server and flight software as two processes over ptys and
# cross-process CAN (udp_multicast on loopback inside a network namespace). Also part of
# `make test` (tests/hil is under tests/).
hil: setup
	$(BIN)/python -m pytest -q tests/hil

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports
	$(BIN)/mypy

clean:
	rm -rf $(VENV) out build *.egg-info .pytest_cache .ruff_cache

# Flight-side tests under an emulated aarch64 Python (qemu-user-static + a Debian arm64
# chroot). Slow the first time (~5 min), cached in .cache/arm afterwards. Not part of CI.
arm-check:
	bash deploy/arm/arm-check.sh

# toolsmith: `make run` and `make test` set everything up on a fresh machine.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test setup lint bench clean

setup: $(STAMP)

# Debian packages: the Python wheels need libusb and libgomp at import time (open3d); xvfb
# gives the GUI test a virtual display.
.debian:
	@if ! ldconfig -p | grep -q 'libusb-1.0.so.0' || ! ldconfig -p | grep -q 'libgomp.so.1' \
		|| ! command -v xvfb-run >/dev/null; then \
		echo "installing Debian packages: libusb-1.0-0 libgomp1 xvfb"; \
		SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
		$$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq libusb-1.0-0 libgomp1 xvfb; \
	fi

$(STAMP): pyproject.toml constraints.txt
	@$(MAKE) --no-print-directory .debian
	@[ -x $(BIN)/python ] || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev,ray]'
	@touch $(STAMP)

run: $(STAMP)
	$(BIN)/toolsmith run

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev,ray,bench]'
	$(BIN)/python -m benchmarks.planner_speed

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache

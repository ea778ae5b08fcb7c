# flexrbo_ros. `make demo`: the end-to-end job; `make test`: the test suite.
# Every target runs `setup` first, which does nothing when .venv and install/ are up to
# date (scripts/setup.sh keeps stamps keyed on its inputs).
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c

VENV := .venv
PY := $(VENV)/bin/python

# .venv is self-contained: a ROS environment sourced in this shell (PYTHONPATH,
# LD_LIBRARY_PATH, ...) or another venv's ROS bootstrap must not leak into it. DDS
# discovery stays on this machine.
RUN := env -u PYTHONPATH -u PYTHONHOME -u _ROS_WHEELS_BOOTSTRAP_COMPLETE \
	-u AMENT_PREFIX_PATH -u CMAKE_PREFIX_PATH -u COLCON_PREFIX_PATH -u LD_LIBRARY_PATH \
	-u ROS_LOCALHOST_ONLY -u ROS_STATIC_PEERS ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

.PHONY: setup test demo bench clean

setup:
	@bash scripts/setup.sh

test: setup
	$(RUN) $(PY) -m pytest -q tests

# The most complete end-to-end job the project has (`flexrbo demo`), in ROS domain
# $(DOMAIN) if given (`make demo DOMAIN=42`), else ROS_DOMAIN_ID, else a free one.
demo: setup
	$(RUN) $(if $(DOMAIN),ROS_DOMAIN_ID=$(DOMAIN),) $(VENV)/bin/flexrbo demo

# Benchmark dependencies (requirements/bench.txt), then every bench/*.py (files whose
# name starts with '_' are helpers); each prints its own ratios.
bench: setup
	@bash scripts/setup.sh --bench
	@shopt -s nullglob; files=(); for f in bench/*.py; do [[ "$$(basename "$$f")" == _* ]] || files+=("$$f"); done; \
	if (( $${#files[@]} == 0 )); then echo "make bench: no benchmarks yet (bench/*.py)"; exit 0; fi; \
	failed=(); for f in "$${files[@]}"; do \
	  echo "== $$f"; $(RUN) $(PY) "$$f" || failed+=("$$f"); \
	done; \
	if (( $${#failed[@]} )); then echo "make bench: failed: $${failed[*]}" >&2; exit 1; fi

# Everything `make setup` and the builds made; sources and results are left alone.
clean:
	rm -rf $(VENV) build install log .setup.lock flexrbo_ros.egg-info .pytest_cache
	find flexrbo_ros tests scripts -name __pycache__ -type d -prune -exec rm -rf {} +

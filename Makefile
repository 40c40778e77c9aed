# blockroots_ros: two commands on a fresh machine, `make demo` and `make test`.
# Everything below installs from the project's own pinned files; nothing by hand.

SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
VENV_PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cksum < requirements.lock | cut -d' ' -f1)
WS := .colcon
INSTALL := $(abspath $(WS)/install)
STEPS ?= 3000
# the shipped config the demo runs: two_link_robot, jet, armax_example, quadruple_tank, ...
PLANT ?= two_link_robot
# the slowest tests are listed at the end, to keep an eye on the suite's 15 minutes
PYTEST_ARGS ?= --durations=15

# ROS 2 must never multicast onto the network here, and parallel runs must not
# cross-talk: discovery stays on localhost and each make run picks its own domain.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
ifndef ROS_DOMAIN_ID
ROS_DOMAIN_ID := $(shell echo $$(( RANDOM % 90 + 10 )))
endif
export ROS_DOMAIN_ID
# More than about five processes on one host need a wider Fast DDS initial-peers range
# with localhost discovery; this profile also keeps UDP on the loopback interface.
export FASTDDS_DEFAULT_PROFILES_FILE ?= $(abspath config/fastdds_localhost.xml)
# ament_index must see the wheels' share folders (the venv) and our install.
export AMENT_PREFIX_PATH := $(INSTALL):$(abspath $(VENV))
export PYTHONPATH := $(INSTALL)/lib/python3.11/site-packages
export PATH := $(abspath $(VENV))/bin:$(PATH)
export MPLBACKEND := Agg
# One OpenBLAS thread: the matrices here are small (a batch fit's Jacobian is about
# 1000 x 24), so BLAS threads only compete with the executor's and the --jobs processes'
# for the cores, and the last bits of a run would depend on how many the machine has.
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: all venv build test lint demo bench clean

all: build

$(STAMP): requirements.lock
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found; set PYTHON=..." >&2; exit 1; }
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV_PY) -m pip install --disable-pip-version-check -q -r requirements.lock
	touch $(VENV)/COLCON_IGNORE $@

venv: $(STAMP)

build: $(STAMP)
	mkdir -p $(WS) && touch $(WS)/COLCON_IGNORE
	$(VENV)/bin/colcon --log-base $(WS)/log build --merge-install --base-paths . \
	    --build-base $(WS)/build --install-base $(WS)/install \
	    --event-handlers console_cohesion- status- summary+

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# pytest exits 5 when it collects nothing; that is a failure here, never a pass.
test: build
	@echo "ROS_DOMAIN_ID=$$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$$ROS_AUTOMATIC_DISCOVERY_RANGE OPENBLAS_NUM_THREADS=$$OPENBLAS_NUM_THREADS"
	@$(VENV_PY) -m pytest test -p no:cacheprovider $(PYTEST_ARGS); status=$$?; \
	if [ $$status -eq 5 ]; then echo "error: pytest collected no tests" >&2; exit 1; fi; \
	exit $$status

demo: build
	$(INSTALL)/lib/blockroots_ros/paper_tables
	$(INSTALL)/lib/blockroots_ros/demo --steps $(STEPS) --plant $(PLANT) --out runs/latest

bench: build
	$(VENV_PY) benchmarks/bench_placement.py
	$(VENV_PY) benchmarks/bench_armax.py
	$(VENV_PY) benchmarks/bench_loop.py
	$(VENV_PY) benchmarks/bench_mcap.py

clean:
	rm -rf $(WS) build install log runs

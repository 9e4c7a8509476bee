# Two commands do all the set-up on a fresh Debian 12 machine:
#   make run    bootstrap if needed, then run the main job (pps-run, default config)
#   make test   bootstrap if needed, then run the test suite (slow simulation tests included)
VENV := .venv
STAMP := $(VENV)/.bootstrap-stamp
ARGS ?=

.PHONY: run test test-fast bench bootstrap lock check-fresh

$(STAMP): pyproject.toml constraints.txt scripts/bootstrap.sh
	bash scripts/bootstrap.sh

bootstrap:
	bash scripts/bootstrap.sh

# Re-resolve pyproject.toml's ranges and rewrite constraints.txt (then run the tests and commit it).
lock:
	bash scripts/lock.sh

# Build a bare Debian 12 root, clone this repository's HEAD into it and run the set-up and the fast
# tests there (root, a few GB of disk and about 15 minutes; not part of `make test`).
check-fresh:
	bash scripts/check-fresh.sh $(ARGS)

run: $(STAMP)
	$(VENV)/bin/pps-run $(ARGS)

# Two test processes (pytest-xdist), which share the session's tiny run and take one test at a
# time (the long ones first, tests/conftest.py), so that they finish together.  The sources are
# byte-compiled first: where PYTHONDONTWRITEBYTECODE is set, every process a test starts would
# otherwise compile them again (0.3 s each).
test: $(STAMP)
	$(VENV)/bin/python -m compileall -q ppsframework plugins actions
	$(VENV)/bin/python -m pytest -q -n 2 --maxschedchunk 1 $(ARGS)

test-fast: $(STAMP)
	$(VENV)/bin/python -m pytest -q -m "not slow" $(ARGS)

bench: $(STAMP)
	$(VENV)/bin/python benchmarks/bench_world.py
	$(VENV)/bin/python benchmarks/bench_graph.py
	$(VENV)/bin/python benchmarks/bench_protocol.py
	@echo 'given a finished run: $(VENV)/bin/python benchmarks/bench_run.py RUN_DIR (where its time went, beside the floor); benchmarks/bench_trial.py RUN_DIR [STAGE]; benchmarks/bench_workers.py RUN_DIR [STAGE] --workers 1,2,4'

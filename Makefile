# Two commands on a fresh machine (each creates the environment first if needed):
#   make run    - the reference scenarios through the ROS 2 node graph: bags + report in out/reference
#   make test   - lint (ruff) and the test suite
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: run test env lint clean bytecode

$(STAMP): requirements.txt requirements-dev.txt setup.py
	test -x $(VENV)/bin/python || $(PY) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip
	$(VENV)/bin/pip install --quiet -r requirements-dev.txt
	$(VENV)/bin/pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

env: bytecode

# The project's own modules byte-compiled (site-packages are, by pip): where PYTHONDONTWRITEBYTECODE is set (as on
# this project's CI machines) Python never writes them itself, and every process (a CLI command, each node of a
# graph run) compiled awd_sim's modules again, 0.28 s each (bench/bench_diagnose_cli.py). Up to date: a no-op.
bytecode: $(STAMP)
	$(VENV)/bin/python -m compileall -q awd_sim truthsim bench > /dev/null

run: bytecode
	$(VENV)/bin/python -m awd_sim.cli reference --out out/reference

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

test: lint bytecode
	$(VENV)/bin/python -m pytest -q tests

clean:
	rm -rf out build install log

# Two commands for a fresh clone: `make demo` (the main job) and `make test` (the test suite).
# Each one sets up .venv first; that step does nothing when its inputs have not changed.
SHELL := /bin/bash
VENV := .venv
STAMP := $(VENV)/.installed
SETUP_INPUTS := tools/setup_venv.sh requirements.txt requirements-test.txt constraints.txt \
	$(wildcard src/*/setup.py src/*/setup.cfg src/*/package.xml)

.PHONY: setup demo test bench build clean

setup: $(STAMP)

$(STAMP): $(SETUP_INPUTS)
	@bash tools/setup_venv.sh

demo: $(STAMP)
	@$(VENV)/bin/python tools/demo.py

test: $(STAMP)
	@$(VENV)/bin/python -m pytest -q

bench: $(STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(VENV)/bin/python $$b || exit 1; done

# colcon build of the workspace, as on a real ROS 2 Jazzy machine (colcon from pip here).
build: $(STAMP)
	@source $(VENV)/bin/activate && colcon build --base-paths src

clean:
	rm -rf $(VENV) build install log

# Two commands for a fresh clone: `make demo` (the main job) and `make test` (the test suite).
# Each one sets up .venv first; that step does nothing when its inputs have not changed.
# Every command runs in the project's own environment whatever the calling shell holds
# (tools/project_env.sh: another ROS-wheel venv's bootstrap, a sourced ROS 2 install, ...).
SHELL := /bin/bash
VENV := .venv
STAMP := $(VENV)/.installed
ENV := bash tools/project_env.sh
SETUP_INPUTS := tools/setup_venv.sh requirements.txt requirements-test.txt constraints.txt \
	$(wildcard src/*/setup.py src/*/setup.cfg src/*/package.xml) \
	tools/build_interfaces.sh tools/cmake/venv_wheel_fixups.cmake \
	$(wildcard src/*/CMakeLists.txt src/*/msg/*.msg src/*/srv/*.srv src/*/action/*.action) \
	$(wildcard tools/vendor/*/* tools/vendor/*/msg/*) $(wildcard src/*/*/*.c) \
	tools/build_kernels.py src/halfcar_model/halfcar_model/compiled.py \
	src/halfcar_model/halfcar_model/_kernels.py $(wildcard src/suspension_optimizer/suspension_optimizer/_fused_*.py)

.PHONY: setup demo test bench soak build check-env clean

setup: $(STAMP)

$(STAMP): $(SETUP_INPUTS)
	@$(ENV) bash tools/setup_venv.sh

demo: $(STAMP)
	@$(ENV) $(VENV)/bin/python tools/demo.py

# three workers (pytest-xdist) on the two cores, each test file on one of them, each worker on a
# DDS domain of its own: the process tests wait on discovery and on their nodes' start-up, and a
# third worker fills those gaps (3 min 33-36 s quiet against 3 min 55 s - 4 min 2 s with two in
# the same session; with two CPU-bound processes beside it, 6 min 7 s against 6 min 5 s); the
# files in pytest.ini's order (the slowest first), not xdist's default (most tests first), which
# left the long one-test process files to the end of the run, a worker idle beside them
test: $(STAMP)
	@$(ENV) $(VENV)/bin/python -m pytest -q -n 3 --dist loadfile --no-loadscope-reorder

bench: $(STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(ENV) $(VENV)/bin/python $$b || exit 1; done

# the graph with the recorder for 30 minutes of ride (benchmarks/soak.py): loss and memory
soak: $(STAMP)
	@$(ENV) $(VENV)/bin/python benchmarks/soak.py

# colcon build of the workspace, as on a real ROS 2 Jazzy machine (colcon from pip here).
build: $(STAMP)
	@$(ENV) bash -c 'source $(VENV)/bin/activate && AMENT_PREFIX_PATH=$$VIRTUAL_ENV CMAKE_PREFIX_PATH=$$VIRTUAL_ENV \
	  colcon build --base-paths src --cmake-args -DCMAKE_PROJECT_INCLUDE=$$PWD/tools/cmake/venv_wheel_fixups.cmake \
	  -DPython3_EXECUTABLE=$$VIRTUAL_ENV/bin/python -DBUILD_TESTING=OFF'

# whether the project's environment works from this shell (rclpy, the interfaces, DDS): no set-up
check-env:
	@$(ENV) $(VENV)/bin/python tools/check_env.py

clean:
	rm -rf $(VENV) build install log
	rm -f src/*/*/*.cpython-*.so

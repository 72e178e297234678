# mtmb_ros: make demo | make test | make bench (each sets up .venv and the interfaces first, if needed).
# Stamp files under .venv/ make a second run a no-op in seconds.

PYTHON ?= python3.11
VENV := $(CURDIR)/.venv
PY := $(VENV)/bin/python
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

REQS_STAMP := $(VENV)/.mtmb-requirements.stamp
PKG_STAMP := $(VENV)/.mtmb-package.stamp
IFACE_STAMP := $(VENV)/.mtmb-interfaces.stamp
NODE_SOURCES := $(wildcard mtmb_ros/nodes/*.py)
MSG_SOURCES := msg_defs/CMakeLists.txt msg_defs/package.xml $(wildcard msg_defs/msg/*.msg msg_defs/srv/*.srv)
MSG_SOURCES += $(wildcard msg_defs/tf2_msgs/CMakeLists.txt msg_defs/tf2_msgs/package.xml msg_defs/tf2_msgs/msg/*.msg)
# The interface packages, in build order (each builds in build/<its folder, / as _>, with a log of that name).
IFACE_DIRS := msg_defs/tf2_msgs msg_defs

.PHONY: all venv interfaces test demo bench reproduce lock clean distclean

all: test

venv: $(PKG_STAMP)

interfaces: $(IFACE_STAMP)

# The pinned dependencies (re-run when requirements.txt changes).
$(REQS_STAMP): requirements.txt
	@test -x $(PY) || { echo "creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV); }
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt
	@touch $@

# mtmb_ros itself, editable (re-run when the package metadata or the set of nodes changes). Editable installs
# skip data_files, so the ament index marker, package.xml and config/ are put into $(VENV)/share here.
$(PKG_STAMP): $(REQS_STAMP) setup.py setup.cfg package.xml resource/mtmb_ros $(NODE_SOURCES)
	$(PY) -m pip install -q --disable-pip-version-check --no-deps -e .
	@mkdir -p $(VENV)/share/ament_index/resource_index/packages $(VENV)/share/mtmb_ros
	@cp resource/mtmb_ros $(VENV)/share/ament_index/resource_index/packages/mtmb_ros
	@ln -sfn $(CURDIR)/package.xml $(VENV)/share/mtmb_ros/package.xml
	@mkdir -p config && ln -sfn $(CURDIR)/config $(VENV)/share/mtmb_ros/config
	@touch $@

# mtmb_interfaces (msg_defs/) and tf2_msgs (msg_defs/tf2_msgs/: the message of /tf, which no wheel ships), generated
# by rosidl and installed into the venv prefix.
$(IFACE_STAMP): $(REQS_STAMP) $(MSG_SOURCES) tools/fix_wheel_cmake.py
	$(PY) tools/fix_wheel_cmake.py $(VENV)
	@mkdir -p build
	@export PATH="$(VENV)/bin:$$PATH"; \
	for src in $(IFACE_DIRS); do name=$$(echo $$src | tr / _); \
	  echo "building $$src (log: build/$$name.log)"; \
	  { cmake -S $$src -B build/$$name -DCMAKE_PREFIX_PATH=$(VENV) -DCMAKE_INSTALL_PREFIX=$(VENV) \
	      -DPython3_EXECUTABLE=$(PY) -DBUILD_TESTING=OFF \
	    && cmake --build build/$$name -j $(JOBS) && cmake --install build/$$name; } > build/$$name.log 2>&1 \
	    || { tail -n 40 build/$$name.log; echo "$$src build failed: see build/$$name.log"; exit 1; }; \
	done
	@touch $@

# The suite on TEST_JOBS processes (pytest-xdist), each on a ROS domain of its own; one module stays on one process.
TEST_JOBS ?= 2
test: $(PKG_STAMP) $(IFACE_STAMP)
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadfile test

demo: $(PKG_STAMP) $(IFACE_STAMP)
	$(VENV)/bin/mtmb demo --config config/demo.yaml

# The paper's comparison at the reduced scale of config/reproduce.yaml (resumable; its cost: config/reproduce.yaml).
reproduce: $(PKG_STAMP) $(IFACE_STAMP)
	$(PY) bench/reproduce.py --config config/reproduce.yaml --out results/reproduce

# bench/fidelity.py is not in the default list: its published full grids took 104 min on 2 cores and its screen
# 6.3 min (results/published/fidelity/, doc/benchmarks.md).
BENCHES ?= bench/control_step.py bench/ros_overhead.py
bench: $(PKG_STAMP) $(IFACE_STAMP)
	@set -e; for f in $(BENCHES); do echo "== $$f"; $(PY) "$$f"; done

# Regenerate requirements.txt from requirements.in in a throw-away venv.
lock:
	rm -rf build/lock-venv
	$(PYTHON) -m venv build/lock-venv
	build/lock-venv/bin/python -m pip install -q --disable-pip-version-check -r requirements.in
	build/lock-venv/bin/python tools/lock.py > requirements.txt.new
	mv requirements.txt.new requirements.txt
	rm -rf build/lock-venv

clean:
	rm -rf build log .pytest_cache $(IFACE_STAMP) $(PKG_STAMP)
	find . -path ./.venv -prune -o -name __pycache__ -type d -print0 | xargs -0 rm -rf

distclean: clean
	rm -rf .venv *.egg-info

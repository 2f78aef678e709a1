# Two commands set everything up on a fresh machine with Python 3.11:
#   make demo   - the main job on the embedded default (synthetic recordings):
#                 recordings -> bags -> training -> live replay through the node -> report
#                 (DATA=../shared/desk/yumi for the real files, SPEED=1 real time, REPLAY=0 all held-out trials)
#   make test   - the test suite
# Both create or reuse .work/venv and build the package with colcon into .work/ws.
PYTHON ?= python3.11
WORK := .work
VENV := $(WORK)/venv
WS := $(WORK)/ws
INSTALL := $(WS)/install/desk_ros
BIN := $(VENV)/bin
STAMP := $(VENV)/.requirements-installed
SOURCES := $(shell find desk_ros config launch models bags resource -type f 2>/dev/null) setup.py setup.cfg package.xml
RUN := env PATH="$(abspath $(BIN)):$$PATH" PYTHONPATH="$(abspath $(INSTALL))/lib/python3.11/site-packages" \
	AMENT_PREFIX_PATH="$(abspath $(INSTALL))" ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
DATA ?=
OUT ?= reports/demo
SPEED ?= 1
REPLAY ?= 1

.PHONY: demo test bench extras build clean

$(STAMP): requirements.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	touch $(WORK)/COLCON_IGNORE
	$(BIN)/python -m pip install --quiet -r requirements.txt
	touch $(STAMP)

$(INSTALL)/.built: $(STAMP) $(SOURCES)
	cd $(WS) 2>/dev/null || mkdir -p $(WS)
	$(BIN)/colcon --log-base $(WS)/log build --base-paths . --build-base $(WS)/build \
		--install-base $(WS)/install \
		> $(WS)/colcon.log 2>&1 || (cat $(WS)/colcon.log; exit 1)
	touch $@

build: $(INSTALL)/.built

demo: build
	$(RUN) $(INSTALL)/lib/desk_ros/pipeline --out $(OUT) $(if $(DATA),--data $(DATA)) --speed $(SPEED) \
		--replay-trials $(REPLAY)

bench: build
	$(RUN) $(BIN)/python bench/benchmark.py $(BENCH_ARGS)

extras: build
	$(RUN) $(BIN)/python bench/online_study_extras.py

test: build
	$(RUN) $(BIN)/pytest -q tests

clean:
	rm -rf $(WORK) reports

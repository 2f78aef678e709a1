# Two commands set everything up on a fresh machine with Python 3.11 (and 3.12 for the Ubuntu 24.04 leg):
#   make demo   - the main job on the embedded default (synthetic recordings), in about a minute:
#                 recordings -> bags -> a quick online model -> live replay through the node -> report
#                 (DATA=../shared/desk/yumi for the real files, SPEED=1 real time, REPLAY=0 all held-out
#                 trials, TRAIN_ARGS= the full study's training instead of the quick model)
#   make study  - the study's experiments and the model nested selection chooses (DATA= as above)
#   make test   - the test suite, on two legs:
#                 main    the pinned venv (.work/venv, requirements.txt, Python 3.11): every test
#                 ubuntu  Ubuntu 24.04's Python 3.12 and apt versions of numpy, scipy, scikit-learn, joblib
#                         (.work/ubuntu24.04, requirements-ubuntu24.04.txt): the runtime tests (-m runtime),
#                         and its labels compared with the main leg's
# Each leg is a venv and a colcon workspace built with it; a second run with nothing changed skips both.
PYTHON ?= python3.11
UBUNTU_PYTHON ?= env PYENV_VERSION=3.12.1 python3.12
WORK := .work
UBUNTU := $(WORK)/ubuntu24.04
SOURCES := $(shell find desk_ros config launch models bags resource -type f 2>/dev/null) setup.py setup.cfg package.xml
DATA ?=
OUT ?= reports/demo
SPEED ?= 4
REPLAY ?= 1
# the demo's training: one online model, no study (the study is `make study`)
TRAIN_ARGS ?= --protocols online --classifiers extra_trees
STUDY_OUT ?= reports/study
# test processes per leg (pytest-xdist; each test file runs whole in one of them, each process on ROS
# domains of its own, see tests/domains.py); TEST_WORKERS=1 runs a leg in one process
TEST_WORKERS ?= 2
XDIST := $(if $(filter 1,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder)
# the real ros2 command line (ros2 run/launch/param/topic), from ../shared when it is there
ROS2_CLI ?= ../shared/ros2-cli

# One leg. $(1): name, $(2): its folder (venv/ and ws/ below it), $(3): interpreter, $(4): pythonX.Y,
# $(5): requirements file. Defines $(1)_BIN, $(1)_BUILT and $(1)_RUN (an env prefix for commands).
define LEG
$(1)_BIN := $(2)/venv/bin
$(1)_BUILT := $(2)/ws/install/desk_ros/.built
$(1)_RUN := env PATH="$(abspath $(2)/venv/bin):$$$$PATH" \
	PYTHONPATH="$(abspath $(2)/ws/install/desk_ros)/lib/$(4)/site-packages" \
	AMENT_PREFIX_PATH="$(abspath $(2)/ws/install/desk_ros)" ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

$(2)/venv/.requirements-installed: $(5)
	test -x $(2)/venv/bin/python || $(3) -m venv $(2)/venv
	touch $(WORK)/COLCON_IGNORE
	$(2)/venv/bin/python -m pip install --quiet -r $(5)
	if [ -f $(ROS2_CLI)/install.sh ]; then bash $(ROS2_CLI)/install.sh $(2)/venv/bin/python; fi
	touch $$@

$(2)/ws/install/desk_ros/.built: $(2)/venv/.requirements-installed $(SOURCES)
	mkdir -p $(2)/ws
	$(2)/venv/bin/colcon --log-base $(2)/ws/log build --base-paths . --build-base $(2)/ws/build \
		--install-base $(2)/ws/install > $(2)/ws/colcon.log 2>&1 || (cat $(2)/ws/colcon.log; exit 1)
	touch $$@
endef

$(eval $(call LEG,MAIN,$(WORK),$(PYTHON),python3.11,requirements.txt))
$(eval $(call LEG,UBUNTU,$(UBUNTU),$(UBUNTU_PYTHON),python3.12,requirements-ubuntu24.04.txt))

.PHONY: demo study test test-main test-ubuntu bench extras build clean

build: $(MAIN_BUILT)

demo: build
	$(MAIN_RUN) $(WORK)/ws/install/desk_ros/lib/desk_ros/pipeline --out $(OUT) $(if $(DATA),--data $(DATA)) \
		--speed $(SPEED) --replay-trials $(REPLAY) --train-args "$(TRAIN_ARGS)"

study: build
	$(MAIN_RUN) $(WORK)/ws/install/desk_ros/lib/desk_ros/train --out $(STUDY_OUT) $(if $(DATA),--data $(DATA)) \
		--model $(STUDY_OUT)/online_model.json

bench: build
	$(MAIN_RUN) $(MAIN_BIN)/python bench/benchmark.py $(BENCH_ARGS)

extras: build
	$(MAIN_RUN) $(MAIN_BIN)/python bench/online_study_extras.py

test: test-main test-ubuntu

test-main: $(MAIN_BUILT)
	mkdir -p $(WORK)/labels
	$(MAIN_RUN) DESK_ROS_TEAM_RUN=1 DESK_ROS_LABELS_OUT=$(abspath $(WORK)/labels/main.json) $(MAIN_BIN)/pytest -q $(XDIST) --durations=15 tests

test-ubuntu: $(UBUNTU_BUILT) test-main
	$(UBUNTU_RUN) DESK_ROS_TEAM_RUN=1 DESK_ROS_LABELS_REFERENCE=$(abspath $(WORK)/labels/main.json) \
		$(UBUNTU_BIN)/pytest -q $(XDIST) --durations=10 -m runtime tests

clean:
	rm -rf $(WORK) reports

# Set-up and the two entry points. `make demo` and `make test` each create .venv if it is missing
# and install the project into it, so a fresh machine needs nothing but Python >= 3.11.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test test-fast mutation install clean policies

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml uavtrack/link/uavtrack.xml
	$(BIN)/python -m pip install --upgrade --quiet pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -m uavtrack.link.dialect
	touch $(STAMP)

install: $(STAMP)

# The live map's browser test (tests/test_web_browser.py) drives Debian's Chromium through its
# ChromeDriver: installed here when missing, as root or through sudo.
CHROMEDRIVER := /usr/bin/chromedriver
$(CHROMEDRIVER):
	if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	export DEBIAN_FRONTEND=noninteractive; \
	$$SUDO apt-get install -y -q chromium chromium-driver \
	  || { $$SUDO apt-get update -q && $$SUDO apt-get install -y -q chromium chromium-driver; }

# The main job: the whole MAVLink stack as separate processes on scenario 1 (lookahead, the
# companion's default policy), checked against the in-process simulator; then the partition picture.
demo: $(STAMP)
	$(BIN)/uavtrack demo configs/scenario1.yaml --policy lookahead --seed 0 --out out/demo
	$(BIN)/uavtrack partition configs/scenario1.yaml --time 30 --out out/demo/scenario1_partition_t30.png

# Everything: the planner's tests and doctests, spread over the cores (pytest-xdist), then the
# integration tests (whole services as processes, real peers, the report) in two phases, two at a
# time each. First those whose stack runs in lockstep (the mock's clock waits for every
# companion): they keep the cores busy, and a busy core only slows them. Then those on the wall
# clock (a real-time mock, MAVSDK / MAVProxy / SITL peers, link time-outs, operator take-overs:
# marker `realclock`): they mostly wait on the clock and use little CPU, but must never share
# the machine with a lockstep stack, which would delay their processes past their time-outs.
test: $(STAMP) $(CHROMEDRIVER)
	$(BIN)/python -m pytest -n auto -m "not integration"
	$(BIN)/python -m pytest -n 2 -m "integration and not realclock"
	$(BIN)/python -m pytest -n 2 -m "integration and realclock"

# The inner loop: all but the integration tests.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -n auto -m "not integration"

# Mutation testing over planner/ (mutmut): every mutant of the planner is run against the fast
# tests; the numba kernels run as plain Python so that they are mutated too. Prints the score
# and the surviving mutants (`.venv/bin/mutmut show NAME` shows one). MUTATE narrows it, e.g.
# MUTATE='planner.world.sensing*'. Each process may take at most MUTATION_MEMORY bytes of
# address space: a mutant that makes the tests grow without bound (a loop that never ends
# appending) then fails with MemoryError, counted as killed, instead of filling the machine.
MUTATE ?=
MUTATION_MEMORY ?= 6000000000
mutation: $(STAMP)
	NUMBA_DISABLE_JIT=1 prlimit --as=$(MUTATION_MEMORY) $(BIN)/mutmut run --max-children $(shell nproc) $(MUTATE)
	$(BIN)/python tools/mutation_score.py

# The shipped policies (configs/policies/): 500 cycles of 80 steps each, the paper's σ, γ and
# initial exploration, training seed 0. They are trained with the paper's free choice among the
# 13 actions (TRUST_DEG 180) and fly with the learned choice kept within FLY_TRUST_<file> of the
# strategy policy's own action, chosen per scenario and kind on development seeds 0-39
# (docs/paper-notes.md, "Trust region"). `make -j2 policies` trains two at a time.
TRUST_DEG ?= 180
FLY_TRUST_scenario1_nashq ?= 60
FLY_TRUST_scenario1_iql ?= 15
FLY_TRUST_scenario2_nashq ?= 15
FLY_TRUST_scenario2_iql ?= 15
POLICIES := $(foreach s,scenario1 scenario2,$(foreach k,nashq iql,configs/policies/$(s)_$(k).json))
# The policies for any map (configs/policies/general_<kind>.json, flown on every scenario without
# a file of its own): the same training over the development scenarios of configs/training
# (drawn from the families with family seed 3) and the paper's two, in turn, in the state space
# for any map; one flying region for all maps, chosen once on other development scenarios
# (docs/paper-notes.md, "One policy for any map").
TRAINING_SCENARIOS := configs/training configs/scenario1.yaml configs/scenario2.yaml
FLY_TRUST_general_nashq ?= 15
FLY_TRUST_general_iql ?= 15
GENERAL := configs/policies/general_nashq.json configs/policies/general_iql.json
POLICIES += $(GENERAL)
# Nash-Q over the team's choices (planner/learn/joint_choice.py) for any map: the same training
# scenarios, this game's own defaults (σ 0.1, ε 0.5, choices held 5 steps, min_visits 20) and
# 200 cycles, chosen on development data (docs/paper-notes.md, "Joint choices as stage-game
# actions").
JOINT := configs/policies/general_nashq-joint.json
POLICIES += $(JOINT)

# Cycles learned at a time (docs/paper-notes.md, "Cycles in parallel"): 1, one after the other as
# the paper learns, is how the shipped files were trained; `make policies PARALLEL_CYCLES=2` (not
# with -j2) learns two at a time on two processes, in about 60 % of the time, and gives other files.
PARALLEL_CYCLES ?= 1

policies: $(STAMP)
	rm -f $(POLICIES)
	$(MAKE) $(POLICIES)

$(GENERAL): configs/policies/general_%.json: | $(STAMP)
	$(BIN)/uavtrack train $(TRAINING_SCENARIOS) --kind $* --seed 0 --trust-deg $(TRUST_DEG) \
		--fly-trust-deg $(FLY_TRUST_general_$*) --parallel-cycles $(PARALLEL_CYCLES) --out $@

$(JOINT): | $(STAMP)
	$(BIN)/uavtrack train $(TRAINING_SCENARIOS) --kind nashq-joint --seed 0 --cycles 200 \
		--parallel-cycles $(PARALLEL_CYCLES) --out $@

configs/policies/%.json: | $(STAMP)
	$(BIN)/uavtrack train configs/$(firstword $(subst _, ,$*)).yaml \
		--kind $(lastword $(subst _, ,$*)) --seed 0 --trust-deg $(TRUST_DEG) \
		--fly-trust-deg $(FLY_TRUST_$*) --parallel-cycles $(PARALLEL_CYCLES) --out $@

clean:
	rm -rf $(VENV) out .pytest_cache mutants

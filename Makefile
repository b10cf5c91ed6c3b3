# Set-up and the two entry points. `make demo` and `make test` each create .venv if it is missing
# and install the project into it, so a fresh machine needs nothing but Python >= 3.11.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test install clean policies

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml uavtrack/link/uavtrack.xml
	$(BIN)/python -m pip install --upgrade --quiet pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -m uavtrack.link.dialect
	touch $(STAMP)

install: $(STAMP)

# The main job: the whole MAVLink stack as separate processes on scenario 1 (strategy, the
# companion's default policy), checked against the in-process simulator; then the partition picture.
demo: $(STAMP)
	$(BIN)/uavtrack demo configs/scenario1.yaml --policy strategy --seed 0 --out out/demo
	$(BIN)/uavtrack partition configs/scenario1.yaml --time 30 --out out/demo/scenario1_partition_t30.png

test: $(STAMP)
	$(BIN)/python -m pytest

# The shipped policies (configs/policies/): 500 cycles of 80 steps each, the paper's σ, γ and
# initial exploration, training seed 0, learned actions within TRUST_DEG of the strategy's own
# (docs/paper-notes.md, "trust region"). `make -j2 policies` trains two at a time.
TRUST_DEG ?= 30
POLICIES := $(foreach s,scenario1 scenario2,$(foreach k,nashq iql,configs/policies/$(s)_$(k).json))

policies: $(STAMP)
	rm -f $(POLICIES)
	$(MAKE) $(POLICIES)

configs/policies/%.json: | $(STAMP)
	$(BIN)/uavtrack train configs/$(firstword $(subst _, ,$*)).yaml \
		--kind $(lastword $(subst _, ,$*)) --seed 0 --trust-deg $(TRUST_DEG) --out $@

clean:
	rm -rf $(VENV) out .pytest_cache

# Two commands on a fresh machine: `make validate` and `make test`.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

.PHONY: validate test test-all lint install clean baselines

$(VPY):
	$(PY) -m venv $(VENV)

# Re-install when the project's metadata changes.
$(STAMP): pyproject.toml | $(VPY)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

validate: $(STAMP)
	$(VENV)/bin/cruise-dash validate

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# Two workers (this machine has 2 cores); a module's shared fixtures stay on one worker
# (xdist_group), so each is computed once. `test` is the fast tier CI runs: every test but
# those marked slow (pyproject.toml). `test-all` adds them: the quick validation of both
# aircraft against the regression baselines, full plans, the Dask cluster, Ctrl-C in IPOPT.
PYTEST  := $(VPY) -m pytest -q -n 2 --dist loadgroup --no-loadscope-reorder

test: lint
	$(PYTEST) -m "not slow" --durations=10

test-all: lint
	$(PYTEST) --durations=15

# Re-record the regression baselines, on purpose: the main job (make test) and the quick
# validation of both aircraft (make test-all); each prints every number it moves.
baselines: $(STAMP)
	$(VENV)/bin/cruise-dash validate --no-figures --no-cache --out logs/baselines/main_job \
		--record-baselines tests/baselines/validate_F4PM.json
	$(VENV)/bin/cruise-dash validate --quick --aircraft all --no-figures --no-cache --out logs/baselines/quick \
		--record-baselines tests/baselines/validate_quick.json

clean:
	rm -rf $(VENV) build *.egg-info

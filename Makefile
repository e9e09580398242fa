# Two commands on a fresh machine: `make validate` and `make test`.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

.PHONY: validate test lint install clean baselines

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

# Two workers (this machine has 2 cores); the consumers of the shared quick validation share one
# worker (xdist_group "quick_validation"), so it is computed once.
test: lint
	$(VPY) -m pytest -q -n 2 --dist loadgroup --durations=15

# Re-record the regression baselines of the predicted-vs-simulated gaps, on purpose.
baselines: $(STAMP)
	$(VENV)/bin/cruise-dash validate --quick --aircraft all --out logs/baselines \
		--record-baselines tests/baselines/validate_quick.json

clean:
	rm -rf $(VENV) build *.egg-info

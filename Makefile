# Two commands on a fresh machine: `make validate` and `make test`.
PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed

.PHONY: validate test install clean baselines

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

test: $(STAMP)
	$(VPY) -m pytest -q

# Re-record the regression baselines of the predicted-vs-simulated gaps, on purpose.
baselines: $(STAMP)
	$(VENV)/bin/cruise-dash validate --quick --aircraft all --out logs/baselines \
		--record-baselines tests/baselines/validate_quick.json

clean:
	rm -rf $(VENV) build *.egg-info

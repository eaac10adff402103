# `make demo` and `make test` install what they need: SWI-Prolog 9.2+ (the system's when new
# enough), a virtual environment with the pinned packages, and this project in it.
SHELL := /bin/bash
DEPS  := .deps
VENV  := .venv
PY    := $(VENV)/bin/python
OUT   ?= out
SWIPL := $(DEPS)/bin/swipl
WEKA_VERSION := 3.8.7
WEKA  := $(DEPS)/weka/weka-stable-$(WEKA_VERSION).jar

.PHONY: demo table1 test setup bench clean postgres

demo: $(VENV)/.installed
	$(PY) -m roll_sim.demo --out $(OUT)

# Table 1 of the navigation and arm choice figures (sim/table1.py): out/table1/summary.json
table1: $(VENV)/.installed
	$(PY) -m roll_sim.table1 --out $(OUT)/table1

test: $(VENV)/.installed $(WEKA) postgres
	ROLL_WEKA_JAR=$(abspath $(WEKA)) $(PY) -m pytest tests

# bench/requirements.txt: the baselines' packages (polars), never roll's
bench: $(VENV)/.installed
	$(VENV)/bin/pip install -q --disable-pip-version-check -r bench/requirements.txt
	$(PY) bench/run_all.py

setup: $(VENV)/.installed

# the PostgreSQL server of the tests (tests/postgres.py starts a throwaway cluster of it)
postgres:
	bash scripts/install-postgres.sh

$(SWIPL): scripts/install-swipl.sh
	bash scripts/install-swipl.sh $(DEPS)

# janus-swi is built against the SWI-Prolog above (first on PATH), never from pip's cache (a
# cached build would point at another checkout's SWI-Prolog), with a fix of its reference
# counting (scripts/install-janus.sh says which).
$(VENV)/.installed: $(SWIPL) requirements.txt pyproject.toml scripts/install-janus.sh scripts/janus-tuple-references.patch
	test -x $(PY) || python3 -m venv $(VENV)
	ln -sf $(abspath $(SWIPL)) $(VENV)/bin/swipl
	PATH=$(abspath $(DEPS))/bin:$$PATH bash scripts/install-janus.sh $(VENV)
	$(VENV)/bin/pip install -q --disable-pip-version-check -r requirements.txt
	$(VENV)/bin/pip install -q --disable-pip-version-check --no-deps -e .
	touch $@

# WEKA 3.8, to check that the ARFF files roll writes load in WEKA (tests/test_weka.py).
$(WEKA):
	mvn -q dependency:copy -Dartifact=nz.ac.waikato.cms.weka:weka-stable:$(WEKA_VERSION) \
	    -DoutputDirectory=$(abspath $(DEPS))/weka

clean:
	rm -rf $(VENV) $(DEPS) $(OUT) build *.egg-info

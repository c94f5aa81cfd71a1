# Two commands do all the setup on a fresh machine (README, Quick start):
#   make run    — create .venv, install hav-sim (the core, no extras), run the virtual shaker
#                 on the default scenario
#   make test   — create .venv, install hav-sim with the test extras (every extra), run the test-suite
#   make docs   — the same venv with the docs extra, then the site into site/ (warnings are errors)
# The install takes its exact versions from requirements/lock.txt, which pins every extra
# too; `make lock` refreshes it.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
RUN_STAMP  := $(VENV)/.installed-run
DOCS_STAMP := $(VENV)/.installed-docs

.PHONY: run test install docs clean lock

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# What running needs: the core dependencies only, not Dask, the file readers or the test tools.
$(RUN_STAMP): pyproject.toml requirements/lock.txt | $(BIN)/python
	# setuptools always adds an information note to an editable install of a flat layout
	PYTHONWARNINGS="ignore:Editable installation" \
		$(BIN)/python -m pip install --quiet -c requirements/lock.txt -e .
	touch $(RUN_STAMP)

# The test install holds the run install: after it, `make run` installs nothing.
$(STAMP): pyproject.toml requirements/lock.txt | $(BIN)/python
	PYTHONWARNINGS="ignore:Editable installation" \
		$(BIN)/python -m pip install --quiet -c requirements/lock.txt -e '.[test]'
	touch $(STAMP) $(RUN_STAMP)

install: $(STAMP)

run: $(RUN_STAMP)
	$(BIN)/hav-sim run scenarios/shaker_bent_arm.toml

test: $(STAMP)
	$(BIN)/python -m pytest -q -n 3 --dist loadfile

$(DOCS_STAMP): $(STAMP)
	PYTHONWARNINGS="ignore:Editable installation" \
		$(BIN)/python -m pip install --quiet -c requirements/lock.txt -e '.[test,docs]'
	touch $(DOCS_STAMP)

# The tutorials' code blocks run during the build (markdown-exec): one that fails fails it.
docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/python -m mkdocs build --strict --site-dir site

# Resolve the newest versions pyproject.toml allows in a throw-away venv and pin them
# (the test extra pulls every other extra, so the lock covers them all).
lock:
	rm -rf .lock-venv
	$(PYTHON) -m venv .lock-venv
	.lock-venv/bin/python -m pip install --quiet --upgrade pip
	.lock-venv/bin/python -m pip install --quiet '.[test,docs]'
	{ grep '^#' requirements/lock.txt; .lock-venv/bin/python -m pip freeze --exclude hav-sim; } > requirements/lock.new
	mv requirements/lock.new requirements/lock.txt
	rm -rf .lock-venv

clean:
	rm -rf $(VENV) build *.egg-info site

# Developer entry points. `make test` is what CI runs (.ci/run).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=

.PHONY: all install system-deps test demo docs docs-images clean

all: test

# The virtual environment, rebuilt when the project's dependencies change.
$(VENV)/.installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -e '.[test]'
	touch $@

install: $(VENV)/.installed

system-deps:
	bash scripts/system-deps.sh

test: system-deps $(VENV)/.installed
	$(PY) -m pytest -q $(PYTEST_ARGS)

demo: $(VENV)/.installed
	$(VENV)/bin/micropatterns demo --out out/demo

# The documentation site (MkDocs + mkdocstrings) into out/site; any warning fails the build.
docs: $(VENV)/.installed
	$(VENV)/bin/mkdocs build --strict --site-dir out/site

# Regenerate docs/images with the tool (renders, evaluate figures, the bake's example page).
docs-images: $(VENV)/.installed
	bash scripts/docs_images.sh

clean:
	rm -rf out build dist .pytest_cache .hypothesis test-artifacts src/*.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

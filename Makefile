# LogExp Deform: venvs, extension package, tests, demo and benchmark.
#
#   make test        pytest tests (core + Blender 5.3 / Python 3.13, venv .venv)
#   make test-lts    the same against Blender 4.5 LTS / Python 3.11 (venv .venv-lts)
#   make test-fallbacks  the core and tool tests twice more, once with cholespy and once with
#                    libigl made unimportable (LOGEXP_WITHOUT), as on platforms without them
#   make extension   dist/<id>-<version>-<platform>.zip for six platforms, built and validated
#                    by Blender's own tool
#   make demo        python -m scripts.demo (writes into out/demo)
#   make bench       python -m scripts.bench (writes .bench/results.json and run.json)
#   make bench-scale python -m scripts.bench --only scale: the 1M morph, 200k cage and 300k
#                    edit beside Blender's own tools (long); LOGEXP_BENCH_BASELINE=<tree> adds
#                    the morph figures of an older checkout, measured in the same run
#   make validate    python -m scripts.validate $(DATA): the morph on every pose pair of the
#                    real meshes in DATA (default ../shared/data), beside the linear blend
#   make clean       build output and caches; `make distclean` also drops venvs and wheels
#
# Interpreters are looked up by tools/find_python.sh (pyenv first, then PATH); name one with
# PYTHON313=/path/to/python3.13 or PYTHON311=/path/to/python3.11. Extra pytest arguments go in
# PYTEST_ARGS, e.g. `make test PYTEST_ARGS="-k install -x"`.

SHELL := /bin/bash
.DEFAULT_GOAL := help

PYTHON313 ?=
PYTHON311 ?=
PYTEST_ARGS ?=
DATA ?= ../shared/data

VENV := .venv
VENV_LTS := .venv-lts
REQ := requirements/current.txt
REQ_LTS := requirements/lts.txt

.PHONY: help venv venv-lts extension extension-lts test test-lts test-fallbacks demo bench bench-scale validate clean distclean

help:
	@sed -n 's/^#   //p' Makefile

# $(call make_venv,DIR,MAJOR.MINOR,PREFERRED_VERSION,OVERRIDE,REQUIREMENTS)
# (Re)creates DIR when it is missing or has the wrong Python, then installs REQUIREMENTS and
# touches DIR/.stamp. The stamp depends on the requirements file, so a changed file refreshes
# the venv and an unchanged one costs nothing.
define make_venv
	@if ! "$(1)/bin/python" -c "import sys; sys.exit('%d.%d' % sys.version_info[:2] != '$(2)')" \
	        2>/dev/null; then \
	    py=$$(sh tools/find_python.sh "$(2)" "$(3)" "$(4)") || exit 1; \
	    echo "creating $(1) with $$py"; \
	    rm -rf "$(1)" && "$$py" -m venv "$(1)" || exit 1; \
	fi
	"$(1)/bin/python" -m pip install --quiet -r "$(5)"
	@touch "$(1)/.stamp"
endef

$(VENV)/.stamp: $(REQ)
	$(call make_venv,$(VENV),3.13,3.13.0,$(PYTHON313),$(REQ))

$(VENV_LTS)/.stamp: $(REQ_LTS)
	$(call make_venv,$(VENV_LTS),3.11,3.11.7,$(PYTHON311),$(REQ_LTS))

venv: $(VENV)/.stamp
venv-lts: $(VENV_LTS)/.stamp

# Always rebuilt (6 s for the six zips once ./wheels/ is filled), so no zip lags the sources.
# One zip per platform (windows-x64, ..., see blender_manifest.toml); each serves both Blender
# versions: it carries the cp311 and the cp313 wheels of its platform.
extension: $(VENV)/.stamp
	$(VENV)/bin/python tools/build_extension.py

# The same build with the LTS venv's bpy, so `make test-lts` needs no .venv.
extension-lts: $(VENV_LTS)/.stamp
	$(VENV_LTS)/bin/python tools/build_extension.py

test: extension
	$(VENV)/bin/python -m pytest tests $(PYTEST_ARGS)

# The install tests are left out: they check that the bundled cholespy and libigl import.
FALLBACK_TESTS := tests/core tests/blender --ignore=tests/blender/test_install.py
# Both runs always happen; the target fails if either failed.
test-fallbacks: extension
	@status=0; for missing in cholespy libigl; do \
	    echo "=== LOGEXP_WITHOUT=$$missing"; \
	    LOGEXP_WITHOUT=$$missing $(VENV)/bin/python -m pytest $(FALLBACK_TESTS) $(PYTEST_ARGS) \
	        || status=1; \
	done; exit $$status

test-lts: extension-lts
	$(VENV_LTS)/bin/python -m pytest tests $(PYTEST_ARGS)

# The demo writes into out/demo and prints where.
demo: extension
	$(VENV)/bin/python -m scripts.demo

bench: extension
	$(VENV)/bin/python -m scripts.bench

bench-scale: extension
	$(VENV)/bin/python -m scripts.bench --only scale

# Reads the folder it is given; writes out/validate/report.json and worst.png.
validate: $(VENV)/.stamp
	$(VENV)/bin/python -m scripts.validate "$(DATA)"

clean:
	rm -rf dist out .bench .pytest_cache .ruff_cache
	find . -path ./.venv -prune -o -path ./.venv-lts -prune -o -path ./.git -prune -o \
	    -name __pycache__ -type d -print0 | xargs -0 rm -rf

distclean: clean
	rm -rf wheels $(VENV) $(VENV_LTS)

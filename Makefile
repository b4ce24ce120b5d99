# `make book` and `make test` are the two commands a reader needs; `make help` lists all of them.
# Every target creates .venv on first use and installs environment.lock (every package, build tools
# included, pinned with hashes) and rotref into it; with nothing changed, re-running is quick.
#
# Python: 3.11, 3.12 or 3.13. The first of python3.11, python3.12, python3.13, python3 on PATH is
# used, or the one you name: `make test PYTHON=/path/to/python3.13` (remove .venv to switch).
PYTHON ?= $(shell for p in python3.11 python3.12 python3.13 python3; do \
                    command -v $$p >/dev/null 2>&1 && { command -v $$p; break; }; done)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.rotref-installed
# pytest-xdist workers for `make test`: one per logical CPU (2 here); `make test JOBS=1` for one
JOBS ?= logical
PYTEST_ARGS ?=
# the lock tool, used by `make lock` only (installed into .cache/lock-tools, not into .venv)
UV_VERSION := 0.13.8

# Everything the tools write at run time stays inside the clone: caches, kernel files, temp files.
CACHE := $(CURDIR)/.cache
export MPLCONFIGDIR := $(CACHE)/matplotlib
export IPYTHONDIR := $(CACHE)/ipython
export JUPYTER_RUNTIME_DIR := $(CACHE)/jupyter/runtime
export JUPYTER_CONFIG_DIR := $(CACHE)/jupyter/config
export TMPDIR := $(CACHE)/tmp

PYVERSION = $$($(PY) -c 'import platform; print(platform.python_version())')
# PYTHON=... names the Python of a new .venv; say so when an existing .venv has another one
ifeq ($(origin PYTHON),command line)
CHECK_PY = @want=$$($(PYTHON) -c 'import platform; print(platform.python_version())'); have=$(PYVERSION); \
  [ "$$want" = "$$have" ] || echo "make: note: .venv has Python $$have, not $$want ($(PYTHON)); remove .venv to switch"
endif

.PHONY: setup help book test types reproduce vectors bench lock clean

# `make` alone: create/update .venv, then list the commands
setup: $(STAMP) help

help:
	@echo "make book       build the book: book/_build/html/index.html"
	@echo "make test       run every test and execute every notebook once (pytest -n $(JOBS))"
	@echo "make test-platforms  run reproduce --check, the peers chapter and the vectors self-check under other"
	@echo "                     OpenBLAS kernels, BLAS thread counts and Pythons"
	@echo "make reproduce  recompute the paper's tables: data/reproduction.csv, data/inconsistencies.csv"
	@echo "make vectors    rewrite the oracle's test vectors: data/vectors.json"
	@echo "make bench      benchmark the estimators (prints a table, writes nothing)"
	@echo "make pdf        the whole book as one PDF: book/_build/rotref.pdf (needs Chromium: /usr/bin/chromium)"
	@echo "make lock       re-resolve environment.txt + environment-build.txt into environment.lock (needs PyPI)"
	@echo "make clean      remove the built book, caches and temp files (keeps .venv)"
	@echo "Python for a new .venv: $(PYTHON) (override: make PYTHON=...)"
	@echo "Other commands: activate the environment first (. .venv/bin/activate), then python -m rotref --help"

$(STAMP): environment.lock pyproject.toml
	@mkdir -p $(TMPDIR)
	@if [ ! -x $(PY) ]; then \
	  if [ -z "$(PYTHON)" ]; then echo "make: no python3.11/3.12/3.13/python3 on PATH; name one: make PYTHON=..."; exit 1; fi; \
	  $(PYTHON) -c 'import sys; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 13))' || { \
	    echo "make: $(PYTHON) is Python $$($(PYTHON) -V 2>&1 | cut -d' ' -f2); rotref needs 3.11, 3.12 or 3.13 (make PYTHON=...)"; exit 1; }; \
	  echo "make: [setup 1/3] creating $(VENV) with $(PYTHON) (Python $$($(PYTHON) -V 2>&1 | cut -d' ' -f2))"; \
	  $(PYTHON) -m venv $(VENV) || exit 1; \
	else echo "make: [setup 1/3] $(VENV) exists (Python $(PYVERSION)); updating it from environment.lock"; fi
	@echo "make: [setup 2/3] installing the $$(grep -c '^[a-z0-9]' environment.lock) packages pinned in environment.lock;"
	@echo "      the first time this downloads about 230 MB (about 1 GB once installed) and takes 2-5 min;"
	@echo "      later runs take them from pip's cache. pip is silent for a minute or two while it unpacks them."
	$(PY) -m pip install --disable-pip-version-check --no-input --require-hashes -r environment.lock
	@echo "make: [setup 3/3] installing rotref itself (editable, with the locked setuptools)"
	@# -qq: errors only; hides setuptools' notice "Editable installation ... folders with the same name as
	@# your package may take precedence", which is informational (rotref/ here IS the package)
	$(PY) -m pip install -qq --disable-pip-version-check --no-input --no-deps --no-build-isolation -e .
	@touch $(STAMP)
	@echo "make: $(VENV) ready: Python $(PYVERSION), $$(du -sh $(VENV) | cut -f1) installed"

book: $(STAMP)
	$(CHECK_PY)
	@echo "make book: Python $(PYVERSION) in $(VENV)"
	@$(PY) -m rotref._book

test: $(STAMP)
	$(CHECK_PY)
	@mkdir -p $(TMPDIR)
	@echo "make test: Python $(PYVERSION) in $(VENV); $(words $(wildcard tests/test_*.py)) test files and $(words \
	  $(wildcard notebooks/*.md)) notebooks (each executed once), then the book built from them,"
	@echo "           and mypy over rotref/ (tests/test_types.py), with pytest-xdist -n $(JOBS) ($$($(PY) -c "import os; print(os.cpu_count())") CPUs here; about 4 min on 2 idle CPUs, about 6 min with one other CPU-bound process beside it)"
	$(PY) -m pytest -n $(JOBS) --dist loadgroup --no-loadscope-reorder -p no:cacheprovider \
	  --basetemp=$(CACHE)/pytest --durations=10 $(PYTEST_ARGS) tests

types: $(STAMP)
	$(PY) -m mypy

reproduce: $(STAMP)
	$(PY) -m rotref reproduce

vectors: $(STAMP)
	$(PY) -m rotref vectors --out data/vectors.json

bench: $(STAMP)
	$(PY) -m rotref bench

# Re-resolve the lock: every package of environment.txt + environment-build.txt and everything they
# need, for Python 3.11-3.13 on every platform (uv's universal mode; "fewest" picks one version of
# each package for all three Pythons), with the hashes of every file. Versions already in the lock are
# kept where they still fit; `make lock UPGRADE=1` takes the newest. Needs PyPI only.
lock:
	@$(CACHE)/lock-tools/bin/uv --version 2>/dev/null | grep -qx "uv $(UV_VERSION).*" || { \
	  echo "make lock: installing uv $(UV_VERSION) into .cache/lock-tools"; \
	  rm -rf $(CACHE)/lock-tools && $(PYTHON) -m venv $(CACHE)/lock-tools && \
	  $(CACHE)/lock-tools/bin/pip install --quiet --disable-pip-version-check uv==$(UV_VERSION); }
	UV_CACHE_DIR=$(CACHE)/uv $(CACHE)/lock-tools/bin/uv pip compile --quiet --universal \
	  --fork-strategy fewest --python-version 3.11 \
	  --generate-hashes --custom-compile-command "make lock" $(if $(UPGRADE),--upgrade) \
	  environment.txt environment-build.txt -o environment.lock
	@echo "make lock: environment.lock pins $$(grep -c '^[a-z0-9]' environment.lock) packages; run make to install them"

clean:
	rm -rf book/_build book/.build.log .pytest_cache .cache

# ---- targets of other work go below this line (issue 11: `make pdf`) ----

# --- make pdf: the whole book as one PDF, offline (single-page HTML printed by headless Chromium through
# Playwright, book/_ext/print_pdf.py). Needs /usr/bin/chromium; not part of `make test`. The notebooks
# are executed by `make book` first, so the single-page build finds them in the cache.
.PHONY: pdf
pdf: book
	@mkdir -p $(TMPDIR) $(MPLCONFIGDIR) $(JUPYTER_RUNTIME_DIR) book/_build
	@echo "make pdf: single-page HTML (book/_build/singlehtml), then printed by Chromium"
	@$(VENV)/bin/jupyter-book build . --config book/_config.yml --toc book/_toc.yml --path-output book \
	  --builder singlehtml -n --keep-going > book/_build/pdf.log 2>&1 || { tail -n 40 book/_build/pdf.log; \
	  echo "make pdf: single-page build FAILED (log: book/_build/pdf.log)"; exit 1; }
	$(PY) book/_ext/print_pdf.py book/_build/singlehtml/index.html book/_build/rotref.pdf

# --- make test-platforms (issue 17): reproduce --check, the peers chapter and the vectors self-check in a
# matrix of lanes: OpenBLAS kernels (OPENBLAS_CORETYPE, probed first; one the CPU lacks is skipped), 1 and 2
# BLAS threads, and Pythons 3.12 and 3.13 (pyenv; venvs from environment.lock in .cache/platforms). Not part
# of `make test`. Driver: rotref/_platforms.py (--help); summary: .cache/platforms/summary.md. Overrides:
#   make test-platforms KERNELS=native,Prescott,Haswell OTHER_KERNELS=0 THREADS=1 PYTHONS=3.13 CHECKS=vectors
#   make test-platforms LANES="current:Prescott:2 3.13:native:1"     (exactly these lanes)
KERNELS ?=
OTHER_KERNELS ?=
THREADS ?=
PYTHONS ?=
CHECKS ?=
LANES ?=
PLATFORMS_ARGS ?=
PLATFORMS_OPTS = $(strip $(if $(KERNELS),--kernels "$(KERNELS)") \
  $(if $(OTHER_KERNELS),--other-kernels $(OTHER_KERNELS)) $(if $(THREADS),--threads "$(THREADS)") \
  $(if $(filter command line environment,$(origin PYTHONS)),--pythons "$(PYTHONS)") \
  $(if $(CHECKS),--checks "$(CHECKS)") $(foreach l,$(LANES),--lane $(l)) $(PLATFORMS_ARGS))
.PHONY: test-platforms
test-platforms: $(STAMP)
	@mkdir -p $(TMPDIR)
	$(PY) -m rotref._platforms $(PLATFORMS_OPTS)

# Two commands: `make book` and `make test`. Both create .venv (Python 3.11) if it is missing and
# install environment.txt and rotref into it; re-running them with nothing changed is quick.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.rotref-installed
JB_FLAGS := --config book/_config.yml --toc book/_toc.yml --path-output book -n -W --keep-going

# Everything the tools write at run time stays inside the clone: caches, kernel files, temp files.
CACHE := $(CURDIR)/.cache
export MPLCONFIGDIR := $(CACHE)/matplotlib
export IPYTHONDIR := $(CACHE)/ipython
export JUPYTER_RUNTIME_DIR := $(CACHE)/jupyter/runtime
export JUPYTER_CONFIG_DIR := $(CACHE)/jupyter/config
export TMPDIR := $(CACHE)/tmp

.PHONY: book test reproduce vectors bench clean

$(STAMP): environment.txt pyproject.toml
	@mkdir -p $(TMPDIR)
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

book: $(STAMP)
	@mkdir -p $(TMPDIR) $(MPLCONFIGDIR) $(JUPYTER_RUNTIME_DIR)
	@$(VENV)/bin/jupyter-book build . $(JB_FLAGS) > book/.build.log 2>&1; status=$$?; \
	  tail -n 25 book/.build.log; \
	  if [ $$status -ne 0 ]; then \
	    for f in book/_build/html/reports/*.log; do [ -f "$$f" ] && { echo "=== $$f"; tail -n 60 "$$f"; }; done; \
	    echo "make book: FAILED (full log: book/.build.log)"; exit $$status; fi; \
	  echo "make book: book/_build/html/index.html"

test: $(STAMP)
	@mkdir -p $(TMPDIR) $(MPLCONFIGDIR) $(JUPYTER_RUNTIME_DIR)
	$(PY) -m pytest --nbmake --nbmake-timeout=300 -q -p no:cacheprovider --basetemp=$(CACHE)/pytest tests notebooks

reproduce: $(STAMP)
	$(PY) -m rotref reproduce

clean:
	rm -rf book/_build book/.build.log .pytest_cache .cache

# --- make pdf: the whole book as one PDF, offline (single-page HTML printed by headless Chromium through
# Playwright, book/_ext/print_pdf.py). Needs /usr/bin/chromium; not part of `make test`.
.PHONY: pdf
pdf: $(STAMP)
	@mkdir -p $(TMPDIR) $(MPLCONFIGDIR) $(JUPYTER_RUNTIME_DIR) book/_build
	@$(VENV)/bin/jupyter-book build . --config book/_config.yml --toc book/_toc.yml --path-output book \
	  --builder singlehtml -n --keep-going > book/_build/pdf.log 2>&1 || { tail -n 40 book/_build/pdf.log; \
	  echo "make pdf: single-page build FAILED (log: book/_build/pdf.log)"; exit 1; }
	$(PY) book/_ext/print_pdf.py book/_build/singlehtml/index.html book/_build/rotref.pdf

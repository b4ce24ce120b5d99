"""Test configuration.

* Property tests are derandomised, so that every run (and CI) tries the same examples and a failure is
  reproducible; run with HYPOTHESIS_PROFILE=explore for fresh random ones.
* Each notebook is executed once per run (``tests/test_notebooks.py``); the executed copy goes into
  the book's cache, from which the session fixture :func:`built_book` builds the HTML without executing
  anything again. Under pytest-xdist (``make test``: ``-n 2 --dist loadgroup``) the book's tests share
  the group ``book``, so one worker builds it once; the notebooks are spread over both workers and a
  file lock per notebook keeps a notebook from being executed twice.
"""

import os
import shutil
import uuid
from pathlib import Path

import pytest
from hypothesis import settings

from rotref import _book

# Hypothesis seeds some draws with literal constants it reads from the local modules already imported
# (hypothesis.internal.conjecture.providers._get_local_constants), so which rotref modules a worker
# happened to import before a property test would change its "derandomised" examples. Importing every
# rotref module here, before any test runs, makes the examples the same whatever the order of the tests
# or their spread over xdist workers.
import importlib  # noqa: E402
import pkgutil  # noqa: E402

import rotref  # noqa: E402

for _m in pkgutil.walk_packages(rotref.__path__, "rotref."):
    if _m.name not in ("rotref.__main__",):
        importlib.import_module(_m.name)

settings.register_profile("reproducible", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "reproducible"))

ROOT = Path(__file__).resolve().parent.parent
RUN_VAR = "ROTREF_TEST_RUN"

# caches, kernel files and temp files stay inside the clone even when pytest is run without make
_book.keep_caches_in_clone()


def pytest_configure(config):
    # One id per test run, shared with the xdist workers (they inherit the environment of the
    # controller, which configures before it starts them); names the per-run notebook markers.
    if not hasattr(config, "workerinput"):
        os.environ[RUN_VAR] = uuid.uuid4().hex


def pytest_unconfigure(config):
    if not hasattr(config, "workerinput") and os.environ.get(RUN_VAR):
        shutil.rmtree(_book.RUNS / os.environ[RUN_VAR], ignore_errors=True)


# The items that take longest (as `make test --durations` and `make book` report), started first so
# that both workers end together. A hint for the order only: nothing depends on it, and a name that
# no longer exists is ignored.
SLOW_FIRST = (
    "tests/test_notebooks.py::test_notebook_runs[monte_carlo]",
    "tests/test_vectors.py::test_committed_file_is_current",
    "tests/test_notebooks.py::test_notebook_runs[weighted_iteration]",
    "tests/test_notebooks.py::test_notebook_runs[equal_weight]",
    "tests/test_notebooks.py::test_notebook_runs[photogrammetry]",
    "tests/test_reproduce_weighted.py::test_meeting_reading_is_the_search_winner",
    "tests/test_reproduce.py::test_committed_files_equal_a_fresh_run",
    "tests/test_reproduce_circle.py::test_equal_weight_search_winner",
    "tests/test_notebooks.py::test_notebook_runs[equations]",
)


def pytest_collection_modifyitems(config, items):
    """Run order (xdist hands out work in this order with --no-loadscope-reorder): the slow items
    above, then the other notebooks, then the book's group (its notebooks are executed by then, or
    it executes them itself), then everything else in collection order."""
    def rank(item):
        nodeid = item.nodeid.split("@")[0]  # xdist appends "@group" to grouped items
        if nodeid in SLOW_FIRST:
            return (0, SLOW_FIRST.index(nodeid))
        if nodeid.startswith("tests/test_notebooks.py::test_notebook_runs["):
            return (1, 0)
        if item.get_closest_marker("xdist_group") is not None:
            return (2, 0)
        return (3, 0)

    items.sort(key=rank)  # stable: collection order within each rank


@pytest.fixture(scope="session")
def notebook_run() -> str:
    """Id of this test run (notebooks are executed once per id)."""
    return os.environ.setdefault(RUN_VAR, uuid.uuid4().hex)


@pytest.fixture(scope="session")
def built_book(notebook_run) -> Path:
    """``book/_build/html``, built once per session from notebooks executed in this run.

    Notebooks not yet executed by their own test are executed here (once); jupyter-book then takes
    every notebook from its cache (``--all``: every page re-read, so the HTML shows this run's outputs),
    with warnings as errors. Tests using it carry ``pytest.mark.xdist_group("book")``.
    """
    outcomes = _book.ensure_all_executed(_book.toc_notebooks(), notebook_run)
    failed = [o.name for o in outcomes if o.error is not None]
    if failed:
        pytest.fail(f"the book is not built: notebooks failed: {', '.join(failed)} (see their tests)",
                    pytrace=False)
    log = ROOT / ".cache" / "book-test.log"
    with open(os.devnull, "w") as sink:
        status = _book.build_html(force_all=True, out=sink, log_path=log)
    if status != 0:
        tail = "\n".join(log.read_text(encoding="utf-8", errors="replace").splitlines()[-80:])
        pytest.fail(f"jupyter-book failed (exit {status}); last lines of {log}:\n{tail}", pytrace=False)
    return _book.HTML

"""Test configuration.

* Property tests are derandomised, so that every run (and CI) tries the same examples and a failure is
  reproducible; run with HYPOTHESIS_PROFILE=explore for fresh random ones.
* Each notebook is executed once per run (``tests/test_notebooks.py``); the executed copy goes into
  the book's cache, from which the session fixture :func:`built_book` builds the HTML without executing
  anything again. Under pytest-xdist (``make test``: ``-n 2 --dist loadgroup``) the book's tests share
  the group ``book``, so one worker builds it once; the notebooks are spread over both workers and a
  file lock per notebook keeps a notebook from being executed twice.
* Progress: pytest prints a dot as each test ends, so a run whose first tests are notebooks of a minute
  or more would sit silent. :class:`SlowProgress` prints one line as each long item (every notebook,
  the slow tests of :data:`SLOW_FIRST`, the book's build) starts and one as it ends, with its outcome
  and duration; under xdist the controller prints them, from the workers' start and report events.
"""

import os
import re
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
        config.pluginmanager.register(SlowProgress(config), "rotref-slow-progress")


def pytest_unconfigure(config):
    if not hasattr(config, "workerinput") and os.environ.get(RUN_VAR):
        shutil.rmtree(_book.RUNS / os.environ[RUN_VAR], ignore_errors=True)


# The items that take longest (as `make test --durations` and `make book` report), started first so
# that both workers end together. A hint for the order only: nothing depends on it, and a name that
# no longer exists is ignored.
SLOW_FIRST = (
    "tests/test_types.py::test_mypy_is_clean",
    "tests/test_bench.py::test_compiled_twins_agree_with_rotref",
    "tests/test_reproduce.py::test_committed_files_agree_with_a_fresh_run",
    "tests/test_notebooks.py::test_notebook_runs[monte_carlo]",
    "tests/test_vectors.py::test_committed_file_is_current",
    "tests/test_notebooks.py::test_notebook_runs[weighted_iteration]",
    "tests/test_notebooks.py::test_notebook_runs[equal_weight]",
    "tests/test_notebooks.py::test_notebook_runs[photogrammetry]",
    "tests/test_reproduce_weighted.py::test_meeting_reading_is_the_search_winner",
    "tests/test_portability.py::test_no_status_or_verdict_depends_on_the_seed",
    "tests/test_reproduce_circle.py::test_equal_weight_search_winner",
    "tests/test_notebooks.py::test_notebook_runs[equations]",
)


NOTEBOOK_TEST = re.compile(r"tests/test_notebooks\.py::test_notebook_runs\[(?P<name>[^\]]+)\]")
BOOK_FILES = ("tests/test_book.py::", "tests/test_browser.py::")


class SlowProgress:
    """One line as each long item starts and one as it ends (registered on the controller only).

    Long items: every notebook's test, the tests of :data:`SLOW_FIRST`, and the first test of the
    book's group (its set-up builds the book). Everything else keeps pytest's dots.
    """

    def __init__(self, config):
        self.config = config
        self.book_announced = False
        self.shown = set()  # node ids whose start line was printed

    def label(self, nodeid: str) -> str | None:
        """What the progress line calls this test, or None for a test that is not shown."""
        base = nodeid.split("@")[0]  # xdist appends "@group" to grouped items
        match = NOTEBOOK_TEST.fullmatch(base)
        if match:
            return f"notebook {match.group('name')}"
        if base in SLOW_FIRST:
            return base
        return None

    def say(self, text: str) -> None:
        reporter = self.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is None or self.config.getoption("verbose") < 0:  # no terminal output, or -q
            return
        # pytest's dots do not end their line: end it, so that the line stands alone (the dots go on below)
        if getattr(getattr(reporter, "_tw", None), "width_of_current_line", 0):
            reporter.write("\n")
        reporter.write_line(f"rotref: {text}")

    def pytest_runtest_logstart(self, nodeid, location):
        label = self.label(nodeid)
        if label is None and not self.book_announced and nodeid.startswith(BOOK_FILES):
            self.book_announced = True
            label = "the book (executing what the notebook tests left, then jupyter-book)"
        if label is not None:
            self.shown.add(nodeid)
            self.say(f"started {label}")

    def pytest_runtest_logreport(self, report):
        if report.nodeid not in self.shown:
            return
        label = self.label(report.nodeid)
        if label is None:  # the book's first test: its set-up is the build
            if report.when == "setup":
                self.shown.discard(report.nodeid)
                self.say(f"the book: {'built' if report.passed else report.outcome} ({report.duration:.0f} s)")
            return
        if report.when == "call" or (report.when == "setup" and not report.passed):
            self.shown.discard(report.nodeid)
            self.say(f"{label}: {report.outcome} ({report.duration:.0f} s)")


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

"""Every notebook runs to the end (so every ``assert`` in it holds), executed the way the book executes it.

Each notebook is executed once per test run; the executed copy goes into the book's cache, where the
book-build test (``built_book`` in tests/conftest.py) finds it. ``pytest --nbmake notebooks/x.ipynb``
still runs one notebook on its own.
"""

import pytest

from rotref import _book

NOTEBOOKS = _book.all_notebooks()


def test_every_book_notebook_is_tested():
    assert set(_book.toc_notebooks()) <= set(NOTEBOOKS)
    assert len(NOTEBOOKS) >= 12


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, notebook_run):
    outcome = _book.ensure_executed(path, notebook_run)
    if outcome.error is not None:
        pytest.fail(f"{path.name} failed:\n{outcome.error}", pytrace=False)

"""Every notebook runs to the end, executed the way the book executes it.

The notebooks are MyST Markdown text notebooks (``notebooks/*.md``). Each is executed once per test
run; the executed copy goes into the book's cache, where the book-build test (``built_book`` in
tests/conftest.py) finds it. ``pytest --nbmake notebooks/x.md`` still runs one notebook on its own
(the root ``conftest.py`` hands nbmake an ``.ipynb`` copy under ``.cache/nbmake/``).
"""

import io
import sys

import pytest

from rotref import _book
from rotref._cli import for_stream

NOTEBOOKS = _book.all_notebooks()


def test_every_book_notebook_is_tested():
    assert set(_book.toc_notebooks()) <= set(NOTEBOOKS)
    assert len(NOTEBOOKS) >= 12


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, notebook_run):
    outcome = _book.ensure_executed(path, notebook_run)
    if outcome.error is not None:
        # IPython colours its tracebacks: keep the colours on a terminal, not in a piped or saved report
        pytest.fail(for_stream(f"{path.name} failed:\n{outcome.error}", sys.__stdout__), pytrace=False)


TEXT_NOTEBOOK = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---
# A title

```{code-cell} ipython3
x = 1
```

Some text.

+++

More text.

```{code-cell} ipython3
:tags: [hide-input]

assert x == 2, 'x is not 2'
```
"""


def test_text_notebooks_are_read_as_jupyter_book_reads_them(tmp_path):
    import nbformat

    path = tmp_path / "note.md"
    path.write_text(TEXT_NOTEBOOK, encoding="utf-8")
    nb = _book.read_notebook(path)
    assert [c.cell_type for c in nb.cells] == ["markdown", "code", "markdown", "markdown", "code"]
    assert nb.cells[4].metadata == {"tags": ["hide-input"]} and nb.metadata.kernelspec.name == "python3"
    copy = _book.write_ipynb(path, tmp_path / "build" / "note.ipynb")
    nbformat.validate(nbformat.read(copy, as_version=4))
    plain = tmp_path / "page.md"
    plain.write_text("# A page, not a notebook\n", encoding="utf-8")
    assert not _book.is_notebook(plain)
    with pytest.raises(ValueError, match="not a MyST Markdown text notebook"):
        _book.read_notebook(plain)


def test_every_notebook_is_a_text_notebook_without_outputs():
    assert not list((_book.ROOT / "notebooks").glob("*.ipynb"))
    for path in NOTEBOOKS:
        nb = _book.read_notebook(path)
        assert all(not c.get("outputs") for c in nb.cells), path.name
        assert any(c.cell_type == "code" for c in nb.cells), path.name


def test_a_failing_assert_fails_the_notebook(tmp_path):
    path = tmp_path / "failing.md"
    path.write_text(TEXT_NOTEBOOK, encoding="utf-8")
    executed, outcome = _book.execute(path)
    assert outcome.error is not None and "x is not 2" in outcome.error
    plain = for_stream(outcome.error, io.StringIO())  # the report as a pipe or a file gets it: no colour codes
    assert "x is not 2" in plain and "\x1b" not in plain
    assert executed.cells[1].execution_count == 1


def test_each_notebook_is_executed_once_per_run(tmp_path, monkeypatch):
    calls = []

    def fake_execute(path):
        calls.append(path.name)
        return None, _book.Outcome(path.name, 1.0, None if path.stem == "good" else "boom")

    monkeypatch.setattr(_book, "execute", fake_execute)
    monkeypatch.setattr(_book, "store", lambda *args: None)
    monkeypatch.setattr(_book, "RUNS", tmp_path / "runs")
    good, bad = tmp_path / "good.md", tmp_path / "bad.md"
    for _ in range(2):
        assert _book.ensure_executed(good, "run-a").error is None
        assert _book.ensure_executed(bad, "run-a").error == "boom"
    assert [o.name for o in _book.ensure_all_executed([good, bad], "run-a")] == ["good.md", "bad.md"]
    assert calls == ["good.md", "bad.md"]
    _book.ensure_executed(good, "run-b")  # a new run executes again
    assert calls == ["good.md", "bad.md", "good.md"]


def test_long_items_get_a_progress_line(pytestconfig):
    # `make test` prints a line as each notebook (and each slow test) starts and ends: not the others
    import conftest

    progress = conftest.SlowProgress(pytestconfig)
    assert progress.label("tests/test_notebooks.py::test_notebook_runs[peers]") == "notebook peers"
    assert progress.label("tests/test_notebooks.py::test_notebook_runs[record]@book") == "notebook record"
    assert progress.label(conftest.SLOW_FIRST[1]) == conftest.SLOW_FIRST[1]
    assert progress.label("tests/test_cli.py::test_version") is None

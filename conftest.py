"""``pytest --nbmake notebooks/x.md``: nbmake runs the MyST Markdown text notebooks too.

nbmake collects ``.ipynb`` files only. With ``--nbmake``, every text notebook given (or found under a
directory given) is written as an ``.ipynb`` file under ``.cache/nbmake/`` (the same relative path,
inside the clone; :func:`rotref._book.write_ipynb`, myst-nb's reader) and run by nbmake from there,
reported under the ``.md`` file's name. ``make test`` does not use this: it executes the notebooks
through ``tests/test_notebooks.py``.
"""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent
BUILD = ROOT / ".cache" / "nbmake"


def pytest_collect_file(file_path: Path, parent: pytest.Collector):
    if not getattr(parent.config.option, "nbmake", False) or file_path.suffix != ".md":
        return None
    if "_build" in file_path.parts or ".cache" in file_path.parts:
        return None
    from rotref import _book

    if not _book.is_notebook(file_path):
        return None
    return TextNotebookFile.from_parent(parent, path=file_path)


try:
    from nbmake.pytest_items import NotebookFile, NotebookItem
except ImportError:  # nbmake not installed: --nbmake is not an option then, and nothing is collected
    pass
else:
    class TextNotebookItem(NotebookItem):
        """nbmake's item for the ``.ipynb`` copy of one text notebook."""

        def runtest(self):
            from rotref import _book

            source = Path(self.filename)
            try:
                relative = source.resolve().relative_to(ROOT)
            except ValueError as exc:
                raise ValueError(f"{source}: a text notebook outside the clone ({ROOT})") from exc
            self.filename = str(_book.write_ipynb(source, BUILD / relative.with_suffix(".ipynb")))
            try:
                super().runtest()
            finally:
                self.filename = str(source)

    class TextNotebookFile(NotebookFile):
        def collect(self):
            yield TextNotebookItem.from_parent(self, filename=str(self.path))

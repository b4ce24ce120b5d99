"""The book builds offline with warnings as errors, has every chapter and loads nothing from another host.

The build is the session fixture ``built_book`` (tests/conftest.py): the notebooks executed once in
this run, then jupyter-book with ``-n -W --keep-going``.
"""

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.xdist_group("book")


def toc_files():
    toc = yaml.safe_load((ROOT / "book" / "_toc.yml").read_text())
    files = [toc["root"]]
    for part in toc.get("parts", []):
        files += [c["file"] for c in part["chapters"]]
    return files


@pytest.fixture(scope="module")
def built(built_book):
    return built_book


def test_every_chapter_is_built(built):
    for f in toc_files():
        assert (built / f"{f}.html").is_file(), f
    assert (built / "index.html").is_file()


def test_first_page_has_scoreboard_and_math(built):
    page = (built / "notebooks" / "intro.html").read_text(encoding="utf-8")
    assert "rotref-scoreboard" in page
    method = (built / "book" / "method.html").read_text(encoding="utf-8")
    assert "_static/mathjax/tex-chtml.js" in method


LOADS = re.compile(r"""<(?:script|img|iframe|source|video|audio)[^>]*\ssrc=["']([^"']+)["']"""
                   r"""|<link[^>]*\shref=["']([^"']+)["']""", re.I)
CSS_URL = re.compile(r"""(?:url\(\s*["']?|@import\s+["'])([^"')]+)""", re.I)


def test_no_page_loads_from_another_host(built):
    offenders = []
    for path in built.rglob("*"):
        if path.suffix not in (".html", ".css", ".js") or not path.is_file():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        urls = []
        if path.suffix == ".html":
            urls = [a or b for a, b in LOADS.findall(text)]
        elif path.suffix == ".css":
            urls = CSS_URL.findall(text)
        for url in urls:
            if re.match(r"^(https?:)?//", url.strip()):
                offenders.append(f"{path.relative_to(built)}: {url}")
    assert offenders == []


def test_book_build_executes_nothing_itself(built):
    # every notebook comes from the cache filled by this run's notebook tests: one execution per
    # notebook per run, and no kernel (nor ipykernel's TCP warning) in the build log
    from rotref import _book

    log = (ROOT / ".cache" / "book-test.log").read_text(encoding="utf-8")
    notebooks = _book.toc_notebooks()
    for path in notebooks:
        assert f"{path}: Using cached notebook" in log, path.name
    assert "Executing notebook" not in log
    assert "without encryption" not in log
    assert "WARNING" not in log


def test_build_output_is_plain_when_not_a_terminal():
    import io

    from rotref import _book

    out, log = io.StringIO(), io.StringIO()
    tee = _book._Tee(out, log)
    tee.feed("\x1b[01mreading sources... \x1b[39;49;00m[ 50%] a\r")
    tee.feed("reading sources... [100%] b\n\x1b[32mbuild succeeded.\x1b[0m")
    tee.close()
    expected = "reading sources... [ 50%] a\nreading sources... [100%] b\nbuild succeeded.\n"
    assert out.getvalue() == expected and log.getvalue() == expected

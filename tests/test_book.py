"""The book builds offline with warnings as errors, has every chapter and loads nothing from another host."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
HTML = ROOT / "book" / "_build" / "html"
JB = Path(sys.executable).parent / "jupyter-book"


def toc_files():
    toc = yaml.safe_load((ROOT / "book" / "_toc.yml").read_text())
    files = [toc["root"]]
    for part in toc.get("parts", []):
        files += [c["file"] for c in part["chapters"]]
    return files


@pytest.fixture(scope="module")
def built():
    cmd = [str(JB), "build", ".", "--config", "book/_config.yml", "--toc", "book/_toc.yml",
           "--path-output", "book", "-n", "-W", "--keep-going"]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return HTML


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

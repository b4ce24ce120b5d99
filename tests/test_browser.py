"""The built book in a real browser (headless Debian Chromium through Playwright): MathJax typeset
every formula, no table cell is cut off at 1280 px, and every in-book link resolves.

Skipped, with the reason, where /usr/bin/chromium is absent (``.ci/run`` installs it from Debian's
packages when it can). No browser is downloaded: Playwright is pointed at the system Chromium.
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
import yaml

CHROMIUM = Path("/usr/bin/chromium")
ROOT = Path(__file__).resolve().parent.parent

pytestmark = [
    pytest.mark.xdist_group("book"),
    pytest.mark.skipif(not CHROMIUM.exists(), reason="no /usr/bin/chromium: install Debian's chromium package "
                       "(apt-get install chromium) to run the browser tests"),
]


def toc_pages():
    toc = yaml.safe_load((ROOT / "book" / "_toc.yml").read_text(encoding="utf-8"))
    files = [toc["root"]]
    for part in toc.get("parts", []):
        files += [c["file"] for c in part["chapters"]]
    return files


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM),
                              args=["--no-sandbox", "--disable-gpu", "--disable-background-networking"])
        yield b
        b.close()


@pytest.fixture(scope="module")
def pages(built_book, browser):
    """{page: (url, data)} for every chapter, loaded once at 1280 px after MathJax finished."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    out = {}
    for f in toc_pages():
        path = built_book / f"{f}.html"
        assert path.is_file(), f"{f}.html was not built"
        page.goto(path.as_uri(), wait_until="load")
        page.wait_for_function("() => !window.MathJax || (MathJax.startup && MathJax.startup.promise)",
                               timeout=30000)
        page.evaluate("() => window.MathJax && MathJax.startup.promise")
        out[f] = dict(url=page.url, math=page.evaluate(MATH_JS), tables=page.evaluate(TABLES_JS),
                      links=page.evaluate(LINKS_JS), unlinked=page.evaluate(UNLINKED_JS, sorted(register_ids())))
    context.close()
    return out


MATH_JS = r"""() => {
  const article = document.querySelector('article') || document.body;
  const maths = [...article.querySelectorAll('.math')];
  const untypeset = maths.filter(m => !m.querySelector('mjx-container')).map(m => m.textContent.slice(0, 80));
  const errors = [...article.querySelectorAll('mjx-merror')].map(e => e.textContent.slice(0, 80));
  const clone = article.cloneNode(true);
  clone.querySelectorAll('pre, code, script, style, mjx-container, .highlight, kbd, samp').forEach(n => n.remove());
  const text = clone.textContent;
  return {n: maths.length, untypeset, errors, text};
}"""

TABLES_JS = r"""() => {
  const article = document.querySelector('article') || document.body;
  const vw = document.documentElement.clientWidth;
  const bad = [];
  let n = 0;
  for (const table of article.querySelectorAll('table')) {
    if (!table.offsetParent) continue;            // not displayed (e.g. folded under a closed toggle)
    n += 1;
    let scroller = null, right = vw;
    for (let a = table.parentElement; a && a !== document.body; a = a.parentElement) {
      const ov = getComputedStyle(a).overflowX;
      if (ov === 'auto' || ov === 'scroll') { scroller = a; break; }
      if (ov === 'hidden' || ov === 'clip') right = Math.min(right, a.getBoundingClientRect().right);
    }
    if (scroller && scroller.scrollWidth > scroller.clientWidth) continue;   // scrolls in its own box
    if (scroller) right = Math.min(right, scroller.getBoundingClientRect().right);
    for (const cell of table.querySelectorAll('td, th')) {
      const r = cell.getBoundingClientRect();
      if (r.width > 0 && r.right > right + 1) {
        bad.push(`${(table.querySelector('caption') || {}).textContent || 'table'}: cell "${cell.textContent.trim().slice(0, 30)}" ends at ${Math.round(r.right)} px > ${Math.round(right)} px`);
        break;
      }
    }
  }
  return {n, bad};
}"""

LINKS_JS = r"""() => [...document.querySelectorAll('a[href]')].map(a => a.href)"""

UNLINKED_JS = r"""(ids) => {
  const valid = new Set(ids);
  const article = document.querySelector('article') || document.body;
  const walker = document.createTreeWalker(article, NodeFilter.SHOW_TEXT);
  const out = [];
  for (let t = walker.nextNode(); t; t = walker.nextNode()) {
    if (t.parentElement.closest('a, code, pre, script, style, mjx-container, .highlight')) continue;
    for (const m of t.textContent.matchAll(/(?<![A-Za-z0-9_#\/.])([A-Z]\d{2})(?![A-Za-z0-9_])/g)) {
      if (valid.has(m[1])) out.push(`${m[1]} in "${t.textContent.trim().slice(0, 60)}"`);
    }
  }
  return out;
}"""


def register_ids() -> set[str]:
    import csv

    with (ROOT / "data" / "inconsistencies.csv").open(encoding="utf-8", newline="") as fh:
        return {r["id"] for r in csv.DictReader(fh)}


@lru_cache(maxsize=None)
def ids_of(path: Path) -> frozenset:
    text = path.read_text(encoding="utf-8", errors="replace")
    return frozenset(re.findall(r"""\s(?:id|name)\s*=\s*["']([^"']+)["']""", text))


def test_every_chapter_loads_with_math(pages):
    assert set(pages) == set(toc_pages())
    assert pages["book/method"]["math"]["n"] > 5
    assert pages["notebooks/equations"]["math"]["n"] > 32   # two display forms per equation, at least


def test_mathjax_typeset_every_formula(pages):
    problems = []
    for f, p in pages.items():
        m = p["math"]
        if m["untypeset"]:
            problems.append(f"{f}: {len(m['untypeset'])} formulas not typeset, e.g. {m['untypeset'][0]!r}")
        if m["errors"]:
            problems.append(f"{f}: MathJax errors {m['errors'][:3]}")
        for raw in (r"\frac", r"\(", r"\[", "$$", r"\begin{", r"\sqrt", r"\left"):
            if raw in m["text"]:
                at = m["text"].index(raw)
                problems.append(f"{f}: raw {raw!r} in the text: {m['text'][max(0, at - 40):at + 40]!r}")
        dollars = re.findall(r".{0,40}\$.{0,40}", m["text"])
        if dollars:
            problems.append(f"{f}: raw $ in the text: {dollars[0]!r}")
    assert problems == []


def test_no_table_cell_cut_off_at_1280px(pages):
    bad = [f"{f}: {b}" for f, p in pages.items() for b in p["tables"]["bad"]]
    assert sum(p["tables"]["n"] for p in pages.values()) > 10
    assert bad == []


def test_every_in_book_link_resolves(pages, built_book):
    root = built_book.resolve()
    broken = []
    checked = 0
    for f, p in pages.items():
        for href in p["links"]:
            parts = urlsplit(href)
            if parts.scheme != "file":
                continue       # links to other hosts (DOIs, the references) are not the book's
            target = Path(unquote(parts.path))
            if target.is_dir():
                target = target / "index.html"
            checked += 1
            if not target.exists():
                broken.append(f"{f}: {href} (no such file)")
                continue
            if root not in target.resolve().parents:
                broken.append(f"{f}: {href} (outside the built book)")
                continue
            frag = unquote(parts.fragment)
            if frag and target.suffix == ".html" and frag not in ids_of(target):
                broken.append(f"{f}: {href} (no anchor #{frag})")
    assert checked > 100
    assert broken == []


def test_register_ids_are_links(pages, built_book):
    """Every register id mentioned in a chapter's text is a link to its entry on the register page."""
    unlinked = [f"{f}: {u}" for f, p in pages.items() for u in p["unlinked"]]
    assert unlinked == []
    register = (built_book / "notebooks" / "register.html").resolve().as_uri()
    linked = {href.split("#", 1)[1] for p in pages.values() for href in p["links"]
              if href.startswith(register + "#")}
    id_like = {a for a in linked if re.fullmatch(r"[A-Z]\d{2}", a)}
    assert id_like <= register_ids()          # never a link to an id the register does not have
    assert len(id_like) > 40

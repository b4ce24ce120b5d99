"""The built book in a real browser (headless Debian Chromium through Playwright), read as a reader's eye
would: MathJax typeset every formula; at 1280 px no table, figure, equation box or code box is wider than
its column (a table fits without scrolling; a formula may scroll inside its own box); at 390 px the page
never scrolls sideways; no page logs a console error; axe-core (axe-playwright-python's bundled
axe.min.js, offline) finds no serious or critical violation, colour contrast included, in the light and
the dark theme; the front page's first screen (1280 x 800) holds the headline and its figure; every
in-book link resolves.

One browser, one page: each chapter is loaded once and every check runs on that load (the theme is
switched by pydata-sphinx-theme's ``data-theme`` attribute, the width by resizing the viewport).
axe's contrast rule runs on one element per distinct combination of text colour, size, weight and
background stack (the rule's verdict depends on nothing else), and MathJax's glyph markup is replaced
by a one-letter stand-in of the same colour before axe runs, which keeps the whole check near a minute.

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


def _axe_script() -> str:
    axe = pytest.importorskip("axe_playwright_python")
    return (Path(axe.__file__).parent / "axe.min.js").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def pages(built_book, browser):
    """{page: data} for every chapter, each loaded once (1280 x 800, light theme) after MathJax finished;
    then the checks at 390 px and, last (they alter the page), axe in the light and the dark theme."""
    axe = _axe_script()
    context = browser.new_context(viewport={"width": 1280, "height": 800}, color_scheme="light")
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    out = {}
    for f in toc_pages():
        path = built_book / f"{f}.html"
        assert path.is_file(), f"{f}.html was not built"
        errors.clear()
        page.set_viewport_size({"width": 1280, "height": 800})
        page.goto(path.as_uri(), wait_until="load")
        page.wait_for_function("() => !window.MathJax || (MathJax.startup && MathJax.startup.promise)",
                               timeout=30000)
        page.evaluate("() => window.MathJax && MathJax.startup.promise")
        data = dict(url=page.url, math=page.evaluate(MATH_JS), tables=page.evaluate(TABLES_JS),
                    links=page.evaluate(LINKS_JS), unlinked=page.evaluate(UNLINKED_JS, sorted(register_ids())),
                    wide=page.evaluate(WIDE_JS), headline=page.evaluate(HEADLINE_JS))
        page.set_viewport_size({"width": 390, "height": 800})
        data["sideways"] = page.evaluate(SIDEWAYS_JS)
        data["phone_figures"] = page.evaluate(PHONE_FIGURES_JS)
        page.set_viewport_size({"width": 1280, "height": 800})
        data["errors"] = list(errors)     # what the page itself logged (axe's own requests come after)
        page.evaluate(axe)
        page.evaluate(STANDIN_JS)
        page.add_style_tag(content="*, *::before, *::after { transition: none !important; }")  # no mid-fade colours
        data["axe"] = {}
        for theme in ("light", "dark"):
            page.evaluate("(t) => { document.documentElement.dataset.theme = t; }", theme)
            page.evaluate(SAMPLE_JS)
            found = page.evaluate(AXE_JS, theme == "light")
            data["axe"][theme] = found
        out[f] = data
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

WIDE_JS = r"""() => {
  // every table, figure, picture, display formula and code box: its box ends inside the article's column;
  // a table also fits without scrolling (a formula or a code box may scroll inside its own box)
  const art = document.querySelector('article.bd-article') || document.querySelector('main') || document.body;
  const right = art.getBoundingClientRect().right;
  const bad = [];
  const sel = 'table, figure, img, mjx-container[display="true"], div.math, pre, div.cell_output > *, .rotref-table-scroll';
  for (const el of art.querySelectorAll(sel)) {
    if (!el.offsetParent) continue;                  // not displayed (folded under a closed toggle)
    if (el.closest('details:not([open]) > :not(summary)')) continue;
    const r = el.getBoundingClientRect();
    if (r.width === 0) continue;
    let scroller = null;
    for (let a = el.parentElement; a && a !== art; a = a.parentElement) {
      const ov = getComputedStyle(a).overflowX;
      if (ov === 'auto' || ov === 'scroll') { scroller = a; break; }
    }
    const name = el.tagName.toLowerCase() + (el.className && typeof el.className === 'string' ? '.' + el.className.split(' ')[0] : '');
    const what = `${name} "${(el.textContent || el.getAttribute('alt') || '').trim().replace(/\s+/g, ' ').slice(0, 40)}"`;
    const box = scroller ? scroller.getBoundingClientRect() : r;
    if (box.right > right + 1) { bad.push(`${what} ends at ${Math.round(box.right)} px, the column at ${Math.round(right)} px`); continue; }
    if (el.tagName === 'TABLE') {
      const sc = scroller && scroller.scrollWidth > scroller.clientWidth + 1 ? scroller : null;
      if (sc) bad.push(`${what}: ${sc.scrollWidth - sc.clientWidth} px of the table hidden, to scroll to at 1280 px`);
    }
  }
  return bad;
}"""

PHONE_FIGURES_JS = r"""() => {
  // every picture shown at 390 px: its file's width and the width it is shown at (a figure drawn for a
  // wider screen shrinks until its text cannot be read)
  const article = document.querySelector('article') || document.body;
  return [...article.querySelectorAll('img')].filter(i => i.offsetParent && i.naturalWidth > 0)
    .map(i => ({src: i.getAttribute('src').split('/').pop().slice(0, 16), natural: i.naturalWidth,
                shown: i.getBoundingClientRect().width,
                headline: !!i.closest('#headline-figure'), twin: !!i.closest('.rotref-narrow-only')}));
}"""

SIDEWAYS_JS = r"""() => {
  const over = document.documentElement.scrollWidth - document.documentElement.clientWidth;
  if (over <= 1) return null;
  const vw = document.documentElement.clientWidth;
  for (const el of document.body.querySelectorAll('*')) {
    const r = el.getBoundingClientRect();
    if (r.right <= vw + 1 || r.width === 0) continue;
    let clipped = false;
    for (let a = el.parentElement; a && a !== document.body; a = a.parentElement) {
      if (getComputedStyle(a).overflowX !== 'visible') { clipped = true; break; }
    }
    if (!clipped) return `${over} px wider than the screen; e.g. ${el.tagName.toLowerCase()} "${el.textContent.trim().slice(0, 50)}"`;
  }
  return `${over} px wider than the screen`;
}"""

HEADLINE_JS = r"""() => {
  const fold = window.innerHeight;
  const at = (sel) => {
    const el = document.querySelector(sel);
    if (!el) return {present: false};
    const r = el.getBoundingClientRect();
    return {present: true, top: Math.round(r.top + window.scrollY), bottom: Math.round(r.bottom + window.scrollY),
            height: Math.round(r.height), fold};
  };
  return {headline: at('#headline'), figure: at('#headline-figure')};
}"""

STANDIN_JS = r"""() => {
  // MathJax's glyph markup (thousands of elements a page) gives axe nothing to judge but slows it
  // tenfold; a one-letter stand-in keeps the formula's colour and size for the contrast rule
  for (const m of document.querySelectorAll('mjx-container')) {
    const s = document.createElement('span');
    s.textContent = 'x';
    m.replaceWith(s);
  }
}"""

SAMPLE_JS = r"""() => {
  // one element per distinct (colour, size, weight, shadow, background stack): what the contrast rule judges
  document.querySelectorAll('[data-rotref-axe]').forEach(e => e.removeAttribute('data-rotref-axe'));
  const seen = new Set(), stack = new Map();
  const bg = (el) => {
    if (!el) return '';
    if (stack.has(el)) return stack.get(el);
    const cs = getComputedStyle(el);
    let me = '';
    if (cs.backgroundColor !== 'rgba(0, 0, 0, 0)' || cs.backgroundImage !== 'none') me = cs.backgroundColor + cs.backgroundImage;
    if (cs.opacity !== '1') me += ' opacity ' + cs.opacity;
    const v = bg(el.parentElement) + (me ? '/' + me : '');
    stack.set(el, v);
    return v;
  };
  for (const el of document.body.querySelectorAll('*')) {
    if (![...el.childNodes].some(c => c.nodeType === 3 && c.textContent.trim())) continue;
    const cs = getComputedStyle(el);
    const key = [cs.color, cs.fontSize, cs.fontWeight, cs.textShadow, bg(el)].join('|');
    if (!seen.has(key)) { seen.add(key); el.setAttribute('data-rotref-axe', ''); }
  }
  return seen.size;
}"""

AXE_JS = r"""async (all) => {
  const pick = (r) => r.violations.filter(v => v.impact === 'serious' || v.impact === 'critical')
    .map(v => `${v.id} (${v.impact}, ${v.nodes.length}x): ${v.nodes.slice(0, 2).map(n => n.target.join(' ') + ' - ' +
      ((n.any[0] || n.all[0] || n.none[0] || {}).message || '')).join('; ')}`.slice(0, 400));
  const found = pick(await axe.run({include: [['[data-rotref-axe]']]},
                                   {runOnly: ['color-contrast'], resultTypes: ['violations'], preload: false}));
  if (all)   // the other rules do not depend on the theme: once, on the light one
    found.push(...pick(await axe.run(document, {rules: {'color-contrast': {enabled: false}}, resultTypes: ['violations'], preload: false})));
  return found;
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


def test_nothing_wider_than_its_column_at_1280px(pages):
    bad = [f"{f}: {b}" for f, p in pages.items() for b in p["wide"]]
    assert bad == []


def test_no_sideways_scroll_at_390px(pages):
    bad = [f"{f}: {p['sideways']}" for f, p in pages.items() if p["sideways"]]
    assert bad == []


def test_figures_readable_at_390px(pages):
    """At 390 px every picture is shown at half its own width or more: the book's figures are drawn
    5.4 in wide with 12 pt text (tests/test_plots.py holds the text at 10 px or more on a phone), so a
    picture drawn for a wider screen shows here; the front page shows the headline figure's stacked
    twin instead of the side-by-side form."""
    bad = [f"{f}: {i['src']} {i['natural']} px shown at {i['shown']:.0f} px" for f, p in pages.items()
           for i in p["phone_figures"] if i["shown"] < 0.5 * i["natural"]]
    assert bad == []
    front = pages[toc_pages()[0]]["phone_figures"]
    assert any(i["twin"] for i in front) and not any(i["headline"] for i in front)


def test_no_console_errors(pages):
    bad = [f"{f}: {e}" for f, p in pages.items() for e in p["errors"]]
    assert bad == []


@pytest.mark.parametrize("theme", ["light", "dark"])
def test_no_serious_accessibility_violations(pages, theme):
    bad = [f"{f}: {v}" for f, p in pages.items() for v in p["axe"][theme]]
    assert bad == []


def test_front_page_first_screen_holds_the_headline_and_its_figure(pages):
    """The front page at 1280 x 800: the element ``#headline`` (the finding in a few sentences) and
    ``#headline-figure`` (its picture) are present and end above the fold, without scrolling."""
    first = pages[toc_pages()[0]]["headline"]
    for key, sel in (("headline", "#headline"), ("figure", "#headline-figure")):
        box = first[key]
        assert box["present"], f"the front page has no {sel} element (the headline's stable id)"
        assert box["height"] > 0, f"{sel} is not displayed"
        assert box["bottom"] <= box["fold"], (f"{sel} ends at {box['bottom']} px, below the first screen "
                                              f"({box['fold']} px at 1280 px)")

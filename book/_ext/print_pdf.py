"""Print the single-page HTML book to a PDF with headless Chromium (``make pdf``).

Usage: ``python book/_ext/print_pdf.py book/_build/singlehtml/index.html book/_build/rotref.pdf``

Playwright (pinned in environment.txt) drives the system browser ``/usr/bin/chromium``; nothing is
downloaded and no network is used. The page is printed after MathJax has typeset every formula and with
every folded table opened, in A4 with the book's print CSS (no scrollbars, wrapped cells), and:

* a title page: the book's title and author (book/_config.yml), rotref's version, the build date and
  commit, and the paper reproduced with its authors, journal, year and DOI (book/references.bib, entry
  ``lu2021``: the one home of the citation);
* page numbers in the footer ("page N of M");
* table and figure numbers prefixed by their chapter ("Table 4.2"), as the chapters are numbered;
* no code-cell toggles, no page-contents block, no navigation.

Exits 2 with one line on stderr if the input or the browser is missing.
"""

from __future__ import annotations

import datetime
import html
import re
import subprocess
import sys
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
BOOK = Path(__file__).resolve().parents[1]
ROOT = BOOK.parent
PAPER_KEY = "lu2021"

# numbers each caption by its chapter: the chapter of a caption is the nearest preceding top-level
# section heading that carries a section number ("4. Resection ..."); captions before any keep theirs
CHAPTER_NUMBERS_JS = r"""
() => {
  let chapter = null, changed = 0;
  const walker = document.createTreeWalker(document.querySelector('main') || document.body,
                                           NodeFilter.SHOW_ELEMENT);
  for (let e = walker.currentNode; e; e = walker.nextNode()) {
    if (/^H[12]$/.test(e.tagName)) {
      const m = (e.textContent || '').trim().match(/^(\d+)\.\s/);
      if (m) chapter = m[1];
    } else if (e.classList && e.classList.contains('rotref-tabnum') && chapter && e.dataset.local) {
      e.textContent = `Table ${chapter}.${e.dataset.local}.`; changed++;   // rotref.tables' own captions
    } else if (e.classList && e.classList.contains('caption-number') && chapter) {
      // a number Sphinx already gave per chapter ("Figure 4.1", numfig by section) is kept as it is
      const m = e.textContent.match(/^(Table|Fig\.|Figure|Listing)\s+(\d+)(?![.\d])(.*)$/s);
      if (m) { e.textContent = `${m[1]} ${chapter}.${m[2]}${m[3]}`; changed++; }
    }
  }
  return changed;
}
"""

PRINT_CSS = """
@media print {
  .bd-sidebar-secondary, .bd-sidebar-primary, .bd-header, .bd-footer, .bd-footer-article,
  .prev-next-area, .header-article, .onlyprint, nav.bd-toc, #pst-back-to-top,
  .bd-header-article, .rotref-pagetoc, details.hide.above-input > summary, .toggle-details__summary,
  div.cell.tag_hide-input > .cell_input, div.cell.tag_remove-input > .cell_input,
  .cell details.above-input, button.toggle-button, .toggle-hidden { display: none !important; }
  /* the theme hides the article's first heading in print, for the print header (.onlyprint) that the
     title page replaces: without this the front page would lose its title */
  .bd-main .bd-content .bd-article h1:first-of-type { display: block !important; }
  /* every chapter starts on a new page (singlehtml marks each document with an empty span) */
  span[id^="document-"] + section { break-before: page; page-break-before: always; }
  /* a long table may break between rows (the theme keeps every table whole, which leaves a blank page
     before any table longer than what is left of the page); a row never breaks */
  .bd-main .bd-content table { break-inside: auto !important; page-break-inside: auto !important; }
  .bd-main .bd-content table tr { break-inside: avoid; page-break-inside: avoid; }
  .rotref-titlepage { page-break-after: always; break-after: page; padding-top: 30mm; }
  .rotref-titlepage h1 { font-size: 24pt; margin-bottom: 6mm; }
  .rotref-titlepage p { font-size: 11pt; margin: 2mm 0; }
}
"""


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: print_pdf.py INDEX.html OUT.pdf", file=sys.stderr)
        return 2
    src, out = Path(argv[0]).resolve(), Path(argv[1]).resolve()
    if not src.is_file():
        print(f"print_pdf: {src} does not exist (build the singlehtml book first)", file=sys.stderr)
        return 2
    if not Path(CHROMIUM).exists():
        print(f"print_pdf: {CHROMIUM} not found (apt-get install chromium)", file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    redirect = re.search(r'http-equiv="Refresh" content="0; url=([^"]+)"', src.read_text(encoding="utf-8"))
    if redirect:  # jupyter-book's index.html only points at the root page, which holds the whole book;
        # that page's links are written relative to the output's root, so print a copy placed there
        page_file = (src.parent / redirect.group(1)).resolve()
        src = src.parent / "_whole_book.html"
        src.write_text(page_file.read_text(encoding="utf-8"), encoding="utf-8")

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM,
                                    args=["--no-sandbox", "--disable-gpu", "--disable-background-networking"])
        page = browser.new_page(viewport={"width": 1100, "height": 1400})
        page.goto(src.as_uri(), wait_until="load", timeout=120000)
        page.wait_for_function("() => !window.MathJax || (MathJax.startup && MathJax.startup.promise)",
                               timeout=60000)
        page.evaluate("() => window.MathJax && MathJax.startup.promise")
        page.evaluate("() => document.querySelectorAll('details.rotref-table-all').forEach(d => { d.open = true; })")
        page.add_style_tag(content=PRINT_CSS)
        page.evaluate("(h) => { const m = document.querySelector('main') || document.body;"
                      " m.insertAdjacentHTML('afterbegin', h); }", title_page())
        page.evaluate(CHAPTER_NUMBERS_JS)
        page.emulate_media(media="print")
        out.parent.mkdir(parents=True, exist_ok=True)
        page.pdf(path=str(out), format="A4", print_background=True, display_header_footer=True,
                 header_template="<span></span>",
                 footer_template='<div style="font-size:8pt;width:100%;text-align:center;color:#444">'
                                 'page <span class="pageNumber"></span> of <span class="totalPages"></span></div>',
                 margin={"top": "14mm", "bottom": "16mm", "left": "12mm", "right": "12mm"})
        browser.close()
    print(f"print_pdf: {out} ({out.stat().st_size // 1024} KiB)")
    return 0


def _config_value(key: str) -> str:
    m = re.search(rf"^{key}:\s*(.+)$", (BOOK / "_config.yml").read_text(encoding="utf-8"), re.M)
    return m.group(1).strip().strip('"') if m else ""


def _bib_entry(key: str) -> dict[str, str]:
    text = (BOOK / "references.bib").read_text(encoding="utf-8")
    m = re.search(r"@\w+\{" + re.escape(key) + r",(.*?)\n\}", text, re.S)
    if not m:
        raise SystemExit(f"print_pdf: no entry {key} in book/references.bib")
    return {k.lower(): v.strip("{} ") for k, v in re.findall(r"(\w+)\s*=\s*\{(.*?)\},?\s*$", m.group(1), re.M)}


def _authors(field: str) -> str:
    names = []
    for a in field.split(" and "):
        last, _, first = a.partition(",")
        names.append(f"{first.strip()} {last.strip()}".strip())
    return ", ".join(names)


def title_page() -> str:
    """The title page's HTML: the book, its version and build, and the paper it reproduces."""
    sys.path.insert(0, str(ROOT))
    from rotref import __version__

    try:
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    paper = _bib_entry(PAPER_KEY)
    e = html.escape
    return (f'<section class="rotref-titlepage"><h1>{e(_config_value("title"))}</h1>'
            f'<p>by {e(_config_value("author"))}</p>'
            f'<p>rotref version {e(__version__)}, commit {e(commit)}, printed {datetime.date.today().isoformat()}</p>'
            f'<p style="margin-top:12mm">A reproduction of the paper by {e(_authors(paper.get("author", "")))}, '
            f'{e(paper.get("journal", ""))} {e(paper.get("volume", ""))} ({e(paper.get("year", ""))}), '
            f'DOI {e(paper.get("doi", ""))} (https://doi.org/{e(paper.get("doi", ""))}).</p></section>')


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Print the single-page HTML book to a PDF with headless Chromium (``make pdf``).

Usage: ``python book/_ext/print_pdf.py book/_build/singlehtml/index.html book/_build/rotref.pdf``

Playwright (pinned in environment.txt) drives the system browser ``/usr/bin/chromium``; nothing is
downloaded and no network is used. The page is printed after MathJax has typeset every formula and with
every folded table opened, in A4 with the book's print CSS (no scrollbars, wrapped cells).
Exits 2 with one line on stderr if the input or the browser is missing.
"""

from __future__ import annotations

import sys
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"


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
    import re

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
        page.emulate_media(media="print")
        out.parent.mkdir(parents=True, exist_ok=True)
        page.pdf(path=str(out), format="A4", print_background=True,
                 margin={"top": "14mm", "bottom": "14mm", "left": "12mm", "right": "12mm"})
        browser.close()
    print(f"print_pdf: {out} ({out.stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""Sphinx extension of the rotref book: linked evidence, page contents, downloads, CSS.

What it does, on every page, after parsing (a post-transform, so glued text and notebook outputs are
included):

* every mention of a register id (C05, P07, W01, ...) in text, table cells and raw HTML output becomes
  a link to that entry's anchor on the register page (``notebooks/register``); the valid ids are read
  from ``data/inconsistencies.csv``, so an id that is not in the register is never linked. Code, math,
  literal blocks, headings and existing links are left alone.
* every test name ``tests/test_x.py`` or ``tests/test_x.py::test_name`` becomes a link to a copy of
  that source file in the built book (``tests/test_x.py`` next to the pages), so no external host is
  involved.
* a page whose raw HTML output carries several anchored headings (``<h2 id=...>``, ``<h3 id=...>``,
  e.g. the register's severity groups or the record's tables) gets a "Page contents" list of them
  under its title.
* the local table numbers of :func:`rotref.tables.show_table` (``number=2``) get the chapter's
  number from the numbered table of contents ("Table 5.2").
* a file path written as inline code (``data/vectors.json``, ``tests/test_x.py``) becomes a link to
  that file's copy in the built book (a download).
* after an HTML build, ``data/`` (CSV, JSON and schema) and ``tests/*.py`` are copied into the output,
  mirroring the repository's layout, so that download links written as ``../data/x.csv`` from a
  chapter work (:func:`rotref.tables.show_table` writes such links).

Nothing is hand-typed: ids and targets come from the register and from the files on disk.
"""

from __future__ import annotations

import csv
import html
import re
import shutil
from pathlib import Path

from docutils import nodes
from sphinx import addnodes
from sphinx.transforms.post_transforms import SphinxPostTransform
from sphinx.util import logging

logger = logging.getLogger(__name__)

REGISTER_DOC = "notebooks/register"
ID_PATTERN = re.compile(r"(?<![A-Za-z0-9_#/.])([A-Z]\d{2})(?![A-Za-z0-9_])")
TEST_PATTERN = re.compile(r"(?<![\w/.])(tests/test_\w+\.py)((?:::\w+)?)")
SKIP_PARENTS = (nodes.reference, nodes.literal, nodes.literal_block, nodes.math, nodes.math_block,
                nodes.raw, nodes.title, nodes.FixedTextElement, nodes.target, nodes.comment)
COPIED = re.compile(r"^(?:data/[\w./-]+\.(?:csv|json)|tests/test_\w+\.py)$")
"""Paths, written as inline code in a page, that become links to the copy in the built book."""
COPIES = ("data/*.csv", "data/*.json", "data/inconsistencies/*.csv", "data/paper/*.csv", "data/erratum/*.csv",
          "tests/*.py")


def valid_ids(root: Path) -> set[str]:
    """The register ids of ``data/inconsistencies.csv`` (empty if the file is absent)."""
    path = root / "data" / "inconsistencies.csv"
    if not path.is_file():
        return set()
    with path.open(encoding="utf-8", newline="") as fh:
        return {row["id"].strip() for row in csv.DictReader(fh) if row.get("id", "").strip()}


def _root_prefix(builder, docname: str) -> str:
    """Relative path from a page to the output's root."""
    if builder.name == "singlehtml":  # one page, whose links are written relative to the output's root
        return ""
    return "../" * docname.count("/")


def _register_href(builder, docname: str, rid: str) -> str:
    if builder.name == "singlehtml":
        return f"#{rid}"
    if docname == REGISTER_DOC:
        return f"#{rid}"
    return f"{builder.get_relative_uri(docname, REGISTER_DOC)}#{rid}"


def _pieces(text: str, ids: set[str], tests: bool):
    """Split text into (kind, text, target) pieces: kind is 'text', 'id' or 'test'."""
    spans = []
    for m in ID_PATTERN.finditer(text):
        if m.group(1) in ids:
            spans.append((m.start(1), m.end(1), "id", m.group(1)))
    if tests:
        for m in TEST_PATTERN.finditer(text):
            spans.append((m.start(), m.end(), "test", m.group(1)))
    spans.sort()
    out, pos = [], 0
    for start, end, kind, target in spans:
        if start < pos:
            continue
        if start > pos:
            out.append(("text", text[pos:start], None))
        out.append((kind, text[start:end], target))
        pos = end
    if pos < len(text):
        out.append(("text", text[pos:], None))
    return out


def link_html(markup: str, ids: set[str], register_href, test_href, existing=None) -> str:
    """Add links to register ids and test names in the text of an HTML fragment.

    Text inside ``<a>``, ``<code>``, ``<pre>``, ``<script>``, ``<style>``, ``<math>`` and headings is
    left alone, as are tag attributes. ``existing`` (a set) collects the test files linked.
    """
    skip_tags = {"a", "code", "pre", "script", "style", "math", "h1", "h2", "h3", "h4", "h5", "h6", "kbd"}
    depth = 0
    stack = []
    out = []
    for token in re.split(r"(<[^>]*>)", markup):
        if token.startswith("<") and token.endswith(">"):
            m = re.match(r"<\s*(/?)\s*([A-Za-z0-9]+)", token)
            if m:
                closing, tag = m.group(1) == "/", m.group(2).lower()
                if tag in skip_tags and not token.rstrip(">").endswith("/"):
                    if closing:
                        if depth:
                            depth -= 1
                    else:
                        depth += 1
            out.append(token)
            continue
        if depth or not token:
            out.append(token)
            continue
        text = html.unescape(token)
        pieces = _pieces(text, ids, tests=True)
        if all(kind == "text" for kind, _, _ in pieces):
            out.append(token)
            continue
        for kind, piece, target in pieces:
            if kind == "text":
                out.append(html.escape(piece, quote=False))
            elif kind == "id":
                out.append(f'<a class="reference internal rotref-id" href="{register_href(target)}">'
                           f"{html.escape(piece)}</a>")
            else:
                if existing is not None:
                    existing.add(target)
                out.append(f'<a class="reference download rotref-test" href="{test_href(target)}">'
                           f"{html.escape(piece)}</a>")
    return "".join(out)


class RegisterLinks(SphinxPostTransform):
    """Links register ids and test names in text nodes and raw HTML; adds page contents."""

    default_priority = 900
    formats = ("html",)

    def run(self, **kwargs) -> None:
        app = self.app
        ids = app.env.rotref_ids if hasattr(app.env, "rotref_ids") else valid_ids(Path(app.srcdir))
        builder = app.builder
        docname = self.env.docname
        prefix = _root_prefix(builder, docname)
        root = Path(app.srcdir)

        def register_href(rid):
            return _register_href(builder, docname, rid)

        def test_href(path):
            return prefix + path

        for text in list(self.document.findall(nodes.Text)):
            parent = text.parent
            if parent is None or any(isinstance(a, SKIP_PARENTS) for a in _ancestors(text)):
                continue
            pieces = _pieces(str(text), ids, tests=True)
            if all(kind == "text" for kind, _, _ in pieces):
                continue
            new = []
            for kind, piece, target in pieces:
                if kind == "text":
                    new.append(nodes.Text(piece))
                elif kind == "id":
                    ref = nodes.reference(piece, piece, refuri=register_href(target), internal=True,
                                          classes=["rotref-id"])
                    new.append(ref)
                else:
                    if not (root / target).is_file():
                        logger.warning(f"rotref_links: test file {target} named in {docname} does not exist",
                                       location=parent)
                        new.append(nodes.Text(piece))
                        continue
                    ref = nodes.reference(piece, piece, refuri=test_href(target), classes=["rotref-test"])
                    new.append(ref)
            parent.replace(text, new)

        for lit in list(self.document.findall(nodes.literal)):
            target = lit.astext().strip()
            if (isinstance(lit.parent, nodes.reference) or not COPIED.match(target)
                    or not (root / target).is_file()):
                continue
            ref = nodes.reference("", "", refuri=prefix + target, classes=["rotref-download"])
            lit.parent.replace(lit, ref)
            ref += lit

        headings = []
        for raw in list(self.document.findall(nodes.raw)):
            if "html" not in raw.get("format", "").split():
                continue
            source = raw.astext()
            linked = link_html(source, ids, register_href, test_href)
            linked = number_tables(linked, self._chapter(raw, docname))
            if linked != source:
                raw.children = [nodes.Text(linked)]
            for m in re.finditer(r"<h([23])\s[^>]*id=['\"]([^'\"]+)['\"][^>]*>(.*?)</h\1>", source, re.S):
                headings.append((m.group(2), html.unescape(re.sub(r"<[^>]+>", "", m.group(3))).strip()))
        if len(headings) >= 3:
            _insert_page_contents(self.document, headings)


    def _chapter(self, node, docname: str) -> str:
        """The chapter number of the page holding ``node`` ("" if the page is not numbered)."""
        for a in _ancestors(node):
            if isinstance(a, addnodes.start_of_file):  # singlehtml: pages are joined into one
                docname = a["docname"]
                break
        numbers = getattr(self.env, "toc_secnumbers", {}).get(docname, {})
        top = numbers.get("") or (min(numbers.values(), key=len) if numbers else ())
        return ".".join(str(n) for n in top[:1])


TABNUM = re.compile(r'<span class="rotref-tabnum" data-local="([^"]+)">Table [^<]*</span>')


def number_tables(markup: str, chapter: str) -> str:
    """Prefix the chapter number to the local table numbers written by rotref.tables.show_table."""
    if not chapter:
        return markup
    return TABNUM.sub(lambda m: f'<span class="rotref-tabnum" data-local="{m.group(1)}">'
                                f"Table {chapter}.{m.group(1)}.</span>", markup)


def _ancestors(node):
    node = node.parent
    while node is not None:
        yield node
        node = node.parent


def _insert_page_contents(document, headings) -> None:
    """A 'Page contents' list of anchored headings found in raw HTML, under the page title."""
    section = next(iter(document.findall(nodes.section)), None)
    if section is None:
        return
    items = nodes.bullet_list()
    for anchor, label in headings:
        para = nodes.paragraph()
        para += nodes.reference(label, label, refuri=f"#{anchor}", internal=True)
        items += nodes.list_item("", para)
    box = nodes.container(classes=["rotref-pagetoc"])
    box += nodes.rubric("Page contents", "Page contents")
    box += items
    title_at = next((i for i, c in enumerate(section.children) if isinstance(c, nodes.title)), -1)
    # after the title and the text that introduces the page, before its first cell or subsection
    prose = (nodes.paragraph, nodes.bullet_list, nodes.enumerated_list, nodes.definition_list, nodes.target,
             nodes.block_quote)
    at = title_at + 1
    while at < len(section.children) and isinstance(section.children[at], prose):
        at += 1
    section.insert(at, box)


def _source_read(app, docname, source) -> None:
    """Every page depends on the register: a changed id list rewrites the links of every page."""
    app.env.note_dependency(str(Path(app.srcdir) / "data" / "inconsistencies.csv"))


def _builder_inited(app) -> None:
    app.env.rotref_ids = valid_ids(Path(app.srcdir))
    if not app.env.rotref_ids:
        logger.warning("rotref_links: no register ids found in data/inconsistencies.csv")


def _env_merge(app, env, docnames, other) -> None:  # parallel builds
    env.rotref_ids = getattr(other, "rotref_ids", getattr(env, "rotref_ids", set()))


def _build_finished(app, exception) -> None:
    if exception is not None or app.builder.format != "html":
        return
    root, out = Path(app.srcdir), Path(app.outdir)
    for pattern in COPIES:
        for src in sorted(root.glob(pattern)):
            dest = out / src.relative_to(root)
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dest)


def unique_scripts(scripts: list) -> list:
    """``scripts`` without repeats: the same file or the same inline body, with the same attributes.

    sphinx-thebe registers its inline configuration (``const THEBE_JS_URL = ...``) each time Sphinx
    fires ``env-before-read-docs``; jupyter-book's build fires it twice, so every page declared the
    constant twice and the browser logged "Identifier 'THEBE_JS_URL' has already been declared".
    """
    seen, out = set(), []
    for js in scripts:
        attrs = getattr(js, "attributes", {}) or {}
        key = (str(getattr(js, "filename", js) or ""), tuple(sorted((k, str(v)) for k, v in attrs.items())))
        if key in seen:
            continue
        seen.add(key)
        out.append(js)
    return out


def _page_context(app, pagename, templatename, context, doctree) -> None:
    if "script_files" in context:
        context["script_files"] = unique_scripts(list(context["script_files"]))


def setup(app):
    app.connect("html-page-context", _page_context, priority=900)
    app.connect("builder-inited", _builder_inited)
    app.connect("source-read", _source_read)
    app.connect("env-merge-info", _env_merge)
    app.connect("build-finished", _build_finished)
    app.add_post_transform(RegisterLinks)
    return {"version": "1.0", "env_version": 1, "parallel_read_safe": True, "parallel_write_safe": True}

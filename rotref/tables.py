"""Tables for reading: one helper, :func:`show_table`, that turns a DataFrame into a captioned HTML table.

Nothing here computes a result; it only lays a frame out for the book. The rendering is done by
:class:`pandas.io.formats.style.Styler` (escaping, caption, per-cell CSS classes); colours come from
CSS classes defined in ``book/_static/rotref.css`` (light and dark mode, screen and print), never from
inline colours.

API (stable: notebooks call it as below; :func:`variant_columns` splits "k=v;k=v" readings into columns)
----------------------------------------
::

    from rotref.tables import show_table
    show_table(df, "Printed beside recomputed, Table 14", number="5.1",
               labels={"abs_diff": "|difference|"}, units={"abs_diff": "mm"},
               precision="printed", status_column="status",
               summary_rows=None, download="data/reproduction.csv")

The call returns a :class:`Table`; as the last value of a cell (or through ``display``) it shows as
HTML. Its ``.html`` attribute is the markup, ``.frame`` the formatted text frame (strings, as shown).

``df``
    Any DataFrame. Its index is never shown: put what it carries into a column first
    (``df.reset_index()``) if a reader needs it. Every row and every column is shown; nothing is
    truncated (no "...").
``caption`` (str)
    What the table shows, in words. Printed above the table as "Table N. caption".
``number`` (int or str, optional)
    The table's number. An int is its number within the chapter: the book's extension prefixes the
    chapter's number from the table of contents, so ``number=2`` in chapter 5 prints "Table 5.2."
    (outside the book, "Table 2."). A str is printed as given. Gives the table an anchor
    ``id="table-2"`` (unique within the page).
``labels`` (dict, optional)
    Column name -> human label. Columns not named get a default: known record columns
    (``printed``, ``recomputed``, ``abs_diff``, ``tolerance``, ``status``, ``variant``, ...) have fixed
    labels (:data:`DEFAULT_LABELS`), other snake_case names become words ("worst_engineering" ->
    "Worst engineering").
``units`` (dict, optional)
    Column name -> unit, appended as "Label (unit)".
``precision`` (int, dict or str, optional)
    Decimals of the numeric (float) columns: an int for all of them, a dict column -> decimals (columns
    not named fall back to the default), or the name of a column of printed text (e.g. ``"printed"``):
    then every float of a row gets one decimal more than that row's printed text has. Default: if the
    frame has a text column ``printed``, that per-row rule; otherwise four significant digits of the
    column's largest magnitude (at most 6 decimals). Integers stay integers; a column of text (e.g.
    the printed values) is shown exactly as given. NaN shows as an en dash.
``status_column`` (str, optional)
    Column of statuses (``reproduced``, ``within_rounding``, ``not_reproduced``, ``contradicted``; any
    other value is shown plain). The cell shows the status as a word and a colour (CSS class
    ``rotref-status-<value>``). Default: the column ``status`` if there is one. Pass ``False`` to
    switch the detection off.
``cell_status`` (DataFrame, optional)
    A frame of statuses of the same shape as ``df``: every cell is coloured by its own status, the
    word is added in small print after the value.
``summary_rows`` (int, DataFrame or None)
    Only for long tables (more than ``max_rows`` rows, default 25): what shows above the fold. An int
    shows the first that many rows; a DataFrame is shown as the summary (same formatting rules);
    ``None`` gives counts per status when there is a status column, else the first 10 rows. The full
    table follows, folded under a ``<details>`` toggle.
``download`` (str, optional)
    Path of the CSV (or JSON) file the table comes from, relative to the repository root
    (``"data/reproduction.csv"``). A link "Download data/reproduction.csv" is added under the table;
    the book's extension (``book/_ext/rotref_links.py``) copies ``data/`` into the built book so the
    link works from every page. ``root`` (default ``"../"``, right for pages in ``notebooks/``) is
    the page's path to the book's root.

Text cells may hold inline math as ``$...$`` (typeset by MathJax); everything else is escaped.
Register ids (C05, P07, ...) and test names (``tests/test_x.py::test_y``) in cells are turned into links
by the book's extension, which also processes raw HTML output; the helper leaves them as text.

Wide tables scroll inside their own box (``div.rotref-table-scroll``, ``overflow-x: auto``), so no
column is hidden; in print they wrap instead and the folded rows are opened.
"""

from __future__ import annotations

import html
import math
import re
import zlib
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypeAlias

import numpy as np
import pandas as pd
from pandas.io.formats.style import Styler

__all__ = ["show_table", "variant_columns", "Table", "DEFAULT_LABELS", "STATUS_WORDS", "MAX_ROWS", "decimals_of", "label_for"]

SHORT_TEXT = 12
"""Text columns whose longest cell has at most this many characters never wrap."""

MAX_ROWS = 25
"""Tables with more rows than this show a summary and fold the full rows under a toggle."""

DEFAULT_LABELS = {
    "table": "Table", "row": "Row", "column": "Column", "printed": "Printed",
    "recomputed": "Recomputed (ours)", "abs_diff": "|Difference|", "tolerance": "Tolerance",
    "status": "Status", "variant": "Reading (variant)", "path": "Path", "note": "Note",
    "eq": "Eq.", "id": "Id", "where": "Where", "kind": "Kind", "severity": "Severity", "test": "Held by",
    "n": "n", "sigma": "σ",
}
"""Labels of the columns of the reproduction record and the register."""

STATUS_WORDS = {"reproduced": "reproduced", "within_rounding": "within rounding",
                "not_reproduced": "not reproduced", "contradicted": "contradicted"}
"""The statuses of :data:`rotref.reproduce.record.STATUSES`, as words."""

_DASH = "\u2013"

ColumnText: TypeAlias = Mapping[Any, str]
"""Column label (a str, or a tuple of a MultiIndex) -> text: the ``labels`` and ``units`` arguments."""
Precision: TypeAlias = int | Mapping[Any, int] | str | None
"""The ``precision`` argument of :func:`show_table`: decimals for all, per column, or a printed column."""


def label_for(column: Hashable, labels: ColumnText | None = None, units: ColumnText | None = None) -> str:
    """The human label of one column: ``labels``, :data:`DEFAULT_LABELS` or the words of the name."""
    labels, units = labels or {}, units or {}
    if column in labels:
        text = str(labels[column])
    elif column in DEFAULT_LABELS:
        text = DEFAULT_LABELS[column]
    elif isinstance(column, tuple):
        text = " / ".join(str(c) for c in column if str(c))
    else:
        text = str(column)
        if "_" in text and " " not in text:
            text = text.replace("_", " ")
            text = text[:1].upper() + text[1:]
    if text[:1].islower() and len(text) > 2 and not text[1:2].isupper():
        text = text[:1].upper() + text[1:]
    if column in units and units[column]:
        text = f"{text} ({units[column]})"
    return text


_NUMBER = re.compile(r"^\s*[-+\u2212]?(\d*)(?:\.(\d*))?(?:[eE][-+]?\d+)?\s*$")


def decimals_of(text: object) -> int | None:
    """Number of decimals of a printed number given as text (``"123.642"`` -> 3); None if not a number."""
    m = _NUMBER.match(str(text))
    if not m or not (m.group(1) or m.group(2)):
        return None
    return len(m.group(2) or "")


def _auto_decimals(values: pd.Series) -> int:
    finite = values[np.isfinite(values.to_numpy(float))]
    if finite.empty:
        return 3
    big = float(np.abs(finite).max())
    if big == 0:
        return 1
    return int(min(6, max(0, 3 - math.floor(math.log10(big)))))


def _fmt_float(x: float | None, decimals: int) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)) or pd.isna(x):
        return _DASH
    return f"{float(x):.{decimals}f}"


SIGNIFICANT = 3
"""Significant digits of p-values and of statistics shown in scientific notation."""

P_FLOOR = 1e-300
"""p-values below this (or exactly 0, an underflow) show as "< 1e-300"."""

_P_NAME = re.compile(r"^(p|p[-_ ]?values?|p_\w+|\w+_p|p \w+)$", re.I)


def is_p_column(column: Hashable) -> bool:
    """Whether a column holds p-values, judged by its name (``p``, ``p_value``, ``p-value``, ``p_misses``)."""
    return isinstance(column, str) and bool(_P_NAME.match(column.strip()))


def fmt_p(x: object) -> str:
    """A p-value at a meaningful precision: 3 significant digits ("0.0123", "4.56e-07"), "< 1e-300" below
    :data:`P_FLOOR`; text such as ``"<3e-05"`` (a bound counted from draws) is kept, spaced ("< 3e-05")."""
    if isinstance(x, str):
        t = x.strip()
        m = re.match(r"^([<>]=?)\s*(.+)$", t)
        return f"{m.group(1)} {m.group(2)}" if m else t
    if x is None or pd.isna(x):
        return _DASH
    v = float(x)  # type: ignore[arg-type]
    if v < P_FLOOR:
        return f"< {P_FLOOR:.0e}".replace("e-0", "e-")
    if v >= 0.001:
        return f"{v:.{SIGNIFICANT}g}"
    return f"{v:.{SIGNIFICANT - 1}e}"


def fmt_sci(x: float | None) -> str:
    """A number in scientific notation with 3 significant digits ("1.08e+10"); plain below 1e4 and
    above 1e-3 ("6.10", "0.108"): for statistics whose values span many orders of magnitude."""
    if x is None or pd.isna(x) or not math.isfinite(float(x)):
        return _DASH
    v = float(x)
    if v == 0:
        return "0"
    if 1e-3 <= abs(v) < 1e4:
        d = max(0, SIGNIFICANT - 1 - math.floor(math.log10(abs(v))))
        return f"{v:.{d}f}"
    return f"{v:.{SIGNIFICANT - 1}e}"


def _wide_range(values: pd.Series) -> bool:
    """Whether a float column spans so many orders of magnitude that fixed decimals would mislead
    (11500000000 beside 0.108): its largest magnitude is at least 1e6, or at least 1e4 times its smallest."""
    a = np.abs(values.to_numpy(float))
    a = a[np.isfinite(a) & (a > 0)]
    if a.size == 0:
        return False
    return bool(a.max() >= 1e6 or a.max() / a.min() >= 1e4 and a.max() >= 100)


def _fmt_other(x: object) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return _DASH
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):  # a float in a column of mixed types: 4 significant digits
        v = float(x)
        if not math.isfinite(v):
            return _DASH
        if v == 0 or 1e-3 <= abs(v) < 1e6:
            return f"{v:.{max(0, 3 - math.floor(math.log10(abs(v)))) if v else 1}f}"
        return f"{v:.3e}"
    return str(x)


def _format_frame(df: pd.DataFrame, precision: Precision) -> tuple[pd.DataFrame, set[Hashable]]:
    """Every cell as display text; also the set of numeric columns (right-aligned)."""
    out = pd.DataFrame(index=range(len(df)), columns=df.columns, dtype=object)
    numeric: set[Hashable] = set()
    row_rule = None
    if isinstance(precision, str):
        if precision not in df.columns:
            raise ValueError(f"precision names column {precision!r}, which the frame does not have")
        row_rule = precision
    elif precision is None and "printed" in df.columns and not pd.api.types.is_numeric_dtype(df["printed"]):
        row_rule = "printed"
    row_decimals = None
    if row_rule is not None:
        row_decimals = [decimals_of(t) for t in df[row_rule]]
    for col in df.columns:
        s = df[col]
        explicit = (isinstance(precision, Mapping) and col in precision) or (
            isinstance(precision, (int, np.integer)) and not isinstance(precision, bool))
        if is_p_column(col) and not explicit and (pd.api.types.is_float_dtype(s) or s.dtype == object
                                                 or pd.api.types.is_string_dtype(s)):
            out[col] = [fmt_p(x) for x in s]
            numeric.add(col)
        elif pd.api.types.is_float_dtype(s):
            numeric.add(col)
            if not explicit and row_decimals is None and _wide_range(s):
                out[col] = [fmt_sci(x) for x in s]
            elif isinstance(precision, Mapping) and col in precision:
                d = int(precision[col])
                out[col] = [_fmt_float(x, d) for x in s]
            elif isinstance(precision, (int, np.integer)) and not isinstance(precision, bool):
                out[col] = [_fmt_float(x, int(precision)) for x in s]
            elif row_decimals is not None:
                fallback = _auto_decimals(s)
                out[col] = [_fmt_float(x, fallback if d is None else d + 1) for x, d in zip(s, row_decimals)]
            else:
                d = _auto_decimals(s)
                out[col] = [_fmt_float(x, d) for x in s]
        else:
            out[col] = [_fmt_other(x) for x in s]
            if row_decimals is not None and col != row_rule:
                # numbers written as text (e.g. the erratum's "3597.111374"), other than the printed
                # column itself: at most one decimal more than the row's printed number
                out[col] = [_round_text(t, d) for t, d in zip(out[col], row_decimals)]
            if (pd.api.types.is_integer_dtype(s) and not pd.api.types.is_bool_dtype(s)) or (
                    len(s) and all(decimals_of(t) is not None for t in out[col] if t not in ("", _DASH))
                    and any(t not in ("", _DASH) for t in out[col])):
                numeric.add(col)  # integers, and text that is a printed number, align right
    return out, numeric


def _round_text(text: str, printed_decimals: int | None) -> str:
    """A number given as text, rounded to one decimal more than ``printed_decimals`` if it has more
    (a sign written in the text is kept); any other text unchanged."""
    d = decimals_of(text)
    if d is None or printed_decimals is None or d <= printed_decimals + 1 or "e" in text.lower():
        return text
    try:
        v = float(text.replace("\u2212", "-"))
    except ValueError:
        return text
    keep = printed_decimals + 1
    return f"{v:+.{keep}f}" if text.strip().startswith("+") else f"{v:.{keep}f}"


def _slug(number: object) -> str:
    return "table-" + re.sub(r"[^0-9A-Za-z]+", "-", str(number)).strip("-")


@dataclass
class Table:
    """A rendered table: ``html`` is its markup, ``frame`` the cells as shown (text)."""

    html: str
    frame: pd.DataFrame
    caption: str
    number: str | None = None
    summary: pd.DataFrame | None = field(default=None, repr=False)

    def _repr_html_(self) -> str:
        return self.html

    def __repr__(self) -> str:
        head = f"Table {self.number}. " if self.number else ""
        return f"{head}{self.caption} ({len(self.frame)} rows)"


def _styled_html(df: pd.DataFrame, caption_id: str, labels: ColumnText | None, units: ColumnText | None,
                 precision: Precision, status_column: str | None, cell_status: pd.DataFrame | None,
                 uid: str) -> tuple[str, pd.DataFrame]:
    text, numeric = _format_frame(df, precision)
    classes = pd.DataFrame("", index=text.index, columns=text.columns)
    for col in text.columns:
        short = text[col].map(len).max() <= SHORT_TEXT if len(text) else True
        classes[col] = "num" if col in numeric else ("txt nw" if short else "txt")
    if status_column:
        raw = df[status_column].astype(str).to_numpy()
        text[status_column] = [STATUS_WORDS.get(v, v) for v in raw]
        classes[status_column] = [f"rotref-status rotref-status-{v}" if v in STATUS_WORDS else "txt"
                                  for v in raw]
    columns = list(df.columns)
    if cell_status is not None:
        # each cell keeps its colour; the words are said once per row, in a last column
        words = []
        for i in range(len(text)):
            by_status: dict[str, list[str]] = {}
            for j, col in enumerate(columns):
                v = str(cell_status.iat[i, j])
                if v in STATUS_WORDS:
                    classes.iat[i, j] += f" rotref-status rotref-status-{v}"
                    by_status.setdefault(v, [])
                    group = _group_of(label_for(col, labels, units))[0]
                    if group not in by_status[v]:
                        by_status[v].append(group)
            words.append(_row_status_words(by_status))
        text[ROW_STATUS] = words
        classes[ROW_STATUS] = [
            "txt rowstatus rotref-status rotref-status-" + _worst(list(st)) if st else "txt rowstatus"
            for st in (_statuses_of_row(cell_status, i) for i in range(len(text)))]
        columns.append(ROW_STATUS)
    shown = text.copy()
    shown.columns = [label_for(c, labels, units) for c in columns]
    classes.columns = shown.columns
    if not shown.columns.is_unique:
        raise ValueError(f"two columns get the same label: {list(shown.columns)}")
    shown = shown.map(_cell_html)
    for j, col in enumerate(columns):  # a reading written as a program string: words, the string in a tooltip
        shown.iloc[:, j] = [_program_words_html(t, h) for t, h in zip(text[col], shown.iloc[:, j])]
    groups = [_group_of(c) for c in shown.columns]
    if sum(1 for g, sub in groups if sub) >= 4 and len({g for g, sub in groups if sub}) >= 2:
        # "X (mm) printed", "X (mm) ours", "X (mm) diff": two header rows, the group spanning its columns
        mi = pd.MultiIndex.from_tuples([(g, sub) if sub else (c, "") for c, (g, sub) in zip(shown.columns, groups)])
        shown.columns = mi
        classes.columns = mi
    sty = (Styler(shown, cell_ids=False).hide(axis="index").set_uuid(uid).set_td_classes(classes)
           .format_index(escape="html", axis=1)
           .set_table_attributes(f'class="rotref-t" aria-labelledby="{caption_id}"'))
    markup = sty.to_html(max_rows=len(shown) + 1, max_columns=len(shown.columns) + 1, doctype_html=False)
    markup = re.sub(r'<style type="text/css">\s*</style>\s*', "", markup)
    return markup, text


ROW_STATUS = "row status"
"""Column added by ``cell_status``: the statuses of the row's numbers in words, once per row."""

_GROUP_SUFFIXES = ("printed", "ours", "diff", "difference", "recomputed")
_STATUS_ORDER = ("contradicted", "not_reproduced", "within_rounding", "reproduced")


def _group_of(label: str) -> tuple[str, str]:
    """``("X (mm)", "ours")`` for a label "X (mm) ours"; ``(label, "")`` if it ends in no known suffix."""
    head, _, tail = str(label).rpartition(" ")
    if head and tail in _GROUP_SUFFIXES:
        return head, tail
    return str(label), ""


def _statuses_of_row(cell_status: pd.DataFrame, i: int) -> set[str]:
    return {str(v) for v in cell_status.iloc[i] if str(v) in STATUS_WORDS}


def _worst(statuses: list[str]) -> str:
    return next(s for s in _STATUS_ORDER if s in statuses)


def _row_status_words(by_status: Mapping[str, list[str]]) -> str:
    """"within rounding" when every number of the row has that status, else "X, Z: within rounding;
    Y: not reproduced" (the worst first)."""
    if not by_status:
        return ""
    if len(by_status) == 1:
        return STATUS_WORDS[next(iter(by_status))]
    parts = [f"{', '.join(by_status[s])}: {STATUS_WORDS[s]}" for s in _STATUS_ORDER if s in by_status]
    return "; ".join(parts)


OPTION_WORDS = {
    "control": "control points", "pp": "principal point", "dist": "distortion", "axes": "image axes",
    "f": "focal length", "branch": "branch", "plane": "plane fit", "through": "bisectors through",
    "objective": "objective", "weights": "weights", "radius_to": "radius measured to",
}
"""Option names of the readings (``k=v`` parts of a program string), as words."""

VALUE_WORDS = {"table5": "of Table 5", "as_printed": "as printed", "none": "none", "any": "any"}
"""Option values of the readings, as words (others: underscores become spaces)."""

_PROGRAM = re.compile(r"(?<![\w.=])([a-z][\w-]*(?:=[\w.+-]+)?(?:[;|][A-Za-z_][\w.-]*(?:=[\w.+-]+)?){2,})(?![\w=])")
"""A program string: at least three ``;``- or ``|``-separated parts, lower-case, ``k=v`` or a word."""


def program_words(text: str) -> str:
    """A reading written as a program string, in words: ``resection;control=1-4;pp=none`` ->
    "resection: control points 1-4, principal point none"; ``meeting-squared|plane-svd`` ->
    "meeting squared, plane svd". Text without a program string comes back unchanged."""
    def words(m: re.Match[str]) -> str:
        parts = re.split(r"[;|]", m.group(1))
        out = []
        for part in parts:
            key, eq, value = part.partition("=")
            if eq:
                out.append(f"{OPTION_WORDS.get(key, key.replace('_', ' '))} "
                           f"{VALUE_WORDS.get(value, value.replace('_', ' '))}")
            else:
                out.append(part.replace("_", " ").replace("-", " ") if not re.fullmatch(r"[\d-]+", part) else part)
        head = out.pop(0) + ": " if ";" in m.group(1) and "=" not in parts[0] else ""
        return head + ", ".join(out)
    return _PROGRAM.sub(words, text)


def _program_words_html(text: str, cell: str) -> str:
    """``cell`` (a cell's HTML) with a program string in words, the string itself in a tooltip."""
    if not isinstance(text, str) or not _PROGRAM.search(text) or "$" in text:
        return cell
    return (f'<span class="rotref-program" title="{html.escape(text)}">'
            f"{html.escape(program_words(text), quote=False)}</span>")


_INLINE_MATH = re.compile(r"\$([^$\n]+?)\$")


_LONG_WORD = re.compile(r"[^\s<>&]{17,}")


def _breakable(escaped: str) -> str:
    """Escaped text with a break opportunity (``<wbr>``) after each ``_``, ``/`` and ``.`` of a long word
    (``circle_fit.least_squares_circle``), so that a narrow column wraps it there instead of widening."""
    return _LONG_WORD.sub(lambda m: re.sub(r"([_/.,])(?=\w)", r"\1<wbr>", m.group(0)), escaped)


def _cell_html(text: str) -> str:
    """A cell's text as HTML: escaped, with ``$...$`` spans typeset by MathJax (as Sphinx marks math)."""
    parts, pos = [], 0
    for m in _INLINE_MATH.finditer(text):
        parts.append(_breakable(html.escape(text[pos:m.start()], quote=False)))
        parts.append(f'<span class="math notranslate nohighlight">\\({html.escape(m.group(1), quote=False)}\\)</span>')
        pos = m.end()
    parts.append(_breakable(html.escape(text[pos:], quote=False)))
    return "".join(parts)


def _status_counts(df: pd.DataFrame, status_column: str) -> pd.DataFrame:
    counts = df[status_column].astype(str).value_counts()
    order = [s for s in STATUS_WORDS if s in counts.index] + [s for s in counts.index if s not in STATUS_WORDS]
    return pd.DataFrame({status_column: order, "rows": [int(counts[s]) for s in order]})


def show_table(df: pd.DataFrame, caption: str, *, number: int | str | None = None,
               labels: ColumnText | None = None, units: ColumnText | None = None, precision: Precision = None,
               status_column: str | Literal[False] | None = None, cell_status: pd.DataFrame | None = None,
               summary_rows: int | pd.DataFrame | None = None, download: str | None = None,
               root: str = "../", max_rows: int = MAX_ROWS) -> Table:
    """A captioned, numbered table for the book (see the module docstring for every argument).

    Parameters
    ----------
    df : pandas.DataFrame
        The rows to show; the index is dropped (never shown).
    caption : str
        The caption, in words.

    Returns
    -------
    Table
        Displays as HTML in a notebook; ``.html`` is the markup.

    Raises
    ------
    ValueError
        If ``df`` is not a DataFrame, ``caption`` is empty, a named column (labels, units, precision,
        status_column) is not in the frame, or ``cell_status`` has another shape.
    """
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"show_table needs a pandas DataFrame, got {type(df).__name__}")
    if not isinstance(caption, str) or not caption.strip():
        raise ValueError("show_table needs a caption (what the table shows, in words)")
    df = df.reset_index(drop=True)
    for what, mapping in (("labels", labels), ("units", units),
                          ("precision", precision if isinstance(precision, Mapping) else None)):
        missing = [k for k in (mapping or {}) if k not in df.columns]
        if missing:
            raise ValueError(f"{what} names columns the frame does not have: {missing}")
    if status_column is None:
        status_column = "status" if "status" in df.columns else None
    elif status_column is False:
        status_column = None
    elif status_column not in df.columns:
        raise ValueError(f"status_column {status_column!r} is not a column of the frame")
    if cell_status is not None:
        cell_status = pd.DataFrame(cell_status).reset_index(drop=True)
        if cell_status.shape != df.shape:
            raise ValueError(f"cell_status has shape {cell_status.shape}, the frame {df.shape}")
    if not isinstance(max_rows, int) or max_rows < 1:
        raise ValueError(f"max_rows must be a positive int, got {max_rows!r}")

    local = isinstance(number, (int, np.integer)) and not isinstance(number, bool)
    number = None if number is None else str(number)
    uid = _slug(number) if number else f"t{zlib.crc32(caption.encode()):08x}"
    if number and local:   # the book's extension prefixes the chapter number: "Table 5.2."
        title = f'<span class="rotref-tabnum" data-local="{number}">Table {number}.</span> {html.escape(caption)}'
    elif number:
        title = f"Table {html.escape(number)}. {html.escape(caption)}"
    else:
        title = html.escape(caption)
    long = len(df) > max_rows

    parts = [f'<div class="rotref-table"' + (f' id="{_slug(number)}"' if number else "") + ">"]
    cap_id = f"{uid}-caption"
    summary = None
    if long:
        if summary_rows is None:
            summary = _status_counts(df, status_column) if status_column else df.head(10)
            note = (f"counts per status of its {len(df)} rows" if status_column
                    else f"first 10 of {len(df)} rows")
        elif isinstance(summary_rows, pd.DataFrame):
            summary, note = summary_rows.reset_index(drop=True), f"summary of {len(df)} rows"
        elif isinstance(summary_rows, (int, np.integer)) and not isinstance(summary_rows, bool) and summary_rows > 0:
            summary, note = df.head(int(summary_rows)), f"first {int(summary_rows)} of {len(df)} rows"
        else:
            raise ValueError(f"summary_rows must be a positive int, a DataFrame or None, got {summary_rows!r}")
        s_status = status_column if status_column in summary.columns else None
        s_prec = precision if not isinstance(precision, str) or precision in summary.columns else None
        title = f"{title} ({html.escape(note)}; all rows below)"
        s_html, _ = _styled_html(summary, cap_id, labels and
                                 {k: v for k, v in labels.items() if k in summary.columns},
                                 units and {k: v for k, v in units.items() if k in summary.columns},
                                 s_prec if not isinstance(s_prec, Mapping) else
                                 {k: v for k, v in s_prec.items() if k in summary.columns},
                                 s_status, None, uid + "-s")
        parts.append(f'<div class="rotref-table-scroll" tabindex="0">{s_html}</div>')
        full_html, text = _styled_html(df, cap_id, labels, units, precision, status_column, cell_status, uid)
        parts.append(f'<details class="rotref-table-all"><summary>All {len(df)} rows</summary>'
                     f'<div class="rotref-table-scroll" tabindex="0">{full_html}</div></details>')
    else:
        full_html, text = _styled_html(df, cap_id, labels, units, precision, status_column, cell_status, uid)
        parts.append(f'<div class="rotref-table-scroll" tabindex="0">{full_html}</div>')
    # the caption sits above the scroll box (a <caption> would scroll with the table and be squeezed to
    # the width of a narrow one); the table names it with aria-labelledby
    parts.insert(1, f'<p class="rotref-table-caption" id="{cap_id}">{title}</p>')
    if download:
        path = str(download).lstrip("./")
        parts.append(f'<p class="rotref-table-download"><a href="{html.escape(root + path)}" download>'
                     f"Download <code>{html.escape(path)}</code></a></p>")
    parts.append("</div>")
    return Table(html="\n".join(parts), frame=text, caption=caption, number=number, summary=summary)


def variant_columns(df: pd.DataFrame, column: str = "variant", sep: str = ";",
                    names: Sequence[str] | None = None) -> pd.DataFrame:
    """``df`` with a column of readings such as ``"plane=svd;through=midpoint"`` split into one column
    per option (``plane``, ``through``), in place of the original column. Parts without ``=`` take the
    next of ``names`` (positional options, e.g. ``"squared|svd"`` with ``sep="|"``,
    ``names=["objective", "plane"]``), or, when those run out, go to a column named after ``column``.
    The frame itself is not changed.

    Raises
    ------
    ValueError
        If ``column`` is not in ``df``.
    """
    if column not in df.columns:
        raise ValueError(f"variant_columns: {column!r} is not a column of the frame")
    rows = []
    names = list(names or [])
    for text in df[column].astype(str):
        row: dict[str, str] = {}
        positional = 0
        for part in filter(None, text.split(sep)):
            key, eq, value = part.partition("=")
            if eq:
                row[key.strip()] = value.strip()
            elif positional < len(names):
                row[names[positional]] = part.strip()
                positional += 1
            else:
                row[column] = (row.get(column, "") + sep + part).strip(sep)
        rows.append(row)
    options = pd.DataFrame(rows, index=df.index).fillna("")
    at = list(df.columns).index(column)
    left, right = df.iloc[:, :at], df.iloc[:, at + 1:]
    return pd.concat([left, options, right], axis=1)


def show_indexed(data: pd.Series | pd.DataFrame, caption: str, **kwargs: Any) -> Table:
    """:func:`show_table` for a Series or a DataFrame whose index carries information (a pivot table,
    a result indexed by estimator): the index levels become the first columns, every column label
    becomes text (a tuple of a MultiIndex joined by spaces); the other arguments are those of
    :func:`show_table` (``status_column`` defaults to ``False`` here)."""
    frame = data.to_frame() if isinstance(data, pd.Series) else data
    if not isinstance(frame.index, pd.RangeIndex) or frame.index.name is not None:
        if frame.index.nlevels == 1 and frame.index.name is None:
            frame = frame.rename_axis(" ")  # an unnamed index: its column gets no label
        frame = frame.reset_index()
    frame = frame.copy()
    frame.columns = [" ".join(str(x) for x in c) if isinstance(c, tuple) else str(c) for c in frame.columns]
    kwargs.setdefault("status_column", False)
    return show_table(frame, caption, **kwargs)

"""What lays out the reproduction record for the book: the scoreboard, the record's blocks, the register.

Nothing here computes a reproduction; it reads the committed files (:mod:`rotref.reproduce.committed`:
``data/reproduction.csv``, ``data/inconsistencies.csv``, ``data/table_verdicts.csv``, written by
``python -m rotref reproduce``) and lays them out as HTML and tables.
"""

from __future__ import annotations

import html
from collections.abc import Iterable

import pandas as pd

from rotref.paper import DATA_DIR, tables
from rotref.reproduce.committed import load_verdicts
from rotref.reproduce.record import STATUSES
from rotref.tables import decimals_of, fmt_p, fmt_sci, program_words

__all__ = ["STATUS_LABELS", "SEVERITY_LABELS", "READING_SETS", "READING_LABELS", "PATH_LABELS", "anchor",
           "counted", "scoreboard", "headline", "verdict_for", "SHORT_STATUS", "STATUS_MARKS", "JOINT_WORDS",
           "scoreboard_html", "record_blocks_html", "explained_counts", "register_summary", "coverage",
           "unbacked_register_rows", "SEVERITY_COLOURS", "register_html", "KIND_WORDS", "kind_html", "verdicts_view"]

STATUS_LABELS = {
    "reproduced": "reproduced",
    "within_rounding": "within rounding",
    "not_reproduced": "not reproduced",
    "contradicted": "contradicted",
}
SEVERITY_LABELS = {1: "changes a conclusion", 2: "changes or blocks a number", 3: "cosmetic"}


READING_SETS = {"stated": ("stated", "common"), "fitted": ("fitted", "common")}
"""The rows each reading counts: its own and those that depend on no fitted parameter."""
READING_LABELS = {"stated": "f as stated (Table 5)", "fitted": "f fitted (Tables 8, 11)"}
PATH_LABELS = {"stage": "stage path", "end_to_end": "end-to-end path"}


def anchor(table: int, path: str, status: str, reading: str = "") -> str:
    """HTML id of the block of record rows for one table, path, reading and status."""
    return f"t{int(table)}-{path}-{reading + '-' if reading else ''}{status}"


def counted(record: pd.DataFrame, path: str, reading: str, kind: str = "recomputed") -> pd.DataFrame:
    """The rows of one path that count under ``reading`` (``stated`` or ``fitted``): of one ``kind``,
    repeats left out."""
    return record[(record["path"] == path) & record["reading"].isin(READING_SETS[reading])
                  & (record["kind"] == kind) & (record["repeats"] == "")]


def scoreboard(record: pd.DataFrame, path: str = "stage", reading: str = "fitted",
               kind: str = "recomputed") -> pd.DataFrame:
    """Counts of printed numbers per table (rows) and status (columns) on one path and reading."""
    sub = counted(record, path, reading, kind)
    counts = sub.groupby(["table", "status"]).size().unstack(fill_value=0)
    counts = counts.reindex(columns=list(STATUSES), fill_value=0)
    counts["total"] = counts.sum(axis=1)
    return counts.astype(int)


def headline(record: pd.DataFrame) -> dict[tuple[str, str], dict[str, int]]:
    """Counts for the front page: ``{(path, reading): {status: n, 'total': n}}`` of recomputed numbers,
    and ``('consistency', reading)`` of the consistency checks (stage path), repeats not counted."""
    out: dict[tuple[str, str], dict[str, int]] = {}
    for path in PATH_LABELS:
        for reading in READING_SETS:
            c = counted(record, path, reading)["status"].value_counts()
            out[(path, reading)] = {s: int(c.get(s, 0)) for s in STATUSES} | {"total": int(c.sum())}
    for reading in READING_SETS:
        c = counted(record, "stage", reading, "consistency")["status"].value_counts()
        out[("consistency", reading)] = {s: int(c.get(s, 0)) for s in STATUSES} | {"total": int(c.sum())}
    return out


def verdict_for(verdicts: pd.DataFrame, table: int, path: str, reading: str) -> pd.Series | None:
    """The verdict row of a table that counts under ``reading`` (its own reading, else ``common``)."""
    for r in READING_SETS[reading]:
        hit = verdicts[(verdicts["table"] == table) & (verdicts["path"] == path) & (verdicts["reading"] == r)]
        if len(hit):
            return hit.iloc[0]
    return None


SHORT_STATUS = {"reproduced": "repro&shy;duced", "within_rounding": "within rounding",
                "not_reproduced": "not repro&shy;duced", "contradicted": "contra&shy;dicted"}
STATUS_MARKS = {"reproduced": "R", "within_rounding": "W", "not_reproduced": "N", "contradicted": "C"}


JOINT_WORDS = {"consistent": "ok", "inconsistent": "no", "borderline": "borderline"}
"""The scoreboard's word for each joint verdict."""


def scoreboard_html(record: pd.DataFrame, record_page: str = "record.html",
                    verdicts: pd.DataFrame | None = None) -> str:
    """The scoreboard as a compact HTML table.

    One row per table; four cells, one per path and focal-length reading, each holding the counts of
    recomputed numbers by status (as coloured badges linking to their rows) and the table's joint
    verdict (``joint: ok``, ``joint: no`` or ``joint: borderline``, with its p-value in the tooltip). Consistency checks and
    repeated rows are not counted here.
    """
    verdicts = load_verdicts() if verdicts is None else verdicts
    index = tables()
    keys = [(p, r) for p in PATH_LABELS for r in READING_SETS]
    boards = {k: scoreboard(record, *k) for k in keys}
    all_tables = sorted(set().union(*(b.index for b in boards.values())))
    style = ("<style>.rotref-scoreboard{border-collapse:collapse;font-size:0.85em;width:100%}"
             ".rotref-scoreboard th,.rotref-scoreboard td{border:1px solid #8884;padding:2px 4px;line-height:1.3}"
             ".rotref-badge{display:inline-block;min-width:1.6em;text-align:center;border-radius:3px;"
             "margin:1px;text-decoration:none}"
             ".rotref-joint{font-size:0.8em;white-space:nowrap}"
             ".rotref-sb-wrap{overflow-x:auto}</style>")
    head = ("<tr><th rowspan='2'>Table</th><th rowspan='2'>what it prints</th>"
            + "".join(f"<th colspan='2'>{PATH_LABELS[p]}</th>" for p in PATH_LABELS) + "</tr><tr>"
            + "".join(f"<th>{READING_LABELS[r]}</th>" for _, r in keys) + "</tr>")
    legend = " ".join(f"<span class='rotref-badge rotref-status-{s}'>{STATUS_MARKS[s]}</span>"
                      f" {STATUS_LABELS[s]}" for s in STATUSES)
    lines = [style, f"<p class='rotref-sb-legend'>{legend}</p>", "<div class='rotref-sb-wrap'>",
             "<table class='rotref-scoreboard'>", f"<thead>{head}</thead><tbody>"]
    for t in all_tables:
        short = index["short"].get(t, "") if "short" in index else ""
        cells = [f"<td><a href='{record_page}#t{t}'>{t}</a></td>", f"<td>{html.escape(short)}</td>"]
        for p, r in keys:
            board = boards[(p, r)]
            badges = []
            for s in STATUSES:
                n = int(board.loc[t, s]) if t in board.index else 0
                if n:
                    badges.append(f"<a class='rotref-badge rotref-status-{s}' "
                                  f"title='{n} {STATUS_LABELS[s]}' href='{record_page}#t{t}'>{n}{STATUS_MARKS[s]}</a>")
            mine = record[(record["table"] == t) & (record["path"] == p) & record["reading"].isin(READING_SETS[r])]
            if len(mine) and (mine["repeats"] != "").all():
                cells.append("<td><span class='rotref-joint'>same as the stage path</span></td>")
                continue
            if not badges and (mine["kind"] == "consistency").any():
                badges.append("<span class='rotref-joint'>consistency checks only</span>")
            v = verdict_for(verdicts, t, p, r)
            if v is not None:
                word = JOINT_WORDS.get(v["verdict"], v["verdict"])
                badges.append(f"<span class='rotref-joint' title='Mahalanobis {fmt_sci(float(v['statistic']))} on "
                              f"{v['dof']} dof, p {_p_words(v['p_value'])} (counted from the rounding draws)'>"
                              f"joint: {word}</span>")
            cells.append(f"<td>{' '.join(badges) or '&middot;'}</td>")
        lines.append("<tr>" + "".join(cells) + "</tr>")
    lines.append("</tbody></table></div>")
    return "\n".join(lines)


def _p_words(p: object) -> str:
    t = fmt_p(p)
    return t if t[:1] in "<>" else f"= {t}"


KIND_WORDS = {
    "recomputed": "recomputed", "consistency": "consistency check",
    "method_mismatch": "method mismatch", "missing_information": "missing information",
    "contradiction": "contradiction", "typo": "typo", "arithmetic": "arithmetic",
}
"""Kinds of record rows and register entries, in words (others: underscores become spaces)."""


def kind_html(kind: str) -> str:
    """A kind in words, its program name (``method_mismatch``) in a tooltip."""
    words = KIND_WORDS.get(kind, str(kind).replace("_", " "))
    return f"<span title='{html.escape(str(kind))}'>{html.escape(words)}</span>"


def _at(text: object, printed: object) -> str:
    """A recomputed number (text) rounded to one decimal more than the printed number it stands beside."""
    t = str(text)
    d, p = decimals_of(t), decimals_of(printed)
    if d is None or p is None or d <= p + 1 or "e" in t.lower():
        return t
    return f"{float(t):.{p + 1}f}"


def verdicts_view(verdicts: pd.DataFrame) -> pd.DataFrame:
    """The joint verdicts (``data/table_verdicts.csv``) for reading: path and reading in words, the columns
    a reader needs (the p-value's method, its standard error and the chi-square value stay in the file)."""
    view = verdicts.drop(columns=[c for c in ("p_method", "p_se", "p_chi2", "numbers") if c in verdicts.columns])
    view = view.copy()
    view["path"] = view["path"].map(lambda p: PATH_LABELS.get(p, p))
    view["reading"] = view["reading"].map(lambda r: READING_LABELS.get(r, "no fitted parameter" if r == "common" else r))
    return view


def record_blocks_html(record: pd.DataFrame) -> str:
    """Every record row, grouped by table, path, reading and status, each group under an anchor.

    Each number takes one line (printed, ours, difference, tolerance, the tolerance in half units of
    the printed digit, the kind of check and the register entries that explain a miss); the reading
    (variant) and the note follow in small print, once per block where all its rows share them.
    """
    style = ("<style>.rotref-rec{border-collapse:collapse;font-size:0.85em;margin-bottom:4px}"
             ".rotref-rec td,.rotref-rec th{padding:1px 6px;border-bottom:1px solid #8883;text-align:right}"
             ".rotref-rec td.l,.rotref-rec th.l{text-align:left}"
             ".rotref-rec-wrap{overflow-x:auto}"
             ".rotref-meta{font-size:0.78em;margin:0 0 2px 0}</style>")
    out = [style]
    num = ["printed", "recomputed", "abs_diff", "tolerance", "tolerance_half_units"]
    labels = {"abs_diff": "|diff|", "tolerance_half_units": "half units", "recomputed": "ours"}
    for t, by_table in record.groupby("table", sort=True):
        out.append(f"<h3 id='t{t}'>Table {t}</h3>")
        for p in ("stage", "end_to_end"):
            for rd in ("common", "stated", "fitted"):
                by_path = by_table[(by_table["path"] == p) & (by_table["reading"] == rd)]
                for s in STATUSES:
                    block = by_path[by_path["status"] == s]
                    if block.empty:
                        continue
                    what = "" if rd == "common" else f", {READING_LABELS[rd]}"
                    out.append(f"<h4 id='{anchor(t, p, s, rd)}'>Table {t}, {PATH_LABELS[p]}{what}: "
                               f"{STATUS_LABELS[s]} ({len(block)})</h4>")
                    shared = {c: block[c].iloc[0] for c in ("variant", "fitted", "note") if block[c].nunique() == 1}
                    head = "<th class='l'>number</th>" + "".join(
                        f"<th>{labels.get(c, c)}</th>" for c in num) + "<th class='l'>finding</th><th class='l'>kind</th>"
                    rows = [f"<div class='rotref-rec-wrap'><table class='rotref-rec'><thead><tr>{head}</tr></thead><tbody>"]
                    for _, r in block.iterrows():
                        finding = " ".join(html.escape(i) for i in str(r["finding"]).split(";") if i)
                        rep = f" (repeats {html.escape(str(r['repeats']).replace('|', ' '))})" if r["repeats"] else ""
                        shown = {c: str(r[c]) if c in ("printed", "tolerance_half_units") else _at(r[c], r["printed"])
                                 for c in num}
                        cells = (f"<td class='l'>{html.escape(str(r['row']))}, {html.escape(str(r['column']))}</td>"
                                 + "".join(f"<td>{html.escape(shown[c])}</td>" for c in num)
                                 + f"<td class='l'>{finding}</td><td class='l'>{kind_html(r['kind'])}{rep}</td>")
                        rows.append(f"<tr class='rotref-status-{s}'>{cells}</tr>")
                        own = [f"{c}: {_words(r[c])}" for c in ("variant", "fitted", "note")
                               if c not in shared and str(r[c])]
                        if own:
                            rows.append(f"<tr><td class='l' colspan='8'><span class='rotref-meta'>"
                                        f"{' &middot; '.join(own)}</span></td></tr>")
                    rows.append("</tbody></table></div>")
                    out.extend(rows)
                    for c, v in shared.items():
                        if str(v):
                            out.append(f"<p class='rotref-meta'><b>{'reading' if c == 'variant' else c}</b>: {_words(v)}</p>")
    return "\n".join(out)


def _words(text: object) -> str:
    """Text with any program string in words, the original text in a tooltip (HTML)."""
    t = str(text)
    w = program_words(t)
    if w == t:
        return html.escape(t)
    return f"<span class='rotref-program' title='{html.escape(t)}'>{html.escape(w)}</span>"


def explained_counts(register: pd.DataFrame) -> pd.DataFrame:
    """Register entries that explain record rows, with how many (the ``record_rows`` column)."""
    sub = register[register["record_rows"].astype(int) > 0]
    return sub[["id", "severity", "where", "record_rows"]].sort_values("record_rows", ascending=False)


def register_summary(register: pd.DataFrame) -> pd.DataFrame:
    """Counts of register entries by kind and severity."""
    table = register.groupby(["kind", "severity"]).size().unstack(fill_value=0)
    table = table.reindex(columns=[1, 2, 3], fill_value=0)
    table.columns = [SEVERITY_LABELS[c] for c in table.columns]
    table["total"] = table.sum(axis=1)
    return table.sort_values("total", ascending=False)


def coverage(record: pd.DataFrame, tables_: Iterable[int] = range(8, 22),
             path: str = "stage") -> list[tuple[int, str, str]]:
    """Printed cells of the given tables that have no row on ``path`` in the record."""
    from rotref.paper import printed

    have = set(zip(record.loc[record["path"] == path, "table"].astype(int),
                   record.loc[record["path"] == path, "row"], record.loc[record["path"] == path, "column"]))
    missing = []
    for n in tables_:
        p = printed(n)
        for r in p.index:
            for c in p.columns:
                if (n, str(r), str(c)) not in have:
                    missing.append((n, str(r), str(c)))
    return missing


def unbacked_register_rows(register: pd.DataFrame) -> list[str]:
    """Ids of register rows whose ``test`` names no existing test function or notebook.

    ``test`` holds one or more references separated by ``;``: a pytest node id
    ``tests/file.py::test_name`` (the file must define ``test_name``) or a notebook path
    ``notebooks/name.md`` (the file must exist).
    """
    root = DATA_DIR.parent
    bad = []
    for _, row in register.iterrows():
        refs = [r.strip() for r in str(row["test"]).split(";") if r.strip()]
        ok = bool(refs)
        for ref in refs:
            file, _, name = ref.partition("::")
            path = root / file
            if not path.is_file():
                ok = False
                break
            if name:
                func = name.split("[")[0].split("::")[-1]
                if f"def {func}(" not in path.read_text(encoding="utf-8"):
                    ok = False
                    break
        if not ok:
            bad.append(row["id"])
    return bad


SEVERITY_COLOURS = {1: "#ef9a9a", 2: "#ffcc80", 3: "#e0e0e0"}


def register_html(register: pd.DataFrame) -> str:
    """The register as readable blocks, one per entry (anchored by its id), grouped by severity."""
    out = ["<style>.rotref-entry{border-left:6px solid #8886;padding:4px 10px;margin:10px 0;"
           "background:#8881}.rotref-entry p{margin:4px 0}.rotref-entry .ev{font-size:0.9em}"
           ".rotref-entry .tst{font-size:0.8em;font-family:monospace}</style>"]
    for severity, block in register.groupby("severity", sort=True):
        out.append(f"<h3 id='severity-{severity}'>Severity {severity}: {SEVERITY_LABELS[severity]} "
                   f"({len(block)})</h3>")
        for _, r in block.iterrows():
            out.append(
                f"<div class='rotref-entry' id='{html.escape(r['id'])}' "
                f"style='border-left-color:{SEVERITY_COLOURS[severity]}'>"
                f"<p><b>{html.escape(r['id'])}</b> &middot; <i>{kind_html(r['kind'])}</i> &middot; "
                f"{html.escape(r['where'])}</p>"
                f"<p>{_words(r['finding'])}</p>"
                f"<p class='ev'><b>Evidence:</b> {_words(r['evidence'])}</p>"
                + (f"<p class='ev'><b>Explains</b> {int(r['record_rows'])} row(s) of the reproduction record "
                   f"(column <code>finding</code>).</p>" if str(r.get("record_rows", "0")) not in ("", "0") else "")
                + f"<p class='tst'>held by: {html.escape(r['test'])}</p></div>")
    return "\n".join(out)

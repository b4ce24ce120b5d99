"""Presentation helpers for the notebooks and the book: the scoreboard and status colours.

Nothing here computes a reproduction; it reads ``data/reproduction.csv`` and
``data/inconsistencies.csv`` (written by ``python -m rotref reproduce``) and lays them out.
"""

from __future__ import annotations

import html

import pandas as pd

from rotref.paper import DATA_DIR, tables
from rotref.reproduce.record import STATUSES

STATUS_COLOURS = {
    "reproduced": "#c8e6c9",
    "within_rounding": "#fff59d",
    "not_reproduced": "#ffcc80",
    "contradicted": "#ef9a9a",
}
STATUS_LABELS = {
    "reproduced": "reproduced",
    "within_rounding": "within rounding",
    "not_reproduced": "not reproduced",
    "contradicted": "contradicted",
}
SEVERITY_LABELS = {1: "changes a conclusion", 2: "changes or blocks a number", 3: "cosmetic"}


def load_record() -> pd.DataFrame:
    """The reproduction record, with ``printed`` kept as text."""
    return pd.read_csv(DATA_DIR / "reproduction.csv", dtype={"printed": str, "row": str, "column": str,
                                                           "variant": str, "note": str},
                       keep_default_na=False)


def load_register() -> pd.DataFrame:
    """The inconsistency register."""
    return pd.read_csv(DATA_DIR / "inconsistencies.csv", dtype=str, keep_default_na=False).assign(
        severity=lambda d: d["severity"].astype(int))


def anchor(table: int, path: str, status: str) -> str:
    """HTML id of the block of record rows for one table, path and status."""
    return f"t{int(table)}-{path}-{status}"


def scoreboard(record: pd.DataFrame, path: str = "stage") -> pd.DataFrame:
    """Counts of printed numbers per table (rows) and status (columns) on one path."""
    sub = record[record["path"] == path]
    counts = sub.groupby(["table", "status"]).size().unstack(fill_value=0)
    counts = counts.reindex(columns=list(STATUSES), fill_value=0)
    counts["total"] = counts.sum(axis=1)
    return counts.astype(int)


SHORT_STATUS = {"reproduced": "repro&shy;duced", "within_rounding": "within rounding",
                "not_reproduced": "not repro&shy;duced", "contradicted": "contra&shy;dicted"}


def scoreboard_html(record: pd.DataFrame, record_page: str = "record.html") -> str:
    """The scoreboard as a compact HTML table: both paths side by side, each count linking to its rows."""
    index = tables()
    boards = {p: scoreboard(record, p) for p in ("stage", "end_to_end")}
    all_tables = sorted(set().union(*(b.index for b in boards.values())))
    style = ("<style>.rotref-scoreboard{border-collapse:collapse;font-size:0.85em;width:100%}"
             ".rotref-scoreboard th,.rotref-scoreboard td{border:1px solid #ddd;padding:2px 5px;line-height:1.2}"
             ".rotref-scoreboard td.n{text-align:center;min-width:2.2em}"
             ".rotref-scoreboard td.z{text-align:center;color:#aaa}</style>")
    head = ["<th rowspan='2'>Table</th><th rowspan='2'>what it prints</th>"]
    head += [f"<th colspan='{len(STATUSES)}'>{'stage path' if p == 'stage' else 'end-to-end path'}</th>"
             for p in boards]
    sub = "".join(f"<th style='background:{STATUS_COLOURS[s]}'>{SHORT_STATUS[s]}</th>"
                  for _ in boards for s in STATUSES)
    lines = [style, "<table class='rotref-scoreboard'>", "<thead><tr>" + "".join(head) + "</tr>",
             f"<tr>{sub}</tr></thead><tbody>"]
    for t in all_tables:
        short = index["short"].get(t, "") if "short" in index else ""
        cells = [f"<td><a href='{record_page}#t{t}'>{t}</a></td>", f"<td>{html.escape(short)}</td>"]
        for p, board in boards.items():
            for s in STATUSES:
                n = int(board.loc[t, s]) if t in board.index else 0
                if n:
                    cells.append(f"<td class='n' style='background:{STATUS_COLOURS[s]}'>"
                                 f"<a href='{record_page}#{anchor(t, p, s)}'>{n}</a></td>")
                else:
                    cells.append("<td class='z'>&middot;</td>")
        lines.append("<tr>" + "".join(cells) + "</tr>")
    lines.append("</tbody></table>")
    return "\n".join(lines)


def record_blocks_html(record: pd.DataFrame) -> str:
    """Every record row, grouped by table, path and status, each group under an anchor.

    Each number takes one line (printed, ours, difference, tolerance); the reading (variant) and the
    note follow in small print, once per block where all its rows share them.
    """
    style = ("<style>.rotref-rec{border-collapse:collapse;font-size:0.85em;margin-bottom:4px}"
             ".rotref-rec td,.rotref-rec th{padding:1px 6px;border-bottom:1px solid #eee;text-align:right}"
             ".rotref-rec td.l,.rotref-rec th.l{text-align:left}"
             ".rotref-meta{font-size:0.78em;color:#444;margin:0 0 2px 0}</style>")
    out = [style]
    num = ["printed", "recomputed", "abs_diff", "tolerance"]
    for t, by_table in record.groupby("table", sort=True):
        out.append(f"<h3 id='t{t}'>Table {t}</h3>")
        for p in ("stage", "end_to_end"):
            by_path = by_table[by_table["path"] == p]
            for s in STATUSES:
                block = by_path[by_path["status"] == s]
                if block.empty:
                    continue
                out.append(f"<h4 id='{anchor(t, p, s)}'>Table {t}, {p.replace('_', '-')} path: "
                           f"{STATUS_LABELS[s]} ({len(block)})</h4>")
                shared = {c: block[c].iloc[0] for c in ("variant", "note") if block[c].nunique() == 1}
                head = "".join(f"<th class='l'>{c}</th>" for c in ("row", "column")) + "".join(
                    f"<th>{c.replace('_', ' ')}</th>" for c in num)
                rows = [f"<table class='rotref-rec'><thead><tr>{head}</tr></thead><tbody>"]
                for _, r in block.iterrows():
                    cells = (f"<td class='l'>{html.escape(str(r['row']))}</td>"
                             f"<td class='l'>{html.escape(str(r['column']))}</td>"
                             + "".join(f"<td>{html.escape(str(r[c]))}</td>" for c in num))
                    rows.append(f"<tr style='background:{STATUS_COLOURS[s]}'>{cells}</tr>")
                    own = [f"{c}: {html.escape(str(r[c]))}" for c in ("variant", "note")
                           if c not in shared and str(r[c])]
                    if own:
                        rows.append(f"<tr><td class='l' colspan='6'><span class='rotref-meta'>"
                                    f"{' &middot; '.join(own)}</span></td></tr>")
                rows.append("</tbody></table>")
                out.extend(rows)
                for c, v in shared.items():
                    if str(v):
                        out.append(f"<p class='rotref-meta'><b>{c}</b>: {html.escape(str(v))}</p>")
    return "\n".join(out)


def styled(frame: pd.DataFrame, status_column: str = "status"):
    """A pandas Styler colouring each row by its status (the column must exist)."""
    def colour(row):
        c = STATUS_COLOURS.get(row[status_column], "")
        return [f"background-color: {c}" if c else ""] * len(row)
    return frame.style.apply(colour, axis=1).hide(axis="index")


def colour_cells(frame: pd.DataFrame, statuses: pd.DataFrame):
    """Styler colouring each cell of ``frame`` by the status in the same cell of ``statuses``."""
    def colours(_):
        return statuses.map(lambda s: f"background-color: {STATUS_COLOURS.get(s, '')}" if s in STATUS_COLOURS else "")
    return frame.style.apply(colours, axis=None)


def register_summary(register: pd.DataFrame) -> pd.DataFrame:
    """Counts of register entries by kind and severity."""
    table = register.groupby(["kind", "severity"]).size().unstack(fill_value=0)
    table = table.reindex(columns=[1, 2, 3], fill_value=0)
    table.columns = [SEVERITY_LABELS[c] for c in table.columns]
    table["total"] = table.sum(axis=1)
    return table.sort_values("total", ascending=False)


def coverage(record: pd.DataFrame, tables_=range(8, 22), path: str = "stage") -> list[tuple[int, str, str]]:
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
    ``notebooks/name.ipynb`` (the file must exist).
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
    out = ["<style>.rotref-entry{border-left:6px solid #ccc;padding:4px 10px;margin:10px 0;"
           "background:#fafafa}.rotref-entry p{margin:4px 0}.rotref-entry .ev{font-size:0.9em;color:#333}"
           ".rotref-entry .tst{font-size:0.8em;color:#555;font-family:monospace}</style>"]
    for severity, block in register.groupby("severity", sort=True):
        out.append(f"<h3 id='severity-{severity}'>Severity {severity}: {SEVERITY_LABELS[severity]} "
                   f"({len(block)})</h3>")
        for _, r in block.iterrows():
            out.append(
                f"<div class='rotref-entry' id='{html.escape(r['id'])}' "
                f"style='border-left-color:{SEVERITY_COLOURS[severity]}'>"
                f"<p><b>{html.escape(r['id'])}</b> &middot; <i>{html.escape(r['kind'])}</i> &middot; "
                f"{html.escape(r['where'])}</p>"
                f"<p>{html.escape(r['finding'])}</p>"
                f"<p class='ev'><b>Evidence:</b> {html.escape(r['evidence'])}</p>"
                f"<p class='tst'>held by: {html.escape(r['test'])}</p></div>")
    return "\n".join(out)

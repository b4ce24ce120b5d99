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
    """Every record row, grouped by table, path and status, each group under an anchor."""
    out = []
    cols = ["row", "column", "printed", "recomputed", "abs_diff", "tolerance", "status", "variant", "note"]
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
                out.append(styled(block[cols]).to_html())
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

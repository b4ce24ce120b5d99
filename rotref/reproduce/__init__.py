"""Recompute every printed number of Tables 8-21 and write the reproduction record.

``python -m rotref reproduce`` writes

* ``data/reproduction.csv``: one row per printed number and path (columns in
  :data:`rotref.reproduce.record.COLUMNS`), from the stage modules
  :mod:`rotref.reproduce.photogrammetry` (Tables 8, 9, 11, 12) and :mod:`rotref.reproduce.circle`
  (Tables 10, 13-15, 20, 21) and :mod:`rotref.reproduce.weighted` (Tables 16-19); and
* ``data/inconsistencies.csv``: the inconsistency register, merged from the fragments in
  ``data/inconsistencies/*.csv`` (one per area), sorted by severity then id.

``--check`` writes nothing and exits 1 when either committed file differs from a fresh run.
"""

from __future__ import annotations

import csv
import importlib
import io
import sys
from pathlib import Path

from rotref._cli import ArgumentParser
from rotref.paper import DATA_DIR
from rotref.reproduce.record import COLUMNS, STATUSES

STAGE_MODULES = ("rotref.reproduce.photogrammetry", "rotref.reproduce.circle", "rotref.reproduce.weighted")
REGISTER_COLUMNS = ["id", "where", "kind", "severity", "finding", "evidence", "test"]
KINDS = ("typo", "duplicate", "contradiction", "impossible_value", "unit", "label", "garbled_equation",
         "missing_information", "method_mismatch")


def all_rows() -> list[dict]:
    """Every row of the reproduction record, in a stable order."""
    rows = []
    for name in STAGE_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        rows.extend(r.as_dict() for r in module.rows())
    for r in rows:
        if r["status"] not in STATUSES:
            raise ValueError(f"row {r['table']}/{r['row']}/{r['column']}: bad status {r['status']!r}")
    path_order = {"stage": 0, "end_to_end": 1}
    rows.sort(key=lambda r: (int(r["table"]), path_order[r["path"]]))
    return rows


def register_rows() -> list[dict]:
    """The inconsistency register merged from ``data/inconsistencies/*.csv``."""
    rows = []
    for path in sorted((DATA_DIR / "inconsistencies").glob("*.csv")):
        with open(path, encoding="utf-8", newline="") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames != REGISTER_COLUMNS:
                raise ValueError(f"{path.name}: columns must be {REGISTER_COLUMNS}, got {reader.fieldnames}")
            for r in reader:
                if r["kind"] not in KINDS:
                    raise ValueError(f"{path.name}: {r['id']}: unknown kind {r['kind']!r}")
                if r["severity"] not in ("1", "2", "3"):
                    raise ValueError(f"{path.name}: {r['id']}: severity must be 1, 2 or 3")
                rows.append(r)
    ids = [r["id"] for r in rows]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ValueError(f"duplicate register ids: {dup}")
    rows.sort(key=lambda r: (int(r["severity"]), r["id"]))
    return rows


def _to_csv(rows: list[dict], columns: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def outputs() -> dict[Path, str]:
    """The text of both output files, keyed by path."""
    return {
        DATA_DIR / "reproduction.csv": _to_csv(all_rows(), COLUMNS),
        DATA_DIR / "inconsistencies.csv": _to_csv(register_rows(), REGISTER_COLUMNS),
    }


def main(argv: list[str]) -> int:
    from rotref._cli import Progress, add_quiet

    parser = ArgumentParser(
        prog="python -m rotref reproduce",
        description=__doc__.splitlines()[0] + "\n(data/reproduction.csv and data/inconsistencies.csv).",
        examples=("python -m rotref reproduce            # rewrite both records",
                  "python -m rotref reproduce --check    # compare with the committed files, write nothing"),
        exit_codes={0: "written, or (--check) both committed files match a fresh run",
                    1: "--check: a committed file differs from a fresh run (named on stderr)",
                    2: "bad option or malformed input data (one line on stderr)"})
    parser.add_argument("--check", action="store_true", help="compare with the committed files, write nothing")
    add_quiet(parser)
    args = parser.parse_args(argv)
    progress = Progress("rotref reproduce", quiet=args.quiet)
    with progress.task("recomputing Tables 8-21 and merging the register"):
        texts = outputs()
    stale, checked = [], []
    for path, text in texts.items():
        rel = path.relative_to(DATA_DIR.parent)
        old = path.read_text(encoding="utf-8") if path.exists() else None
        if args.check:
            if old != text:
                stale.append(path.name)
            checked.append(f"{rel} ({text.count(chr(10)) - 1} rows)")
        elif old != text:
            path.write_text(text, encoding="utf-8")
            if not args.quiet:
                print(f"wrote {rel}")
        elif not args.quiet:
            print(f"unchanged {rel}")
    if stale:
        print(f"out of date: {', '.join(stale)} (run python -m rotref reproduce)", file=sys.stderr)
        return 1
    if args.check and not args.quiet:
        print(f"up to date: {' and '.join(checked)} match a fresh recomputation")
    return 0

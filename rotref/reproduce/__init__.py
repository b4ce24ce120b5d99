"""Recompute every printed number of Tables 8-21 and write the reproduction record.

``python -m rotref reproduce`` writes

* ``data/reproduction.csv``: one row per printed number and path (columns in
  :data:`rotref.reproduce.record.COLUMNS`), from the stage modules
  :mod:`rotref.reproduce.photogrammetry` (Tables 8, 9, 11, 12) and :mod:`rotref.reproduce.circle`
  (Tables 10, 13-15, 20, 21) and :mod:`rotref.reproduce.weighted` (Tables 16-19); and
* ``data/inconsistencies.csv``: the inconsistency register, merged from the fragments in
  ``data/inconsistencies/*.csv`` (one per area), sorted by severity then id, with ``record_rows``: how
  many rows of the record each entry explains;
* ``data/table_verdicts.csv``: the joint verdict of every table, path and reading
  (:func:`rotref.reproduce.record.joint_verdict`);
* ``data/fitted_parameters.csv``: every parameter a reading fits, with its value, standard error and
  the printed numbers it had to explain;
* ``data/erratum/tableNN.csv`` (:mod:`rotref.reproduce.erratum`, when present);
* ``data/searches/*.csv``: every search over readings that chose a stage's reading, best first
  (:mod:`rotref.reproduce.searches`), and ``data/monte_carlo/*.csv``: the Monte Carlo study of the
  estimators (:mod:`rotref.reproduce.monte_carlo`), so that the book reads them instead of computing.

Which register entries explain which rows is declared in ``data/inconsistencies/explains.csv``
(``id,table,path,reading,row,column``; ``*`` matches anything): every row that is not reproduced or
is contradicted must be matched by at least one entry, and every id there must exist.

``--check`` writes nothing and exits 1 when a committed file differs from a fresh run beyond the
numerical tolerances of :mod:`rotref.reproduce.compare` (statuses, verdicts and texts exactly).
Re-recording is the separate, deliberate ``python -m rotref reproduce`` (``make reproduce``).
"""

from __future__ import annotations

import csv
import importlib
import importlib.util
import io
import sys
from collections.abc import Iterable, Mapping, Sequence
from functools import lru_cache
from pathlib import Path

from rotref._cli import ArgumentParser
from rotref.paper import DATA_DIR
from rotref.readings import record_order
from rotref.reproduce.record import COLUMNS, SEED, STATUSES, VERDICT_P, Row, joint_verdicts

__all__ = ["STAGE_MODULES", "REGISTER_COLUMNS", "REGISTER_OUTPUT_COLUMNS", "EXPLAINS_COLUMNS",
           "VERDICT_COLUMNS", "FITTED_COLUMNS", "FINDING_KINDS", "fitted_directions", "record_rows",
           "linearity_disagreements", "CHANCE_MISS", "all_rows", "explains", "unexplained_rows",
           "table_verdicts", "fitted_parameters", "register_rows", "register_with_counts", "outputs",
           "check_outputs", "single_blas_thread", "main"]

STAGE_MODULES = ("rotref.reproduce.photogrammetry", "rotref.reproduce.circle", "rotref.reproduce.weighted")
REGISTER_COLUMNS = ["id", "where", "kind", "severity", "finding", "evidence", "test"]
REGISTER_OUTPUT_COLUMNS = REGISTER_COLUMNS + ["record_rows"]
EXPLAINS_COLUMNS = ["id", "table", "path", "reading", "row", "column"]
VERDICT_COLUMNS = ["table", "path", "reading", "numbers", "statistic", "dof", "p_value", "p_se", "p_chi2",
                   "verdict", "misses", "chance_misses", "p_misses", "deciding", "p_method"]
FITTED_COLUMNS = ["parameter", "experiment", "stated_value (mm)", "fitted_value (mm)", "standard_error (mm)",
                  "fitted_to", "numbers", "dof", "statistic", "p_value", "label"]
FINDING_KINDS = ("typo", "duplicate", "contradiction", "impossible_value", "unit", "label", "garbled_equation",
         "missing_information", "method_mismatch")


@lru_cache(maxsize=None)
def _stage_rows() -> tuple:
    """Every row of the stage modules, ordered, with ``repeats`` and the declared findings filled in."""
    rows = []
    for name in STAGE_MODULES:
        rows.extend(importlib.import_module(name).rows())
    for r in rows:
        if r.status not in STATUSES:
            raise ValueError(f"row {r.table}/{r.row}/{r.column}: bad status {r.status!r}")
    path_order = {"stage": 0, "end_to_end": 1}
    rows.sort(key=lambda r: (int(r.table), path_order[r.path], record_order(r.reading)))
    _mark_repeats(rows)
    _attach_findings(rows, explains())
    return tuple(rows)


def fitted_directions() -> dict:
    """``(table, reading) -> direction`` for every table whose numbers a parameter was fitted to: the
    change of its residual vector per unit of that parameter (the focal lengths, fitted to Tables 8
    and 11 under the ``fitted`` reading), in the order of the table's rows in the record."""
    from rotref.paper import EXPERIMENTS, experiment
    from rotref.reproduce.photogrammetry import fitted_focal_length
    return {(experiment(e).tables.orientation, "fitted"): fitted_focal_length(e)["direction"] for e in EXPERIMENTS}


@lru_cache(maxsize=None)
def _verdicts(seed: int = SEED) -> tuple:
    """``((table, path, reading), verdict dict)`` for every group of the record, in record order."""
    groups: dict[tuple[int, str, str], list[Row]] = {}
    for r in _stage_rows():
        groups.setdefault((r.table, r.path, r.reading), []).append(r)
    directions = fitted_directions()
    found = joint_verdicts([(rows, directions.get((key[0], key[2]))) for key, rows in groups.items()], seed=seed)
    return tuple(zip(groups, found))


@lru_cache(maxsize=None)
def record_rows(seed: int = SEED) -> tuple:
    """Every :class:`rotref.reproduce.record.Row` of the record, ordered, with ``repeats`` and
    ``finding`` filled in. A miss that no declared entry explains, in a table that is consistent with
    rounding as a whole and whose number of misses rounding alone produces often enough
    (``p_misses >= VERDICT_P``), is recorded as the chance miss it is (register P12)."""
    import copy
    verdicts = dict(_verdicts(seed))
    rows = [copy.copy(r) for r in _stage_rows()]
    disagree = linearity_disagreements()
    for r in rows:
        r.linearity = disagree.get((str(r.table), r.row, r.column, r.path, r.reading), "")
        v = verdicts[(r.table, r.path, r.reading)]
        if (r.status == "not_reproduced" and not r.finding and v["verdict"] != "inconsistent"
                and v["p_misses"] >= VERDICT_P):
            r.finding = CHANCE_MISS
    return tuple(rows)


def linearity_disagreements() -> dict:
    """``(table, row, column, path, reading) -> reason`` for every row whose status the committed Monte
    Carlo cross-check (``data/linearity.csv``, :mod:`rotref.reproduce.crosscheck`) would change."""
    path = DATA_DIR / "linearity.csv"
    if not path.exists():
        return {}
    with open(path, encoding="utf-8", newline="") as fh:
        return {(r["table"], r["row"], r["column"], r["path"], r["reading"]):
                f"Monte Carlo spread {r['spread_mc']} +/- {r['spread_mc_se']} against the linear {r['spread_linear']}: "
                f"status {r['status_mc']}" for r in csv.DictReader(fh) if r["agrees"] != "yes"}


CHANCE_MISS = "P12"
"""The register entry of a per-number miss that rounding alone explains (a false alarm of the 95 %
rule in a table that is consistent as a whole)."""


def all_rows(seed: int = SEED) -> list[dict]:
    """Every row of the reproduction record as a dict of its CSV columns, in a stable order."""
    return [r.as_dict() for r in record_rows(seed)]


def _mark_repeats(rows: Iterable[Row]) -> None:
    """A row that compares the same recomputed number with the same printed text, under the same
    reading, as an earlier row repeats it (Tables 8/11 end to end repeat the stage; Table 20's end-to-end
    measured values repeat Tables 10, 14 and 17): it is kept, marked, and not counted again."""
    seen: dict[tuple[str, str, str, str], Row] = {}
    for r in rows:
        key = (r.reading, r.printed, f"{r.recomputed:.9e}", r.status)
        if key in seen:
            first = seen[key]
            r.repeats = f"{first.table}|{first.row}|{first.column}|{first.path}"
        else:
            seen[key] = r


def explains() -> list[dict]:
    """The declared links from register entries to record rows (``data/inconsistencies/explains.csv``)."""
    path = DATA_DIR / "inconsistencies" / "explains.csv"
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames != EXPLAINS_COLUMNS:
            raise ValueError(f"{path.name}: columns must be {EXPLAINS_COLUMNS}, got {reader.fieldnames}")
        return list(reader)


def _matches(link: Mapping[str, str], r: Row) -> bool:
    def ok(pattern: str, value: object) -> bool:
        return pattern == "*" or any(p.strip() == str(value) for p in pattern.split("|"))
    return (ok(link["table"], r.table) and ok(link["path"], r.path) and ok(link["reading"], r.reading)
            and ok(link["row"], r.row) and ok(link["column"], r.column))


def _attach_findings(rows: Iterable[Row], links: Sequence[Mapping[str, str]]) -> None:
    for r in rows:
        if r.status in ("not_reproduced", "contradicted"):
            ids = sorted({link["id"] for link in links if _matches(link, r)})
            r.finding = ";".join(ids)


def unexplained_rows(rows: Iterable[Row] | None = None) -> list[str]:
    """Rows that are not reproduced or are contradicted and that no register entry explains."""
    rows = record_rows() if rows is None else rows
    return [f"{r.table}|{r.row}|{r.column}|{r.path}|{r.reading}" for r in rows
            if r.status in ("not_reproduced", "contradicted") and not r.finding]


def table_verdicts(seed: int = SEED) -> list[dict]:
    """The joint verdict (:func:`rotref.reproduce.record.joint_verdict`) of each table, path and reading,
    as the rows of ``data/table_verdicts.csv``."""
    out = []
    for (table, path, reading), v in _verdicts(seed):
        out.append(dict(table=table, path=path, reading=reading, numbers=v["numbers"],
                        statistic=f"{v['statistic']:.4g}", dof=v["dof"], p_value=_p_text(v["p_value"], v["draws"]),
                        p_se=f"{v['p_se']:.2g}", p_chi2=f"{v['p_chi2']:.3g}", verdict=v["verdict"],
                        misses=v["misses"], chance_misses=f"{v['chance_misses']:.3f}",
                        p_misses=_p_text(v["p_misses"], v["draws"]), deciding=v["deciding"],
                        p_method=f"counted from {v['draws']} draws (seed {v['seed']}) of the linearised rounding"))
    return out


def _p_text(p: float, draws: int) -> str:
    """A counted p-value to 3 significant digits; at its floor ``1 / (draws + 1)`` it is an upper bound."""
    if p <= 1.0 / (draws + 1) * (1 + 1e-12):
        return f"<{3.0 / draws:.1g}"  # the 95 % upper bound when no draw reaches the statistic
    return f"{p:.3g}"


def fitted_parameters() -> list[dict]:
    """Every fitted parameter of the record's readings (the two focal lengths)."""
    from rotref.reproduce.photogrammetry import EXPERIMENTS, fitted_focal_length
    out = []
    for e in EXPERIMENTS:
        f = fitted_focal_length(e)
        out.append({"parameter": f["parameter"], "experiment": e,
                    "stated_value (mm)": f"{f['stated']:.2f}", "fitted_value (mm)": f"{f['value']:.6f}",
                    "standard_error (mm)": f"{f['se']:.6f}", "fitted_to": f"Table {f['table']}",
                    "numbers": f["numbers"], "dof": f["dof"], "statistic": f"{f['statistic']:.4g}",
                    "p_value": f"{f['p_value']:.3g}", "label": f["label"]})
    return out


def register_rows() -> list[dict]:
    """The inconsistency register merged from ``data/inconsistencies/*.csv``."""
    rows = []
    for path in sorted((DATA_DIR / "inconsistencies").glob("*.csv")):
        if path.name == "explains.csv":  # the links to the record, not register entries
            continue
        with open(path, encoding="utf-8", newline="") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames != REGISTER_COLUMNS:
                raise ValueError(f"{path.name}: columns must be {REGISTER_COLUMNS}, got {reader.fieldnames}")
            for r in reader:
                if r["kind"] not in FINDING_KINDS:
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


def register_with_counts(seed: int = SEED) -> list[dict]:
    """The register with ``record_rows``: how many (uncounted repeats excluded) record rows each
    entry explains."""
    counts: dict[str, int] = {}
    for r in record_rows(seed):
        if r.repeats:
            continue
        for i in filter(None, r.finding.split(";")):
            counts[i] = counts.get(i, 0) + 1
    return [dict(r, record_rows=counts.get(r["id"], 0)) for r in register_rows()]


def outputs(seed: int = SEED, studies: bool = True) -> dict[Path, str]:
    """The text of every output file, keyed by path (``seed``: of the null draws of the verdicts).

    ``studies``: also the searches over readings (``data/searches/*.csv``,
    :mod:`rotref.reproduce.searches`) and the Monte Carlo study (``data/monte_carlo/*.csv``,
    :mod:`rotref.reproduce.monte_carlo`), run in two worker processes while the record is computed here.
    """
    if not studies:
        return _record_outputs(seed)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from rotref.reproduce import monte_carlo as M, pipeline as PL, searches as S
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context("spawn"),
                             initializer=single_blas_thread) as pool:
        searched = S.submit(pool)  # the longest first
        simulated = M.submit(pool)
        piped = PL.submit(pool)
        out = _record_outputs(seed)
        out.update(S.collect(searched))
        out.update(M.collect(simulated))
        out.update(PL.collect(piped))
    return out


def single_blas_thread() -> None:
    """Limit BLAS to one thread in this process. The record runs three processes (itself and two
    workers) on small matrices; BLAS threads on top of them only contend for the cores. The results
    do not depend on it (every member of a batch is computed alike)."""
    from threadpoolctl import threadpool_limits
    threadpool_limits(limits=1)


def _record_outputs(seed: int) -> dict[Path, str]:
    """The record's own files: reproduction, register, verdicts, fitted parameters, erratum."""
    record_text = _to_csv(all_rows(seed), COLUMNS)
    out = {
        DATA_DIR / "reproduction.csv": record_text,
        DATA_DIR / "inconsistencies.csv": _to_csv(register_with_counts(seed), REGISTER_OUTPUT_COLUMNS),
        DATA_DIR / "table_verdicts.csv": _to_csv(table_verdicts(seed), VERDICT_COLUMNS),
        DATA_DIR / "fitted_parameters.csv": _to_csv(fitted_parameters(), FITTED_COLUMNS),
    }
    if importlib.util.find_spec("rotref.reproduce.erratum") is not None:
        from rotref.reproduce.committed import load_record
        record = load_record(io.StringIO(record_text))
        out.update(importlib.import_module("rotref.reproduce.erratum").outputs(record=record))
    return out


def check_outputs(texts: dict[Path, str]) -> list:
    """Compare fresh output texts with the committed files (:mod:`rotref.reproduce.compare`)."""
    from rotref.reproduce.compare import compare_text
    return [compare_text(path.name, path.read_text(encoding="utf-8") if path.exists() else None, text)
            for path, text in texts.items()]


def main(argv: list[str]) -> int:
    from rotref._cli import Progress, add_quiet

    parser = ArgumentParser(
        prog="python -m rotref reproduce",
        description=__doc__.splitlines()[0] + "\n(data/reproduction.csv, data/inconsistencies.csv, "
                    "data/table_verdicts.csv, data/fitted_parameters.csv, data/erratum/, data/searches/, data/monte_carlo/).",
        examples=("python -m rotref reproduce            # re-record: rewrite the committed records",
                  "python -m rotref reproduce --check    # verify: compare with the committed files, write nothing",
                  "python -m rotref reproduce --check --record-only   # the record alone (no searches, no Monte Carlo)",
                  "python -m rotref reproduce --check --seed 3   # verify under other null draws of the verdicts"),
        exit_codes={0: "written, or (--check) every committed file agrees with a fresh run within its tolerances",
                    1: "--check: a number moved beyond its tolerance, or a status, verdict or text differs",
                    2: "bad option or malformed input data (one line on stderr)"})
    parser.add_argument("--check", action="store_true",
                        help="compare with the committed files within the stated numerical tolerances "
                             "(rotref.reproduce.compare), write nothing")
    parser.add_argument("--seed", type=int, default=SEED,
                        help=f"seed of the null draws that count the tables' p-values (default {SEED}); "
                             "no status depends on it, only verdicts labelled borderline may")
    parser.add_argument("--record-only", action="store_true",
                        help="only the record's own files: leave out the searches over readings and the Monte "
                             "Carlo study (data/searches/, data/monte_carlo/; about half of the wall time)")
    parser.add_argument("--cross-check", action="store_true",
                        help="also run the Monte Carlo cross-check of the linearised tolerances "
                             "(rotref.reproduce.crosscheck: data/linearity.csv; about 5 minutes on 2 cores)")
    add_quiet(parser)
    args = parser.parse_args(argv)
    single_blas_thread()
    progress = Progress("rotref reproduce", quiet=args.quiet)
    what = "" if args.record_only else ", the searches over readings and the Monte Carlo study"
    with progress.task(f"recomputing Tables 8-21 and merging the register{what}"):
        texts = outputs(args.seed, studies=False) if args.record_only else outputs(args.seed)
    if args.cross_check:
        from rotref.reproduce import crosscheck
        with progress.task(f"Monte Carlo cross-check: {crosscheck.DRAWS} draws of the nonlinear chain per "
                           "experiment and reading"):
            texts[DATA_DIR / "linearity.csv"] = _to_csv(crosscheck.cross_check(), crosscheck.COLUMNS)
    if args.check:
        results = check_outputs(texts)
        bad = [c for c in results if not c.ok]
        if not args.quiet or bad:
            for path, c in zip(texts, results):
                state = "agrees" if c.ok else f"DIFFERS ({len(c.differences)})"
                moved = (f"; {c.moved} numbers moved within tolerance, most: {c.largest[1]}" if c.moved else "")
                print(f"{path.relative_to(DATA_DIR.parent)}: {c.rows} rows, {state}{moved}",
                      file=sys.stderr if bad else sys.stdout)
                for line in c.differences[:20]:
                    print(f"  {line}", file=sys.stderr)
                if len(c.differences) > 20:
                    print(f"  ... and {len(c.differences) - 20} more", file=sys.stderr)
        if bad:
            print(f"reproduce --check: {len(bad)} of {len(results)} files differ from a fresh recomputation "
                  "beyond the stated tolerances (listed above); the committed record was left as it is",
                  file=sys.stderr)
            return 1
        if not args.quiet:
            print(f"reproduce --check: all {len(results)} files agree with a fresh recomputation "
                  f"(seed {args.seed})")
        return 0
    for path, text in texts.items():
        rel = path.relative_to(DATA_DIR.parent)
        old = path.read_text(encoding="utf-8") if path.exists() else None
        if old != text:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            if not args.quiet:
                print(f"wrote {rel}")
        elif not args.quiet:
            print(f"unchanged {rel}")
    return 0

"""An erratum of the results tables (Tables 8-21): each printed number beside two recomputations.

``python -m rotref.reproduce.erratum`` writes ``data/erratum/tableNN.csv`` (14 files), one row per
printed number, with the columns of :data:`COLUMNS`:

``printed``
    the number as printed (text, trailing zeros kept).
``reading_value``, ``reading``, ``reading_status``
    (a) what the paper's own printed inputs give under the reading that reproduces the table, taken
    from the reproduction record (``data/reproduction.csv``, stage path): its ``recomputed`` value,
    its ``variant`` (plus, where the record names one, the fitted parameter, e.g. a focal length fitted
    to Table 8) and its ``status``. Where the record holds both a stated and a fitted reading of a
    number, the fitted one is taken (``reading`` = ``fitted``, else ``common``, else ``stated``).
``corrected_value``, ``corrected_method``, ``corrected_minus_printed``
    (b) the method as the paper describes it, done right on the same printed inputs as the stage path:

    * Tables 8/11: space resection with the focal length that Table 5 states, under the resection
      reading the record chose (:func:`rotref.reproduce.photogrammetry.chosen_resection_variant`);
    * Tables 9/12: forward intersection from the printed Table 8/11 with Table 5's focal length;
    * Tables 10/13: the classical fit of Section II-B-2 on all four points of Table 9/12 (the sphere
      of eq. 2 cut by the fitted plane, ``sphere_plane_svd``);
    * Tables 14/15: the equal-weight centre of the record's reading with eq. 7's radius measured to
      the points (not to the chord midpoints);
    * Tables 16-19: the loop of Fig. 9 on the printed stage inputs
      (:func:`rotref.reproduce.weighted.our_loop`), its radius by eq. 7 to the points with the loop's
      own bisector weights, stopped by eq. 16 as stated (threshold ``termination_threshold``, cap
      ``max_iterations`` of ``data/paper/facts.csv``); a loop the stated rule never runs has no value
      and its method says where the rule ended;
    * Tables 20/21: the radii of the three corrected methods (classical of Table 10/13, equal weight
      of Table 14/15, weighted at the loop the stated rule outputs), their absolute errors
      ``|R - R_true|`` and relative errors ``100 |R - R_true| / R_true`` (true radii from facts.csv).

    ``corrected_minus_printed`` is ``corrected_value - float(printed)``.

Numbers carry the printed precision plus three digits (as the record does); ``unit`` is read from
the row or column label (``mm``, ``rad``, ``%``, or empty for the weights). ``--check`` writes nothing
and exits 1 when a committed file differs from a fresh run.
"""

from __future__ import annotations

import io
import re
import sys
from functools import lru_cache
from pathlib import Path
from typing import Literal, TypedDict

import numpy as np
import pandas as pd

from rotref import circle, paper
from rotref._cli import ArgumentParser
from rotref.paper import DATA_DIR
from rotref.reproduce.committed import load_erratum
from rotref.reproduce.record import printed_decimals
from rotref.weighting import WeightingVariant

__all__ = ["COLUMNS", "TABLES", "weighted_errors", "loop_off_plane", "OUT_DIR", "READING_ORDER", "readings", "corrected", "tables", "to_csv",
           "outputs", "write", "summary", "view", "notes", "main", "committed_tables", "value"]

COLUMNS = ["table", "row", "column", "unit", "printed", "reading_value", "reading", "reading_status",
           "corrected_value", "corrected_method", "corrected_minus_printed"]
TABLES = tuple(range(8, 22))
OUT_DIR = DATA_DIR / "erratum"
READING_ORDER = ("fitted", "common", "stated")
"""Preference among the record's readings of one printed number (column ``reading``, when present)."""
UNITS = ("mm", "rad", "%")

_PHOTO = {8: ("verification", "resection"), 9: ("verification", "intersection"),
          11: ("engineering", "resection"), 12: ("engineering", "intersection")}
_CIRCLE = {10: ("verification", "classical"), 13: ("engineering", "classical"),
           14: ("verification", "equal"), 15: ("engineering", "equal")}
_LOOP: dict[int, tuple[str, Literal["weights", "results"]]] = {
    16: ("verification", "weights"), 17: ("verification", "results"),
    18: ("engineering", "weights"), 19: ("engineering", "results")}
_SUMMARY = {20: "verification", 21: "engineering"}


def _check_table(n: int) -> int:
    if n not in TABLES:
        raise ValueError(f"the erratum covers Tables {TABLES[0]}-{TABLES[-1]}, got {n!r}")
    return int(n)


def unit_of(row: str, column: str) -> str:
    """Unit of a printed number from its row and column labels: ``mm``, ``rad``, ``%`` or ``''``."""
    found = {u for u in re.findall(r"\(([^()]*)\)", f"{row} {column}") if u in UNITS}
    if len(found) > 1:
        raise ValueError(f"labels {row!r} / {column!r} name more than one unit: {sorted(found)}")
    return found.pop() if found else ""


# ---------------------------------------------------------------------------------------------------
# (a) the reading that reproduces the table, from the record


def _number(text: object) -> float:
    s = str(text).strip()
    return float(s) if s else np.nan


def readings(record: pd.DataFrame | None = None) -> pd.DataFrame:
    """One stage-path row of the record per printed number: the reading that reproduces it.

    Parameters
    ----------
    record : pandas.DataFrame, optional
        The reproduction record (default :func:`rotref.reproduce.committed.load_record`). Either today's columns,
        or with the columns ``reading`` (``stated``, ``fitted``, ``common``) and ``fitted`` (text
        naming the fitted parameter, or empty).

    Returns
    -------
    pandas.DataFrame
        Columns ``table``, ``row``, ``column``, ``reading_value`` (float, NaN where the record has
        none), ``reading`` (variant, plus ``"; " + fitted`` where not empty) and ``reading_status``.
        Where a number has several readings, the first of :data:`READING_ORDER` is taken.

    Raises
    ------
    ValueError
        On an unknown ``reading`` value, or two rows of one number under the same reading.
    """
    if record is None:
        from rotref.reproduce.committed import load_record
        record = load_record()
    for col in ("table", "row", "column", "recomputed", "status", "variant", "path"):
        if col not in record.columns:
            raise ValueError(f"the record has no column {col!r}")
    stage = record[record["path"] == "stage"].copy()
    stage["table"] = stage["table"].astype(int)
    if "reading" in stage.columns:
        unknown = sorted(set(stage["reading"]) - set(READING_ORDER))
        if unknown:
            raise ValueError(f"unknown values in the record's reading column: {unknown}; "
                             f"expected {list(READING_ORDER)}")
        stage["_rank"] = stage["reading"].map({r: k for k, r in enumerate(READING_ORDER)})
    else:
        stage["_rank"] = 0
    keys = ["table", "row", "column"]
    dup = stage.duplicated(keys + ["_rank"], keep=False)
    if dup.any():
        first = stage[dup].iloc[0]
        raise ValueError(f"the record has two stage rows of Table {first['table']} ({first['row']}, "
                         f"{first['column']}) under one reading")
    stage = stage.sort_values(keys + ["_rank"], kind="stable").drop_duplicates(keys, keep="first")
    fitted = stage["fitted"].fillna("").astype(str) if "fitted" in stage.columns else pd.Series("", stage.index)
    reading = [v if not f.strip() else f"{v}; {f.strip()}" for v, f in zip(stage["variant"], fitted)]
    return pd.DataFrame({"table": stage["table"].to_numpy(), "row": stage["row"].astype(str).to_numpy(),
                         "column": stage["column"].astype(str).to_numpy(),
                         "reading_value": [_number(x) for x in stage["recomputed"]],
                         "reading": reading, "reading_status": stage["status"].to_numpy()})


# ---------------------------------------------------------------------------------------------------
# (b) the method done right on the same printed inputs


def _photogrammetry(n: int) -> tuple[np.ndarray, str]:
    from rotref.reproduce import photogrammetry as ph
    experiment, step = _PHOTO[n]
    from rotref.readings import INTERSECTION, RESECTION
    e = paper.experiment(experiment)
    t = e.tables
    f_label, f_value = e.focal_parameter, str(e.focal_length.text)
    if step == "resection":
        v = RESECTION.reading(**dict(ph.chosen_resection_variant(), f="table5"))
        values = ph.resection_values(experiment, v)
        method = (f"space resection of Tables {t.control} + {t.images} with {f_label} = {f_value} mm as Table 5 "
                  f"states; reading resection;{v.name}")
    else:
        v = INTERSECTION.reading(**dict(ph.chosen_intersection_variant(), f="table5"))
        values = ph.intersection_values(experiment, v)
        method = (f"forward intersection from printed Table {t.orientation} and Table {t.images} with {f_label} = "
                  f"{f_value} mm as Table 5 states; reading intersection;{v.name}")
    return np.asarray(values, dtype=float), method


EQUAL_WEIGHT_TO_POINTS = "equal_weight_radius_to_points"


def _equal_weight_variant():
    from rotref.reproduce.circle import EQUAL_WEIGHT
    return circle.with_options(EQUAL_WEIGHT, name=EQUAL_WEIGHT_TO_POINTS, radius_from="points")


def _circle(n: int) -> tuple[np.ndarray, str]:
    from rotref.reproduce import circle as cs
    experiment, kind = _CIRCLE[n]
    src = paper.experiment(experiment).tables.points
    pts = cs.points(experiment)
    if kind == "classical":
        values = cs.classical_values(pts, "sphere_plane_svd")
        method = (f"classical fit of all four points of printed Table {src}: sphere of eq. 2 cut by the "
                  "least-squares plane (sphere_plane_svd)")
    else:
        v = _equal_weight_variant()
        values = cs.equal_weight_values(pts, v)
        method = (f"equal-weight centre of printed Table {src} (the record's reading: bisectors through the "
                  f"chord midpoints, squared distances); eq. 7 radius measured to the points, eq. 6 weights")
    return np.asarray(values, dtype=float)[None, :], method


class StatedLoop(TypedDict):
    """What :func:`stated_loop` returns (shapes and units in its docstring)."""

    weights: np.ndarray
    results: np.ndarray
    chosen: int
    ran: int
    stopped: str
    objective: np.ndarray


class CorrectedSummary(TypedDict):
    """What :func:`corrected_summary` returns (mm, and % for ``relative``)."""

    true: float
    radii: np.ndarray
    errors: np.ndarray
    relative: np.ndarray


@lru_cache(maxsize=None)
def stated_loop(experiment: str, weighting: str | None = None) -> StatedLoop:
    """The loop of Fig. 9 on the printed stage inputs, stopped by eq. 16 as stated.

    Returns ``{'weights': (k, 3), 'results': (k, 4) centre X, Y, Z and radius (mm), 'chosen': index of the
    loop Fig. 9 outputs, 'ran': k loops run, 'stopped': 'threshold' or 'cap', 'objective': (k,) eq. 16
    values (mm)}``. The loop is :func:`rotref.reproduce.weighted.our_loop` (the record's weighting and
    meeting-point readings); its centres and weights do not depend on the radius, which is measured here
    by eq. 7 to the points with the loop's bisector weights
    (:func:`rotref.iteration.radius_reading`, ``'points'``, ``'iteration'``). ``weighting``: the name of
    another reading of :data:`rotref.weighting.WEIGHTING_SPACE` (eqs. 12-15) to run the loop with
    (default: the record's).
    """
    from rotref.iteration import radius_reading
    from rotref.reproduce import weighted as wt
    fit = wt.our_loop(experiment, run_all=False, weighting=_weighting_variant(weighting))
    v0, _, unpack = wt.printed_inputs(experiment)
    pts = unpack(v0)[0]
    radii = [radius_reading(pts, r.centre, r.weights, "points", "iteration", wt.MEETING[1]) for r in fit.records]
    return StatedLoop(weights=np.array([r.weights for r in fit.records]),
                      results=np.array([np.append(r.centre, R) for r, R in zip(fit.records, radii)]),
                      chosen=int(fit.chosen), ran=len(fit.records), stopped=fit.stopped,
                      objective=np.array([r.objective for r in fit.records]))


@lru_cache(maxsize=None)
def _weighting_readings() -> dict[str, WeightingVariant]:
    from rotref.weighting import variants
    return {v.name: v for v in variants()}


def _weighting_variant(name: str | None) -> WeightingVariant:
    from rotref.weighting import WEIGHTING
    if name is None:
        return WEIGHTING
    known = _weighting_readings()
    if name not in known:
        raise ValueError(f"unknown weighting reading {name!r}; known: the {len(known)} names of "
                         "rotref.weighting.variants()")
    return known[name]


def weighted_errors(weighting: str | None = None) -> dict[str, tuple[float, float, float]]:
    """Per experiment, the corrected errors (mm) of the classical, equal-weight and weighted methods.

    The weighted radius is that of :func:`stated_loop` with the weighting reading ``weighting`` (the
    loop of Fig. 9 stopped by eq. 16, eq. 7's radius to the points); the classical and equal-weight
    ones are those of the corrected Tables 10/13 and 14/15, which no weighting reading changes. Returns
    ``{experiment: (classical, equal, weighted)}``, errors ``|R - true|`` in mm, so that the erratum's
    weighted column can be shown over every reading of eqs. 12-15 searched
    (``data/searches/weighted_errors.csv``).
    """
    out = {}
    for experiment, (tc, te) in (("verification", (10, 14)), ("engineering", (13, 15))):
        true, classical, equal = _fixed_radii(experiment, tc, te)
        loop = stated_loop(experiment, weighting)
        radii = (classical, equal, float(loop["results"][loop["chosen"], 3]))
        c, e, w = (abs(r - true) for r in radii)
        out[experiment] = (c, e, w)
    return out


@lru_cache(maxsize=None)
def _fixed_radii(experiment: str, classical: int, equal: int) -> tuple[float, float, float]:
    """The true radius and the corrected classical and equal-weight radii (mm), which no weighting
    reading changes."""
    return (float(paper.fact(f"{experiment}_true_radius")), float(_circle(classical)[0][0, 3]),
            float(_circle(equal)[0][0, 3]))


def loop_off_plane(experiment: str, weighting: str | None = None) -> float:
    """The largest distance (mm) of a centre of :func:`stated_loop` (reading ``weighting``) from the
    least-squares (SVD) plane of the experiment's printed test points (Table 9 or 12)."""
    from rotref.reproduce import circle as cs
    pts = cs.points(experiment)
    origin, normal = circle.fit_plane(pts, "svd")
    centres = stated_loop(experiment, weighting)["results"][:, :3]
    return float(np.abs((centres - origin) @ normal).max())


def _loop(n: int) -> tuple[np.ndarray, np.ndarray]:
    experiment, kind = _LOOP[n]
    shape = paper.printed(n).shape
    loop = stated_loop(experiment)
    values = np.full(shape, np.nan)
    methods = np.empty(shape, dtype=object)
    threshold = float(paper.fact("termination_threshold"))
    cap = int(paper.fact("max_iterations"))
    ran = loop["ran"]
    why = ("eq. 16 holds there" if loop["stopped"] == "threshold"
           else f"eq. 16 never holds; the cap is reached and loop {loop['chosen'] + 1} has the smallest eq. 16 value")
    how = (f"loop of Fig. 9 on the printed stage inputs, stopped by eq. 16 as stated ({threshold:g} mm, at most "
           f"{cap} loops): it ends at loop {ran} ({why})")
    if kind == "results":
        how += "; eq. 7 radius measured to the points with the loop's weights"
    for k in range(shape[0]):
        if k < ran:
            values[k] = loop[kind][k]
            methods[k] = how
        else:
            methods[k] = f"not run: the stated stopping rule ends at loop {ran}"
    return values, methods


def corrected_summary(experiment: str) -> CorrectedSummary:
    """Radii (mm) of the three corrected methods and their errors against the true radius.

    Returns ``{'true': mm, 'radii': (3,), 'errors': (3,) mm, 'relative': (3,) %}`` in the order of
    Table 20's columns (classical, equal weight, weighted).
    """
    exp = {v: k for k, v in _SUMMARY.items()}
    if experiment not in exp:
        raise ValueError(f"experiment must be one of {sorted(exp)}, got {experiment!r}")
    n = exp[experiment]
    classical = _circle(10 if n == 20 else 13)[0][0, 3]
    equal = _circle(14 if n == 20 else 15)[0][0, 3]
    loop = stated_loop(experiment)
    weighted = loop["results"][loop["chosen"], 3]
    true = float(paper.fact(f"{experiment}_true_radius"))
    radii = np.array([classical, equal, weighted], dtype=float)
    errors = np.abs(radii - true)
    return CorrectedSummary(true=true, radii=radii, errors=errors, relative=100.0 * errors / true)


def _summary(n: int) -> tuple[np.ndarray, np.ndarray]:
    experiment = _SUMMARY[n]
    s = corrected_summary(experiment)
    loop = stated_loop(experiment)
    t = (10, 14, 17) if n == 20 else (13, 15, 19)
    sources = [f"corrected Table {t[0]} R (classical fit of all four points)",
               f"corrected Table {t[1]} R (equal weight, radius to the points)",
               f"corrected Table {t[2]} loop{loop['chosen'] + 1} R (the loop eq. 16 outputs, radius to the points)"]
    values = np.vstack([s["radii"], s["errors"], s["relative"]])
    true = f"{s['true']:g}"
    methods = np.array([sources,
                        [f"|R - {true}| with R = " + src for src in sources],
                        [f"100 |R - {true}| / {true} with R = " + src for src in sources]], dtype=object)
    return values, methods


def corrected(n: int) -> tuple[np.ndarray, np.ndarray]:
    """(b) for Table ``n``: values shaped like the printed table (NaN where not computed) and methods.

    Returns
    -------
    values : numpy.ndarray
        Float array of the printed table's shape (rows x columns, as :func:`rotref.paper.printed`).
    methods : numpy.ndarray
        Object array of the same shape: how each value was computed.
    """
    n = _check_table(n)
    shape = paper.printed(n).shape
    method: str | np.ndarray  # one text for the table, or one per cell
    if n in _PHOTO:
        values, method = _photogrammetry(n)
    elif n in _CIRCLE:
        values, method = _circle(n)
    elif n in _LOOP:
        values, method = _loop(n)
    else:
        values, method = _summary(n)
    values = np.asarray(values, dtype=float)
    if values.shape != shape:
        raise ValueError(f"Table {n}: corrected values have shape {values.shape}, the table {shape}")
    methods = np.broadcast_to(np.asarray(method, dtype=object), shape)
    return values, methods


# ---------------------------------------------------------------------------------------------------
# the tables


def _table(n: int, reading: pd.DataFrame) -> pd.DataFrame:
    pr = paper.printed(n)
    values, methods = corrected(n)
    lookup = {(r.row, r.column): r for r in reading[reading["table"] == n].itertuples(index=False)}
    out = []
    for i, row in enumerate(pr.index):
        for j, col in enumerate(pr.columns):
            printed = pr.iloc[i, j]
            if (row, col) not in lookup:
                raise ValueError(f"the record has no stage row for Table {n} ({row}, {col})")
            a = lookup[(row, col)]
            out.append(dict(table=n, row=row, column=col, unit=unit_of(row, col), printed=printed,
                            reading_value=a.reading_value, reading=a.reading, reading_status=a.reading_status,
                            corrected_value=values[i, j], corrected_method=methods[i, j],
                            corrected_minus_printed=values[i, j] - float(printed)))
    return pd.DataFrame(out, columns=COLUMNS)


def tables(record: pd.DataFrame | None = None) -> dict[int, pd.DataFrame]:
    """The erratum: ``{table number: DataFrame}`` for Tables 8-21, one row per printed number.

    Columns :data:`COLUMNS`; ``printed`` is text, ``reading_value``, ``corrected_value`` and
    ``corrected_minus_printed`` are floats (NaN where there is no value). ``record`` as in
    :func:`readings`.
    """
    reading = readings(record)
    return {n: _table(n, reading) for n in TABLES}


def to_csv(frame: pd.DataFrame) -> str:
    """CSV text of one erratum table, numbers with the printed precision plus three digits."""
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"an erratum table needs the columns {COLUMNS}; missing {missing}")
    out = frame[COLUMNS].copy()
    for col in ("reading_value", "corrected_value", "corrected_minus_printed"):
        out[col] = [("" if not np.isfinite(x) else f"{float(x):.{printed_decimals(p) + 3}f}")
                    for x, p in zip(frame[col], frame["printed"])]
    buf = io.StringIO()
    out.to_csv(buf, index=False, lineterminator="\n")
    return buf.getvalue()


def path_of(n: int, out_dir: Path | None = None) -> Path:
    """Path of the erratum file of Table ``n``."""
    return Path(OUT_DIR if out_dir is None else out_dir) / f"table{_check_table(n):02d}.csv"


def outputs(out_dir: Path | None = None, record: pd.DataFrame | None = None) -> dict[Path, str]:
    """The text of every erratum file, keyed by path (as :func:`rotref.reproduce.outputs`).

    ``record`` defaults to the committed ``data/reproduction.csv``; to build the erratum from a record
    computed in the same run, pass ``pandas.DataFrame(rotref.reproduce.all_rows())`` (the same text
    results: values are read from the record's formatted ``recomputed`` column either way).
    """
    return {path_of(n, out_dir): to_csv(frame) for n, frame in tables(record).items()}


def write(out_dir: Path | None = None, record: pd.DataFrame | None = None) -> list[Path]:
    """Write the files that changed; returns their paths."""
    changed = []
    for path, text in outputs(out_dir, record).items():
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            changed.append(path)
    return changed


def summary(frames: dict[int, pd.DataFrame] | None = None) -> pd.DataFrame:
    """Tables 20 and 21 side by side: per table and method, printed and corrected radius and errors."""
    frames = tables() if frames is None else frames
    out = []
    for n in (20, 21):
        f = frames[n]
        for method in paper.printed(n).columns:
            sub = f[f["column"] == method].reset_index(drop=True)
            out.append(dict(table=n, method=method,
                            printed_R=float(sub.loc[0, "printed"]), corrected_R=sub.loc[0, "corrected_value"],
                            printed_error=float(sub.loc[1, "printed"]), corrected_error=sub.loc[1, "corrected_value"],
                            printed_relative=float(sub.loc[2, "printed"]),
                            corrected_relative=sub.loc[2, "corrected_value"]))
    return pd.DataFrame(out)


def committed_tables() -> dict[int, pd.DataFrame]:
    """The erratum as committed (``data/erratum/``; held to :func:`tables` by ``reproduce --check``),
    in the form :func:`tables` returns."""
    return {n: load_erratum(n) for n in TABLES}


def value(frame: pd.DataFrame, row: str, column: str, key: str = "corrected_value") -> float:
    """The number ``key`` (a column of :data:`COLUMNS`) of the printed cell (``row``, ``column``) of one
    erratum table; ValueError if the table has no such cell."""
    hit = frame[(frame["row"] == row) & (frame["column"] == column)]
    if len(hit) != 1:
        raise ValueError(f"erratum table has {len(hit)} cells at row {row!r}, column {column!r}")
    return float(hit[key].iloc[0])


def view(frame: pd.DataFrame) -> pd.DataFrame:
    """One erratum table for reading: printed beside (a) and (b), numbers as text (as in the CSV).

    Columns: ``row``, ``column``, ``printed``, ``(a) value``, ``(a) status``, ``(b) value``,
    ``(b) - printed``; the long texts of ``reading`` and ``corrected_method`` are in :func:`notes`.
    """
    text = pd.read_csv(io.StringIO(to_csv(frame)), dtype=str, keep_default_na=False)
    return pd.DataFrame({"row": text["row"], "column": text["column"], "printed": text["printed"],
                         "(a) value": text["reading_value"],
                         "(a) status": text["reading_status"].str.replace("_", " "),
                         "(b) value": text["corrected_value"], "(b) - printed": text["corrected_minus_printed"]})


def notes(frame: pd.DataFrame) -> pd.DataFrame:
    """The distinct readings (a) and methods (b) of one erratum table, in order of first appearance."""
    out = [("(a) reading", r) for r in dict.fromkeys(frame["reading"])]
    out += [("(b) method", m) for m in dict.fromkeys(frame["corrected_method"])]
    return pd.DataFrame(out, columns=["column", "text"])


def main(argv: list[str]) -> int:
    parser = ArgumentParser(prog="python -m rotref.reproduce.erratum", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed files, write nothing")
    args = parser.parse_args(argv)
    root = DATA_DIR.parent

    def shown(path):
        return path.relative_to(root) if path.is_relative_to(root) else path

    stale = []
    for path, text in outputs().items():
        old = path.read_text(encoding="utf-8") if path.exists() else None
        if old == text:
            if not args.check:
                print(f"unchanged {shown(path)}")
        elif args.check:
            stale.append(path.name)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            print(f"wrote {shown(path)}")
    if stale:
        print(f"out of date: {', '.join(stale)} (run python -m rotref.reproduce.erratum)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover - thin CLI: a bad argument is one line on stderr, exit 2
    try:
        sys.exit(main(sys.argv[1:]))
    except (ValueError, OSError) as exc:
        print(f"rotref.reproduce.erratum: error: {' '.join(str(exc).split())}", file=sys.stderr)
        sys.exit(2)

"""Reproduction of Tables 10, 13-15, 20 and 21: the classical circle fit and the equal-weight method.

Paths (see :mod:`rotref.reproduce.record`):

``stage``
    Table 10 from Table 9 and Table 13 from Table 12 (classical fit, :data:`CLASSICAL`); Table 14
    from Table 9 and Table 15 from Table 12 (equal weight, :data:`EQUAL_WEIGHT`); Tables 20 and 21:
    the measured values compared with the tables they summarise (Tables 10/13, 14 or our Table 12
    recomputation, 17/19), the errors and relative errors recomputed from the printed measured
    values and the true radii (facts ``verification_true_radius``, ``engineering_true_radius``).
``end_to_end``
    our photogrammetry's points (:func:`rotref.reproduce.photogrammetry.end_to_end`) through the same
    readings, and for the weighted column of Tables 20/21 the whole loop of Fig. 9
    (:func:`rotref.iteration.weighted_fit`); rows omitted while those modules are absent.

Readings are chosen by documented searches (:func:`search_classical`, :func:`search_equal_weight`)
scored on both experiments at once; a test checks that the constants below are still the winners.
The tolerance of every row comes from :func:`rotref.reproduce.record.propagate` (the record's one
method: the linearised, deterministic propagation of uniform rounding of every printed input that
feeds the number); end to end, the design points are those of the whole chain from Tables 1-7
(:func:`rotref.reproduce.photogrammetry.chain`). The reading searches use the same propagation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rotref import circle, paper
from rotref.paper import Tables
from rotref.readings import Reading, Space
from rotref.reproduce.record import (group_rows, half_unit, propagate, rank_key, rounding_design, rounding_spread,
                                     spread_of, status_for)

if TYPE_CHECKING:
    import pandas

__all__ = ["EXPERIMENTS", "CLASSICAL", "EQUAL_WEIGHT", "points", "classical_values",
           "equal_weight_values", "batched_spread", "equal_weight_readings", "search_classical",
           "search_equal_weight", "consistent_errors", "rows", "CLASSICAL_SPACE", "EQUAL_WEIGHT_SPACE",
           "equal_weight_reading", "N_CLASSICAL_READINGS", "N_EQUAL_WEIGHT_READINGS"]


EXPERIMENTS = paper.EXPERIMENTS
"""The two experiments (their tables: :func:`rotref.paper.experiment`)."""

CLASSICAL_SPACE = Space("classical", (("classical", tuple(circle.CLASSICAL_VARIANTS)),), doc=(
    "The classical fit of Tables 10 and 13: the readings of rotref.circle.CLASSICAL_VARIANTS."))
"""The classical readings searched (:func:`search_classical`); a reading's name is the variant's."""
EQUAL_WEIGHT_SPACE = Space("equal_weight", (("plane", circle.PLANE_METHODS), ("through", circle.THROUGH),
                                            ("objective", circle.OBJECTIVES), ("weights", circle.RADIUS_WEIGHTS),
                                            ("radius_to", circle.RADIUS_FROM)), doc=(
    "The equal-weight method of Tables 14, 15 and 21: fitted plane, point the bisectors pass through, "
    "meeting-point objective, eq. 6 radius weights, what eq. 7's radius is measured to."))
"""The equal-weight readings searched (:func:`search_equal_weight`), options from :mod:`rotref.circle`."""

CLASSICAL = "circumcircle_first3"
"""The classical reading chosen by :func:`search_classical`: circle through A, B, C only."""

EQUAL_WEIGHT = circle.EQUAL_WEIGHT_VARIANTS["midpoint_squared_eq6_feet"]
"""The equal-weight reading chosen by :func:`search_equal_weight`."""

_CELLS = ["O X (mm)", "O Y (mm)", "O Z (mm)", "R (mm)"]
_METHODS = list(paper.printed(20).columns)  # classical, equal weight, weighted
_SUMMARY_ROWS = list(paper.printed(20).index)  # measured value, absolute error, relative error


def _exp(experiment: str) -> Tables:
    return paper.experiment(experiment).tables  # raises ValueError naming the experiments


def points(experiment: str) -> np.ndarray:
    """The printed test points A-D (Table 9 or 12), shape (4, 3), mm."""
    return paper.table(_exp(experiment).points).to_numpy()


def classical_values(pts: ArrayLike, variant: str = CLASSICAL) -> np.ndarray:
    """``(..., 4)``: centre X, Y, Z and radius (mm) of the classical fit under ``variant``."""
    fit = circle.classical_fit(pts, variant)
    return np.concatenate([fit.centre, np.asarray(fit.radius)[..., None]], axis=-1)


def equal_weight_values(pts: ArrayLike, variant: circle.EqualWeightVariant = EQUAL_WEIGHT) -> np.ndarray:
    """``(..., 4)``: centre X, Y, Z and radius (mm) of the equal-weight method under ``variant``."""
    fit = circle.equal_weight_fit(pts, variant)
    return np.concatenate([fit.centre, np.asarray(fit.radius)[..., None]], axis=-1)


def batched_spread(func: Callable[..., Any], inputs: ArrayLike, half_units: ArrayLike,
                   quantile: float = 0.95) -> np.ndarray:
    """:func:`rotref.reproduce.record.rounding_spread` in one batched call (``func`` takes a batch axis)."""
    return rounding_spread(func, inputs, half_units, quantile, batched=True)


def _half_units(n: int) -> np.ndarray:
    return paper.half_units(n).to_numpy()


def _printed_cells(n: int) -> list[str]:
    return list(paper.printed(n).iloc[0])


def _matches(printed_cells: Sequence[str], values: np.ndarray, spread: np.ndarray) -> int:
    return sum(status_for(p, v, s) in ("reproduced", "within_rounding")
               for p, v, s in zip(printed_cells, values, spread))


# ---------------------------------------------------------------------------------------------------
# searches


def search_classical() -> list[dict]:
    """Score every reading of :data:`rotref.circle.CLASSICAL_VARIANTS` on Tables 10 and 13 together.

    Returns one dict per reading: ``variant``, ``matched`` (cells of the 8 reproduced or within
    rounding), ``score`` (sum over cells of ``|diff| / (half unit + spread)``), best first.
    """
    out = []
    for v in (r.name for r in CLASSICAL_SPACE.readings()):
        matched, score = 0, 0.0
        for exp in EXPERIMENTS:
            e = _exp(exp)
            pts = points(exp)
            vals = classical_values(pts, v)
            sp = batched_spread(lambda p: classical_values(p, v), pts, _half_units(e.points))
            cells = _printed_cells(e.classical)
            matched += _matches(cells, vals, sp)
            score += sum(abs(val - float(p)) / (half_unit(p) + s) for p, val, s in zip(cells, vals, sp))
        out.append(dict(variant=v, matched=matched, cells=8, score=float(score)))
    return sorted(out, key=lambda d: (-d["matched"], rank_key(d["score"]), d["variant"]))


def equal_weight_readings() -> list[circle.EqualWeightVariant]:
    """Every reading of :data:`EQUAL_WEIGHT_SPACE` (plane x line point x objective x weights x radius
    target: 2 x 2 x 2 x 4 x 2 = 64) as the variant :func:`rotref.circle.equal_weight_fit` takes."""
    return [_equal_weight_variant(r) for r in EQUAL_WEIGHT_SPACE.readings()]


def _equal_weight_variant(r: Reading) -> circle.EqualWeightVariant:
    return circle.EqualWeightVariant(r.name, r["plane"], r["through"], r["objective"], r["weights"], r["radius_to"])


def search_equal_weight() -> list[dict]:
    """Score every :func:`equal_weight_readings` reading on Table 14 (4 cells, from Table 9) and the
    equal-weight radius of Table 21 (1 cell, from Table 12) together; best first (as
    :func:`search_classical`)."""
    t14 = _printed_cells(14)
    t21 = paper.printed(21).loc["Measured value (mm)", "equal weight algorithm"]
    out = []
    # both tables' printed points and rounding designs (rotref.reproduce.record.rounding_design) in one
    # batched fit per reading; spreads as rounding_spread computes them
    x9, e9 = rounding_design(points("verification"), _half_units(9))
    x12, e12 = rounding_design(points("engineering"), _half_units(12))
    stacked = np.concatenate([x9[None], x9 + e9, x12[None], x12 + e12])
    k = 1 + len(e9)
    for v in equal_weight_readings():
        y = equal_weight_values(stacked, v)
        vals9, val21 = y[0], y[k][3]
        sp9 = spread_of(y[1:k] - vals9)
        sp21 = spread_of(y[k + 1:, 3] - val21)
        cells = list(zip(t14, vals9, sp9)) + [(t21, val21, float(sp21))]
        matched = sum(status_for(p, val, s) in ("reproduced", "within_rounding") for p, val, s in cells)
        score = sum(abs(val - float(p)) / (half_unit(p) + s) for p, val, s in cells)
        out.append(dict(variant=v.name, matched=matched, cells=5, score=float(score)))
    return sorted(out, key=lambda d: (-d["matched"], rank_key(d["score"]), d["variant"]))


N_CLASSICAL_READINGS = len(CLASSICAL_SPACE)
N_EQUAL_WEIGHT_READINGS = len(EQUAL_WEIGHT_SPACE)


def equal_weight_reading(v: circle.EqualWeightVariant) -> Reading:
    """The reading of :data:`EQUAL_WEIGHT_SPACE` that ``v`` is (its name is the record's ``variant``)."""
    return EQUAL_WEIGHT_SPACE.reading(plane=v.plane, through=v.through, objective=v.objective,
                                      weights=v.radius_weights, radius_to=v.radius_from)


def _ew_key(v: circle.EqualWeightVariant) -> str:
    return equal_weight_reading(v).name


# ---------------------------------------------------------------------------------------------------
# the consequence for the paper's conclusion


def consistent_errors(experiment: str) -> dict:
    """Absolute radius errors (mm) of the three methods with radii consistent with their centres.

    ``printed``: Table 20/21 as printed. ``consistent``: the classical radius of the reading the text
    describes (sphere of eq. 2 cut by the plane, all four points), the equal-weight radius of eq. 7
    measured to the points from our equal-weight centre, and the weighted radius measured to the
    points (eq. 7 with the printed loop-3 weights of Table 16/18) from the printed loop-3 centre of
    Table 17/19. Also the true radius and the three consistent radii.
    """
    e = _exp(experiment)
    true = paper.experiment(experiment).true_radius
    pts = points(experiment)
    printed = paper.table(e.summary).loc["Measured value (mm)", _METHODS].to_numpy()
    classical = float(circle.classical_fit(pts, "sphere_plane_svd").radius)
    eq_points = circle.with_options(EQUAL_WEIGHT, name="ew_to_points", radius_from="points")
    equal = float(circle.equal_weight_fit(pts, eq_points).radius)
    wtab = paper.table(e.results)
    wcentre = wtab.iloc[-1, :3].to_numpy()
    qtab = paper.table(e.weights).iloc[-1].to_numpy()
    weighted = float(circle.weighted_radius(pts, wcentre, qtab))
    radii = np.array([classical, equal, weighted])
    return dict(true=true, printed_radii=printed, printed_errors=np.abs(printed - true),
                radii=radii, errors=np.abs(radii - true))


# ---------------------------------------------------------------------------------------------------
# rows


def _fit_cells(table: int) -> list[tuple[str, str, str]]:
    return [("fit", col, p) for col, p in zip(_CELLS, _printed_cells(table))]


def _stage_rows(experiment: str) -> list:
    e = _exp(experiment)
    pts, hu = points(experiment), _half_units(e.points)
    out = []
    cv, cd = propagate(lambda p: classical_values(p), pts, hu, batched=True)
    out += group_rows(e.classical, _fit_cells(e.classical), cv, cd, CLASSICAL, "stage",
                      f"circle through the first three points of Table {e.points}; chosen among "
                      f"{N_CLASSICAL_READINGS} classical readings (the text's 4-point sphere/plane fit "
                      "does not match)")
    ev, ed = propagate(lambda p: equal_weight_values(p), pts, hu, batched=True)
    note = (f"Table {e.points}: bisectors through chord midpoints, squared distances, eq. 6 weights, "
            f"eq. 7 radius measured to the chord midpoints; chosen among {N_EQUAL_WEIGHT_READINGS} readings")
    if experiment == "verification":
        out += group_rows(14, _fit_cells(14), ev, ed, _ew_key(EQUAL_WEIGHT), "stage", note)
    else:
        out += group_rows(15, _fit_cells(15), ev, ed, _ew_key(EQUAL_WEIGHT), "stage",
                          "every cell repeats Table 13 (classical fit) and R differs from Table 21's "
                          "equal-weight radius 562.348: the equal-weight result is not printed; " + note,
                          contradicted=True)
    return out


def _summary_group(experiment: str, path: str, compared: ArrayLike, compared_d: ArrayLike, measured: ArrayLike,
                   measured_d: ArrayLike, variants: dict, notes: dict, kinds: dict, contradicted: dict,
                   reading: str = "common", fitted: str = "") -> list:
    """Rows of Table 20/21.

    Row "measured value": ``compared`` (3,), the value each printed measured value is compared with,
    and its draws ``compared_d`` (m, 3). Rows "absolute error" and "relative error": from ``measured``
    (3,) (the printed measured values on the stage path, ours end to end) and the true radius, with the
    draws ``measured_d`` (m, 3) of the same propagation.
    """
    e = _exp(experiment)
    n = e.summary
    pr = paper.printed(n)
    true = paper.experiment(experiment).true_radius
    m = np.asarray(measured, dtype=float)
    md = np.asarray(measured_d, dtype=float)
    err, errd = np.abs(m - true), np.abs(m + md - true) - np.abs(m - true)
    values = np.concatenate([np.asarray(compared, dtype=float), err, 100 * err / true])
    draws = np.concatenate([np.asarray(compared_d, dtype=float), errd, 100 * errd / true], axis=1)
    cells, var, note, kind, bad = [], [], [], [], []
    src = "from the printed measured value" if path == "stage" else "from our measured value"
    for i, label in enumerate(_SUMMARY_ROWS):
        for method in _METHODS:
            cells.append((label, method, pr.loc[label, method]))
            if i == 0:
                var.append(variants[method])
                note.append(notes[method])
                kind.append(kinds[method])
                bad.append(contradicted.get(method, False))
            else:
                var.append(f"|R - {true:g}|" if i == 1 else f"100 |R - {true:g}| / {true:g}")
                note.append(f"{src}; true radius {true:g} mm (facts.csv)")
                kind.append("consistency" if path == "stage" else "recomputed")
                bad.append(False)
    return group_rows(n, cells, values, draws, var, path, note, bad, kind, reading, fitted)


def _stage_summary(experiment: str) -> list:
    """Table 20/21 on the stage path: each measured value against the printed table it summarises
    (a consistency check; the engineering equal-weight value, which no table prints, against our
    recomputation from Table 12), and the errors from the printed measured values. Rounded inputs:
    the printed radii compared with, the printed measured values (for the errors) and, for the
    engineering equal-weight value, Table 12."""
    e = _exp(experiment)
    n = e.summary
    pr = paper.printed(n)
    printed_m = pr.loc[_SUMMARY_ROWS[0], _METHODS].astype(float).to_numpy()
    h_m = np.array([half_unit(x) for x in pr.loc[_SUMMARY_ROWS[0], _METHODS]])
    c = float(paper.table(e.classical).iloc[0, 3])
    w = float(paper.table(e.results).iloc[-1, 3])
    hc = float(paper.half_units(e.classical).iloc[0, 3])
    hw = float(paper.half_units(e.results).iloc[-1, 3])
    from rotref.reproduce.weighted import radius_bounds

    (p_lo, p_hi), (m_lo, m_hi) = radius_bounds(experiment)[-1]
    w_impossible = not (p_lo <= w <= p_hi) and not (m_lo <= w <= m_hi)
    pts, hp = points(experiment), _half_units(e.points)
    if experiment == "verification":
        eq, heq = float(paper.table(14).iloc[0, 3]), float(paper.half_units(14).iloc[0, 3])
    else:
        eq, heq = float(equal_weight_values(pts)[3]), 0.0
    x0 = np.concatenate([[c, eq, w], printed_m, pts.ravel()])
    hu = np.concatenate([[hc, heq, hw], h_m, hp.ravel() if experiment == "engineering" else 0 * hp.ravel()])

    def func(x):
        x = np.atleast_2d(x)
        eq_s = x[:, 1] if experiment == "verification" else equal_weight_values(x[:, 6:].reshape(-1, 4, 3))[:, 3]
        # row 0 compares the summarised values; rows 1-2 follow from the printed measured values
        return np.concatenate([np.stack([x[:, 0], eq_s, x[:, 2]], axis=1), x[:, 3:6]], axis=1)

    y0, d = propagate(func, x0, hu, batched=True)
    y0, d = y0.ravel(), d.reshape(len(d), -1)
    variants = {_METHODS[0]: f"printed Table {e.classical}", _METHODS[2]: f"printed Table {e.results} loop3"}
    notes = {_METHODS[0]: f"compared with Table {e.classical}'s R",
             _METHODS[2]: f"compared with Table {e.results}'s loop-3 R"
             + (f"; impossible: it lies outside the distances from that loop's printed centre to the points "
                f"({p_lo:.3f}-{p_hi:.3f} mm) and to the chord midpoints ({m_lo:.3f}-{m_hi:.3f} mm), register W01"
                if w_impossible else "")}
    kinds = {_METHODS[0]: "consistency", _METHODS[2]: "consistency"}
    bad = {_METHODS[2]: w_impossible}
    if experiment == "verification":
        ours = float(equal_weight_values(pts)[3])
        variants[_METHODS[1]] = "printed Table 14"
        notes[_METHODS[1]] = (f"Table 14 prints 123.642 and our recomputation from Table 9 gives {ours:.4f}; "
                              "122.642 differs in one digit (the errors in this column follow 122.642)")
        kinds[_METHODS[1]] = "consistency"
        bad[_METHODS[1]] = True
    else:
        variants[_METHODS[1]] = _ew_key(EQUAL_WEIGHT)
        notes[_METHODS[1]] = ("no equal-weight centre table is printed (Table 15 repeats Table 13): compared with "
                              "our recomputation from Table 12")
        kinds[_METHODS[1]] = "recomputed"
    return _summary_group(experiment, "stage", y0[:3], d[:, :3], printed_m, d[:, 3:6], variants, notes, kinds, bad)


def _end_to_end_rows(experiment: str, reading: str) -> list:
    """Tables 10/13, 14/15 and 20/21 from the end-to-end chain's points and the whole Fig. 9 loop, with
    the chain's rounding draws (:func:`rotref.reproduce.photogrammetry.chain`)."""
    from rotref.reproduce import photogrammetry, weighted
    ch = photogrammetry.chain(experiment, reading)
    fitted, f_text = photogrammetry.reading_texts(experiment, reading)
    e = _exp(experiment)
    pts, draws = ch["points"], ch["points"] + ch["points_deltas"]
    note = f"our photogrammetry's test points (end_to_end) through the stage's reading, {f_text}"
    cv = classical_values(pts)
    cd = classical_values(draws) - cv
    ev = equal_weight_values(pts)
    ed = equal_weight_values(draws) - ev
    out = group_rows(e.classical, _fit_cells(e.classical), cv, cd, CLASSICAL, "end_to_end", note,
                     reading=reading, fitted=fitted)
    if experiment == "verification":
        out += group_rows(14, _fit_cells(14), ev, ed, _ew_key(EQUAL_WEIGHT), "end_to_end", note,
                          reading=reading, fitted=fitted)
    else:
        out += group_rows(15, _fit_cells(15), ev, ed, _ew_key(EQUAL_WEIGHT), "end_to_end",
                          "Table 15 repeats Table 13; " + note, contradicted=True, reading=reading, fitted=fitted)
    loops = weighted.chain_loops(experiment, reading)
    w, wd = loops["results"][-1, 3], loops["results_deltas"][:, -1, 3]
    measured = np.array([cv[3], ev[3], w])
    deltas = np.stack([cd[:, 3], ed[:, 3], wd], axis=1)
    variants = {_METHODS[0]: CLASSICAL, _METHODS[1]: _ew_key(EQUAL_WEIGHT), _METHODS[2]: loops["variant"].name}
    notes = {_METHODS[0]: note, _METHODS[1]: note,
             _METHODS[2]: f"whole Fig. 9 loop from our points and cameras, loop {weighted.LOOPS} as the paper prints"}
    kinds = dict.fromkeys(_METHODS, "recomputed")
    out += _summary_group(experiment, "end_to_end", measured, deltas, measured, deltas, variants, notes, kinds, {},
                          reading, fitted)
    return out


def rows() -> list:
    """Every printed number of Tables 10, 13-15, 20, 21 on the stage path, and end_to_end if available."""
    out = []
    for exp in EXPERIMENTS:
        out += _stage_rows(exp)
        out += _stage_summary(exp)
    for exp in EXPERIMENTS:
        for reading in ("stated", "fitted"):
            out += _end_to_end_rows(exp, reading)
    return out


# ---------------------------------------------------------------------------------------------------
# views for the notebooks


def stage_rows(experiment: str) -> list:
    """The stage-path rows of one experiment (fit tables and the summary table)."""
    return _stage_rows(experiment) + _stage_summary(experiment)


def frame(rows_: Sequence[Any]) -> pandas.DataFrame:
    """Rows as a DataFrame with the record's columns (numbers as floats, printed as text)."""
    import pandas as pd

    return pd.DataFrame([dict(table=r.table, row=r.row, column=r.column, printed=r.printed,
                              recomputed=r.recomputed, abs_diff=r.abs_diff, tolerance=r.tolerance,
                              status=r.status, variant=r.variant, path=r.path, note=r.note) for r in rows_])


def in_plane_geometry(experiment: str) -> dict:
    """2D coordinates (mm) in the SVD plane of the points, for plotting.

    Keys: ``points`` (4, 2); ``midpoints`` (3, 2); ``directions`` (3, 2) of the bisectors;
    ``centres`` dict name -> (2,) for the printed and recomputed classical and equal-weight centres
    (and the printed weighted loop-3 centre); ``radii`` dict name -> float; ``off_plane`` (4,) the
    points' signed distances from the plane (mm).
    """
    e = _exp(experiment)
    pts = points(experiment)
    origin, normal = circle.fit_plane(pts, "svd")
    e1, e2 = circle.plane_basis(normal)
    to2 = lambda x: circle.to_plane(np.atleast_2d(x), origin, normal)  # noqa: E731
    fit = circle.equal_weight_fit(pts, EQUAL_WEIGHT)
    cfit = circle.classical_fit(pts, CLASSICAL)
    four = circle.classical_fit(pts, "sphere_plane_svd")
    centres = {"classical (ours, A-B-C circle)": cfit.centre, "classical (text: 4-point sphere x plane)": four.centre,
               "equal weight (ours)": fit.centre,
               f"weighted (printed, Table {e.results} loop 3)": paper.table(e.results).iloc[-1, :3].to_numpy()}
    if experiment == "verification":
        centres["classical (printed, Table 10)"] = paper.table(10).iloc[0, :3].to_numpy()
        centres["equal weight (printed, Table 14)"] = paper.table(14).iloc[0, :3].to_numpy()
    else:
        centres["classical (printed, Table 13)"] = paper.table(13).iloc[0, :3].to_numpy()
    radii = {"classical (ours, A-B-C circle)": float(cfit.radius),
             "classical (text: 4-point sphere x plane)": float(four.radius),
             "equal weight to points (eq. 7)": float(circle.equal_weight_fit(
                 pts, circle.with_options(EQUAL_WEIGHT, name="to_points", radius_from="points")).radius),
             "equal weight to midpoints (as printed)": float(fit.radius)}
    d3 = fit.directions
    dirs = np.stack([d3 @ e1, d3 @ e2], axis=-1)
    return dict(points=to2(pts), midpoints=to2(fit.line_points), directions=dirs,
                centres={k: to2(v)[0] for k, v in centres.items()}, radii=radii,
                off_plane=(pts - origin) @ normal)


def weighted_radius_readings(experiment: str) -> dict:
    """Radius of each printed weighted loop (Table 17 or 19) recomputed from its own printed centre.

    Readings: eq. 7 to the points with the printed bisector weights (Table 16/18), and eq. 7 to the
    chord midpoints with eq. 6 weights (proportional to each bisector's distance from that centre),
    the reading that explains the equal-weight radii (:data:`EQUAL_WEIGHT`). Returns arrays of the
    three loops: ``printed``, ``points_printed_weights``, ``midpoints_eq6``.
    """
    e = _exp(experiment)
    pts = points(experiment)
    res = paper.table(e.results).to_numpy()
    q = paper.table(e.weights).to_numpy()
    _, normal = circle.fit_plane(pts, EQUAL_WEIGHT.plane)
    lp, ld = circle.bisectors(pts, normal, EQUAL_WEIGHT.through)
    centres = res[:, :3]
    d = circle.line_distances(centres, lp[None], ld[None])
    return dict(printed=res[:, 3],
                points_printed_weights=circle.weighted_radius(np.broadcast_to(pts, (3,) + pts.shape), centres, q),
                midpoints_eq6=circle.foot_radius(centres, np.broadcast_to(lp, (3,) + lp.shape),
                                                 circle.distance_weights(d, "distance")))

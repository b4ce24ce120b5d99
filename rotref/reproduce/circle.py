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
The tolerance of each stage row adds to half a printed unit the 95th-percentile spread of the
output when Table 9 (12) is perturbed by uniform rounding errors of half a unit (0.0005 mm),
:data:`N_SAMPLES` seeded samples.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import product

import numpy as np

from rotref import circle, paper
from rotref.reproduce.record import half_unit, make_row, rounding_spread, status_for

__all__ = ["EXPERIMENTS", "CLASSICAL", "EQUAL_WEIGHT", "N_SAMPLES", "points", "classical_values",
           "equal_weight_values", "batched_spread", "equal_weight_readings", "search_classical",
           "search_equal_weight", "consistent_errors", "rows"]

N_SAMPLES = 2000
SEED = 20211001

EXPERIMENTS = {
    "verification": dict(points=9, classical=10, equal=14, weighted=17, summary=20,
                         true="verification_true_radius"),
    "engineering": dict(points=12, classical=13, equal=15, weighted=19, summary=21,
                        true="engineering_true_radius"),
}

CLASSICAL = "circumcircle_first3"
"""The classical reading chosen by :func:`search_classical`: circle through A, B, C only."""

EQUAL_WEIGHT = circle.EQUAL_WEIGHT_VARIANTS["midpoint_squared_eq6_feet"]
"""The equal-weight reading chosen by :func:`search_equal_weight`."""

_CELLS = ["O X (mm)", "O Y (mm)", "O Z (mm)", "R (mm)"]
_METHODS = list(paper.printed(20).columns)  # classical, equal weight, weighted
_SUMMARY_ROWS = list(paper.printed(20).index)  # measured value, absolute error, relative error


def _exp(experiment: str) -> dict:
    if experiment not in EXPERIMENTS:
        raise ValueError(f"experiment must be one of {sorted(EXPERIMENTS)}, got {experiment!r}")
    return EXPERIMENTS[experiment]


def points(experiment: str) -> np.ndarray:
    """The printed test points A-D (Table 9 or 12), shape (4, 3), mm."""
    return paper.table(_exp(experiment)["points"]).to_numpy()


def classical_values(pts, variant: str = CLASSICAL) -> np.ndarray:
    """``(..., 4)``: centre X, Y, Z and radius (mm) of the classical fit under ``variant``."""
    fit = circle.classical_fit(pts, variant)
    return np.concatenate([fit.center, np.asarray(fit.radius)[..., None]], axis=-1)


def equal_weight_values(pts, variant=EQUAL_WEIGHT) -> np.ndarray:
    """``(..., 4)``: centre X, Y, Z and radius (mm) of the equal-weight method under ``variant``."""
    fit = circle.equal_weight_fit(pts, variant)
    return np.concatenate([fit.center, np.asarray(fit.radius)[..., None]], axis=-1)


def batched_spread(func, inputs, half_units, n_samples: int = N_SAMPLES, seed: int = SEED,
                   quantile: float = 0.95) -> np.ndarray:
    """:func:`rotref.reproduce.record.rounding_spread` in one batched call (``func`` takes a batch axis)."""
    return rounding_spread(func, inputs, half_units, n_samples, seed, quantile, batched=True)


def _half_units(n: int) -> np.ndarray:
    return paper.half_unit(n).to_numpy()


@lru_cache(maxsize=None)
def _spread(kind: str, experiment: str, variant_key) -> np.ndarray:
    e = _exp(experiment)
    pts, hu = points(experiment), _half_units(e["points"])
    if kind == "classical":
        return batched_spread(lambda p: classical_values(p, variant_key), pts, hu)
    return batched_spread(lambda p: equal_weight_values(p, variant_key), pts, hu)


def _printed_cells(n: int) -> list[str]:
    return list(paper.printed(n).iloc[0])


def _matches(printed_cells, values, spread) -> int:
    return sum(status_for(p, v, s) in ("reproduced", "within_rounding")
               for p, v, s in zip(printed_cells, values, spread))


# ---------------------------------------------------------------------------------------------------
# searches


def search_classical(n_samples: int = 500) -> list[dict]:
    """Score every reading of :data:`rotref.circle.CLASSICAL_VARIANTS` on Tables 10 and 13 together.

    Returns one dict per reading: ``variant``, ``matched`` (cells of the 8 reproduced or within
    rounding), ``score`` (sum over cells of ``|diff| / (half unit + spread)``), best first.
    """
    out = []
    for v in circle.CLASSICAL_VARIANTS:
        matched, score = 0, 0.0
        for exp in EXPERIMENTS:
            e = _exp(exp)
            pts = points(exp)
            vals = classical_values(pts, v)
            sp = batched_spread(lambda p: classical_values(p, v), pts, _half_units(e["points"]), n_samples)
            cells = _printed_cells(e["classical"])
            matched += _matches(cells, vals, sp)
            score += sum(abs(val - float(p)) / (half_unit(p) + s) for p, val, s in zip(cells, vals, sp))
        out.append(dict(variant=v, matched=matched, cells=8, score=float(score)))
    return sorted(out, key=lambda d: (-d["matched"], d["score"]))


def equal_weight_readings() -> list[circle.EqualWeightVariant]:
    """Every combination of the equal-weight options (plane x line point x objective x weights x
    radius target): 2 x 2 x 2 x 4 x 2 = 64 readings."""
    out = []
    for plane, through, objective, weights, target in product(
            circle.PLANE_METHODS, circle.THROUGH, circle.OBJECTIVES, circle.RADIUS_WEIGHTS, circle.RADIUS_FROM):
        name = f"plane={plane};through={through};objective={objective};weights={weights};radius_to={target}"
        out.append(circle.EqualWeightVariant(name, plane, through, objective, weights, target))
    return out


def search_equal_weight(n_samples: int = 200) -> list[dict]:
    """Score every :func:`equal_weight_readings` reading on Table 14 (4 cells, from Table 9) and the
    equal-weight radius of Table 21 (1 cell, from Table 12) together; best first (as
    :func:`search_classical`)."""
    t14 = _printed_cells(14)
    t21 = paper.printed(21).loc["Measured value (mm)", "equal weight algorithm"]
    out = []
    for v in equal_weight_readings():
        p9, p12 = points("verification"), points("engineering")
        vals9 = equal_weight_values(p9, v)
        sp9 = batched_spread(lambda p: equal_weight_values(p, v), p9, _half_units(9), n_samples)
        val21 = equal_weight_values(p12, v)[3]
        sp21 = batched_spread(lambda p: equal_weight_values(p, v)[..., 3], p12, _half_units(12), n_samples)
        cells = list(zip(t14, vals9, sp9)) + [(t21, val21, float(sp21))]
        matched = sum(status_for(p, val, s) in ("reproduced", "within_rounding") for p, val, s in cells)
        score = sum(abs(val - float(p)) / (half_unit(p) + s) for p, val, s in cells)
        out.append(dict(variant=v.name, matched=matched, cells=5, score=float(score)))
    return sorted(out, key=lambda d: (-d["matched"], d["score"]))


N_CLASSICAL_READINGS = len(circle.CLASSICAL_VARIANTS)
N_EQUAL_WEIGHT_READINGS = 64


def _ew_key(v: circle.EqualWeightVariant) -> str:
    return (f"plane={v.plane};through={v.through};objective={v.objective};weights={v.radius_weights};"
            f"radius_to={v.radius_from}")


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
    true = paper.fact(e["true"])
    pts = points(experiment)
    printed = paper.table(e["summary"]).loc["Measured value (mm)", _METHODS].to_numpy()
    classical = float(circle.classical_fit(pts, "sphere_plane_svd").radius)
    eq_points = circle.with_options(EQUAL_WEIGHT, name="ew_to_points", radius_from="points")
    equal = float(circle.equal_weight_fit(pts, eq_points).radius)
    wtab = paper.table(e["weighted"])
    wcentre = wtab.iloc[-1, :3].to_numpy()
    qtab = paper.table(16 if experiment == "verification" else 18).iloc[-1].to_numpy()
    weighted = float(circle.weighted_radius(pts, wcentre, qtab))
    radii = np.array([classical, equal, weighted])
    return dict(true=true, printed_radii=printed, printed_errors=np.abs(printed - true),
                radii=radii, errors=np.abs(radii - true))


# ---------------------------------------------------------------------------------------------------
# rows


def _fit_rows(table: int, values, spread, variant: str, path: str, note: str, contradicted=False) -> list:
    cells = _printed_cells(table)
    return [make_row(table, "fit", col, p, val, s, variant, path, note, contradicted)
            for col, p, val, s in zip(_CELLS, cells, values, spread)]


def _stage_rows(experiment: str) -> list:
    e = _exp(experiment)
    pts = points(experiment)
    out = []
    cv = classical_values(pts)
    out += _fit_rows(e["classical"], cv, _spread("classical", experiment, CLASSICAL), CLASSICAL, "stage",
                     f"circle through the first three points of Table {e['points']}; chosen among "
                     f"{N_CLASSICAL_READINGS} classical readings (the text's 4-point sphere/plane fit "
                     "does not match)")
    ev = equal_weight_values(pts)
    es = _spread("equal", experiment, EQUAL_WEIGHT)
    note = (f"Table {e['points']}: bisectors through chord midpoints, squared distances, eq. 6 weights, "
            f"eq. 7 radius measured to the chord midpoints; chosen among {N_EQUAL_WEIGHT_READINGS} readings")
    if experiment == "verification":
        out += _fit_rows(14, ev, es, _ew_key(EQUAL_WEIGHT), "stage", note)
    else:
        out += _fit_rows(15, ev, es, _ew_key(EQUAL_WEIGHT), "stage",
                         "every cell repeats Table 13 (classical fit) and R differs from Table 21's "
                         "equal-weight radius 562.348: the equal-weight result is not printed; " + note,
                         contradicted=True)
    return out


def _summary_rows(experiment: str, measured: dict, path: str, variants: dict, notes: dict) -> list:
    """Rows of Table 20/21: measured value vs ``measured``; errors recomputed from the printed values."""
    e = _exp(experiment)
    n = e["summary"]
    pr = paper.printed(n)
    true = paper.fact(e["true"])
    out = []
    for method in _METHODS:
        if method not in measured:
            continue
        value, spread, contradicted = measured[method]
        out.append(make_row(n, _SUMMARY_ROWS[0], method, pr.loc[_SUMMARY_ROWS[0], method], value, spread,
                            variants[method], path, notes[method], contradicted))
        # errors: on the stage path from the printed measured value, end_to_end from ours
        m = float(pr.loc[_SUMMARY_ROWS[0], method]) if path == "stage" else value
        src = "from the printed measured value" if path == "stage" else "from our measured value"
        err = abs(m - true)
        out.append(make_row(n, _SUMMARY_ROWS[1], method, pr.loc[_SUMMARY_ROWS[1], method], err,
                            0.0 if path == "stage" else spread, f"|R - {true:g}|", path,
                            f"{src}; true radius {true:g} mm (facts.csv)"))
        out.append(make_row(n, _SUMMARY_ROWS[2], method, pr.loc[_SUMMARY_ROWS[2], method], 100 * err / true,
                            0.0 if path == "stage" else 100 * spread / true, f"100 |R - {true:g}| / {true:g}",
                            path, f"{src}; true radius {true:g} mm (facts.csv)"))
    return out


def _stage_summary(experiment: str) -> list:
    e = _exp(experiment)
    c = float(paper.table(e["classical"]).iloc[0, 3])
    w = float(paper.table(e["weighted"]).iloc[-1, 3])
    # the weighted radius is the loop-3 radius of Table 17/19: impossible when no weighted mean of the
    # distances from that loop's printed centre (to the points, or to the chord midpoints) can give it
    from rotref.reproduce.weighted import radius_bounds

    (p_lo, p_hi), (m_lo, m_hi) = radius_bounds(experiment)[-1]
    w_impossible = not (p_lo <= w <= p_hi) and not (m_lo <= w <= m_hi)
    measured = {_METHODS[0]: (c, 0.0, False), _METHODS[2]: (w, 0.0, w_impossible)}
    variants = {_METHODS[0]: f"printed Table {e['classical']}", _METHODS[2]: f"printed Table {e['weighted']} loop3"}
    notes = {_METHODS[0]: f"compared with Table {e['classical']}'s R",
             _METHODS[2]: f"compared with Table {e['weighted']}'s loop-3 R"
             + (f"; impossible: it lies outside the distances from that loop's printed centre to the points "
                f"({p_lo:.3f}-{p_hi:.3f} mm) and to the chord midpoints ({m_lo:.3f}-{m_hi:.3f} mm), register W01"
                if w_impossible else "")}
    if experiment == "verification":
        t14 = float(paper.table(14).iloc[0, 3])
        measured[_METHODS[1]] = (t14, 0.0, True)
        variants[_METHODS[1]] = "printed Table 14"
        ours = float(equal_weight_values(points(experiment))[3])
        notes[_METHODS[1]] = (f"Table 14 prints 123.642 and our recomputation from Table 9 gives {ours:.4f}; "
                              "122.642 differs in one digit (the errors in this column follow 122.642)")
    else:
        ours = float(equal_weight_values(points(experiment))[3])
        measured[_METHODS[1]] = (ours, float(_spread("equal", experiment, EQUAL_WEIGHT)[3]), False)
        variants[_METHODS[1]] = _ew_key(EQUAL_WEIGHT)
        notes[_METHODS[1]] = ("no equal-weight centre table is printed (Table 15 repeats Table 13): compared with "
                              "our recomputation from Table 12")
    return _summary_rows(experiment, measured, "stage", variants, notes)


def _end_to_end_points(experiment: str):
    try:
        from rotref.reproduce import photogrammetry
    except ModuleNotFoundError:
        return None, None
    if not hasattr(photogrammetry, "end_to_end"):
        return None, None
    data = photogrammetry.end_to_end(experiment)
    return np.asarray(data["points"], dtype=float), data


def _end_to_end_weighted(experiment: str, pts, data):
    """Loop-3-equivalent radius of the whole Fig. 9 loop from our points, or None if unavailable."""
    try:
        from rotref import iteration
        from rotref.reproduce import weighted
    except ModuleNotFoundError:
        return None
    if not (hasattr(iteration, "weighted_fit") and hasattr(weighted, "printed_inputs")):
        return None
    v0, _, unpack = weighted.printed_inputs(experiment)
    _, image_points, _, distortion = unpack(v0)
    variant = iteration.IterationVariant(weighted.WEIGHTING, *weighted.MEETING)
    start = equal_weight_values(pts)[:3]
    fit = iteration.weighted_fit(pts, image_points, data["cameras"], distortion, start,
                                 threshold=paper.fact("termination_threshold"),
                                 max_iterations=int(paper.fact("max_iterations")), variant=variant)
    return float(fit.records[fit.chosen].radius), variant.name


def _end_to_end_rows(experiment: str) -> list:
    pts, data = _end_to_end_points(experiment)
    if pts is None:
        return []
    e = _exp(experiment)
    out = []
    note = "our photogrammetry's test points (end_to_end) through the stage's reading"
    cv = classical_values(pts)
    out += _fit_rows(e["classical"], cv, [0.0] * 4, CLASSICAL, "end_to_end", note)
    ev = equal_weight_values(pts)
    if experiment == "verification":
        out += _fit_rows(14, ev, [0.0] * 4, _ew_key(EQUAL_WEIGHT), "end_to_end", note)
    else:
        out += _fit_rows(15, ev, [0.0] * 4, _ew_key(EQUAL_WEIGHT), "end_to_end",
                         "Table 15 repeats Table 13; " + note, contradicted=True)
    measured = {_METHODS[0]: (float(cv[3]), 0.0, False), _METHODS[1]: (float(ev[3]), 0.0, False)}
    variants = {_METHODS[0]: CLASSICAL, _METHODS[1]: _ew_key(EQUAL_WEIGHT)}
    notes = {_METHODS[0]: note, _METHODS[1]: note}
    w = _end_to_end_weighted(experiment, pts, data)
    if w is not None:
        measured[_METHODS[2]] = (w[0], 0.0, False)
        variants[_METHODS[2]] = w[1]
        notes[_METHODS[2]] = "whole Fig. 9 loop from our points and cameras (rotref.iteration.weighted_fit)"
    out += _summary_rows(experiment, measured, "end_to_end", variants, notes)
    return out


def rows() -> list:
    """Every printed number of Tables 10, 13-15, 20, 21 on the stage path, and end_to_end if available."""
    out = []
    for exp in EXPERIMENTS:
        out += _stage_rows(exp)
        out += _stage_summary(exp)
    for exp in EXPERIMENTS:
        out += _end_to_end_rows(exp)
    return out


# ---------------------------------------------------------------------------------------------------
# views for the notebooks


def stage_rows(experiment: str) -> list:
    """The stage-path rows of one experiment (fit tables and the summary table)."""
    return _stage_rows(experiment) + _stage_summary(experiment)


def frame(rows_) -> "pandas.DataFrame":  # noqa: F821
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
    centres = {"classical (ours, A-B-C circle)": cfit.center, "classical (text: 4-point sphere x plane)": four.center,
               "equal weight (ours)": fit.center,
               f"weighted (printed, Table {e['weighted']} loop 3)": paper.table(e["weighted"]).iloc[-1, :3].to_numpy()}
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
    res = paper.table(e["weighted"]).to_numpy()
    q = paper.table(16 if experiment == "verification" else 18).to_numpy()
    _, normal = circle.fit_plane(pts, EQUAL_WEIGHT.plane)
    lp, ld = circle.bisectors(pts, normal, EQUAL_WEIGHT.through)
    centres = res[:, :3]
    d = circle.line_distances(centres, lp[None], ld[None])
    return dict(printed=res[:, 3],
                points_printed_weights=circle.weighted_radius(np.broadcast_to(pts, (3,) + pts.shape), centres, q),
                midpoints_eq6=circle.foot_radius(centres, np.broadcast_to(lp, (3,) + lp.shape),
                                                 circle.distance_weights(d, "distance")))

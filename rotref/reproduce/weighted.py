"""Reproduction of Tables 16-19: weights of the bisectors and results of the weighted iteration.

Two paths (see :mod:`rotref.reproduce.record`):

``stage``
    Table 16 loop 1 from Table 14's printed centre with Tables 4, 5 (f_1), 6, 8 and 9; Table 16 loop
    ``k + 1`` from Table 17 loop ``k``'s printed centre; Table 17 loop ``k`` from Table 16 loop ``k``'s
    printed weights and Table 9 (weighted meeting point, eq. 8; radius eq. 7). Likewise Tables 18/19
    with Tables 4, 5 (f_2), 7, 11 and 12, except that the engineering equal-weight centre is not
    printed (Table 15 repeats Table 13, the classical fit), so Table 18 loop 1 starts from *our*
    equal-weight centre of Table 12 (unweighted squared meeting point, the reading that reproduces
    Table 14 for the verification test).
``end_to_end``
    the photogrammetry stage's own cameras and points (:func:`rotref.reproduce.photogrammetry.end_to_end`)
    through the equal-weight centre and the whole loop of Fig. 9; omitted while that module is absent.

The weighting reading is found by a documented search over :func:`rotref.weighting.variants`
(:func:`search_weighting`), scored on Tables 16 and 18 *jointly* (one reading for both
experiments, for the whole table); no reading comes near them, so the record uses the reading
closest to the print (:data:`rotref.weighting.AS_PRINTED`); the meeting-point reading by a search over
:data:`rotref.iteration.OBJECTIVES` x :data:`rotref.iteration.PLANE_METHODS` (:func:`search_meeting`)
and the radius reading by one over :data:`rotref.iteration.RADIUS_FROM` x
:data:`rotref.iteration.RADIUS_WEIGHTS` (:func:`search_radius`), both scored on Tables 17 and 19 by
the number of printed values they explain. Findings: register entries W01-W11
(``data/inconsistencies/weighted.csv``).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotref import circle, paper
from rotref.paper import Tables
from rotref.iteration import (MEETING_SPACE, RADIUS_SPACE, IterationVariant, RADIUS_FROM, RADIUS_WEIGHTS,
                              plane_bisectors, radius_reading, weighted_fit, weighted_loops, weighted_meeting_point,
                              weighted_objective)
from rotref.reproduce.record import group_rows, propagate, rounding_spread, rank_key, status_for
from rotref.iteration import MEETING, FitResult, _radius
from rotref.weighting import (AS_PRINTED, DISTORTION_KEYS, EXPERIMENTS, WEIGHTING, WeightingVariant,
                              _bisector_weights_many, printed_inputs, printed_vector, variants)

__all__ = ["EXPERIMENTS", "printed_inputs", "AS_PRINTED", "LOOPS", "loop_function", "chain_loops",
           "search_weighting", "search_meeting", "WEIGHTING", "MEETING",
           "stage_weights", "stage_results", "radius_bounds", "rows",
           "printed_objective", "weight_sum_deviation", "our_loop", "search_radius", "RADIUS"]


# The radius reading that wins the search over RADIUS_FROM x RADIUS_WEIGHTS (search_radius): eq. 7 to the
# chord midpoints with eq. 6's distance weights, the same reading that explains Tables 14 and 21 (C01).
RADIUS = ("midpoints", "distance")


def _equal_weight_centre(points, plane="svd", objective="squared"):
    _, feet, dirs = plane_bisectors(points, plane)
    return weighted_meeting_point(feet, dirs, np.ones(len(feet)), objective)


def _experiment(experiment: str) -> Tables:
    return paper.experiment(experiment).tables  # raises ValueError naming the experiments


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@lru_cache(maxsize=None)
def _printed_centres(experiment: str) -> tuple[tuple[np.ndarray, str] | None, tuple[tuple[np.ndarray, str], ...]]:
    """The printed centres the loops start from (read once per experiment, read-only): loop 1's
    (``None`` where it is not printed) and loop k+1's (the printed loop k)."""
    e = _experiment(experiment)
    start = None if e.start is None else (_read_only(paper.table(e.start).iloc[0, :3].to_numpy()),
                                          f"Table {e.start} centre")
    res = paper.table(e.results)
    return start, tuple((_read_only(res.iloc[k, :3].to_numpy()), f"Table {e.results} {res.index[k]} centre")
                        for k in range(len(res) - 1))


@lru_cache(maxsize=None)
def _printed_stage_inputs(experiment: str) -> tuple[np.ndarray, Callable[[Any], tuple]]:
    """:func:`rotref.weighting.printed_inputs`' values (read-only) and unpacker, built once per experiment."""
    v0, _, unpack = printed_inputs(experiment)
    return _read_only(v0), unpack


def _start_centre(experiment: str, points: np.ndarray) -> tuple[np.ndarray, str]:
    start = _printed_centres(experiment)[0]
    if start is not None:
        return start
    return _equal_weight_centre(points, *MEETING[::-1]), "our equal-weight centre of Table 12 (not printed)"


def _centres(experiment: str, points: np.ndarray) -> list[tuple[np.ndarray, str]]:
    """Centre each printed loop starts from: loop 1 the equal-weight centre, loop k+1 the printed loop k."""
    return [_start_centre(experiment, points), *_printed_centres(experiment)[1]]


def stage_weights(experiment: str, variant: WeightingVariant | None = None, values: ArrayLike | None = None,
                  centres: np.ndarray | None = None) -> np.ndarray:
    """Weights of every printed loop from the printed centre it starts from (stage path), shape (loops, 3).

    ``centres``: the printed start centres (loops, 3) to use instead of Tables 14/17 (19) as printed
    (a NaN row: the centre is computed from the points, as engineering loop 1 is). ``values`` (and
    ``centres``) may carry a leading batch axis of input sets, solved in one batch: (m, loops, 3).
    """
    variant = WEIGHTING if variant is None else variant
    v0, unpack = _printed_stage_inputs(experiment)
    x = np.asarray(v0 if values is None else values, dtype=float)
    many = x.reshape(-1, x.shape[-1])
    m = len(many)
    cs = None if centres is None else np.broadcast_to(np.asarray(centres, dtype=float), (m,) + np.shape(centres)[-2:])
    pts, imgs, cams, starts = [], [], [], []
    for i in range(m):
        points, image_points, cameras, distortion = unpack(many[i])
        for k, (centre, _) in enumerate(_centres(experiment, points)):
            if cs is not None and np.all(np.isfinite(cs[i, k])):
                centre = cs[i, k]
            pts.append(points)
            imgs.append(image_points)
            cams.append(cameras)
            starts.append(centre)
    arrays = {"position": np.array([[c.position for c in cc] for cc in cams]),
              "angles": np.array([[c.angles for c in cc] for cc in cams]),
              "focal_length": np.array([[c.focal_length for c in cc] for cc in cams]),
              "principal_point": np.array([[c.principal_point for c in cc] for cc in cams])}
    coeff = {k: np.array([cc[0].distortion.get(k, 0.0) for cc in cams]) for k in DISTORTION_KEYS}
    w, _ = _bisector_weights_many(np.array(pts), np.array(imgs), arrays, coeff, np.array(starts, dtype=float),
                                  variant)
    return w.reshape(x.shape[:-1] + (len(w) // m, w.shape[-1]))


def _printed_start_centres(experiment: str) -> tuple[np.ndarray, np.ndarray]:
    """The printed centres the loops of Table 16 (18) start from, (loops, 3), with their half units; the
    engineering loop 1 starts from our own centre (NaN row, no rounding)."""
    e = _experiment(experiment)
    res, hres = paper.table(e.results), paper.half_units(e.results)
    c = [res.iloc[k, :3].to_numpy(float) for k in range(len(res) - 1)]
    h = [hres.iloc[k, :3].to_numpy(float) for k in range(len(res) - 1)]
    if e.start is not None:
        c.insert(0, paper.table(e.start).iloc[0, :3].to_numpy(float))
        h.insert(0, paper.half_units(e.start).iloc[0, :3].to_numpy(float))
    else:
        c.insert(0, np.full(3, np.nan))
        h.insert(0, np.zeros(3))
    return np.array(c), np.array(h)


def stage_results(experiment: str, objective: str | None = None, plane: str | None = None,
                  inputs: ArrayLike | None = None, radius: tuple[str, str] | None = None) -> np.ndarray:
    """Centre (X, Y, Z) and radius of every printed loop from the printed weights and points, shape (loops, 4).

    ``inputs``: flat vector ``[weights (loops x 3), points (4 x 3)]``; default the printed values.
    """
    objective = MEETING[0] if objective is None else objective
    plane = MEETING[1] if plane is None else plane
    radius = RADIUS if radius is None else radius
    w, p = _stage_result_inputs(experiment)[:2] if inputs is None else _split(experiment, inputs)
    lead = p.shape[:-2]
    pm, wm = p.reshape((-1,) + p.shape[-2:]), w.reshape((-1,) + w.shape[-2:])  # (m, 4, 3), (m, loops, 3)
    planes = [plane_bisectors(q, plane) for q in pm]
    loops = wm.shape[1]
    feet = np.repeat(np.stack([q[1] for q in planes])[:, None], loops, axis=1)
    dirs = np.repeat(np.stack([q[2] for q in planes])[:, None], loops, axis=1)
    # every loop (and every input set) in one batch: rotref.circle.meeting_point, the radius by
    # rotref.iteration.radius_reading's rule
    centre = circle.meeting_point(feet, dirs, wm, objective)
    R = _radius(np.repeat(pm[:, None], loops, axis=1), centre, wm, radius[0], radius[1], feet, dirs)
    return np.concatenate([centre, R[..., None]], axis=-1).reshape(lead + (loops, 4))


def _stage_result_inputs(experiment):
    e = _experiment(experiment)
    w = paper.table(e.weights).to_numpy()
    p = paper.table(e.points).to_numpy()
    hw = paper.half_units(e.weights).to_numpy()
    hp = paper.half_units(e.points).to_numpy()
    return w, p, np.concatenate([w.ravel(), p.ravel()]), np.concatenate([hw.ravel(), hp.ravel()])


def _split(experiment, v):
    loops = len(paper.table(_experiment(experiment).weights))
    v = np.asarray(v, dtype=float)
    lead = v.shape[:-1]
    return v[..., :3 * loops].reshape(lead + (loops, 3)), v[..., 3 * loops:].reshape(lead + (4, 3))


def radius_bounds(experiment: str) -> np.ndarray:
    """Range (mm) any weighted mean of eq. 7's distances can take from each printed loop centre, (loops, 2, 2).

    ``[k, 0]``: smallest and largest distance to the printed points (eq. 7 as printed);
    ``[k, 1]``: smallest and largest distance to the chord midpoints (the reading of register C01).
    With weights >= 0 summing to 1 the radius must lie in one of the two ranges.
    """
    e = _experiment(experiment)
    res = paper.table(e.results).iloc[:, :3].to_numpy()
    p = paper.table(e.points).to_numpy()
    mid = 0.5 * (p[:-1] + p[1:])
    d = np.linalg.norm(p[None] - res[:, None], axis=-1)
    m = np.linalg.norm(mid[None] - res[:, None], axis=-1)
    return np.stack([np.stack([d.min(axis=1), d.max(axis=1)], axis=1),
                     np.stack([m.min(axis=1), m.max(axis=1)], axis=1)], axis=1)


@lru_cache(maxsize=None)
def search_radius() -> list[tuple]:
    """Score the radius readings (:data:`RADIUS_FROM` x :data:`RADIUS_WEIGHTS`) on Tables 17 and 19.

    Each reading is applied to the printed centre and weights of every loop; the score is the number of
    the 6 printed radii it explains (``reproduced`` or ``within_rounding``, spread from rounding the
    centre, the weights and the points), then the worst difference.
    """
    out = []
    for reading in RADIUS_SPACE.readings():
        rf, rw = reading["radius_from"], reading["radius_weights"]
        explained, worst = 0, []
        for exp in EXPERIMENTS:
            pr = paper.printed(_experiment(exp).results)
            v0, h = _radius_inputs(exp)
            ours = _radii_from_printed(exp, v0, (rf, rw))
            spread = rounding_spread(lambda v: _radii_from_printed(exp, v, (rf, rw)), v0, h)
            for k in range(len(pr)):
                explained += status_for(pr.iloc[k, 3], ours[k], spread[k]) != "not_reproduced"
            worst.append(float(np.abs(ours - pr.iloc[:, 3].astype(float).to_numpy()).max()))
        out.append((explained, (rf, rw), worst[0], worst[1]))
    out.sort(key=lambda t: (-t[0], rank_key(max(t[2], t[3])), t[1]))
    return out


def _radius_inputs(experiment):
    e = _experiment(experiment)
    c = paper.table(e.results).iloc[:, :3].to_numpy()
    hc = paper.half_units(e.results).iloc[:, :3].to_numpy()
    _, _, v, h = _stage_result_inputs(experiment)
    return np.concatenate([c.ravel(), v]), np.concatenate([hc.ravel(), h])


def _radii_from_printed(experiment, values, radius):
    """Radius of each printed loop from its printed centre, weights and the printed points."""
    loops = len(paper.table(_experiment(experiment).results))
    c = np.asarray(values[:3 * loops], dtype=float).reshape(loops, 3)
    w, p = _split(experiment, values[3 * loops:])
    return np.array([radius_reading(p, c[k], w[k], radius[0], radius[1], MEETING[1]) for k in range(loops)])


def printed_objective(experiment: str) -> np.ndarray:
    """Eq. 16's ``QDYD`` (mm) at each printed loop: printed weights, printed centre, bisectors of the printed points.

    The paper's threshold is 4 mm (Section III-D); a value below it means Fig. 9 stops at that loop.
    """
    e = _experiment(experiment)
    w = paper.table(e.weights).to_numpy()
    c = paper.table(e.results).iloc[:, :3].to_numpy()
    p = paper.table(e.points).to_numpy()
    _, n = circle.fit_plane(p, MEETING[1])
    feet, dirs = circle.bisectors(p, n, through="midpoint")
    return np.array([weighted_objective(c[k], feet, dirs, w[k]) for k in range(len(w))])


def weight_sum_deviation(experiment: str) -> np.ndarray:
    """``sum_g Q_g - 1`` of each printed row of Table 16 / 18 (eq. 15 makes the sum exactly 1)."""
    e = _experiment(experiment)
    from decimal import Decimal
    pr = paper.printed(e.weights)
    return np.array([float(sum(Decimal(x) for x in pr.loc[i]) - 1) for i in pr.index])


def our_loop(experiment: str, run_all: bool = True, weighting: WeightingVariant = WEIGHTING) -> FitResult:
    """Fig. 9 on the printed inputs (stage inputs, the record's readings, or another ``weighting`` reading of
    eqs. 12-15), from the same start as Table 16/18 loop 1."""
    v0, unpack = _printed_stage_inputs(experiment)
    points, image_points, cameras, distortion = unpack(v0)
    start, _ = _start_centre(experiment, points)
    threshold, cap = _loop_rule()
    return weighted_fit(points, image_points, cameras, distortion, start, threshold=threshold, max_iterations=cap,
                        variant=IterationVariant(weighting, *MEETING, *RADIUS), run_all=run_all)


@lru_cache(maxsize=None)
def _loop_rule() -> tuple[float, int]:
    """Eq. 16's threshold (mm) and the cap of Fig. 9 (``data/paper/facts.csv``), read once."""
    return float(paper.fact("termination_threshold")), int(paper.fact("max_iterations"))


# loops whose starting centre is printed (engineering loop 1 starts from our own centre, W08)
_PRINTED_START_LOOPS = {"verification": [0, 1, 2], "engineering": [1, 2]}


@lru_cache(maxsize=None)
def search_weighting() -> list[tuple]:
    """Score every weighting reading on Tables 16 and 18 together.

    Only loops whose starting centre is printed are scored (all of Table 16; loops 2-3 of Table 18).
    Returns a list of ``(score, variant, max_diff_verification, max_diff_engineering)`` sorted by
    score = the larger of the two worst absolute weight differences. The search holds
    ``len(variants())`` readings.
    """
    out = []
    for v in variants():
        diffs = []
        for exp in EXPERIMENTS:
            loops = _PRINTED_START_LOOPS[exp]
            printed_w = paper.table(_experiment(exp).weights).to_numpy()[loops]
            try:
                w = stage_weights(exp, v)[loops]
                diffs.append(float(np.abs(w - printed_w).max()))
            except ValueError:
                diffs.append(np.inf)
        out.append((max(diffs), v, diffs[0], diffs[1]))
    out.sort(key=lambda t: (rank_key(t[0]), t[1].name))
    return out


@lru_cache(maxsize=None)
def search_meeting() -> list[tuple]:
    """Score every meeting-point reading on the centres of Tables 17 and 19 (radii are contradicted).

    Returns ``(explained, (objective, plane), max_diff_verification, max_diff_engineering)`` sorted by
    the number ``explained`` of the 18 printed centre coordinates whose status would be ``reproduced``
    or ``within_rounding`` (most first), then by the worst difference.
    """
    out = []
    for reading in MEETING_SPACE.readings():
        obj, plane = reading["objective"], reading["plane"]
        explained, worst = 0, []
        for exp in EXPERIMENTS:
            pr = paper.printed(_experiment(exp).results)
            _, _, v0, h = _stage_result_inputs(exp)
            ours = stage_results(exp, obj, plane)
            spread = rounding_spread(lambda v: stage_results(exp, obj, plane, inputs=v), v0, h, batched=True)
            for k in range(len(pr)):
                for j in range(3):
                    explained += status_for(pr.iloc[k, j], ours[k, j], spread[k, j]) != "not_reproduced"
            worst.append(float(np.abs(ours[:, :3] - pr.iloc[:, :3].astype(float).to_numpy()).max()))
        out.append((explained, (obj, plane), worst[0], worst[1]))
    out.sort(key=lambda t: (-t[0], rank_key(max(t[2], t[3])), t[1]))
    return out


def _rows_weights(experiment: str, reading: str) -> list:
    """Table 16 (18) on the stage path under one focal-length reading (``stated``: Table 5's f, rounded;
    ``fitted``: :func:`rotref.reproduce.photogrammetry.fitted_focal_length`, held fixed). Rounded
    inputs: :func:`printed_inputs` and the printed centres each loop starts from."""
    from rotref.reproduce.photogrammetry import fitted_focal_length, reading_texts
    e = _experiment(experiment)
    vec, unpack = printed_vector(experiment)
    fit = fitted_focal_length(experiment)
    if reading == "fitted":
        vec = vec.replace("focal_length", fit["value"], half_unit=0.0)
    v0, h = vec.values, vec.half_units
    c0, hc = _printed_start_centres(experiment)
    n = len(v0)
    x0 = np.concatenate([v0, np.nan_to_num(c0, nan=0.0).ravel()])
    hx = np.concatenate([h, hc.ravel()])
    nan_rows = ~np.isfinite(c0).all(axis=1)

    def func(x):
        c = x[..., n:].reshape(x.shape[:-1] + c0.shape).copy()
        c[..., nan_rows, :] = np.nan
        return stage_weights(experiment, values=x[..., :n], centres=c)

    ours, deltas = propagate(func, x0, hx, batched=True)
    pr = paper.printed(e.weights)
    starts = _centres(experiment, unpack(v0)[0])
    best = search_weighting()[0]
    fitted, f_text = reading_texts(experiment, reading)
    cells, notes = [], []
    for k, label in enumerate(pr.index):
        for col in pr.columns:
            cells.append((label, col, pr.loc[label, col]))
            notes.append(f"weights from {starts[k][1]}, {f_text}; eqs. 12-15 as printed; none of {len(variants())} "
                         f"readings reproduces Tables 16 and 18 (best {best[1].name}: worst weight difference "
                         f"{best[0]:.3f})")
    return group_rows(e.weights, cells, ours, deltas, WEIGHTING.name, "stage", notes, reading=reading,
                      fitted=fitted)


def _rows_results(experiment: str) -> list:
    e = _experiment(experiment)
    _, _, v0, h = _stage_result_inputs(experiment)
    ours, deltas = propagate(lambda v: stage_results(experiment, inputs=v), v0, h, batched=True)
    pr = paper.printed(e.results)
    bounds = radius_bounds(experiment)
    variant = f"meeting-{MEETING[0]}|plane-{MEETING[1]}|R-to-{RADIUS[0]}-{RADIUS[1]}"
    cells, notes, contradicted = [], [], []
    for k, label in enumerate(pr.index):
        for j, col in enumerate(pr.columns):
            note = f"from Table {e.weights} {label} weights and Table {e.points} points"
            bad = False
            if j == 3:
                (plo, phi), (mlo, mhi) = bounds[k]
                R = float(pr.iloc[k, j])
                note += (f"; radius by eq. 7 to the chord midpoints with eq. 6 weights (best of "
                         f"{len(RADIUS_SPACE)} radius readings, as for Table 14)")
                if not (plo <= R <= phi or mlo <= R <= mhi):
                    bad = True
                    note = (f"no weighted mean of eq. 7's distances gives R = {R}: from this row's printed "
                            f"centre the points are {plo:.3f}-{phi:.3f} mm away and the chord midpoints "
                            f"{mlo:.3f}-{mhi:.3f} mm; recomputed value: eq. 7 to the midpoints with eq. 6 weights")
            cells.append((label, col, pr.iloc[k, j]))
            notes.append(note)
            contradicted.append(bad)
    return group_rows(e.results, cells, ours, deltas, variant, "stage", notes, contradicted)


LOOPS = 3
"""Loops of Fig. 9 the paper prints (Tables 16-19)."""


def loop_function(unpack: Callable[[np.ndarray], Any]) -> tuple[Callable[..., Any], IterationVariant]:
    """The whole Fig. 9 loop on our cameras and points, as one function of a chain point.

    ``unpack`` splits the chain's raw inputs (:func:`rotref.reproduce.photogrammetry.chain_function`)
    into their parts, from which the image points, principal point, distortion and focal length are
    taken. Returns ``(run, variant)``: ``run(points, positions, angles, x, max_iterations=LOOPS)`` ->
    ``(fit, (weights (3, 3), results (3, 4)))``, the equal-weight start (:data:`MEETING`), then the
    loops under the record's reading (``run_all``).
    """
    variant = IterationVariant(WEIGHTING, *MEETING, *RADIUS)
    threshold = _loop_rule()[0]

    def run(points, positions, angles, x, max_iterations=LOOPS):
        p = unpack(x)
        cameras = [paper.camera(positions[k], angles[k], p.focal_length, p.principal_point, p.distortion)
                   for k in range(2)]
        timg, d = p.test_images, p.distortion
        start = _equal_weight_centre(points, MEETING[1], MEETING[0])
        fit = weighted_fit(points, timg.transpose(1, 0, 2), cameras, d, start, threshold=threshold,
                           max_iterations=max_iterations, variant=variant, run_all=True)
        return fit, (np.array([r.weights for r in fit.records[:LOOPS]]),
                     np.array([np.append(r.centre, r.radius) for r in fit.records[:LOOPS]]))

    return run, variant


@lru_cache(maxsize=None)
def chain_loops(experiment: str, reading: str) -> dict:
    """The whole Fig. 9 loop on the end-to-end chain (:func:`rotref.reproduce.photogrammetry.chain`).

    For the chain's values and each of its rounding design points: our points and cameras, the
    equal-weight start (:data:`MEETING`), then :data:`LOOPS` loops under the record's reading
    (:func:`loop_function`, as the paper prints three loops). Returns ``weights`` (3, 3), ``results``
    (3, 4: centre, radius) and their ``weights_deltas`` (m, 3, 3), ``results_deltas`` (m, 3, 4), and
    ``first_below_threshold`` of the full loop at the chain's values. A design point at which the loop
    fails is an error (:func:`rotref.reproduce.record.propagate`).
    """
    from rotref.reproduce.photogrammetry import chain
    ch = chain(experiment, reading)
    run, variant = loop_function(ch["unpack"])
    x0 = ch["x0"]
    pos0 = ch["eo"][:3].T
    ang0 = ch["eo"][3:].T
    full, (w0, r0) = run(ch["points"], pos0, ang0, x0, _loop_rule()[1])
    # every design point in one batch (rotref.iteration.weighted_loops), as run() computes each alone
    pts = ch["points"] + ch["points_deltas"]
    parts = [ch["unpack"](x) for x in ch["inputs"]]
    _, normal = circle.fit_plane(pts, MEETING[1])  # the equal-weight start of each (as run() computes it)
    feet, dirs = circle.bisectors(pts, normal, through="midpoint")
    starts = circle.meeting_point(feet, dirs, np.ones(feet.shape[:-1]), MEETING[0])
    loops = weighted_loops(pts, np.stack([q.test_images.transpose(1, 0, 2) for q in parts]), ch["positions"],
                           ch["angles"], np.array([q.focal_length for q in parts]),
                           np.stack([q.principal_point for q in parts]),
                           {k: np.array([q.distortion[k] for q in parts]) for k in parts[0].distortion},
                           starts, LOOPS, variant)
    results = np.concatenate([loops["centres"], loops["radii"][..., None]], axis=-1)
    return dict(weights=w0, results=r0, weights_deltas=loops["weights"] - w0, results_deltas=results - r0,
                first_below_threshold=full.first_below_threshold, variant=variant)


def _end_to_end_rows(experiment: str, reading: str) -> list:
    from rotref.reproduce.photogrammetry import reading_texts
    e = _experiment(experiment)
    loops = chain_loops(experiment, reading)
    fitted, f_text = reading_texts(experiment, reading)
    note = (f"whole pipeline, {f_text}: photogrammetry end_to_end -> equal-weight centre -> Fig. 9 loop; eq. 16 "
            f"holds from loop {loops['first_below_threshold']}")
    rows = []
    for tab, values, deltas in ((e.weights, loops["weights"], loops["weights_deltas"]),
                                (e.results, loops["results"], loops["results_deltas"])):
        pr = paper.printed(tab)
        cells = [(label, col, pr.loc[label, col]) for label in pr.index for col in pr.columns]
        rows += group_rows(tab, cells, values, deltas, loops["variant"].name, "end_to_end", note,
                           reading=reading, fitted=fitted)
    return rows


def rows() -> list:
    """Every printed number of Tables 16-19 on the stage path and end to end, under both focal-length
    readings where f enters (Tables 16 and 18 and every end-to-end row)."""
    out = []
    for exp in EXPERIMENTS:
        out += _rows_weights(exp, "stated") + _rows_weights(exp, "fitted") + _rows_results(exp)
    for exp in EXPERIMENTS:
        for reading in ("stated", "fitted"):
            out += _end_to_end_rows(exp, reading)
    return out

"""Reproduction of Tables 8, 9, 11 and 12 (Section III-B-2): space resection and forward intersection.

Paths (see :mod:`rotref.reproduce.record`):

``stage``
    Table 8 (11) by resection of each photo from Tables 1 + 6 (2 + 7), with Tables 4 and 5;
    Table 9 (12) by intersection from the *printed* exterior orientation of Table 8 (11) and the
    image points of Table 6 (7).
``end_to_end``
    Table 8 (11) as on the stage path (its inputs are raw inputs), and Table 9 (12) by intersection
    from *our* resection.

Readings (variants). The paper names the method (its ref. [19]) but not these choices (the spaces
:data:`rotref.readings.RESECTION` and :data:`rotref.readings.INTERSECTION`; the experiment's printed
facts come from :func:`rotref.paper.experiment`):

``control``
    ``1-4`` (the control points of Section III-A-1) or ``1-4+ab`` (the pointer points a, b as extra
    control points; Tables 1-2 give their object coordinates).
``pp``
    principal-point sign of eq. 9: ``minus`` (as printed), ``plus``, ``none``.
``dist``
    distortion correction of the measured points: ``none``, ``normalised`` (MATLAB's convention,
    coefficients on ``x / f``), ``mm`` (eqs. 10-11 in mm); see
    :data:`rotref.photogrammetry.DISTORTION_UNITS`.
``axes``
    image axes ``as_printed`` or ``rotated`` (``(x, y) -> (y, -x)``: portrait photos read as landscape).
``f``
    ``table5`` (f1 for the verification test, f2 for the engineering test, Section III-A-2) or
    ``swapped``; in the record, rows under the fitted focal length carry ``f=fitted``
    (:func:`fitted_focal_length`).
``branch``
    ``front``: the camera must face the control points (``w < 0`` in eq. 9); ``any``: the least-squares
    solution with the smallest residual on either side (the collinearity equations alone allow a
    camera facing away, which is the mirror image of a camera facing the points).

Angles are compared modulo ``2 pi`` (the rotation of eq. 9 is periodic): the recomputed angle is the
representative of ours nearest the print (:func:`rotref.photogrammetry.wrap_to_reference`). This is
what makes Table 11's ``26.583`` and ``31.458`` comparable at all; reading them as degrees is checked
separately (:func:`degree_reading_residuals`).

Search: every combination above (144 for resection, :data:`RESECTION_VARIANTS`; 18 for intersection,
which needs neither control points nor a branch, :data:`INTERSECTION_VARIANTS`)
is run on both experiments; the reading chosen for a stage is the one with the smallest score
``sum log10(1 + |diff| / half_unit)`` over *both* tables of the stage (Tables 8 and 11 together; 9 and
12 together), i.e. the smallest geometric-mean miss in units of the printed precision. One reading
holds for a whole stage.

Focal-length readings (column ``reading`` of the record). Every row that depends on the focal length
is recorded twice: ``stated`` uses Table 5's value (a rounded printed input), ``fitted`` the value
estimated once per experiment from its exterior-orientation table (:func:`fitted_focal_length`: one
parameter fitted to the 12 numbers of Table 8, or of Table 11, by generalised least squares, 11 degrees
of freedom left), written to ``data/fitted_parameters.csv``. The discrete choices of the chosen
readings are the same under both.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rotref import paper
from rotref.paper import Camera, Experiment, Vector
from rotref.photogrammetry import (IntersectionResult, ResectionBatch, ResectionResult, intersect, intersect_batch,
                                   resection, resection_batch, wrap_to_reference)
from rotref.readings import FOCAL, INTERSECTION, RESECTION, Reading, Space
from rotref.reproduce.record import propagate, rank_key

__all__ = ["EXPERIMENTS", "CONTROL_SETS", "PP_SIGNS", "DISTORTIONS", "AXES", "FOCALS", "BRANCHES",
           "RESECTION_VARIANTS", "INTERSECTION_VARIANTS", "AS_PRINTED", "READINGS", "FOCAL_STEP", "FOCAL_TOL",
           "ChainInputs", "image_points", "test_labels", "resect_experiment", "printed_orientation",
           "printed_cameras", "end_to_end", "resection_values", "intersection_values", "resection_search",
           "intersection_search", "chosen_resection_reading", "chosen_intersection_reading",
           "chosen_resection_variant", "chosen_intersection_variant", "readings_searched", "printed_reprojection",
           "degree_reading_residuals", "implied_focal_length", "images_alone", "raw_inputs", "chain_function", "split_chain",
           "eo_table", "chain", "fitted_focal_length", "reading_texts", "FOCAL_BAND_STEPS",
           "points_verdict_against_focal", "printed_cells", "rows", "comparison",
           "focal_scan", "main"]

Variant = Reading | dict
"""A reading of :data:`rotref.readings.RESECTION` or :data:`rotref.readings.INTERSECTION`, or its options
as a dict (missing ones at the literal reading)."""

EXPERIMENTS = paper.EXPERIMENTS
CONTROL_SETS = {"1-4": ("1", "2", "3", "4"), "1-4+ab": ("1", "2", "3", "4", "a", "b")}
"""The control points of each value of the ``control`` option."""
if tuple(CONTROL_SETS) != RESECTION.values("control"):
    raise RuntimeError("CONTROL_SETS and rotref.readings.RESECTION disagree")
PP_SIGNS = RESECTION.values("pp")
DISTORTIONS = RESECTION.values("dist")
AXES = RESECTION.values("axes")
FOCALS = RESECTION.values("f")
BRANCHES = RESECTION.values("branch")

RESECTION_VARIANTS = [r.as_dict() for r in RESECTION.readings()]
"""All readings searched for the resection stage (144), as dicts (:data:`rotref.readings.RESECTION`)."""
INTERSECTION_VARIANTS = [r.as_dict() for r in INTERSECTION.readings()]
"""All readings searched for the intersection stage (18, :data:`rotref.readings.INTERSECTION`): the printed
exterior orientation fixes the control points, and the focal length is Table 5's (swapping it is
already rejected by resection)."""
AS_PRINTED = RESECTION.reading().as_dict()
"""The literal reading: control points 1-4, eq. 9 with its minus sign, no distortion (Section II-C
uses distortion only for weights), axes as printed, Table 5's focal length per experiment."""


def _reading(v: Variant | None, space: Space = RESECTION) -> Reading:
    if isinstance(v, Reading):
        return v
    return space.reading(**{k: x for k, x in dict(v or {}).items() if k in space.keys})


def _experiment(experiment: str) -> Experiment:
    return paper.experiment(experiment)  # raises ValueError naming the experiments


def _focal_length(e: Experiment, v: Variant) -> float:
    f = e.focal_length if v.get("f", "table5") in ("table5", "fitted") else e.other_focal_length
    return float(np.ravel(f.values)[0])


def _distortion(e: Experiment) -> dict[str, float]:
    return e.distortion_coefficients()


def _axes(xy: np.ndarray, axes: str) -> np.ndarray:
    if axes == "as_printed":
        return xy
    if axes == "rotated":
        return np.stack([xy[..., 1], -xy[..., 0]], axis=-1)
    raise ValueError(f"axes must be one of {AXES}, got {axes!r}")


def image_points(experiment: str, labels: Sequence[str]) -> np.ndarray:
    """Table 6 (7) image points of ``labels`` (control or test points), shape (n, 2 photos, 2) (mm)."""
    e = _experiment(experiment)
    t = paper.table(e.tables.images)
    return t.loc[list(labels)].to_numpy(dtype=float).reshape(len(labels), 2, 2)


def test_labels(experiment: str) -> list[str]:
    """Row labels of the test points in the image table (A-D; DA-DD)."""
    return list(_experiment(experiment).test_labels)


def _resect_many(v: Variant, obj: np.ndarray, img: np.ndarray, f: Any, pp: np.ndarray, dist: dict[str, Any],
                 initial: Sequence[np.ndarray | None] | None = None) -> ResectionBatch:
    """Resect both photos of ``m`` input sets in one batch (:func:`rotref.photogrammetry.resection_batch`):
    ``obj`` (n, 3) or (m, n, 3), ``img`` (m, n, 2 photos, 2), ``f`` float or (m,), ``pp`` (2,) or (m, 2),
    ``dist`` coefficients (floats or (m,) arrays), ``initial`` one start per photo. Members in the order
    (set, photo)."""
    m, n = img.shape[:2]
    imgs = _axes(np.moveaxis(img, 2, 1), v["axes"]).reshape(2 * m, n, 2)
    obj2 = np.repeat(obj, 2, axis=0) if obj.ndim == 3 else obj
    f2 = np.repeat(np.broadcast_to(np.asarray(f, dtype=float), (m,)), 2)
    pp2 = np.repeat(np.broadcast_to(np.asarray(pp, dtype=float), (m, 2)), 2, axis=0)
    dist2 = None if v["dist"] == "none" else {k: np.repeat(np.broadcast_to(np.asarray(x, dtype=float), (m,)), 2)
                                              for k, x in dist.items()}
    init = None if initial is None else np.tile(np.asarray(initial, dtype=float), (m, 1))
    return resection_batch(obj2, imgs, f2, pp2, v["pp"], dist2, v["dist"], initial=init,
                           in_front=v.get("branch", "front") == "front")


def _solve_resection(v: Variant, obj: np.ndarray, img: np.ndarray, f: float, pp: np.ndarray,
                     dist: dict[str, float],
                     initial: Sequence[np.ndarray | None] | None = None) -> list[ResectionResult]:
    """Resect both photos; ``img`` (n, 2, 2)."""
    res = _resect_many(v, obj, img[None], f, pp, dist, initial)
    return [res.member(side) for side in range(2)]


def _eo_many(res: ResectionBatch, ang_p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions and angles (m, 2, 3) of :func:`_resect_many`'s batch, the angles wrapped to the printed
    ``ang_p`` (2, 3), and which sets succeeded (m,); NaN where a photo failed."""
    m = len(res.failure) // 2
    ok: np.ndarray = np.asarray(res.converged.reshape(m, 2).all(axis=1))
    pos = np.where(ok[:, None, None], res.position.reshape(m, 2, 3), np.nan)
    ang = np.full((m, 2, 3), np.nan)
    ang[ok] = wrap_to_reference(res.angles.reshape(m, 2, 3)[ok], ang_p)
    return pos, ang, ok


def _intersect_many(v: Variant, positions: np.ndarray, angles: np.ndarray, f: Any, pp: np.ndarray,
                    dist: dict[str, Any], img: np.ndarray) -> np.ndarray:
    """Test points (m, P, 3) from ``m`` sets of both cameras (m, 2, 3) and image points (m, P, 2, 2)
    (:func:`rotref.photogrammetry.intersect_batch`); NaN for a set whose cameras are NaN or that fails."""
    m = img.shape[0]
    ok = np.all(np.isfinite(positions), axis=(1, 2)) & np.all(np.isfinite(angles), axis=(1, 2))
    out = np.full(img.shape[:2] + (3,), np.nan)
    if not ok.any():
        return out
    f = np.broadcast_to(np.asarray(f, dtype=float), (m,))[ok]
    pp = np.broadcast_to(np.asarray(pp, dtype=float), (m, 2))[ok]
    d = None if v["dist"] == "none" else {k: np.broadcast_to(np.asarray(x, dtype=float), (m,))[ok]
                                          for k, x in dist.items()}
    res = intersect_batch(_axes(img[ok], v["axes"]), positions[ok], angles[ok], f, pp, v["pp"], d, v["dist"])
    out[ok] = np.where(res.converged[:, None, None], res.points, np.nan)
    return out


def resect_experiment(experiment: str, variant: Variant | None = None) -> list[ResectionResult]:
    """Our space resection of the left and right photos under ``variant`` (default :data:`AS_PRINTED`)."""
    v = _reading(variant)
    e = _experiment(experiment)
    labels = CONTROL_SETS[v["control"]]
    return _solve_resection(v, e.control_points(labels), e.control_image_points(labels), _focal_length(e, v),
                            e.principal_point.values[:, 0], _distortion(e))


def _cameras(e: Experiment, positions: Any, angles: Any, f: float, pp: Any) -> list[Camera]:
    return [paper.camera(p, a, f, pp, e.distortion_coefficients()) for p, a in zip(positions, angles)]


def printed_orientation(experiment: str) -> tuple[np.ndarray, np.ndarray]:
    """Printed exterior orientation of Table 8 (11): positions (2, 3) mm and angles (2, 3) rad as printed."""
    eo = _experiment(experiment).orientation.values.T
    return eo[:, :3], eo[:, 3:]


def printed_cameras(experiment: str) -> dict:
    """Printed cameras of Tables 8/11 with Tables 4-5, and the printed test points of Tables 9/12.

    Returns ``{'points': (4, 3), 'cameras': [left, right], 'variant': str}``; each camera
    (:class:`rotref.paper.Camera`) has ``position`` (mm), ``angles`` (phi, omega, kappa; rad, as
    printed), ``focal_length`` (mm, Table 5) and ``principal_point`` ((Δx, Δy) mm, Table 4; it enters
    eq. 9 with the ``variant``'s sign).
    """
    e = _experiment(experiment)
    return {"points": np.array(e.test_points.values), "cameras": list(e.cameras),
            "variant": "printed;" + chosen_intersection_reading().name}


def _intersect_points(e: Experiment, v: Variant, positions: Any, angles: Any, f: float, pp: Any,
                      dist: dict[str, float], img: np.ndarray) -> IntersectionResult:
    cams = _cameras(e, positions, angles, f, pp)  # each camera carries its f and principal point
    return intersect(_axes(img, v["axes"]), cams, principal_point_sign=v["pp"],
                     distortion=dist if v["dist"] != "none" else None, distortion_units=v["dist"])


def end_to_end(experiment: str) -> dict:
    """Test points of Table 9 (12) from raw inputs: our resection, then our intersection.

    Uses the resection reading chosen by the search (:func:`chosen_resection_reading`) for both steps.
    Returns ``{'points': (4, 3) mm, 'cameras': [left, right] (as :func:`printed_cameras`),
    'variant': str}``; camera angles are canonical (:func:`rotref.photogrammetry.canonical_angles`).
    """
    _experiment(experiment)
    return _end_to_end(experiment, chosen_resection_reading())


@lru_cache(maxsize=None)
def _end_to_end(experiment: str, v: Reading) -> dict:
    e = _experiment(experiment)
    res = resect_experiment(experiment, v)
    f, pp, dist = _focal_length(e, v), e.principal_point.values[:, 0], _distortion(e)
    pos = [r.position for r in res]
    ang = [r.angles for r in res]
    pts = _intersect_points(e, v, pos, ang, f, pp, dist, e.test_images.values)
    return {"points": pts.points, "cameras": _cameras(e, pos, ang, f, pp), "variant": "end_to_end;" + v.name}


# ---------------------------------------------------------------------------------------------------
# the variant search

def resection_values(experiment: str, v: Variant) -> np.ndarray:
    """(6, 2) table-shaped values (X, Y, Z, phi, omega, kappa) x (left, right) of our resection under
    ``v``, angles wrapped to the print."""
    res = resect_experiment(experiment, v)
    _, ang_p = printed_orientation(experiment)
    vals = np.array([np.concatenate([r.position, wrap_to_reference(r.angles, ang_p[k])]) for k, r in enumerate(res)])
    return vals.T


def _score(diff: np.ndarray, hu: np.ndarray) -> float:
    """Sum over a table of ``log10(1 + |diff| / half_unit)``: 0 when every number is reproduced; each
    printed number counts by the order of magnitude of its miss, so no single cell dominates."""
    return float(np.sum(np.log10(1.0 + np.abs(diff) / hu)))


def _search(readings: list[Reading], block: Callable[[Experiment], paper.Printed],
            values: Callable[[str, list[Reading]], list[np.ndarray | None]]) -> list[tuple[Reading, float]]:
    """Score every reading over both experiments' printed ``block`` (Tables 8 and 11, or 9 and 12), best first.

    ``values(experiment, readings)`` gives every reading's table at once (``None`` where it fails). A
    reading that fails for an experiment (no convergence, points behind the camera) scores ``inf``.
    """
    scores = [0.0] * len(readings)
    for name in EXPERIMENTS:
        printed = block(_experiment(name))
        for i, vals in enumerate(values(name, readings)):
            scores[i] = np.inf if vals is None else scores[i] + _score(vals - printed.values, printed.half_units)
    return sorted(zip(readings, scores), key=lambda t: (rank_key(t[1]), t[0].name))


def _resection_values_many(experiment: str, readings: list[Reading]) -> list[np.ndarray | None]:
    """:func:`resection_values` of every reading (``None`` where it fails), all photos of one control set
    in one batch (:func:`rotref.photogrammetry.resection_batch`)."""
    e = _experiment(experiment)
    _, ang_p = printed_orientation(experiment)
    pp, dist = e.principal_point.values[:, 0], _distortion(e)
    out: list[np.ndarray | None] = [None] * len(readings)
    for control, labels in CONTROL_SETS.items():
        idx = [i for i, v in enumerate(readings) if v["control"] == control]
        if not idx:
            continue
        obj, img = e.control_points(labels), e.control_image_points(labels)
        vs = [readings[i] for i in idx]
        imgs = np.stack([_axes(img[:, side], v["axes"]) for v in vs for side in range(2)])
        res = resection_batch(obj, imgs, np.repeat([_focal_length(e, v) for v in vs], 2), pp,
                              [v["pp"] for v in vs for _ in range(2)], dist,
                              [v["dist"] for v in vs for _ in range(2)],
                              in_front=np.repeat([v.get("branch", "front") == "front" for v in vs], 2))
        pos, ang, ok = _eo_many(res, ang_p)
        for j, i in enumerate(idx):
            if ok[j]:
                out[i] = np.concatenate([pos[j], ang[j]], axis=-1).T
    return out


def _intersection_values_many(experiment: str, readings: list[Reading]) -> list[np.ndarray | None]:
    """:func:`intersection_values` of every reading (``None`` where it fails), in one batch."""
    e = _experiment(experiment)
    pos, ang = printed_orientation(experiment)
    m = len(readings)
    img = np.stack([_axes(e.test_images.values, v["axes"]) for v in readings])
    dist = _distortion(e)
    res = intersect_batch(img, pos, ang, [_focal_length(e, v) for v in readings], e.principal_point.values[:, 0],
                          [v["pp"] for v in readings], dist, [v["dist"] for v in readings])
    return [res.points[i] if res.converged[i] else None for i in range(m)]


@lru_cache(maxsize=None)
def _resection_search() -> tuple[tuple[Reading, float], ...]:
    return tuple(_search(RESECTION.readings(), lambda e: e.orientation, _resection_values_many))


@lru_cache(maxsize=None)
def _intersection_search() -> tuple[tuple[Reading, float], ...]:
    return tuple(_search(INTERSECTION.readings(), lambda e: e.test_points, _intersection_values_many))


def resection_search() -> list[tuple[str, float]]:
    """Every resection reading's name with its score (:func:`_score` summed over Tables 8 and 11), best first."""
    return [(r.name, s) for r, s in _resection_search()]


def intersection_values(experiment: str, v: Variant) -> np.ndarray:
    """Table 9 (12), (4, 3) mm: intersection from the printed Table 8 (11) under the reading ``v``."""
    e = _experiment(experiment)
    pos, ang = printed_orientation(experiment)
    return _intersect_points(e, v, pos, ang, _focal_length(e, v), e.principal_point.values[:, 0], _distortion(e),
                             e.test_images.values).points


def intersection_search() -> list[tuple[str, float]]:
    """Every intersection reading with its score over Tables 9 and 12 (as :func:`resection_search`)."""
    return [(r.name, s) for r, s in _intersection_search()]


_WHY = "the smallest score sum log10(1 + |diff| / half_unit) over Tables {} of both experiments, of {} readings"


def chosen_resection_reading() -> Reading:
    """The resection reading that best explains Tables 8 and 11 together (see the module docstring)."""
    return _resection_search()[0][0].choose(_WHY.format("8 and 11", len(RESECTION)))


def chosen_intersection_reading() -> Reading:
    """The intersection reading that best explains Tables 9 and 12 together."""
    return _intersection_search()[0][0].choose(_WHY.format("9 and 12", len(INTERSECTION)))


def chosen_resection_variant() -> dict:
    """:func:`chosen_resection_reading` as a dict of its options."""
    return chosen_resection_reading().as_dict()


def chosen_intersection_variant() -> dict:
    """:func:`chosen_intersection_reading` as a dict of its options."""
    return chosen_intersection_reading().as_dict()


def readings_searched() -> dict:
    """How many readings each search ran (recorded in the notes of the rows)."""
    return {"resection": len(RESECTION), "intersection": len(INTERSECTION)}


# ---------------------------------------------------------------------------------------------------
# diagnostics (findings, never used to set a status)

def printed_reprojection(experiment: str, principal_point_sign: str = "minus") -> dict:
    """Image residuals (Table 6/7 minus reprojection) of the control and pointer points under the printed
    exterior orientation of Table 8/11 and Table 5's focal length; mm and pixels (4.14 μm, Table 3)."""
    from rotref.camera import project
    from rotref.photogrammetry import ideal_image_points
    e = _experiment(experiment)
    labels = list(CONTROL_SETS["1-4+ab"])
    obj, img = e.control_points(labels), e.control_image_points(labels)
    cams = e.cameras
    res = np.stack([img[:, k] - project(obj, c.position, c.angles, c.focal_length, c.principal_point,
                                        principal_point_sign) for k, c in enumerate(cams)], axis=1)
    pixel_mm = 4.14e-3
    return {"labels": labels, "residuals_mm": res, "residuals_pixels": res / pixel_mm,
            "rms_mm": float(np.sqrt((res**2).mean()))}


def degree_reading_residuals(experiment: str = "engineering") -> float:
    """RMS image residual (mm) of the control points when the printed angles are read as degrees."""
    from rotref.camera import project
    e = _experiment(experiment)
    labels = list(CONTROL_SETS["1-4"])
    obj, img = e.control_points(labels), e.control_image_points(labels)
    res = np.stack([img[:, k] - project(obj, c.position, np.deg2rad(c.angles), c.focal_length, c.principal_point,
                                        "minus") for k, c in enumerate(e.cameras)])
    return float(np.sqrt((res**2).mean()))


def implied_focal_length(experiment: str, variant: Variant | None = None) -> np.ndarray:
    """Per photo, the focal length (mm) whose resection (control 1-4) lands nearest the printed centre.

    A diagnostic of which ``f`` the authors must have used: a 1-D scan of ``f`` then golden-section
    refinement of ``|X_S(f) - X_S printed|``. Not used for any status.
    """
    from scipy.optimize import minimize_scalar
    v = _reading(variant)
    e = _experiment(experiment)
    labels = CONTROL_SETS[v["control"]]
    obj, img = e.control_points(labels), e.control_image_points(labels)
    pp = e.principal_point.values[:, 0]
    pos_p, _ = printed_orientation(experiment)
    out = []
    for side in range(2):
        def gap(f: float) -> float:
            r = resection(obj, img[:, side], f, pp, v["pp"], in_front=v["branch"] == "front")
            return float(np.linalg.norm(r.position - pos_p[side]))
        out.append(minimize_scalar(gap, bounds=(40.0, 80.0), method="bounded",
                                   options={"xatol": 1e-6}).x)
    return np.array(out)



def images_alone(experiment: str) -> dict:
    """What the image points alone say about the focal length, and how the pointer points a, b fit.

    Diagnostic only (findings P06 and P11). Functional model: eq. 9 under the chosen resection reading
    (:func:`chosen_resection_variant`) for the control points 1-4 of both photos (Tables 1/2 with 6/7),
    ``x_ij = project(X_i; position_j, angles_j, f)``; unknowns the two exterior orientations and one
    shared focal length ``f`` (13 unknowns, 16 image coordinates, 3 degrees of freedom). Minimised:
    the sum of squared image residuals (mm^2), by Levenberg-Marquardt from our resections at Table 5's
    focal length (so on their branch). The standard error of ``f`` is ``s0 sqrt((J^T J)^-1_ff)`` with
    ``s0^2`` the residual sum of squares over the degrees of freedom.

    Returns ``focal_length`` and ``standard_error`` (mm), ``dof``, and image RMS residuals (mm, over
    every coordinate of points 1-4 in both photos): ``rms_fit`` at the fitted ``f``, ``rms_stated``
    from our resections at Table 5's ``f``, ``rms_printed`` under the printed exterior orientation of
    Table 8/11 with Table 5's ``f``; ``s0_fit`` (mm), the residual standard deviation at the fitted
    ``f``. The pointer points a, b (Tables 1/2 with 6/7), never used as control points: ``pointer_largest``
    (mm), their largest image residual (coordinate) under our resections from 1-4 at the record's fitted
    focal length (:func:`fitted_focal_length`), beside ``control_s0_fitted`` (mm), the control points'
    own residual standard deviation there (``sqrt(sum r^2 / (16 - 12))``); ``pointer_largest_image_f``
    (mm), the same under the orientations fitted here with the images' own ``f``.
    """
    from scipy.optimize import least_squares
    from rotref.camera import project
    from rotref.photogrammetry import ideal_image_points

    v = chosen_resection_variant()
    e = _experiment(experiment)
    labels = list(CONTROL_SETS["1-4"])
    obj, img = e.control_points(labels), e.control_image_points(labels)
    pp, dist, f_stated = e.principal_point.values[:, 0], _distortion(e), _focal_length(e, v)
    start = _solve_resection(v, obj, img, f_stated, pp, dist)

    def seen(points: np.ndarray, f: float) -> np.ndarray:
        """Image points (n, 2 photos, 2) as the resection reading sees them: its axes, its distortion."""
        pts = _axes(points, v["axes"])
        if v["dist"] == "none":
            return pts
        return np.stack([ideal_image_points(pts[:, k], f, dist, v["dist"]) for k in range(2)], axis=1)

    def residuals(x: np.ndarray) -> np.ndarray:
        ideal = seen(img, float(x[12]))
        return np.concatenate([(ideal[:, k] - project(obj, x[6 * k:6 * k + 3], x[6 * k + 3:6 * k + 6], x[12], pp,
                                                      v["pp"])).ravel() for k in range(2)])

    x0 = np.concatenate([np.concatenate([r.position, r.angles]) for r in start] + [np.array([f_stated])])
    sol = least_squares(residuals, x0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, x_scale="jac")
    r = sol.fun
    dof = r.size - x0.size
    s0_sq = float(r @ r) / dof
    se = float(np.sqrt(s0_sq * np.linalg.inv(sol.jac.T @ sol.jac)[12, 12]))
    rms_stated = float(np.sqrt(np.mean(np.concatenate([s.residuals.ravel() for s in start]) ** 2)))
    printed = np.concatenate([(seen(img, c.focal_length)[:, k] - project(obj, c.position, c.angles, c.focal_length, pp,
                                                                         v["pp"])).ravel()
                              for k, c in enumerate(e.cameras)])
    f_fit = float(fitted_focal_length(experiment)["value"])
    fitted = _solve_resection(v, obj, img, f_fit, pp, dist)
    ab = list(CONTROL_SETS["1-4+ab"][4:])
    ab_obj, ab_img = e.control_points(ab), e.control_image_points(ab)

    def pointer_largest(eo: Sequence[tuple[np.ndarray, np.ndarray]], f: float) -> float:
        ideal = seen(ab_img, f)
        return float(max(np.abs(ideal[:, k] - project(ab_obj, p, a, f, pp, v["pp"])).max() for k, (p, a) in enumerate(eo)))

    control = np.concatenate([s.residuals.ravel() for s in fitted])
    x = sol.x
    return dict(focal_length=float(x[12]), standard_error=se, dof=int(dof),
                rms_fit=float(np.sqrt(np.mean(r ** 2))), s0_fit=float(np.sqrt(s0_sq)), rms_stated=rms_stated,
                rms_printed=float(np.sqrt(np.mean(printed ** 2))),
                pointer_largest=pointer_largest([(s.position, s.angles) for s in fitted], f_fit),
                control_s0_fitted=float(np.sqrt(control @ control / (control.size - 12))),
                pointer_largest_image_f=pointer_largest([(x[6 * k:6 * k + 3], x[6 * k + 3:6 * k + 6]) for k in range(2)],
                                                        float(x[12])))

# ---------------------------------------------------------------------------------------------------
# rounding draws, the fitted focal length, rows

READINGS = tuple(r.name for r in FOCAL.readings())
"""``stated``: Table 5's focal length of the experiment (a rounded printed input);
``fitted``: the focal length estimated from the experiment's exterior-orientation table
(:func:`fitted_focal_length`), held fixed (:data:`rotref.readings.FOCAL`)."""


class ChainInputs(NamedTuple):
    """The parts of the chain's raw inputs (:func:`raw_inputs`), by name."""

    control_points: np.ndarray
    control_images: np.ndarray
    test_images: np.ndarray
    principal_point: np.ndarray
    distortion: dict
    focal_length: float


def raw_inputs(experiment: str, v: Variant, f: float, f_rounded: bool,
               test_images: bool = True) -> tuple[Vector, Callable[[np.ndarray], ChainInputs]]:
    """The printed inputs of the whole chain from raw data as a named :class:`rotref.paper.Vector`.

    Parts: ``control_points`` (n x 3, Table 1/2), ``control_images`` (n x 2 photos x 2, Table 6/7),
    ``test_images`` (4 x 2 x 2; left out with ``test_images=False``, for the resection alone),
    ``principal_point`` (2, Table 4), ``k12`` (k1, k2, Table 4; q1 .. s2 are printed as exact zeros),
    ``focal_length`` (Table 5, or ``f`` with no rounding unless ``f_rounded``). Returns the vector and
    ``unpack(x) -> ChainInputs``.
    """
    e = _experiment(experiment)
    labels = CONTROL_SETS[v["control"]]
    idx = [e.control.labels.index(x) for x in labels]
    dist = _distortion(e)
    parts: list[tuple[str, ArrayLike, ArrayLike]] = [
        ("control_points", e.control.values[idx], e.control.half_units[idx]),
        ("control_images", e.control_images.values[idx], e.control_images.half_units[idx])]
    if test_images:
        parts.append(("test_images", e.test_images.values, e.test_images.half_units))
    parts += [("principal_point", e.principal_point.values[:, 0], e.principal_point.half_units[:, 0]),
              ("k12", e.distortion.values[:2, 0], e.distortion.half_units[:2, 0]),
              ("focal_length", f, e.focal_length.half_units if f_rounded else 0.0)]
    vec = Vector.of(*parts)
    layout = vec.layout

    def unpack(x: np.ndarray) -> ChainInputs:
        k12 = layout.get(x, "k12")
        timg = layout.get(x, "test_images") if test_images else np.zeros((0, 2, 2))
        return ChainInputs(layout.get(x, "control_points"), layout.get(x, "control_images"), timg,
                           layout.get(x, "principal_point"), dict(dist, k1=float(k12[0]), k2=float(k12[1])),
                           float(layout.get(x, "focal_length")))
    return vec, unpack


def _resect_inputs(v: Variant, p: ChainInputs,
                   initial: Sequence[np.ndarray | None] | None = None) -> list[ResectionResult]:
    return _solve_resection(v, p.control_points, p.control_images, p.focal_length, p.principal_point,
                            p.distortion, initial=initial)


def _focal_value(experiment: str, reading: str) -> float:
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}, got {reading!r}")
    e = _experiment(experiment)
    return _focal_length(e, RESECTION.reading()) if reading == "stated" else fitted_focal_length(experiment)["value"]


Chain = tuple[Callable[[np.ndarray], np.ndarray], np.ndarray, np.ndarray, Callable[[np.ndarray], ChainInputs],
              float, Reading]
"""What :func:`chain_function` returns: ``(func, x0, hu, unpack, f, reading)``."""


def _many_inputs(layout: paper.Layout, x: np.ndarray, dist: dict[str, float]) -> dict[str, Any]:
    """The parts of ``m`` raw input vectors ``x`` (m, k) of :func:`raw_inputs` as batched arrays."""
    k12 = layout.get(x, "k12")
    return dict(obj=layout.get(x, "control_points"), img=layout.get(x, "control_images"),
                pp=layout.get(x, "principal_point"), f=layout.get(x, "focal_length"),
                dist=dict(dist, k1=k12[:, 0], k2=k12[:, 1]))


def _one_or_many(many: Callable[[np.ndarray], np.ndarray], what: str) -> Callable[[np.ndarray], np.ndarray]:
    """``many`` (m, k) -> (m, d), NaN rows where the computation fails, as a function of one input (k,)
    (a failure raises ``ValueError``) or of a batch (..., k)."""
    def func(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        y = many(x.reshape(-1, x.shape[-1]))
        if x.ndim == 1:
            if not np.all(np.isfinite(y[0])):
                raise ValueError(f"{what} failed at these inputs")
            return y[0]
        return y.reshape(x.shape[:-1] + y.shape[1:])
    return func


def chain_function(experiment: str, reading: str) -> Chain:
    """The chain from raw inputs as one function: ``(func, x0, hu, unpack, f, reading)``.

    ``func(x)`` maps the raw printed inputs ``x`` (:func:`raw_inputs`: Tables 1/2, 6/7, 4 and, under
    ``stated``, Table 5's f; ``hu`` their half units) to our camera positions (2, 3), angles (2, 3) and
    test points (4, 3), flattened: resection of both photos under the chosen reading, then intersection.
    ``x`` may carry leading batch axes (every input set solved in one batch, a failed one NaN); one
    input set that fails raises ``ValueError``.
    """
    f = _focal_value(experiment, reading)
    v = chosen_resection_reading()
    vec, unpack = raw_inputs(experiment, v, f, reading == "stated")
    _, ang_p = printed_orientation(experiment)
    init = [r.parameters for r in _resect_inputs(v, unpack(vec.values))]
    layout, dist = vec.layout, _distortion(_experiment(experiment))

    def many(x: np.ndarray) -> np.ndarray:
        p = _many_inputs(layout, x, dist)
        pos, ang, _ = _eo_many(_resect_many(v, p["obj"], p["img"], p["f"], p["pp"], p["dist"], init), ang_p)
        pts = _intersect_many(v, pos, ang, p["f"], p["pp"], p["dist"], layout.get(x, "test_images"))
        m = len(x)
        return np.concatenate([pos.reshape(m, -1), ang.reshape(m, -1), pts.reshape(m, -1)], axis=1)

    return _one_or_many(many, "the chain"), vec.values, vec.half_units, unpack, f, v


def split_chain(y: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(positions, angles, points)`` from :func:`chain_function`'s flat output (leading axes kept)."""
    y = np.asarray(y, dtype=float)
    lead = y.shape[:-1]
    return (y[..., :6].reshape(lead + (2, 3)), y[..., 6:12].reshape(lead + (2, 3)),
            y[..., 12:].reshape(lead + (4, 3)))


def eo_table(positions: Any, angles: Any) -> np.ndarray:
    """Our Table 8 (11) layout, (..., 6, 2): X, Y, Z, psi, omega, kappa by photo."""
    return np.swapaxes(np.concatenate([positions, angles], axis=-1), -1, -2)


@lru_cache(maxsize=None)
def chain(experiment: str, reading: str) -> dict:
    """The chain from raw inputs under the chosen resection reading, at its values and on the rounding design.

    ``reading`` is ``stated`` (Table 5's f, rounded like every printed input) or ``fitted``
    (:func:`fitted_focal_length`, held fixed). Returns ``eo`` (6, 2) and ``points`` (4, 3) at the
    printed inputs ``x0``; ``eo_deltas`` (m, 6, 2), ``points_deltas`` (m, 4, 3), ``positions`` / ``angles``
    (m, 2, 3) and ``inputs`` (m, k) for the ``m`` design points
    (:func:`rotref.reproduce.record.propagate`), ``unpack`` for ``inputs``, ``focal_length`` and
    ``variant`` (the resection reading).
    The downstream stages of the end-to-end path reuse these design points.
    """
    from rotref.reproduce.record import rounding_design
    func, x0, hu, unpack, f, v = chain_function(experiment, reading)
    y0, deltas = propagate(func, x0, hu, batched=True)
    _, e = rounding_design(x0, hu)  # the same design points, for the stages downstream
    inputs = x0 + e
    pos, ang, pts = split_chain(y0)
    dpos, dang, dpts = split_chain(deltas)
    return dict(eo=eo_table(pos, ang), points=pts, eo_deltas=eo_table(dpos, dang), points_deltas=dpts,
                positions=pos + dpos, angles=ang + dang, inputs=inputs, x0=x0, unpack=unpack,
                focal_length=f, variant=v)


def _eo_many_values(experiment: str, v: Reading, layout: paper.Layout, x: np.ndarray,
                    initial: Sequence[np.ndarray | None] | None = None) -> np.ndarray:
    """Our Table 8 (11), flat (m, 12) in the table's order (angles wrapped to the print), from ``m`` raw
    input vectors ``x`` (m, k) of :func:`raw_inputs`; NaN rows where the resection fails."""
    _, ang_p = printed_orientation(experiment)
    p = _many_inputs(layout, x, _distortion(_experiment(experiment)))
    pos, ang, _ = _eo_many(_resect_many(v, p["obj"], p["img"], p["f"], p["pp"], p["dist"], initial), ang_p)
    return eo_table(pos, ang).reshape(len(x), -1)


FOCAL_STEP = 1e-4
"""Step (mm) of the central difference ``dr/df`` in :func:`fitted_focal_length`."""
FOCAL_TOL = 1e-10
"""The Gauss-Newton iteration of :func:`fitted_focal_length` stops when its step is below this (mm)."""


@lru_cache(maxsize=None)
def fitted_focal_length(experiment: str) -> dict:
    """The focal length that best explains the printed exterior orientation of the experiment.

    Declared fit, once per experiment: the 12 printed numbers of Table 8 (verification) or Table 11
    (engineering) are explained by the chosen resection reading with one free parameter, the focal
    length ``f`` (mm), by generalised least squares: minimise ``r(f)^T C^-1 r(f)``, where ``r`` is our
    resection minus the print and ``C`` the covariance that rounding the other printed inputs (Tables
    1/2, 6/7 control points, 4) and the printed outputs cause, propagated at the stated f
    (:func:`rotref.reproduce.record.propagate`, :func:`rotref.reproduce.record.covariance_of`; the test
    points' images do not enter a resection, so they are not moved). Solved by Gauss-Newton from the
    stated focal length, each resection started from the one at the stated f, with ``J = dr/df`` by
    central differences (step :data:`FOCAL_STEP`), until the step is below :data:`FOCAL_TOL` mm, far
    below the standard error ``(J^T C^-1 J)^(-1/2)``.

    Returns ``parameter`` (``f_1`` or ``f_2``), ``value``, ``se`` (mm), ``stated`` (Table 5),
    ``table``, ``numbers`` (12), ``dof`` (11), ``statistic`` (the minimum), ``p_value`` (chi-square,
    ``dof``), ``direction`` (``J`` at the solution, (12,): the change of the residual per mm of f,
    which the joint verdict of the same 12 numbers projects off) and ``label``
    (``f_1=<value>(<standard error>) mm from Table 8``, :func:`rotref.reproduce.record.format_estimate`;
    the committed values are ``data/fitted_parameters.csv``, :attr:`rotref.paper.Experiment.fitted_focal_length`).
    """
    from scipy.special import chdtrc  # the chi-square survival function (scipy.stats.chi2.sf), lighter to import
    from rotref.reproduce.record import covariance_of, format_estimate

    e = _experiment(experiment)
    v = chosen_resection_reading()
    f_stated = _focal_length(e, v)
    vec, unpack = raw_inputs(experiment, v, f_stated, False, test_images=False)
    p0 = unpack(vec.values)
    init = [r.parameters for r in _resect_inputs(v, p0)]
    eo_values = _one_or_many(lambda x: _eo_many_values(experiment, v, vec.layout, x, init), "the resection")

    _, deltas = propagate(eo_values, vec.values, vec.half_units, batched=True)
    h_out = e.orientation.half_units.ravel()
    c = covariance_of(deltas) + np.diag(h_out ** 2 / 3.0)
    ci = np.linalg.inv(c)
    ci = 0.5 * (ci + ci.T)

    printed = e.orientation.values.ravel()

    at_f = vec.layout.slice("focal_length")

    def residuals_and_jacobian(f: float) -> tuple[np.ndarray, np.ndarray]:
        x = np.tile(vec.values, (3, 1))
        x[:, at_f] = np.array([f, f + FOCAL_STEP, f - FOCAL_STEP])[:, None]
        r = eo_values(x) - printed
        if not np.all(np.isfinite(r)):
            raise ValueError(f"{experiment}: the resection failed at f = {f:.6g} mm")
        return r[0], (r[1] - r[2]) / (2 * FOCAL_STEP)

    f = f_stated
    for _ in range(50):
        r, jac = residuals_and_jacobian(f)
        step = -float(jac @ ci @ r) / float(jac @ ci @ jac)
        f += step
        if abs(step) < FOCAL_TOL:
            break
    else:
        raise ValueError(f"{experiment}: the focal-length fit did not converge (last step {step:.2g} mm)")
    r, jac = residuals_and_jacobian(f)
    stat = float(r @ ci @ r)
    se = float(1.0 / np.sqrt(jac @ ci @ jac))
    dof = 12 - 1
    return dict(parameter=e.focal_parameter, value=f, se=se, stated=float(f_stated), table=e.tables.orientation,
                numbers=12, dof=dof, statistic=stat, p_value=float(chdtrc(dof, stat)), direction=jac,
                label=f"{e.focal_parameter}={format_estimate(f, se)} mm from Table {e.tables.orientation}")


def reading_texts(experiment: str, reading: str) -> tuple[str, str]:
    """``(fitted, focal)`` of a row under a focal-length reading: the record's ``fitted`` column (the
    fitted parameter's label, empty under ``stated``) and a phrase for its note."""
    fit = fitted_focal_length(experiment)
    if reading == "fitted":
        return fit["label"], f"fitted f = {fit['value']:.4f} mm"
    return "", f"Table 5's f = {fit['stated']:g} mm"


def printed_cells(n: int) -> list[tuple[str, str, str]]:
    """``(row, column, printed text)`` of every cell of Table ``n``, row by row."""
    pr = paper.printed(n)
    return [(r, c, pr.loc[r, c]) for r in pr.index for c in pr.columns]


def _intersection_stage(experiment: str, reading: str,
                        focal_length: float | None = None) -> tuple[np.ndarray, np.ndarray, Reading]:
    """Table 9 (12) from the printed Table 8 (11): values (4, 3) and rounding deltas (m, 4, 3).

    Rounded inputs: test image points (Table 6/7), the printed exterior orientation, the principal
    point, k1, k2 and, under the stated reading, f (Table 5). ``focal_length`` (mm, held fixed like
    the fitted one): another value of f to intersect with, for :func:`points_verdict_against_focal`.
    """
    f = _focal_value(experiment, reading) if focal_length is None else float(focal_length)
    e = _experiment(experiment)
    v = chosen_intersection_reading()
    dist = _distortion(e)
    eo, eo_h = e.orientation.values.T, e.orientation.half_units.T  # (2 photos, 6)
    vec = Vector.of(("test_images", e.test_images.values, e.test_images.half_units),
                    ("positions", eo[:, :3], eo_h[:, :3]), ("angles", eo[:, 3:], eo_h[:, 3:]),
                    ("principal_point", e.principal_point.values[:, 0], e.principal_point.half_units[:, 0]),
                    ("k12", e.distortion.values[:2, 0], e.distortion.half_units[:2, 0]),
                    ("focal_length", f, e.focal_length.half_units if reading == "stated" else 0.0))
    get = vec.layout.get

    def many(x: np.ndarray) -> np.ndarray:
        k12 = get(x, "k12")
        d = dict(dist, k1=k12[:, 0], k2=k12[:, 1])
        pts = _intersect_many(v, get(x, "positions"), get(x, "angles"), get(x, "focal_length"),
                              get(x, "principal_point"), d, get(x, "test_images"))
        return pts.reshape(len(x), -1)

    y0, deltas = propagate(_one_or_many(many, "the intersection"), vec.values, vec.half_units, batched=True)
    y0, deltas = y0.reshape(4, 3), deltas.reshape(len(deltas), 4, 3)
    return y0, deltas, v


@lru_cache(maxsize=None)
def _all_rows() -> tuple:
    from rotref.reproduce.record import group_rows
    v_res, v_int = chosen_resection_reading(), chosen_intersection_reading()
    rows = []
    for name in EXPERIMENTS:
        t = _experiment(name).tables
        for reading in READINGS:
            fitted, f_text = reading_texts(name, reading)
            ch = chain(name, reading)
            # rows under the fitted focal length name it in the reading: f=fitted
            r_res = RESECTION.reading(**dict(v_res.as_dict(), f="fitted")) if reading == "fitted" else v_res
            r_int = INTERSECTION.reading(**dict(v_int.as_dict(), f="fitted")) if reading == "fitted" else v_int
            note = (f"resection of Tables {t.control} + {t.images} (control {v_res['control']}), {f_text}; angles "
                    f"compared modulo 2 pi; best of {len(RESECTION)} readings searched")
            for path in ("stage", "end_to_end"):
                rows += group_rows(t.orientation, printed_cells(t.orientation), ch["eo"], ch["eo_deltas"],
                                   "resection;" + r_res.name, path, note, reading=reading, fitted=fitted)
            vals, deltas, _ = _intersection_stage(name, reading)
            note = (f"intersection from printed Table {t.orientation} and Table {t.images}, {f_text}; "
                    f"best of {len(INTERSECTION)} readings searched")
            rows += group_rows(t.points, printed_cells(t.points), vals, deltas, "intersection;" + r_int.name,
                               "stage", note, reading=reading, fitted=fitted)
            note = (f"our resection (Tables {t.control} + {t.images}) then intersection, one camera model "
                    f"(the chosen resection reading), {f_text}")
            rows += group_rows(t.points, printed_cells(t.points), ch["points"], ch["points_deltas"],
                               "end_to_end;" + r_res.name, "end_to_end", note, reading=reading,
                               fitted=fitted)
    return tuple(rows)


FOCAL_BAND_STEPS = (-1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0)
"""Trial focal lengths of :func:`points_verdict_against_focal`: the fitted value plus these multiples of
its standard error."""


def points_verdict_against_focal(experiment: str = "verification") -> list[dict]:
    """The joint verdict of the stage path's test points (Table 9 or 12 from the printed cameras) when
    intersected with focal lengths near the fitted one (:data:`FOCAL_BAND_STEPS` standard errors off).

    Returns per trial ``{'steps': multiple of the standard error, 'focal_length': mm, 'statistic':
    squared Mahalanobis distance, 'p_value', 'verdict'}`` (:func:`rotref.reproduce.record.joint_verdict`,
    seeded as the record). Shows how narrow the band of f is in which the printed points are consistent
    with the printed cameras.
    """
    from rotref.reproduce.record import group_rows, joint_verdict
    fit = fitted_focal_length(experiment)
    t = _experiment(experiment).tables
    out = []
    for k in FOCAL_BAND_STEPS:
        f = float(fit["value"]) + k * float(fit["se"])
        vals, deltas, v = _intersection_stage(experiment, "fitted", focal_length=f)
        rows_ = group_rows(t.points, printed_cells(t.points), vals, deltas, "intersection;" + v.name, "stage", "",
                           reading="fitted", fitted="")
        jv = joint_verdict(rows_)
        out.append(dict(steps=k, focal_length=f, statistic=float(jv["statistic"]), p_value=float(jv["p_value"]),
                        verdict=str(jv["verdict"])))
    return out


def rows() -> list:
    """Rows of the reproduction record for every printed number of Tables 8, 9, 11, 12 on both paths."""
    return list(_all_rows())


# ---------------------------------------------------------------------------------------------------
# helpers for the notebooks

def comparison(table: int, path: str = "stage", reading: str = "fitted",
               record: Any = None) -> tuple[Any, Any]:
    """Printed beside recomputed for one table, path and focal-length reading: ``(values, statuses)``.

    Read from the record (``record``: a frame like :func:`rotref.reproduce.committed.load_record`, default the
    committed ``data/reproduction.csv``), so nothing is recomputed. ``values`` has, for every printed
    column, the columns ``'<col> printed'``, ``'<col> ours'`` and ``'<col> diff'``; ``statuses`` has the
    same shape, each cell holding the status of its number.
    """
    import pandas as pd
    from rotref.reproduce.committed import load_record
    record = load_record() if record is None else record
    sel = record[(record["table"] == table) & (record["path"] == path) & (record["reading"] == reading)]
    if sel.empty:
        raise ValueError(f"no rows for table {table} on path {path!r} under reading {reading!r}")
    pr = paper.printed(table)
    vals = pd.DataFrame(index=pr.index)
    stats = pd.DataFrame(index=pr.index)
    lookup = {(r["row"], r["column"]): r for _, r in sel.iterrows()}
    for c in pr.columns:
        rr = [lookup[(i, c)] for i in pr.index]
        for suffix, get in (("printed", lambda r: r["printed"]), ("ours", lambda r: f"{float(r['recomputed']):.4f}"),
                            ("diff", lambda r: f"{float(r['recomputed']) - float(r['printed']):+.4f}")):
            vals[f"{c} {suffix}"] = [get(r) for r in rr]
            stats[f"{c} {suffix}"] = [r["status"] for r in rr]
    return vals, stats


def focal_scan(experiment: str, focal_lengths: Any) -> np.ndarray:
    """Largest |our end-to-end test point - Table 9 (12)| (mm) for each trial focal length.

    Diagnostic only (finding P01): resection from points 1-4 with the chosen reading, then
    intersection, with ``f`` replaced by each trial value.
    """
    e = _experiment(experiment)
    v = chosen_resection_reading()
    labels = CONTROL_SETS[v["control"]]
    obj, img = e.control_points(labels), e.control_image_points(labels)
    pp, dist = e.principal_point.values[:, 0], _distortion(e)
    f = np.atleast_1d(np.asarray(focal_lengths, dtype=float))
    res = _resect_many(v, obj, np.broadcast_to(img, (len(f),) + img.shape), f, pp, dist)
    for t in res.failure:
        if t:
            raise ValueError(t)
    m = len(f)
    pts = _intersect_many(v, res.position.reshape(m, 2, 3), res.angles.reshape(m, 2, 3), f, pp, dist,
                          np.broadcast_to(e.test_images.values, (m,) + e.test_images.values.shape))
    if not np.all(np.isfinite(pts)):
        raise ValueError("focal_scan: forward intersection failed")
    return np.abs(pts - e.test_points.values).max(axis=(-1, -2))


def main(argv: list[str]) -> int:  # pragma: no cover - thin CLI
    """Print this stage's rows as CSV (the full record is written by ``python -m rotref reproduce``)."""
    import csv
    import sys
    from rotref._cli import ArgumentParser
    from rotref.reproduce.record import COLUMNS
    ArgumentParser(prog="python -m rotref.reproduce.photogrammetry", description=__doc__.splitlines()[0]).parse_args(argv)
    w = csv.DictWriter(sys.stdout, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(r.as_dict() for r in rows())
    return 0

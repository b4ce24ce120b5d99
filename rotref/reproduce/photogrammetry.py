"""Reproduction of Tables 8, 9, 11 and 12 (Section III-B-2): space resection and forward intersection.

Paths (see :mod:`rotref.reproduce.record`):

``stage``
    Table 8 (11) by resection of each photo from Tables 1 + 6 (2 + 7), with Tables 4 and 5;
    Table 9 (12) by intersection from the *printed* exterior orientation of Table 8 (11) and the
    image points of Table 6 (7).
``end_to_end``
    Table 8 (11) as on the stage path (its inputs are raw inputs), and Table 9 (12) by intersection
    from *our* resection.

Readings (variants). The paper names the method (its ref. [19]) but not these choices:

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

import itertools
from functools import lru_cache

import numpy as np

from rotref import paper
from rotref.photogrammetry import intersect, resection, wrap_to_reference
from rotref.reproduce.record import propagate

EXPERIMENTS = ("verification", "engineering")
_TABLES = {  # object points, image points, exterior orientation, test points, focal-length row
    "verification": dict(obj=1, img=6, eo=8, pts=9, f="f_1 (mm)", f_other="f_2 (mm)"),
    "engineering": dict(obj=2, img=7, eo=11, pts=12, f="f_2 (mm)", f_other="f_1 (mm)"),
}
CONTROL_SETS = {"1-4": ("1", "2", "3", "4"), "1-4+ab": ("1", "2", "3", "4", "a", "b")}
PP_SIGNS = ("minus", "plus", "none")
DISTORTIONS = ("none", "normalised", "mm")
AXES = ("as_printed", "rotated")
FOCALS = ("table5", "swapped")
BRANCHES = ("front", "any")

RESECTION_VARIANTS = [dict(control=c, pp=p, dist=d, axes=a, f=f, branch=b)
                      for c, p, d, a, f, b in itertools.product(CONTROL_SETS, PP_SIGNS, DISTORTIONS, AXES, FOCALS,
                                                                BRANCHES)]
"""All readings searched for the resection stage (144)."""
INTERSECTION_VARIANTS = [dict(pp=p, dist=d, axes=a, f="table5")
                         for p, d, a in itertools.product(PP_SIGNS, DISTORTIONS, AXES)]
"""All readings searched for the intersection stage (18): the printed exterior orientation fixes the
control points, and the focal length is Table 5's (swapping it is already rejected by resection)."""
AS_PRINTED = dict(control="1-4", pp="minus", dist="none", axes="as_printed", f="table5", branch="front")
"""The literal reading: control points 1-4, eq. 9 with its minus sign, no distortion (Section II-C
uses distortion only for weights), axes as printed, Table 5's focal length per experiment."""


def variant_name(v: dict) -> str:
    """Stable text name of a reading, e.g. ``control=1-4;pp=minus;dist=none;axes=as_printed;f=table5``."""
    return ";".join(f"{k}={v[k]}" for k in ("control", "pp", "dist", "axes", "f", "branch") if k in v)


def _check_experiment(experiment: str) -> dict:
    if experiment not in _TABLES:
        raise ValueError(f"experiment must be one of {EXPERIMENTS}, got {experiment!r}")
    return _TABLES[experiment]


def _camera_constants(experiment: str, v: dict) -> tuple[float, np.ndarray, dict]:
    t = _check_experiment(experiment)
    t4, t5 = paper.table(4).iloc[:, 0], paper.table(5).iloc[:, 0]
    f = float(t5[t["f"] if v.get("f", "table5") == "table5" else t["f_other"]])
    pp = np.array([t4["Δx (mm)"], t4["Δy (mm)"]], dtype=float)
    dist = {"k1": t4["k_1"], "k2": t4["k_2"], "q1": t4["q_1"], "q2": t4["q_2"], "s1": t4["s_1"], "s2": t4["s_2"]}
    return f, pp, dist


def _axes(xy: np.ndarray, axes: str) -> np.ndarray:
    if axes == "as_printed":
        return xy
    if axes == "rotated":
        return np.stack([xy[..., 1], -xy[..., 0]], axis=-1)
    raise ValueError(f"axes must be one of {AXES}, got {axes!r}")


def image_points(experiment: str, labels) -> np.ndarray:
    """Table 6 (7) image points of ``labels``, shape (n, 2 photos, 2) (mm)."""
    t = paper.table(_check_experiment(experiment)["img"])
    return t.loc[list(labels)].to_numpy(dtype=float).reshape(len(labels), 2, 2)


def test_labels(experiment: str) -> list[str]:
    """Row labels of the test points in the image table (A-D; DA-DD)."""
    t = paper.table(_check_experiment(experiment)["img"])
    return list(t.index[6:])


def _solve_resection(experiment, v, obj, img, f, pp, dist, initial=None):
    """Resect both photos; ``img`` (n, 2, 2). Returns list of ResectionResult."""
    out = []
    for side in range(2):
        init = None if initial is None else initial[side]
        out.append(resection(obj, _axes(img[:, side], v["axes"]), f, pp, v["pp"],
                             distortion=dist if v["dist"] != "none" else None,
                             distortion_units=v["dist"], initial=init, in_front=v.get("branch", "front") == "front"))
    return out


def resect_experiment(experiment: str, variant: dict | None = None) -> list:
    """Our space resection of the left and right photos under ``variant`` (default :data:`AS_PRINTED`)."""
    v = dict(AS_PRINTED, **(variant or {}))
    t = _check_experiment(experiment)
    labels = CONTROL_SETS[v["control"]]
    obj = paper.table(t["obj"]).loc[list(labels)].to_numpy(dtype=float)
    f, pp, dist = _camera_constants(experiment, v)
    return _solve_resection(experiment, v, obj, image_points(experiment, labels), f, pp, dist)


def _cameras(positions, angles, f, pp):
    return [dict(position=np.asarray(p, float), angles=np.asarray(a, float), focal_length=float(f),
                 principal_point=np.asarray(pp, float)) for p, a in zip(positions, angles)]


def printed_orientation(experiment: str) -> tuple[np.ndarray, np.ndarray]:
    """Printed exterior orientation of Table 8 (11): positions (2, 3) mm and angles (2, 3) rad as printed."""
    eo = paper.table(_check_experiment(experiment)["eo"]).to_numpy(dtype=float).T
    return eo[:, :3], eo[:, 3:]


def printed_cameras(experiment: str) -> dict:
    """Printed cameras of Tables 8/11 with Tables 4-5, and the printed test points of Tables 9/12.

    Returns ``{'points': (4, 3), 'cameras': [left, right], 'variant': str}``; each camera has
    ``position`` (mm), ``angles`` (phi, omega, kappa; rad, as printed), ``focal_length`` (mm, Table 5)
    and ``principal_point`` ((Δx, Δy) mm, Table 4; it enters eq. 9 with the ``variant``'s sign).
    """
    t = _check_experiment(experiment)
    f, pp, _ = _camera_constants(experiment, AS_PRINTED)
    pos, ang = printed_orientation(experiment)
    return {"points": paper.table(t["pts"]).to_numpy(dtype=float), "cameras": _cameras(pos, ang, f, pp),
            "variant": "printed;" + variant_name(chosen_intersection_variant())}


def _intersect_points(experiment, v, positions, angles, f, pp, dist, img):
    cams = _cameras(positions, angles, f, pp)
    return intersect(_axes(img, v["axes"]), cams, f, pp, v["pp"],
                     distortion=dist if v["dist"] != "none" else None, distortion_units=v["dist"])


def end_to_end(experiment: str) -> dict:
    """Test points of Table 9 (12) from raw inputs: our resection, then our intersection.

    Uses the resection reading chosen by the search (:func:`chosen_resection_variant`) for both steps.
    Returns ``{'points': (4, 3) mm, 'cameras': [left, right] (as :func:`printed_cameras`),
    'variant': str}``; camera angles are canonical (:func:`rotref.photogrammetry.canonical_angles`).
    """
    _check_experiment(experiment)
    v = chosen_resection_variant()
    return _end_to_end(experiment, variant_name(v))


@lru_cache(maxsize=None)
def _end_to_end(experiment: str, name: str) -> dict:
    v = dict(kv.split("=") for kv in name.split(";"))
    res = resect_experiment(experiment, v)
    f, pp, dist = _camera_constants(experiment, v)
    pos = [r.position for r in res]
    ang = [r.angles for r in res]
    pts = _intersect_points(experiment, v, pos, ang, f, pp, dist, image_points(experiment, test_labels(experiment)))
    return {"points": pts.points, "cameras": _cameras(pos, ang, f, pp), "variant": "end_to_end;" + name}


# ---------------------------------------------------------------------------------------------------
# the variant search

def _resection_values(experiment, v) -> np.ndarray:
    """(6, 2) table-shaped values (X, Y, Z, phi, omega, kappa) x (left, right), angles wrapped to the print."""
    res = resect_experiment(experiment, v)
    _, ang_p = printed_orientation(experiment)
    vals = np.array([np.concatenate([r.position, wrap_to_reference(r.angles, ang_p[k])]) for k, r in enumerate(res)])
    return vals.T


def _score(diff, hu) -> float:
    """Sum over a table of ``log10(1 + |diff| / half_unit)``: 0 when every number is reproduced; each
    printed number counts by the order of magnitude of its miss, so no single cell dominates."""
    return float(np.sum(np.log10(1.0 + np.abs(diff) / hu)))


def _search(variants, table_key: str, values) -> list[tuple[str, float]]:
    """Score every reading over both experiments' tables ``_TABLES[e][table_key]``, best first.

    A reading that fails for an experiment (no convergence, points behind the camera) scores ``inf``.
    """
    out = []
    for v in variants:
        s = 0.0
        for e in EXPERIMENTS:
            n = _TABLES[e][table_key]
            try:
                vals = values(e, v)
            except ValueError:
                s = np.inf
                break
            s += _score(vals - paper.table(n).to_numpy(dtype=float), paper.half_unit(n).to_numpy())
        out.append((variant_name(v), s))
    return sorted(out, key=lambda t: t[1])


@lru_cache(maxsize=None)
def resection_search() -> list[tuple[str, float]]:
    """Every resection reading with its score (:func:`_score` summed over Tables 8 and 11), best first."""
    return _search(RESECTION_VARIANTS, "eo", _resection_values)


def _intersection_stage_values(experiment, v) -> np.ndarray:
    f, pp, dist = _camera_constants(experiment, v)
    pos, ang = printed_orientation(experiment)
    return _intersect_points(experiment, v, pos, ang, f, pp, dist,
                             image_points(experiment, test_labels(experiment))).points


@lru_cache(maxsize=None)
def intersection_search() -> list[tuple[str, float]]:
    """Every intersection reading with its score over Tables 9 and 12 (as :func:`resection_search`)."""
    return _search(INTERSECTION_VARIANTS, "pts", _intersection_stage_values)


def _parse(name: str) -> dict:
    return dict(kv.split("=") for kv in name.split(";"))


def chosen_resection_variant() -> dict:
    """The resection reading that best explains Tables 8 and 11 together (see the module docstring)."""
    return _parse(resection_search()[0][0])


def chosen_intersection_variant() -> dict:
    """The intersection reading that best explains Tables 9 and 12 together."""
    return _parse(intersection_search()[0][0])


def readings_searched() -> dict:
    """How many readings each search ran (recorded in the notes of the rows)."""
    return {"resection": len(RESECTION_VARIANTS), "intersection": len(INTERSECTION_VARIANTS)}


# ---------------------------------------------------------------------------------------------------
# diagnostics (findings, never used to set a status)

def printed_reprojection(experiment: str, principal_point_sign: str = "minus") -> dict:
    """Image residuals (Table 6/7 minus reprojection) of the control and pointer points under the printed
    exterior orientation of Table 8/11 and Table 5's focal length; mm and pixels (4.14 μm, Table 3)."""
    from rotref.camera import project
    t = _check_experiment(experiment)
    labels = list(CONTROL_SETS["1-4+ab"])
    obj = paper.table(t["obj"]).loc[labels].to_numpy(dtype=float)
    f, pp, _ = _camera_constants(experiment, AS_PRINTED)
    pos, ang = printed_orientation(experiment)
    img = image_points(experiment, labels)
    res = np.stack([img[:, k] - project(obj, pos[k], ang[k], f, pp, principal_point_sign) for k in range(2)], axis=1)
    pixel_mm = 4.14e-3
    return {"labels": labels, "residuals_mm": res, "residuals_pixels": res / pixel_mm,
            "rms_mm": float(np.sqrt((res**2).mean()))}


def degree_reading_residuals(experiment: str = "engineering") -> float:
    """RMS image residual (mm) of the control points when the printed angles are read as degrees."""
    from rotref.camera import project
    t = _check_experiment(experiment)
    labels = list(CONTROL_SETS["1-4"])
    obj = paper.table(t["obj"]).loc[labels].to_numpy(dtype=float)
    f, pp, _ = _camera_constants(experiment, AS_PRINTED)
    pos, ang = printed_orientation(experiment)
    img = image_points(experiment, labels)
    res = np.stack([img[:, k] - project(obj, pos[k], np.deg2rad(ang[k]), f, pp, "minus") for k in range(2)])
    return float(np.sqrt((res**2).mean()))


def implied_focal_length(experiment: str, variant: dict | None = None) -> np.ndarray:
    """Per photo, the focal length (mm) whose resection (control 1-4) lands nearest the printed centre.

    A diagnostic of which ``f`` the authors must have used: a 1-D scan of ``f`` then golden-section
    refinement of ``|X_S(f) - X_S printed|``. Not used for any status.
    """
    from scipy.optimize import minimize_scalar
    v = dict(AS_PRINTED, **(variant or {}))
    t = _check_experiment(experiment)
    labels = CONTROL_SETS[v["control"]]
    obj = paper.table(t["obj"]).loc[list(labels)].to_numpy(dtype=float)
    _, pp, dist = _camera_constants(experiment, v)
    img = image_points(experiment, labels)
    pos_p, _ = printed_orientation(experiment)
    out = []
    for side in range(2):
        def gap(f):
            r = resection(obj, img[:, side], f, pp, v["pp"], in_front=v["branch"] == "front")
            return float(np.linalg.norm(r.position - pos_p[side]))
        out.append(minimize_scalar(gap, bounds=(40.0, 80.0), method="bounded",
                                   options={"xatol": 1e-6}).x)
    return np.array(out)


# ---------------------------------------------------------------------------------------------------
# rounding draws, the fitted focal length, rows

READINGS = ("stated", "fitted")
"""``stated``: Table 5's focal length of the experiment (a rounded printed input);
``fitted``: the focal length estimated from the experiment's exterior-orientation table
(:func:`fitted_focal_length`), held fixed."""


def _raw_inputs(experiment: str, v: dict, f: float, f_rounded: bool):
    """The printed inputs of the whole chain from raw data, flat, with their half units and an unpacker.

    Order: control object points (n x 3, Table 1/2), control image points (n x 2 photos x 2, Table
    6/7), test image points (4 x 2 x 2), principal point (2, Table 4), k1, k2 (Table 4; q1 .. s2 are
    printed as exact zeros), focal length (Table 5, or the fitted value with no rounding).
    """
    t = _check_experiment(experiment)
    labels = list(CONTROL_SETS[v["control"]])
    tl = test_labels(experiment)
    _, pp, dist = _camera_constants(experiment, v)
    t4h = paper.half_unit(4).iloc[:, 0]
    x0 = np.concatenate([paper.table(t["obj"]).loc[labels].to_numpy(float).ravel(),
                         image_points(experiment, labels).ravel(), image_points(experiment, tl).ravel(),
                         pp, [dist["k1"], dist["k2"]], [f]])
    hu = np.concatenate([paper.half_unit(t["obj"]).loc[labels].to_numpy().ravel(),
                         paper.half_unit(t["img"]).loc[labels].to_numpy().ravel(),
                         paper.half_unit(t["img"]).loc[tl].to_numpy().ravel(),
                         paper.half_unit(4).iloc[:2, 0].to_numpy(), [t4h["k_1"], t4h["k_2"]],
                         [paper.half_unit(5).loc[t["f"]].iloc[0] if f_rounded else 0.0]])
    n, m = len(labels), len(tl)

    def unpack(x):
        i = 0
        def take(k):
            nonlocal i
            i += k
            return x[i - k:i]
        obj = take(3 * n).reshape(n, 3)
        cimg = take(4 * n).reshape(n, 2, 2)
        timg = take(4 * m).reshape(m, 2, 2)
        pp_s = take(2)
        k12 = take(2)
        d = dict(dist, k1=float(k12[0]), k2=float(k12[1]))
        return obj, cimg, timg, pp_s, d, float(take(1)[0])
    return x0, hu, unpack


def chain_function(experiment: str, reading: str):
    """The chain from raw inputs as one function: ``(func, x0, hu, unpack, f, variant)``.

    ``func(x)`` maps the raw printed inputs ``x`` (Tables 1/2, 6/7, 4 and, under ``stated``, Table 5's
    f; ``hu`` their half units) to our camera positions (2, 3), angles (2, 3) and test points (4, 3),
    flattened: resection of both photos under the chosen reading, then intersection.
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}, got {reading!r}")
    v = chosen_resection_variant()
    f_stated = _camera_constants(experiment, v)[0]
    f = f_stated if reading == "stated" else fitted_focal_length(experiment)["value"]
    x0, hu, unpack = _raw_inputs(experiment, v, f, reading == "stated")
    _, ang_p = printed_orientation(experiment)
    base = _solve_resection(experiment, v, *_unpack_resection(unpack(x0)))
    init = [r.parameters for r in base]

    def func(x):
        obj, cimg, timg, pp_s, d, f_s = unpack(x)
        res = _solve_resection(experiment, v, obj, cimg, f_s, pp_s, d, initial=init)
        pos = [r.position for r in res]
        ang = [wrap_to_reference(r.angles, ang_p[k]) for k, r in enumerate(res)]
        pts = _intersect_points(experiment, v, pos, ang, f_s, pp_s, d, timg).points
        return np.concatenate([np.ravel(pos), np.ravel(ang), np.ravel(pts)])

    return func, x0, hu, unpack, f, v


def split_chain(y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(positions, angles, points)`` from :func:`chain_function`'s flat output (leading axes kept)."""
    y = np.asarray(y, dtype=float)
    lead = y.shape[:-1]
    return (y[..., :6].reshape(lead + (2, 3)), y[..., 6:12].reshape(lead + (2, 3)),
            y[..., 12:].reshape(lead + (4, 3)))


def eo_table(positions, angles) -> np.ndarray:
    """Our Table 8 (11) layout, (..., 6, 2): X, Y, Z, psi, omega, kappa by photo."""
    return np.swapaxes(np.concatenate([positions, angles], axis=-1), -1, -2)


@lru_cache(maxsize=None)
def chain(experiment: str, reading: str) -> dict:
    """The chain from raw inputs under the chosen resection reading, at its values and on the rounding design.

    ``reading`` is ``stated`` (Table 5's f, rounded like every printed input) or ``fitted``
    (:func:`fitted_focal_length`, held fixed). Returns ``eo`` (6, 2) and ``points`` (4, 3) at the
    printed inputs ``x0``; ``eo_deltas`` (m, 6, 2), ``points_deltas`` (m, 4, 3), ``positions`` / ``angles``
    (m, 2, 3) and ``inputs`` (m, k) for the ``m`` design points
    (:func:`rotref.reproduce.record.propagate`), ``unpack`` for ``inputs``, and ``focal_length``.
    The downstream stages of the end-to-end path reuse these design points.
    """
    from rotref.reproduce.record import rounding_design
    func, x0, hu, unpack, f, v = chain_function(experiment, reading)
    y0, deltas = propagate(func, x0, hu)
    _, e = rounding_design(x0, hu)  # the same design points, for the stages downstream
    inputs = x0 + e
    pos, ang, pts = split_chain(y0)
    dpos, dang, dpts = split_chain(deltas)
    return dict(eo=eo_table(pos, ang), points=pts, eo_deltas=eo_table(dpos, dang), points_deltas=dpts,
                positions=pos + dpos, angles=ang + dang, inputs=inputs, x0=x0, unpack=unpack,
                focal_length=f, variant=v)


def _unpack_resection(parts):
    obj, cimg, _, pp_s, d, f_s = parts
    return obj, cimg, f_s, pp_s, d


def _residuals_at(experiment: str, f: float) -> np.ndarray:
    """Our Table 8 (11) minus the print, flat (12,), with the chosen reading and focal length ``f``."""
    v = dict(chosen_resection_variant())
    t = _check_experiment(experiment)
    labels = CONTROL_SETS[v["control"]]
    obj = paper.table(t["obj"]).loc[list(labels)].to_numpy(dtype=float)
    _, pp, dist = _camera_constants(experiment, v)
    res = _solve_resection(experiment, v, obj, image_points(experiment, labels), f, pp, dist)
    _, ang_p = printed_orientation(experiment)
    vals = np.array([np.concatenate([r.position, wrap_to_reference(r.angles, ang_p[k])])
                     for k, r in enumerate(res)]).T
    return (vals - paper.table(t["eo"]).to_numpy(dtype=float)).ravel()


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
    1/2, 6/7, 4) and the printed outputs cause, propagated at the stated f
    (:func:`rotref.reproduce.record.propagate`, :func:`rotref.reproduce.record.covariance_of`). Solved
    by Gauss-Newton from the focal length the positions imply, with ``J = dr/df`` by central
    differences (step :data:`FOCAL_STEP`), until the step is below :data:`FOCAL_TOL` mm, far below
    the standard error ``(J^T C^-1 J)^(-1/2)``.

    Returns ``value``, ``se`` (mm), ``stated`` (Table 5), ``table``, ``numbers`` (12), ``dof`` (11),
    ``statistic`` (the minimum), ``p_value`` (chi-square, ``dof``), ``direction`` (``J`` at the
    solution, (12,): the change of the residual per mm of f, which the joint verdict of the same 12
    numbers projects off) and ``label`` (``f_1=<value>(<standard error>) mm from Table 8``,
    :func:`rotref.reproduce.record.format_estimate`).
    """
    from scipy.stats import chi2
    from rotref.reproduce.record import covariance_of, format_estimate

    t = _check_experiment(experiment)
    v = chosen_resection_variant()
    f_stated = _camera_constants(experiment, v)[0]
    x0, hu, unpack = _raw_inputs(experiment, v, f_stated, False)
    base = resect_experiment(experiment, v)
    init = [r.parameters for r in base]
    _, ang_p = printed_orientation(experiment)

    def eo_of(x):
        obj, cimg, _, pp_s, d, f_s = unpack(x)
        res = _solve_resection(experiment, v, obj, cimg, f_s, pp_s, d, initial=init)
        return np.array([np.concatenate([r.position, wrap_to_reference(r.angles, ang_p[k])])
                         for k, r in enumerate(res)]).T.ravel()

    _, deltas = propagate(eo_of, x0, hu)
    h_out = paper.half_unit(t["eo"]).to_numpy().ravel()
    c = covariance_of(deltas) + np.diag(h_out ** 2 / 3.0)
    ci = np.linalg.inv(c)
    ci = 0.5 * (ci + ci.T)

    def jacobian(f):
        return (_residuals_at(experiment, f + FOCAL_STEP) - _residuals_at(experiment, f - FOCAL_STEP)) / (2 * FOCAL_STEP)

    f = float(implied_focal_length(experiment, v).mean())
    for _ in range(50):
        r, jac = _residuals_at(experiment, f), jacobian(f)
        step = -float(jac @ ci @ r) / float(jac @ ci @ jac)
        f += step
        if abs(step) < FOCAL_TOL:
            break
    else:
        raise ValueError(f"{experiment}: the focal-length fit did not converge (last step {step:.2g} mm)")
    r, jac = _residuals_at(experiment, f), jacobian(f)
    stat = float(r @ ci @ r)
    se = float(1.0 / np.sqrt(jac @ ci @ jac))
    dof = 12 - 1
    symbol = t["f"].split(" ")[0]
    return dict(value=f, se=se, stated=float(f_stated), table=t["eo"], numbers=12, dof=dof,
                statistic=stat, p_value=float(chi2.sf(stat, dof)), direction=jac,
                label=f"{symbol}={format_estimate(f, se)} mm from Table {t['eo']}")


def reading_texts(experiment: str, reading: str) -> tuple[str, str]:
    """``(fitted, focal)`` of a row under a focal-length reading: the record's ``fitted`` column (the
    fitted parameter's label, empty under ``stated``) and a phrase for its note."""
    fit = fitted_focal_length(experiment)
    if reading == "fitted":
        return fit["label"], f"fitted f = {fit['value']:.4f} mm"
    return "", f"Table 5's f = {fit['stated']:g} mm"


def _cells(n: int) -> list[tuple[str, str, str]]:
    pr = paper.printed(n)
    return [(r, c, pr.loc[r, c]) for r in pr.index for c in pr.columns]


def _intersection_stage(experiment: str, reading: str):
    """Table 9 (12) from the printed Table 8 (11): values (4, 3) and rounding deltas (m, 4, 3).

    Rounded inputs: test image points (Table 6/7), the printed exterior orientation, the principal
    point, k1, k2 and, under the stated reading, f (Table 5).
    """
    t = _check_experiment(experiment)
    v = chosen_intersection_variant()
    f_stated, pp, dist = _camera_constants(experiment, v)
    f = f_stated if reading == "stated" else fitted_focal_length(experiment)["value"]
    tl = test_labels(experiment)
    pos, ang = printed_orientation(experiment)
    t4h = paper.half_unit(4).iloc[:, 0]
    x0 = np.concatenate([image_points(experiment, tl).ravel(), pos.ravel(), ang.ravel(), pp,
                         [dist["k1"], dist["k2"]], [f]])
    hu = np.concatenate([paper.half_unit(t["img"]).loc[tl].to_numpy().ravel(),
                         paper.half_unit(t["eo"]).to_numpy().T.ravel(), paper.half_unit(4).iloc[:2, 0].to_numpy(),
                         [t4h["k_1"], t4h["k_2"]],
                         [paper.half_unit(5).loc[t["f"]].iloc[0] if reading == "stated" else 0.0]])
    m = 4 * len(tl)

    def func(x):
        img = x[:m].reshape(-1, 2, 2)
        p, a = x[m:m + 6].reshape(2, 3), x[m + 6:m + 12].reshape(2, 3)
        d = dict(dist, k1=float(x[m + 14]), k2=float(x[m + 15]))
        return _intersect_points(experiment, v, p, a, x[-1], x[m + 12:m + 14], d, img).points

    y0, deltas = propagate(func, x0, hu)
    return y0, deltas, v


@lru_cache(maxsize=None)
def _all_rows() -> tuple:
    from rotref.reproduce.record import group_rows
    counts = readings_searched()
    v_res = chosen_resection_variant()
    v_int = chosen_intersection_variant()
    rows = []
    for e in EXPERIMENTS:
        t = _TABLES[e]
        for reading in READINGS:
            fitted, f_text = reading_texts(e, reading)
            ch = chain(e, reading)
            name_res = variant_name(dict(v_res, f="fitted") if reading == "fitted" else v_res)
            name_int = variant_name(dict(v_int, f="fitted") if reading == "fitted" else v_int)
            note = (f"resection of Tables {t['obj']} + {t['img']} (control {v_res['control']}), {f_text}; angles "
                    f"compared modulo 2 pi; best of {counts['resection']} readings searched")
            for path in ("stage", "end_to_end"):
                rows += group_rows(t["eo"], _cells(t["eo"]), ch["eo"], ch["eo_deltas"],
                                   "resection;" + name_res, path, note, reading=reading, fitted=fitted)
            vals, deltas, _ = _intersection_stage(e, reading)
            note = (f"intersection from printed Table {t['eo']} and Table {t['img']}, {f_text}; "
                    f"best of {counts['intersection']} readings searched")
            rows += group_rows(t["pts"], _cells(t["pts"]), vals, deltas, "intersection;" + name_int,
                               "stage", note, reading=reading, fitted=fitted)
            note = (f"our resection (Tables {t['obj']} + {t['img']}) then intersection, one camera model "
                    f"(the chosen resection reading), {f_text}")
            rows += group_rows(t["pts"], _cells(t["pts"]), ch["points"], ch["points_deltas"],
                               "end_to_end;" + name_res, "end_to_end", note, reading=reading,
                               fitted=fitted)
    return tuple(rows)


def rows() -> list:
    """Rows of the reproduction record for every printed number of Tables 8, 9, 11, 12 on both paths."""
    return list(_all_rows())


# ---------------------------------------------------------------------------------------------------
# helpers for the notebooks

def comparison(table: int, path: str = "stage", reading: str = "fitted", record=None):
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


def focal_scan(experiment: str, focal_lengths) -> np.ndarray:
    """Largest |our end-to-end test point - Table 9 (12)| (mm) for each trial focal length.

    Diagnostic only (finding P01): resection from points 1-4 with the chosen reading, then
    intersection, with ``f`` replaced by each trial value.
    """
    t = _check_experiment(experiment)
    v = chosen_resection_variant()
    obj = paper.table(t["obj"]).loc[list(CONTROL_SETS[v["control"]])].to_numpy(dtype=float)
    img = image_points(experiment, CONTROL_SETS[v["control"]])
    test = image_points(experiment, test_labels(experiment))
    printed_pts = paper.table(t["pts"]).to_numpy(dtype=float)
    _, pp, dist = _camera_constants(experiment, v)
    out = []
    for f in np.atleast_1d(focal_lengths):
        res = _solve_resection(experiment, v, obj, img, float(f), pp, dist)
        pts = _intersect_points(experiment, v, [r.position for r in res], [r.angles for r in res], float(f), pp,
                                dist, test).points
        out.append(np.abs(pts - printed_pts).max())
    return np.array(out)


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

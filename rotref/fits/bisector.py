"""The perpendicular bisectors, their meeting point and the radius of eqs. 5-7 (Section II-B-2 to II-B-4).

Functional model: the points lie on a circle; every perpendicular bisector of a chord between
adjacent points passes through its centre. Bisector ``g`` (eq. 3) lies in the fitted plane through
the chord midpoint (or, eqs. 4-5 as printed, through ``X_g``) with unit direction
``(X_{g+1} - X_g) x n``. The meeting point (eq. 4; eq. 8 weighted) minimises ``sum_g w_g d_g(o)^2``
(``'squared'``, mm^2) or ``sum_g w_g d_g(o)`` (``'sum'``, eqs. 4 and 8 as printed, mm), with residuals
``d_g(o) = |(I - u_g u_g^T)(o - p_g)|`` (:func:`line_distances`, ``dd_g`` of eq. 5). The radius is the
weighted mean of eq. 7 over the chords (:func:`weighted_radius`, weights of eq. 6:
:func:`distance_weights`), or the same mean to the bisectors' own points (:func:`foot_radius`).
Texts: :data:`BISECTOR_MODELS`, :data:`MEETING_MODELS`, :data:`RADIUS_MODELS`.

Faces: the public functions validate their arguments once and raise ``ValueError`` (strict);
:func:`bisector_meeting_point` is the batch face (reports parallel bisectors per member). The
kernels (leading underscore, no checks) are what the composite fits of :mod:`rotref.fits.equal_weight`
call. The in-plane closed form :func:`bisector_centre` (from the core's plane frame) and the general
3D one :func:`meeting_core` are the two solvers of the squared meeting point.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rotref._validate import as_finite, as_points
from rotref.fits.frame import POINTS_REFUSED, check_distinct, components, flatten, plane_frame, unit
from rotref.fits.models import (BISECTORS as BISECTOR_MODELS, MEETING_POINT as MEETING_MODELS,
                                WEIGHTED_RADIUS as RADIUS_MODELS)

__all__ = ["THROUGH", "OBJECTIVES", "BISECTOR_MODELS", "MEETING_MODELS", "RADIUS_MODELS", "bisectors",
           "line_distances", "meeting_point", "meeting_core", "bisector_centre", "bisector_centre_2d",
           "distance_weights", "weighted_radius", "foot_radius", "bisector_meeting_point", "POINTS_REFUSED"]

THROUGH = ("midpoint", "first_point")
OBJECTIVES = ("squared", "sum")

_SUM_MAX_ITER = 200
_SUM_RTOL = 1e-10
_SUM_SMOOTH = 1e-8  # smoothing of |d| in the re-weighting, relative to the lines' spread






def _centre(centre: ArrayLike) -> np.ndarray:
    o = as_finite(centre, "centre")
    if o.shape[-1:] != (3,):
        raise ValueError(f"centre must have shape (..., 3), got {o.shape}")
    return o


def _weights(weights: ArrayLike, m: int) -> np.ndarray:
    w = as_finite(weights, "weights")
    if w.shape[-1:] != (m,):
        raise ValueError(f"weights must have shape (..., {m}), got {w.shape}")
    if np.any(w < 0) or np.any(w.sum(axis=-1) <= 0):
        raise ValueError("weights must be non-negative with a positive sum")
    return w


def bisector_centre_2d(u: np.ndarray, v: np.ndarray,
                       weights: np.ndarray | None = None) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """Least-squares meeting point of the perpendicular bisectors of adjacent chords, in the plane.

    With in-plane coordinates ``(u, v)`` (n, B) the bisector of chord ``g`` (points ``g, g+1``) is
    the line ``h_g . x = (|x_{g+1}|^2 - |x_g|^2) / 2`` with ``h_g = x_{g+1} - x_g``; its distance from
    ``x`` is ``|h_g . x - c_g| / |h_g|``. Minimising ``sum_g w_g (h_g . x - c_g)^2 / |h_g|^2`` gives
    2x2 normal equations, solved by Cramer's rule. This is the in-plane part of the 3D problem of
    eq. 4 (squared) for bisectors lying in the plane through the chord midpoints (their distance to
    a 3D point splits into the in-plane distance and the offset along the normal).

    Returns
    -------
    centre : tuple of two (B,) arrays
    singular : numpy.ndarray of bool, shape (B,)
        All bisectors (nearly) parallel: no meeting point (smallest eigenvalue of the normal matrix at
        most 1e-10 of the sum of the weights, as :func:`meeting_core`).
    """
    hu, hv = u[1:] - u[:-1], v[1:] - v[:-1]
    l2 = hu * hu + hv * hv
    inv = 1.0 / np.where(l2 > 0, l2, 1.0)
    if weights is not None:
        inv = inv * weights
    cg = 0.5 * (hu * (u[1:] + u[:-1]) + hv * (v[1:] + v[:-1]))  # = (|x_{g+1}|^2 - |x_g|^2) / 2
    au, av = hu * inv, hv * inv
    a11 = np.einsum("gb,gb->b", au, hu)
    a12 = np.einsum("gb,gb->b", au, hv)
    a22 = np.einsum("gb,gb->b", av, hv)
    b1 = np.einsum("gb,gb->b", au, cg)
    b2 = np.einsum("gb,gb->b", av, cg)
    det = a11 * a22 - a12 * a12
    # smallest eigenvalue det / lam_max against the sum of the weights (the 3D normal matrix's largest
    # eigenvalue, along the normal): the rule of meeting_core, 1e-10
    tr = a11 + a22
    lam_max = 0.5 * tr + np.sqrt(np.maximum(0.25 * (a11 - a22) ** 2 + a12 * a12, 0.0))
    wsum = float(u.shape[0] - 1) if weights is None else weights.sum(axis=0)
    singular = ~(det > 1e-10 * wsum * lam_max)
    det = np.where(singular, 1.0, det)
    return ((a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det), singular


def bisector_centre(centroid: np.ndarray, frame: np.ndarray, coords: np.ndarray, weights: np.ndarray | None = None
                    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """Least-squares meeting point (3D, eq. 4 squared; eq. 8 with ``weights``) of the perpendicular
    bisectors of adjacent chords, lying in the orthogonal plane and passing through the chord
    midpoints, from the output of :func:`plane_frame`.

    The squared distance of a point to such a bisector splits into its in-plane part and its offset
    along the normal, so the in-plane centre is :func:`bisector_centre_2d` and the normal coordinate
    is the (weighted) mean normal coordinate of the chord midpoints.

    Returns
    -------
    centre : numpy.ndarray, shape (3, B)
    local : tuple of three (B,) arrays
        The centre's frame coordinates (relative to the centroid).
    singular : numpy.ndarray of bool, shape (B,)
    """
    (cu, cv), singular = bisector_centre_2d(coords[0], coords[1], weights)
    wm = 0.5 * (coords[2][1:] + coords[2][:-1])
    if weights is None:
        cw = wm.mean(axis=0)
    else:
        cw = np.einsum("gb,gb->b", weights, wm) / weights.sum(axis=0)
    centre = centroid + cu * frame[0] + cv * frame[1] + cw * frame[2]
    return centre, (cu, cv, cw), singular

def bisectors(points: ArrayLike, normal: ArrayLike, through: str = "midpoint") -> tuple[np.ndarray, np.ndarray]:
    """Perpendicular bisectors of the chords between adjacent points (Section II-B-2, eq. 3).

    Line ``g`` (``g = 1 .. n-1``) belongs to the chord from ``X_g`` to ``X_{g+1}``; it lies in the
    plane with unit ``normal`` and is perpendicular to the chord: direction ``(m_g, n_g, p_g) =
    (X_{g+1} - X_g) x normal``, normalised.

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
        Points in their order around the circle (mm).
    normal : array_like, shape (..., 3)
        Plane normal (need not be unit).
    through : {'midpoint', 'first_point'}
        The point the line passes through: the chord's midpoint (a true perpendicular bisector), or
        the fitting point ``X_g`` itself (eqs. 4-5 as printed use ``X_g`` as the line's point).

    Returns
    -------
    line_points : numpy.ndarray, shape (..., n-1, 3)
    directions : numpy.ndarray, shape (..., n-1, 3)
        Unit directions.
    """
    pts = as_points(points, min_points=2)
    check_distinct(pts)
    if through not in THROUGH:
        raise ValueError(f"through must be one of {THROUGH}, got {through!r}")
    return _bisectors(pts, unit(as_finite(normal, "normal"), "normal"), through)


def _bisectors(pts: np.ndarray, n: np.ndarray, through: str, check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bisectors` of validated points with a unit normal; raises for a chord along ``n`` when
    ``check`` (else that line's direction is NaN)."""
    a, b = pts[..., :-1, :], pts[..., 1:, :]
    chord = b - a
    d = np.cross(chord, n[..., None, :])
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    if check and np.any(norm <= 1e-12 * np.linalg.norm(chord, axis=-1, keepdims=True)):
        raise ValueError("normal: a chord is parallel to the plane normal (points not in the plane)")
    with np.errstate(invalid="ignore", divide="ignore"):
        d = d / norm
    p = 0.5 * (a + b) if through == "midpoint" else a.copy()
    return p, d


def line_distances(centre: ArrayLike, line_points: ArrayLike, directions: ArrayLike) -> np.ndarray:
    """Distances (mm) from ``centre`` to each line (``dd_g`` of eq. 5; the terms of eqs. 4 and 8).

    Computed as ``|(o - P_g) x u_g| / |u_g|``, without the cancellation of
    ``sqrt(|o - P|^2 - ((o - P).u)^2)``.

    Parameters
    ----------
    centre : array_like, shape (..., 3)
    line_points : array_like, shape (..., m, 3)
    directions : array_like, shape (..., m, 3)

    Returns
    -------
    numpy.ndarray, shape (..., m)
    """
    o = _centre(centre)
    p = as_points(line_points, min_points=1, name="line_points")
    u = as_points(directions, min_points=1, name="directions")
    return _line_distances(o, p, unit(u, "directions"))


def _line_distances(o: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """:func:`line_distances` for a centre (..., 3), line points and *unit* directions (no checks)."""
    r = o[..., None, :] - p
    return np.linalg.norm(np.cross(r, u), axis=-1)


def _complement_projector(u):
    """``I - u u^T`` for unit ``u`` (..., 3), assembled as ``e1 e1^T + e2 e2^T`` from two unit vectors
    orthogonal to ``u``: no entry is a difference of nearly equal numbers, so nearly parallel lines
    keep the small eigenvalue of the summed normal matrix accurate."""
    k = np.argmin(np.abs(u), axis=-1)
    axis = np.zeros_like(u)
    np.put_along_axis(axis, k[..., None], 1.0, axis=-1)
    e1 = np.cross(u, axis)
    e1 = e1 / np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = np.cross(u, e1)
    return e1[..., :, None] * e1[..., None, :] + e2[..., :, None] * e2[..., None, :]


def meeting_core(p: np.ndarray, u: np.ndarray, w: np.ndarray, screen: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form minimiser of ``sum_g w_g |(I - u_g u_g^T)(x - p_g)|^2`` over a batch of line sets.

    ``p`` (..., m, 3) line points, ``u`` (..., m, 3) unit directions, ``w`` (..., m) weights. Solved
    relative to the weighted mean line point (no cancellation at large coordinates), with the normal
    matrix assembled from :func:`_complement_projector`. With ``screen`` the members whose directions
    are (nearly) all parallel (smallest eigenvalue of the normal matrix at most 1e-10 of the largest)
    are reported and left out of the solve, so one of them never fails the batch; they get NaN.

    Returns
    -------
    x : numpy.ndarray, shape (..., 3)
    singular : numpy.ndarray of bool, shape (...)
    """
    ref = np.einsum("...g,...gi->...i", w, p) / w.sum(axis=-1)[..., None]
    q = p - ref[..., None, :]
    proj = _complement_projector(u)
    a = np.einsum("...g,...gij->...ij", w, proj)
    rhs = np.einsum("...g,...gij,...gj->...i", w, proj, q)
    if not screen:
        return ref + np.linalg.solve(a, rhs[..., None])[..., 0], np.zeros(a.shape[:-2], dtype=bool)
    ev = np.linalg.eigvalsh(a)
    singular = ~(ev[..., 0] > 1e-10 * ev[..., -1])
    x = np.full(ref.shape, np.nan)
    ok = ~singular
    x[ok] = ref[ok] + np.linalg.solve(a[ok], rhs[ok][..., None])[..., 0]
    return x, singular


def _squared_meeting(p, u, w, check: bool = True):
    """:func:`meeting_core`, raising ValueError (``check``) when the lines do not fix a point."""
    x, singular = meeting_core(p, u, w, screen=check)
    if np.any(singular):
        # directions all parallel -> the lines do not fix a point
        raise ValueError("lines: directions (nearly) parallel, no unique meeting point")
    return x


def meeting_point(line_points: ArrayLike, directions: ArrayLike, weights: ArrayLike | None = None,
                  objective: str = "squared") -> np.ndarray:
    """The point nearest to a set of lines (Section II-B-3, eq. 4; weighted: eq. 8).

    Parameters
    ----------
    line_points : array_like, shape (..., m, 3)
        A point of each line (mm), ``m >= 2``.
    directions : array_like, shape (..., m, 3)
        Directions (need not be unit), not all parallel.
    weights : array_like, shape (..., m), optional
        Non-negative weights ``QL_g`` (eq. 8); ``None`` gives equal weights (eq. 4).
    objective : {'squared', 'sum'}
        ``'squared'``: minimise ``sum_g w_g d_g^2``; the closed form solves the normal equations
        ``sum_g w_g (I - u_g u_g^T) (x - P_g) = 0``. For lines lying in one plane this 3x3 system is
        regular (its eigenvector along the plane normal has eigenvalue ``sum w``), so no constraint is
        needed; it is solved relative to the weighted mean line point to avoid cancellation at large
        coordinates. ``'sum'``: minimise ``sum_g w_g d_g`` (eqs. 4 and 8 as printed, a sum of
        distances): iteratively re-weighted least squares (Weiszfeld, ``|d|`` smoothed to
        ``sqrt(d^2 + (1e-8 s)^2)``, ``s`` the spread of the line points) from the squared solution,
        at most 200 iterations or until the step is below 1e-10 s; then the exact minimiser along
        each line (bisection on the derivative, which is monotone because the objective is convex)
        is tried too, and the lowest objective kept. The minimum of a sum of distances usually sits
        on one of the lines, a kink that re-weighting approaches only slowly. For lines that are not
        coplanar (bisectors through the midpoints of noisy points) it can also sit just off a line,
        where re-weighting converges slowly too: the objective then ends within about 1e-6 (relative)
        of its minimum.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        The meeting point (mm).
    """
    p = as_points(line_points, min_points=2, name="line_points")
    u = as_points(directions, min_points=2, name="directions")
    if p.shape[-2:] != u.shape[-2:]:
        raise ValueError(f"line_points {p.shape} and directions {u.shape} must match")
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    u = unit(u, "directions")
    batch = np.broadcast_shapes(p.shape[:-2], u.shape[:-2])
    m = p.shape[-2]
    if weights is None:
        w = np.ones(batch + (m,))
    else:
        w = _weights(weights, m)
        batch = np.broadcast_shapes(batch, w.shape[:-1])
    return _meeting(np.broadcast_to(p, batch + (m, 3)), np.broadcast_to(u, batch + (m, 3)),
                    np.broadcast_to(w, batch + (m,)), objective)


def _meeting(p: np.ndarray, u: np.ndarray, w: np.ndarray, objective: str) -> np.ndarray:
    """:func:`meeting_point` of validated lines (unit directions) and weights of one batch shape."""
    m = p.shape[-2]
    x = _squared_meeting(p, u, w)
    if objective == "squared":
        return x

    scale = np.linalg.norm(p - p.mean(axis=-2, keepdims=True), axis=-1).max(axis=-1)
    scale = np.maximum(scale, 1.0)
    smooth = _SUM_SMOOTH * scale
    for _ in range(_SUM_MAX_ITER):
        d = _line_distances(x, p, u)
        w_eff = w / np.sqrt(d**2 + smooth[..., None] ** 2)
        x_new = _squared_meeting(p, u, w_eff, check=False)
        step = np.linalg.norm(x_new - x, axis=-1)
        x = x_new
        if np.all(step <= _SUM_RTOL * scale):
            break

    def objective_of(c):
        return np.einsum("...g,...g->...", w, _line_distances(c, p, u))

    best, best_val = x, objective_of(x)
    # the minimum of a sum of distances often sits on one of the lines (a kink IRLS approaches
    # slowly): minimise exactly along each line and keep the lowest value
    for g in range(m):
        c = _min_along_line(p, u, w, g, x, scale)
        val = objective_of(c)
        better = val < best_val
        best = np.where(better[..., None], c, best)
        best_val = np.where(better, val, best_val)
    return best


def _min_along_line(p, u, w, g, x0, scale, iterations: int = 200):
    """Minimiser over points ``p_g + t u_g`` of ``sum_h w_h d_h`` (convex in t): bisection on the
    derivative over a bracket that contains the foot of ``x0`` and every line's closest approach."""
    pg, ug = p[..., g, :], u[..., g, :]
    others = [h for h in range(p.shape[-2]) if h != g]
    ph, uh, wh = p[..., others, :], u[..., others, :], w[..., others]
    t0 = np.einsum("...i,...i->...", x0 - pg, ug)
    reach = np.abs(t0) + 4.0 * scale + np.linalg.norm(ph - pg[..., None, :], axis=-1).max(axis=-1)
    lo, hi = -reach, reach
    # component of u_g perpendicular to each other line
    ug_perp = ug[..., None, :] - np.einsum("...hi,...i->...h", uh, ug)[..., None] * uh

    def slope(t):
        r = (pg + t[..., None] * ug)[..., None, :] - ph
        r_perp = r - np.einsum("...hi,...hi->...h", r, uh)[..., None] * uh
        dist = np.linalg.norm(r_perp, axis=-1)
        num = np.einsum("...hi,...hi->...h", r_perp, ug_perp)
        return np.einsum("...h,...h->...", wh, num / np.maximum(dist, 1e-300))

    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        up = slope(mid) > 0
        hi = np.where(up, mid, hi)
        lo = np.where(up, lo, mid)
        if np.all(hi - lo <= 1e-15 * reach):
            break
    t = 0.5 * (lo + hi)
    return pg + t[..., None] * ug


def _pair_radii(points: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = np.linalg.norm(points - centre[..., None, :], axis=-1)
    return r, 0.5 * (r[..., :-1] + r[..., 1:])


def distance_weights(distances: ArrayLike, rule: str = "distance") -> np.ndarray:
    """Normalised radius weights of the bisectors from their distances to the centre (eq. 6).

    Parameters
    ----------
    distances : array_like, shape (..., m)
        ``dd_g`` (mm), from :func:`line_distances`.
    rule : {'distance', 'inverse_distance', 'equal'}
        ``'distance'``: ``QO_g = dd_g / sum dd`` (eq. 6 as printed: a line far from the centre gets
        *more* weight, although the text of Section II-B-4 calls that line less reliable);
        ``'inverse_distance'``: ``dd_g^-1 / sum dd^-1`` (what the text argues for, and the form of
        eq. 15; a line at distance 0 takes all the weight, the limit of the formula);
        ``'equal'``: ``1 / m``.

    Returns
    -------
    numpy.ndarray, shape (..., m)
        Weights summing to 1.
    """
    d = as_finite(distances, "distances")
    if d.ndim < 1 or np.any(d < 0):
        raise ValueError("distances must be a non-negative array of shape (..., m)")
    return _distance_weights(d, rule)


def _distance_weights(d: np.ndarray, rule: str) -> np.ndarray:
    """:func:`distance_weights` of non-negative distances (..., m) (no checks of the values)."""
    if rule == "distance":
        s = d.sum(axis=-1, keepdims=True)
        if np.any(s == 0):
            raise ValueError("distances: all zero (lines meet exactly), eq. 6 is 0/0")
        return d / s
    if rule == "inverse_distance":
        zero = d == 0
        has_zero = zero.any(axis=-1, keepdims=True)
        # a line through the centre takes all the weight (the limit of d^-1 / sum d^-1)
        inv = np.where(has_zero, zero.astype(float), 1.0 / np.where(zero, 1.0, d))
        return inv / inv.sum(axis=-1, keepdims=True)
    if rule == "equal":
        return np.full(d.shape, 1.0 / d.shape[-1])
    raise ValueError(f"rule must be one of ('distance', 'inverse_distance', 'equal'), got {rule!r}")


def weighted_radius(points: ArrayLike, centre: ArrayLike, weights: ArrayLike | None = None) -> np.ndarray:
    """Weighted radius ``R_DQ`` of eq. 7 (mm).

    ``R = sum_g w_g (|o - X_g| + |o - X_{g+1}|) / 2`` over the ``n - 1`` adjacent pairs, with the
    weights normalised to sum 1: a weighted mean of the pair-mean radii, so it always lies between the
    smallest and largest point distance ``|o - X_k|``.

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
    centre : array_like, shape (..., 3)
    weights : array_like, shape (..., n-1), optional
        Non-negative, positive sum; ``None`` gives equal weights.

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    pts = as_points(points, min_points=2)
    o = _centre(centre)
    w = None if weights is None else _weights(weights, pts.shape[-2] - 1)
    return _weighted_radius(pts, o, w)


def _weighted_radius(pts: np.ndarray, o: np.ndarray, w: np.ndarray | None) -> np.ndarray:
    """:func:`weighted_radius` of validated inputs (no checks)."""
    _, pair = _pair_radii(pts, o)
    if w is None:
        w = np.ones(pair.shape)
    return np.einsum("...g,...g->...", w, pair) / w.sum(axis=-1)


def foot_radius(centre: ArrayLike, line_points: ArrayLike, weights: ArrayLike | None = None) -> np.ndarray:
    """Weighted mean distance (mm) from ``centre`` to the bisectors' own points.

    ``R = sum_g w_g |o - P_g| / sum_g w_g``. With bisectors through the chord midpoints this is the
    mean distance from the centre to the feet of the bisectors (the chord midpoints, ``h_g`` of
    Fig. 7), i.e. eq. 7 evaluated with ``X_g = X_{g+1} = P_g``. On an exact circle it equals
    ``sqrt(R^2 - (c_g / 2)^2)`` for chord length ``c_g``, not the radius ``R``: it is *shorter* than
    the radius. This is the reading that reproduces the printed equal-weight radii (Tables 14 and 21).

    Parameters
    ----------
    centre : array_like, shape (..., 3)
    line_points : array_like, shape (..., m, 3)
    weights : array_like, shape (..., m), optional

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    o = _centre(centre)
    p = as_points(line_points, min_points=1, name="line_points")
    w = None if weights is None else _weights(weights, p.shape[-2])
    return _foot_radius(o, p, w)


def _foot_radius(o: np.ndarray, p: np.ndarray, w: np.ndarray | None) -> np.ndarray:
    """:func:`foot_radius` of validated inputs (no checks)."""
    r = np.linalg.norm(p - o[..., None, :], axis=-1)
    if w is None:
        w = np.ones(r.shape)
    return np.einsum("...g,...g->...", w, r) / w.sum(axis=-1)

def bisector_meeting_point(points: ArrayLike, normal: ArrayLike | None = None,
                           weights: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares meeting point of the adjacent-chord perpendicular bisectors (eqs. 3-4, squared).

    Bisector ``g`` passes through the chord midpoint ``m_g = (X_g + X_{g+1}) / 2`` with unit direction
    ``u_g = normal x (X_{g+1} - X_g) / |...|`` (in the plane, perpendicular to the chord). The point
    minimises ``sum_g w_g |(I - u_g u_g^T)(o - m_g)|^2``. With the default normal (the orthogonal
    plane's) this is the core's :func:`bisector_centre` (in-plane 2x2 normal
    equations plus the mean normal offset); with a given ``normal`` the general 3D form
    :func:`meeting_core`.

    Parameters
    ----------
    points : array_like, shape (batch, n, 3)
        Points in order around the circle (mm).
    normal : array_like, shape (batch, 3), optional
        Plane normal; default the orthogonal plane's (:func:`fit_plane`).
    weights : array_like, shape (batch, n - 1), optional
        Line weights (``QL_g`` of eq. 8); default equal.

    Returns
    -------
    centre : numpy.ndarray, shape (batch, 3)
    singular : numpy.ndarray of bool, shape (batch,)
        Members whose bisectors are all parallel (no meeting point); their centre is NaN.
    """
    pts, lead = flatten(points)
    b, n, _ = pts.shape
    w = None if weights is None else np.ascontiguousarray(
        np.broadcast_to(np.asarray(weights, dtype=float).reshape(-1, n - 1), (b, n - 1)))
    if normal is None:
        centroid, frame, coords, _ = plane_frame(components(pts))
        o, _, singular = bisector_centre(centroid, frame, coords, None if w is None else w.T)
        o = np.where(singular, np.nan, o).T
    else:
        nn = np.broadcast_to(np.asarray(normal, dtype=float).reshape(-1, 3), (b, 3))
        chord = pts[:, 1:] - pts[:, :-1]
        u = np.cross(nn[:, None, :], chord)
        u = u / np.where((norm := np.linalg.norm(u, axis=-1, keepdims=True)) > 0, norm, 1.0)
        o, singular = meeting_core(0.5 * (pts[:, 1:] + pts[:, :-1]), u, np.ones((b, n - 1)) if w is None else w)
    return o.reshape(lead + (3,)), singular.reshape(lead)


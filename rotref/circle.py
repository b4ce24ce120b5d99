"""Circle estimation from a few 3D points: the classical fit and the equal-weight bisector method.

Section II-B of the paper. All coordinates are object-space millimetres; all functions broadcast over
leading batch axes, so ``points`` has shape ``(..., n, 3)`` with the ``n`` points in their order
around the circle (A, B, C, D in Tables 9 and 12).

Stages
------
plane (eq. 1)
    :func:`fit_plane`: the orthogonal total-least-squares plane (``'svd'``) or eq. 1's algebraic fit
    ``a X + b Y + c Z + 1 = 0`` (``'eq1'``).
classical space circle (eqs. 1-2)
    :func:`classical_fit`: named readings of "sphere fitted to the points, intersected with the
    plane", plus the readings the search of :mod:`rotref.reproduce.circle` considers.
perpendicular bisectors (eq. 3)
    :func:`bisectors`: one line per pair of adjacent points (``n`` points give ``n - 1`` lines), in
    the fitted plane, perpendicular to the chord.
meeting point (eqs. 4 and 8)
    :func:`meeting_point`: the point minimising the (weighted) sum of squared distances to the lines
    (closed form) or the sum of plain distances (eqs. 4 and 8 taken literally; iteratively
    re-weighted least squares polished by an exact search along each line).
radius (eqs. 5-7)
    :func:`line_distances` (``dd_g`` of eq. 5), :func:`distance_weights` (``QO_g`` of eq. 6) and
    :func:`weighted_radius` (``R_DQ`` of eq. 7, distances to the points); :func:`foot_radius` (the
    same mean with distances to the bisectors' own points: the chord midpoints, which is what the
    paper's printed radii turn out to be).
whole method
    :func:`equal_weight_fit` with a named :class:`EqualWeightVariant`.

Batch core
----------
The geometry shared with :mod:`rotref.estimators` (one code, covered by the oracle's vectors through
the functions above): :func:`components` (the ``(3, n, B)`` layout), :func:`plane_frame` (orthogonal
plane, in-plane basis and coordinates, by a Jacobi eigen-decomposition of the scatter refined on the
projected points where the spreads are far apart: as accurate as an SVD of the centred points on
short arcs and near-collinear sets, with no LAPACK call per member), :func:`core_degeneracy` (the
repeated / collinear verdicts, O(n)), :func:`bisector_centre` (meeting point of the chord bisectors
in the plane) and :func:`meeting_core` (the general 3D closed form). The core does not validate; the
public functions here validate once and then call it (:func:`fit_plane`, :func:`degeneracy`,
:func:`meeting_point`, :func:`equal_weight_fit`).

Accuracy: every estimator recovers a noise-free circle to better than 1e-9 relative at coordinates of
1e4 mm (tests/test_circle.py), except readings that are wrong on an exact circle by construction
(bisectors through the first point of the chord; radius measured to the chord midpoints).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from rotref._validate import as_finite, as_points

__all__ = [
    "fit_plane", "plane_basis", "to_plane", "from_plane", "bisectors", "line_distances",
    "meeting_point", "distance_weights", "weighted_radius", "circumcircle", "sphere_fit",
    "kasa_circle", "geometric_circle", "classical_fit", "equal_weight_fit", "EqualWeightVariant",
    "EqualWeightFit", "ClassicalFit", "EQUAL_WEIGHT_VARIANTS", "CLASSICAL_VARIANTS",
    "PLANE_METHODS", "THROUGH", "OBJECTIVES", "RADIUS_WEIGHTS", "RADIUS_FROM", "foot_radius",
    "with_options", "degeneracy", "check_distinct", "check_not_collinear", "components", "plane_frame",
    "core_degeneracy", "bisector_centre", "bisector_centre_2d", "meeting_core", "RTOL",
    "circumcentre_rounding_bound", "CIRCUMCENTRE_RTOL",
]

PLANE_METHODS = ("svd", "eq1")
THROUGH = ("midpoint", "first_point")
OBJECTIVES = ("squared", "sum")
RADIUS_WEIGHTS = ("distance", "inverse_distance", "equal", "point_mean")
RADIUS_FROM = ("points", "line_points")

_SUM_MAX_ITER = 200
_SUM_RTOL = 1e-10
_SUM_SMOOTH = 1e-8  # smoothing of |d| in the re-weighting, relative to the lines' spread


def _unit(v: np.ndarray, name: str = "vector") -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError(f"{name}: zero-length vector")
    return v / norm


def _orient(normal: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Flip ``normal`` so that the points run counter-clockwise about it (sign fixed by the data)."""
    c = points.mean(axis=-2, keepdims=True)
    r = points - c
    area = np.cross(r[..., :-1, :], r[..., 1:, :]).sum(axis=-2)
    s = np.sign(np.einsum("...i,...i->...", area, normal))
    s = np.where(s == 0, 1.0, s)
    return normal * s[..., None]


# ----------------------------------------------------------------------------------------------
# the batch geometry core (shared with rotref.estimators)
#
# Everything below works on a flat batch in *component layout*: a point set (B, n, 3) becomes three
# contiguous (n, B) arrays, so that a sum over the points is a row addition over the whole batch and
# every step is O(n) elementwise work per circle, with no LAPACK call per member and no Python loop
# over the batch or over point pairs. Nothing here validates: the public functions do that once.

RTOL = 1e-9
"""Relative tolerance of the degeneracy verdicts (:func:`core_degeneracy`)."""

CIRCUMCENTRE_RTOL = 1e-4
"""Largest first-order centre error, relative to the radius, that rounding the inputs may cause in the
circle through three points before the batch flags it (:func:`circumcentre_rounding_bound`); the
accuracy promised for unflagged noise-free fits (issue 12)."""

_PAIRWISE_MAX_N = 16  # up to this many points the repeated-point test compares every pair directly
_REFINE_BELOW = 1e-4  # plane_frame refines members whose second squared spread is below this of the first


def components(pts: np.ndarray) -> np.ndarray:
    """``(B, n, 3)`` points -> contiguous ``(3, n, B)`` components (the core's layout).

    Copied in blocks of members (a plain transposing copy strides through memory and costs more
    than the whole fit at large ``n``)."""
    b, n = pts.shape[0], pts.shape[1]
    out = np.empty((pts.shape[2], n, b))
    step = max(64, 32768 // max(n, 1))
    for lo in range(0, b, step):
        out[:, :, lo:lo + step] = pts[lo:lo + step].transpose(2, 1, 0)
    return out


def _rotate(a, v, p: int, q: int):
    """One Jacobi rotation annihilating ``a[p][q]`` of batched symmetric 3x3 matrices ``a`` (nested
    lists of (B,) arrays, updated in place, symmetric storage kept) and accumulating it into ``v``.

    ``t = tan(phi) = 2 a_pq sgn(d) / (|d| + sqrt(d^2 + 4 a_pq^2))`` with ``d = a_qq - a_pp`` (the
    smaller root, no division by a tiny ``a_pq``); ``t = 0`` where ``a_pq = 0``."""
    apq = a[p][q]
    diff = a[q][q] - a[p][p]
    two = apq + apq
    den = np.abs(diff) + np.hypot(diff, two)
    t = np.where(diff < 0, -two, two) / np.where(den > 0, den, 1.0)
    c = 1.0 / np.sqrt(t * t + 1.0)
    s = t * c
    r = 3 - p - q
    arp, arq = a[r][p], a[r][q]
    a[r][p] = a[p][r] = c * arp - s * arq
    a[r][q] = a[q][r] = s * arp + c * arq
    tapq = t * apq
    a[p][p] = a[p][p] - tapq
    a[q][q] = a[q][q] + tapq
    a[p][q] = a[q][p] = np.zeros_like(apq)
    for k in range(3):
        vkp, vkq = v[k][p], v[k][q]
        v[k][p] = c * vkp - s * vkq
        v[k][q] = s * vkp + c * vkq


def _jacobi(a, sweeps: int):
    """Eigen-decomposition of batched symmetric 3x3 matrices by cyclic Jacobi sweeps.

    ``a``: nested 3x3 list of (B,) arrays. Returns the eigenvalues (list of 3, descending) and the
    eigenvectors as the columns of a nested 3x3 list ``v`` (``v[i][k]``: component ``i`` of vector
    ``k``). Jacobi is used because its rotations are computed from the entries themselves: on a
    nearly diagonal matrix (the refinement step of :func:`plane_frame`) it keeps the small
    eigenvalues and their vectors to full relative accuracy, where a closed form loses them.
    """
    a = [list(row) for row in a]
    one, nil = np.ones_like(a[0][0]), np.zeros_like(a[0][0])
    v = [[one if i == k else nil for k in range(3)] for i in range(3)]
    for _ in range(sweeps):
        for p, q in ((0, 1), (0, 2), (1, 2)):
            _rotate(a, v, p, q)
    lam = [a[0][0], a[1][1], a[2][2]]
    for i, j in ((0, 1), (1, 2), (0, 1)):  # sort descending, columns follow
        swap = lam[j] > lam[i]
        lam[i], lam[j] = np.where(swap, lam[j], lam[i]), np.where(swap, lam[i], lam[j])
        for k in range(3):
            v[k][i], v[k][j] = np.where(swap, v[k][j], v[k][i]), np.where(swap, v[k][i], v[k][j])
    return lam, v


def _scatter(q):
    """Nested 3x3 list of the second moments ``sum_k q_i q_j`` of components ``q`` (3, n, B)."""
    s = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            s[i][j] = s[j][i] = np.einsum("kb,kb->b", q[i], q[j])
    return s


def plane_frame(comp: np.ndarray):
    """Orthogonal (total least squares) plane of each member, with its frame and spreads.

    Model: the plane through the centroid minimising the sum of squared perpendicular distances
    (eq. 1 in TLS form); its normal is the right singular vector of the centred points with the
    smallest singular value. Computed without a per-member SVD: a Jacobi eigen-decomposition of the
    3x3 scatter gives a first frame; the centred points are projected onto it and the scatter of the
    *projected* coordinates (nearly diagonal, and free of the cancellation that forming the scatter
    of the raw coordinates causes when two eigenvalues are far below the largest: short arcs,
    near-collinear sets) is diagonalised again by Jacobi, which fixes the small eigenvalues and their
    vectors to the accuracy of an SVD of the centred points.

    Parameters
    ----------
    comp : numpy.ndarray, shape (3, n, B)
        Components (mm), see :func:`components`.

    Returns
    -------
    centroid : numpy.ndarray, shape (3, B)
    frame : numpy.ndarray, shape (3, 3, B)
        ``frame[k]`` is unit vector ``k`` (components along axis 1): ``e1`` (largest spread), ``e2``,
        and the normal ``e3`` (smallest spread); right-handed, sign of ``e3`` arbitrary.
    coords : numpy.ndarray, shape (3, n, B)
        The centred points in that frame (mm): in-plane ``coords[0], coords[1]``, out-of-plane
        ``coords[2]``.
    spread2 : numpy.ndarray, shape (3, B)
        Sums of squared coordinates along each frame vector (the squared singular values, mm^2),
        descending.
    """
    centroid = comp.mean(axis=1)
    d = comp - centroid[:, None, :]
    _, v = _jacobi(_scatter(d), sweeps=4)
    frame = np.array(v).transpose(1, 0, 2)             # frame[k] = vector k (components, B)
    coords = np.einsum("inb,kib->knb", d, frame)
    spread2 = np.einsum("knb,knb->kb", coords, coords)
    # Refinement where the second spread is far below the first (short arcs, near-collinear sets):
    # there the scatter's rounding (1e-16 of the largest eigenvalue) is not small against the
    # others, so the frame is rotated by a second Jacobi on the scatter of the projected points.
    # Elsewhere the first frame is already exact to rounding for the fits (an error angle a between
    # e2 and the normal changes the in-plane coordinates by a factor cos a = 1 - O(1e-20)).
    ill = np.flatnonzero(~(spread2[1] > _REFINE_BELOW * spread2[0]))
    if ill.size:
        q = coords[:, :, ill]
        _, w = _jacobi(_scatter(q), sweeps=2)
        w = np.array(w)
        frame[:, :, ill] = np.einsum("kib,kjb->jib", frame[:, :, ill], w)
        coords[:, :, ill] = np.einsum("knb,kjb->jnb", q, w)
        spread2[:, ill] = np.einsum("knb,knb->kb", coords[:, :, ill], coords[:, :, ill])
        order = np.argsort(-spread2[:, ill], axis=0)   # keep the frame sorted by spread
        frame[:, :, ill] = np.take_along_axis(frame[:, :, ill], order[:, None, :], axis=0)
        coords[:, :, ill] = np.take_along_axis(coords[:, :, ill], order[:, None, :], axis=0)
        spread2[:, ill] = np.take_along_axis(spread2[:, ill], order, axis=0)
    # right-handed: e3 = e1 x e2 (flip e3 and its coordinate where needed)
    e1, e2, e3 = frame
    cross = np.stack([e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                      e1[0] * e2[1] - e1[1] * e2[0]])
    flip = np.where(np.einsum("ib,ib->b", cross, e3) < 0, -1.0, 1.0)
    frame[2] *= flip
    coords[2] *= flip
    return centroid, frame, coords, spread2


def core_degeneracy(comp: np.ndarray, spread2: np.ndarray | None = None, rtol: float = RTOL,
                    coords: np.ndarray | None = None) -> np.ndarray:
    """Why each member cannot define a circle (``''`` when it can), in O(n) (O(n log n) beyond 16 points).

    ``'repeated points'``: two points closer than ``rtol`` times the spread (the largest distance
    from the centroid); ``'collinear points'``: second singular value of the centred points at most
    ``rtol`` times the first. The singular values and centred coordinates come from
    :func:`plane_frame` (pass its ``coords`` and ``spread2`` to reuse them). Repeated points: up to
    16 points every pair is compared (vectorised over the pairs); beyond, the points are sorted along
    ``e1`` and ``e2`` of the frame: when all gaps between neighbours along either axis exceed the
    tolerance, no two points can be that close (a pair's distance is at least its gap along any
    axis), and only the members without that certificate are compared pair by pair.

    Parameters
    ----------
    comp : numpy.ndarray, shape (3, n, B)
    spread2 : numpy.ndarray, shape (3, B), optional
    rtol : float
    coords : numpy.ndarray, shape (3, n, B), optional

    Returns
    -------
    numpy.ndarray of str, shape (B,)
    """
    n, b = comp.shape[1], comp.shape[2]
    if coords is None or spread2 is None:
        _, _, coords, spread2 = plane_frame(comp)
    tiny = np.finfo(float).tiny
    scale = np.sqrt(np.einsum("inb,inb->nb", coords, coords).max(axis=0))
    tol = rtol * np.maximum(scale, tiny)
    collinear = np.sqrt(np.maximum(spread2[1], 0.0)) <= rtol * np.maximum(np.sqrt(spread2[0]), tiny)
    if n <= _PAIRWISE_MAX_N:
        repeated = _pairwise_min(coords) <= tol
    else:
        repeated = np.zeros(b, dtype=bool)
        suspect = np.flatnonzero(~(np.diff(np.sort(coords[0], axis=0), axis=0).min(axis=0) > tol))
        if suspect.size:
            gap2 = np.diff(np.sort(coords[1][:, suspect], axis=0), axis=0).min(axis=0)
            suspect = suspect[~(gap2 > tol[suspect])]
        if suspect.size:
            repeated[suspect] = _pairwise_min(coords[:, :, suspect]) <= tol[suspect]
    out = np.full(b, "", dtype=object)
    out[collinear] = "collinear points"
    out[repeated] = "repeated points"
    return out


def _pairwise_min(comp: np.ndarray) -> np.ndarray:
    """Smallest distance between two points of each member (components (3, n, B)): for each offset
    ``k`` the differences of all points ``k`` apart at once (n - 1 vectorised steps, every pair once)."""
    n = comp.shape[1]
    best = np.full(comp.shape[2], np.inf)
    for k in range(1, n):
        diff = comp[:, k:, :] - comp[:, :-k, :]
        np.minimum(best, (diff * diff).sum(axis=0).min(axis=0), out=best)
    return np.sqrt(best)


def circumcentre_rounding_bound(u, v, scale):
    """First-order bound on the circumcentre's error, relative to the radius, from rounding the inputs.

    Three points ``a, b, c`` in plane coordinates, ``u = b - a`` and ``v = c - a`` (tuples of two
    (B,) arrays, mm), whose coordinates each carry an error of at most ``delta = eps * scale``
    (``scale`` (B,) mm: the largest absolute input coordinate, so that points far from the origin
    count with the resolution they were stored at). The centre ``o`` solves
    ``M o = r`` with the rows of ``M`` the chords ``u, v`` and ``r_k = (|x_k|^2 - |a|^2) / 2``; moving
    each point by ``delta`` changes every residual by at most ``2 R delta``, and
    ``1 / sigma_min(M) <= P / |u x v|`` (``P`` the perimeter), so the centre moves by at most
    ``2 sqrt(2) delta P R / |u x v|``. Returned divided by ``R``: on a short arc of angle ``theta``
    between the outer points this is about ``45 delta / (R theta^2)``. It bounds what the data allow
    however the circle is computed: the exact circle through the rounded points is off by a fraction
    of it (up to about a half on noise-free arcs, tests/test_core.py), and rotref's float code adds
    little to that.

    Returns
    -------
    numpy.ndarray, shape (B,)
        ``inf`` where the three points are exactly collinear in the plane.
    """
    (ux, uy), (vx, vy) = u, v
    cross = np.abs(ux * vy - uy * vx)
    perimeter = np.hypot(ux, uy) + np.hypot(vx, vy) + np.hypot(vx - ux, vy - uy)
    delta = np.finfo(float).eps * np.asarray(scale, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(cross > 0, 2.0 * np.sqrt(2.0) * delta * perimeter / np.where(cross > 0, cross, 1.0),
                        np.inf)


def bisector_centre_2d(u: np.ndarray, v: np.ndarray, weights=None):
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


def bisector_centre(centroid, frame, coords, weights=None):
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


def _frame_of(pts: np.ndarray):
    """:func:`plane_frame` of points (..., n, 3): centroid (..., 3), frame (..., 3, 3) (rows e1, e2,
    normal), coordinates (..., n, 3) and squared spreads (..., 3)."""
    lead, n = pts.shape[:-2], pts.shape[-2]
    flat = pts.reshape((-1, n, 3))
    c, frame, coords, spread2 = plane_frame(components(flat))
    return (c.T.reshape(lead + (3,)), np.transpose(frame, (2, 0, 1)).reshape(lead + (3, 3)),
            np.transpose(coords, (2, 1, 0)).reshape(lead + (n, 3)), spread2.T.reshape(lead + (3,)))


def degeneracy(points, rtol: float = RTOL) -> np.ndarray:
    """Per batch member, why a set of points cannot define a circle ('' when it can).

    Returns an array of strings of the batch shape of ``points`` (..., n, 2 or 3): ``'repeated
    points'`` when two points coincide (closer than ``rtol`` times the spread of the set, its largest
    distance from the centroid), ``'collinear points'`` when all points lie on one line (second
    singular value of the centred set at most ``rtol`` times the first). These are the verdicts of
    :func:`core_degeneracy`, which every fit of rotref uses (the reference functions here refuse
    such sets with a ValueError, the batch estimators flag them with the same reason). No validation.
    """
    pts = np.asarray(points, dtype=float)
    if pts.shape[-1] == 2:
        pts = np.concatenate([pts, np.zeros(pts.shape[:-1] + (1,))], axis=-1)
    if pts.ndim < 2 or pts.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., n, 2 or 3), got {pts.shape}")
    lead, n = pts.shape[:-2], pts.shape[-2]
    if pts.size == 0:
        return np.full(lead, "", dtype=object)
    return core_degeneracy(components(pts.reshape((-1, n, 3))), rtol=rtol).reshape(lead)


def check_distinct(points: np.ndarray, name: str = "points", rtol: float = RTOL) -> None:
    """ValueError if any two points of any batch member coincide."""
    if np.any(degeneracy(points, rtol) == "repeated points"):
        raise ValueError(f"{name}: repeated points (two points coincide)")


def check_not_collinear(points: np.ndarray, name: str = "points", rtol: float = RTOL) -> None:
    """ValueError if the points of any batch member are collinear (or repeated)."""
    reasons = degeneracy(points, rtol)
    if np.any(reasons == "repeated points"):
        raise ValueError(f"{name}: repeated points (two points coincide)")
    if np.any(reasons == "collinear points"):
        raise ValueError(f"{name}: collinear points (no unique circle passes through them)")


def _check_circle_points(points, name="points") -> np.ndarray:
    pts = as_points(points, min_points=3, name=name)
    check_not_collinear(pts, name=name)
    return pts


def fit_plane(points, method: str = "svd"):
    """Plane through 3D points (Section II-B-1, eq. 1).

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
        Points (mm), ``n >= 3``, not collinear.
    method : {'svd', 'eq1'}
        ``'svd'``: orthogonal (total) least squares, minimising the sum of squared perpendicular
        distances of the points to the plane; the plane passes through the centroid and its normal
        is the right singular vector of the centred points with the smallest singular value.
        ``'eq1'``: eq. 1 read as the least-squares solution of ``a X + b Y + c Z + 1 = 0`` (``a = A/D``
        etc.), minimising the sum of squared *algebraic* residuals ``(a X_k + b Y_k + c Z_k + 1)^2``;
        normal equations ``(sum x_k x_k^T) u = -sum x_k``. (The print of eq. 1 multiplies by the
        matrix instead of its inverse.) This form cannot represent a plane through the origin and
        depends on where the origin is.

    Returns
    -------
    point : numpy.ndarray, shape (..., 3)
        A point of the plane (mm): the centroid for ``'svd'``, the foot of the centroid for ``'eq1'``.
    normal : numpy.ndarray, shape (..., 3)
        Unit normal, oriented so that the points run counter-clockwise about it.

    Raises
    ------
    ValueError
        Bad points; unknown method; for ``'eq1'`` a plane passing (nearly) through the origin.
    """
    pts = _check_circle_points(points)
    if method not in PLANE_METHODS:
        raise ValueError(f"method must be one of {PLANE_METHODS}, got {method!r}")
    centroid = pts.mean(axis=-2)
    normal = _frame_of(pts)[1][..., 2, :]
    if method == "eq1":
        centred = pts - centroid[..., None, :]
        spread = np.linalg.norm(centred, axis=-1).max(axis=-1)
        offset = np.abs(np.einsum("...i,...i->...", normal, centroid))
        if np.any(offset <= 1e-6 * spread):
            raise ValueError("eq. 1 (a X + b Y + c Z + 1 = 0) cannot represent a plane through the origin")
        # least squares of pts @ u = -1 by QR (the normal equations of eq. 1 square the condition)
        q, r = np.linalg.qr(pts)
        u = np.linalg.solve(r, -q.sum(axis=-2)[..., None])[..., 0]
        unorm = np.linalg.norm(u, axis=-1, keepdims=True)
        normal = u / unorm
        # foot of the centroid on u.x + 1 = 0
        t = (np.einsum("...i,...i->...", u, centroid) + 1.0) / unorm[..., 0] ** 2
        point = centroid - t[..., None] * u
    else:
        point = centroid
    return point, _orient(normal, pts)


def plane_basis(normal) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``(e1, e2)`` spanning the plane with unit ``normal``, ``e1 x e2 = normal``."""
    n = _unit(as_finite(normal, "normal"), "normal")
    # the coordinate axis least aligned with n
    k = np.argmin(np.abs(n), axis=-1)
    axis = np.eye(3)[k]
    e1 = _unit(np.cross(axis, n), "normal")
    e2 = np.cross(n, e1)
    return e1, e2


def to_plane(points, origin, normal) -> np.ndarray:
    """2D coordinates (mm) of ``points`` (..., m, 3) in the plane frame ``(origin, e1, e2)``."""
    e1, e2 = plane_basis(normal)
    r = np.asarray(points, float) - np.asarray(origin, float)[..., None, :]
    return np.stack([np.einsum("...ki,...i->...k", r, e1), np.einsum("...ki,...i->...k", r, e2)], axis=-1)


def from_plane(uv, origin, normal) -> np.ndarray:
    """3D points (mm) from plane coordinates ``uv`` (..., m, 2); inverse of :func:`to_plane`."""
    e1, e2 = plane_basis(normal)
    uv = np.asarray(uv, float)
    return (np.asarray(origin, float)[..., None, :] + uv[..., :1] * e1[..., None, :]
            + uv[..., 1:2] * e2[..., None, :])


def bisectors(points, normal, through: str = "midpoint"):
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
    n = _unit(as_finite(normal, "normal"), "normal")
    a, b = pts[..., :-1, :], pts[..., 1:, :]
    chord = b - a
    d = np.cross(chord, n[..., None, :])
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    if np.any(norm <= 1e-12 * np.linalg.norm(chord, axis=-1, keepdims=True)):
        raise ValueError("normal: a chord is parallel to the plane normal (points not in the plane)")
    d = d / norm
    p = 0.5 * (a + b) if through == "midpoint" else a.copy()
    return p, d


def line_distances(center, line_points, directions) -> np.ndarray:
    """Distances (mm) from ``center`` to each line (``dd_g`` of eq. 5; the terms of eqs. 4 and 8).

    Computed as ``|(o - P_g) x u_g| / |u_g|``, without the cancellation of
    ``sqrt(|o - P|^2 - ((o - P).u)^2)``.

    Parameters
    ----------
    center : array_like, shape (..., 3)
    line_points : array_like, shape (..., m, 3)
    directions : array_like, shape (..., m, 3)

    Returns
    -------
    numpy.ndarray, shape (..., m)
    """
    o = as_finite(center, "center")
    p = as_points(line_points, min_points=1, name="line_points")
    u = as_points(directions, min_points=1, name="directions")
    if o.shape[-1:] != (3,):
        raise ValueError(f"center must have shape (..., 3), got {o.shape}")
    u = _unit(u, "directions")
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


def meeting_core(p, u, w, screen: bool = True):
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


def meeting_point(line_points, directions, weights=None, objective: str = "squared") -> np.ndarray:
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
    u = _unit(u, "directions")
    batch = np.broadcast_shapes(p.shape[:-2], u.shape[:-2])
    m = p.shape[-2]
    if weights is None:
        w = np.ones(batch + (m,))
    else:
        w = as_finite(weights, "weights")
        if w.shape[-1:] != (m,):
            raise ValueError(f"weights must have shape (..., {m}), got {w.shape}")
        if np.any(w < 0) or np.any(w.sum(axis=-1) <= 0):
            raise ValueError("weights must be non-negative with a positive sum")
        batch = np.broadcast_shapes(batch, w.shape[:-1])
    p = np.broadcast_to(p, batch + (m, 3))
    u = np.broadcast_to(u, batch + (m, 3))
    w = np.broadcast_to(w, batch + (m,))
    x = _squared_meeting(p, u, w)
    if objective == "squared":
        return x

    scale = np.linalg.norm(p - p.mean(axis=-2, keepdims=True), axis=-1).max(axis=-1)
    scale = np.maximum(scale, 1.0)
    smooth = _SUM_SMOOTH * scale
    for _ in range(_SUM_MAX_ITER):
        d = line_distances(x, p, u)
        w_eff = w / np.sqrt(d**2 + smooth[..., None] ** 2)
        x_new = _squared_meeting(p, u, w_eff, check=False)
        step = np.linalg.norm(x_new - x, axis=-1)
        x = x_new
        if np.all(step <= _SUM_RTOL * scale):
            break

    def objective_of(c):
        return np.einsum("...g,...g->...", w, line_distances(c, p, u))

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


def _pair_radii(points, center):
    r = np.linalg.norm(points - center[..., None, :], axis=-1)
    return r, 0.5 * (r[..., :-1] + r[..., 1:])


def distance_weights(distances, rule: str = "distance") -> np.ndarray:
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


def weighted_radius(points, center, weights=None) -> np.ndarray:
    """Weighted radius ``R_DQ`` of eq. 7 (mm).

    ``R = sum_g w_g (|o - X_g| + |o - X_{g+1}|) / 2`` over the ``n - 1`` adjacent pairs, with the
    weights normalised to sum 1: a weighted mean of the pair-mean radii, so it always lies between the
    smallest and largest point distance ``|o - X_k|``.

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
    center : array_like, shape (..., 3)
    weights : array_like, shape (..., n-1), optional
        Non-negative, positive sum; ``None`` gives equal weights.

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    pts = as_points(points, min_points=2)
    o = as_finite(center, "center")
    if o.shape[-1:] != (3,):
        raise ValueError(f"center must have shape (..., 3), got {o.shape}")
    _, pair = _pair_radii(pts, o)
    if weights is None:
        w = np.ones(pair.shape)
    else:
        w = as_finite(weights, "weights")
        if w.shape[-1:] != pair.shape[-1:]:
            raise ValueError(f"weights must have shape (..., {pair.shape[-1]}), got {w.shape}")
        if np.any(w < 0) or np.any(w.sum(axis=-1) <= 0):
            raise ValueError("weights must be non-negative with a positive sum")
    return np.einsum("...g,...g->...", w, pair) / w.sum(axis=-1)


def foot_radius(center, line_points, weights=None) -> np.ndarray:
    """Weighted mean distance (mm) from ``center`` to the bisectors' own points.

    ``R = sum_g w_g |o - P_g| / sum_g w_g``. With bisectors through the chord midpoints this is the
    mean distance from the centre to the feet of the bisectors (the chord midpoints, ``h_g`` of
    Fig. 7), i.e. eq. 7 evaluated with ``X_g = X_{g+1} = P_g``. On an exact circle it equals
    ``sqrt(R^2 - (c_g / 2)^2)`` for chord length ``c_g``, not the radius ``R``: it is *shorter* than
    the radius. This is the reading that reproduces the printed equal-weight radii (Tables 14 and 21).

    Parameters
    ----------
    center : array_like, shape (..., 3)
    line_points : array_like, shape (..., m, 3)
    weights : array_like, shape (..., m), optional

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    o = as_finite(center, "center")
    p = as_points(line_points, min_points=1, name="line_points")
    if o.shape[-1:] != (3,):
        raise ValueError(f"center must have shape (..., 3), got {o.shape}")
    r = np.linalg.norm(p - o[..., None, :], axis=-1)
    if weights is None:
        w = np.ones(r.shape)
    else:
        w = as_finite(weights, "weights")
        if w.shape[-1:] != r.shape[-1:]:
            raise ValueError(f"weights must have shape (..., {r.shape[-1]}), got {w.shape}")
        if np.any(w < 0) or np.any(w.sum(axis=-1) <= 0):
            raise ValueError("weights must be non-negative with a positive sum")
    return np.einsum("...g,...g->...", w, r) / w.sum(axis=-1)


# ----------------------------------------------------------------------------------------------
# classical fits


def circumcircle(points):
    """Circle through three points (mm): centre (..., 3), radius (...), unit normal (..., 3).

    With ``u = B - A``, ``v = C - A`` and ``w = u x v``, the circumcentre is
    ``A + ((|u|^2 v - |v|^2 u) x w) / (2 |w|^2)``, evaluated relative to ``A`` so that large
    coordinates do not cancel. Exact (no fitting) for three non-collinear points.
    """
    pts = _check_circle_points(points)
    if pts.shape[-2] != 3:
        raise ValueError(f"circumcircle needs exactly 3 points, got {pts.shape[-2]}")
    a = pts[..., 0, :]
    u = pts[..., 1, :] - a
    v = pts[..., 2, :] - a
    w = np.cross(u, v)
    ww = np.einsum("...i,...i->...", w, w)
    uu = np.einsum("...i,...i->...", u, u)
    vv = np.einsum("...i,...i->...", v, v)
    rel = np.cross(uu[..., None] * v - vv[..., None] * u, w) / (2.0 * ww[..., None])
    center = a + rel
    radius = np.linalg.norm(rel, axis=-1)
    return center, radius, _unit(w, "points")


def sphere_fit(points, singular: str = "min_norm"):
    """Algebraic least-squares sphere (eq. 2): centre (..., 3) and radius (...) in mm.

    Minimises ``sum_k (|x_k|^2 - 2 c.x_k - e)^2`` over ``c`` and ``e = R^2 - |c|^2`` (the linear form
    of ``(X - a)^2 + (Y - b)^2 + (Z - c)^2 - R^2 = 0``), in coordinates relative to the centroid to
    avoid cancellation, by the singular value decomposition of the design matrix (not the normal
    equations of eq. 2, which square its condition number). Four points in general position give the
    sphere through them. Nearly coplanar noisy points give a large, ill-determined sphere (Tables 9,
    12: R_s 1449 and 3486 mm), which is why the intersection with the plane matters.

    Parameters
    ----------
    singular : {'min_norm', 'raise'}
        For coplanar points (smallest singular value of the design matrix below 1e-7 of the largest:
        beyond that the sphere's cut with the plane loses its accuracy in float arithmetic) the spheres
        through their circle form a family: ``'min_norm'`` returns its smallest member relative to the
        centroid (centred in the points' plane; every member cuts the plane in the same circle),
        ``'raise'`` raises ValueError (the sphere itself is not determined).
    """
    pts = as_points(points, min_points=4)
    check_not_collinear(pts)
    if singular not in ("min_norm", "raise"):
        raise ValueError(f"singular must be 'min_norm' or 'raise', got {singular!r}")
    ref = pts.mean(axis=-2)
    q = pts - ref[..., None, :]
    a = np.concatenate([2.0 * q, np.ones(q.shape[:-1] + (1,))], axis=-1)
    b = np.einsum("...ki,...ki->...k", q, q)
    u, sv, vt = np.linalg.svd(a, full_matrices=False)
    keep = sv > 1e-7 * sv[..., :1]
    if singular == "raise" and not np.all(keep):
        raise ValueError("points: coplanar points (on one circle) do not determine a sphere")
    inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    sol = np.einsum("...ji,...j,...kj,...k->...i", vt, inv, u, b)
    c = sol[..., :3]
    r2 = sol[..., 3] + np.einsum("...i,...i->...", c, c)
    return ref + c, np.sqrt(np.maximum(r2, 0.0))


def kasa_circle(points, method: str = "svd"):
    """Kasa (algebraic) circle in the fitted plane: centre (..., 3), radius (...), normal (..., 3).

    Projects the points onto the plane of :func:`fit_plane` and minimises
    ``sum_k (|x_k - c|^2 - R^2)^2`` in the plane's 2D coordinates (linear least squares).
    """
    pts = _check_circle_points(points)
    origin, normal = fit_plane(pts, method)
    uv = to_plane(pts, origin, normal)
    ref = uv.mean(axis=-2)
    q = uv - ref[..., None, :]
    a = np.concatenate([2.0 * q, np.ones(q.shape[:-1] + (1,))], axis=-1)
    b = np.einsum("...ki,...ki->...k", q, q)
    sol = np.linalg.solve(np.einsum("...ki,...kj->...ij", a, a),
                          np.einsum("...ki,...k->...i", a, b)[..., None])[..., 0]
    c2 = sol[..., :2]
    r = np.sqrt(sol[..., 2] + np.einsum("...i,...i->...", c2, c2))
    center = from_plane((ref + c2)[..., None, :], origin, normal)[..., 0, :]
    return center, r, normal


def geometric_circle(points, method: str = "svd", iterations: int = 50):
    """Orthogonal (geometric) least-squares circle in the fitted plane: centre, radius, normal.

    Minimises ``sum_k (|x_k - c| - R)^2`` over the in-plane centre and ``R`` by Gauss-Newton from the
    Kasa solution (fixed ``iterations``, stops early when the step is below 1e-14 of the radius).
    Each step is the least-squares solution of the linearised problem by the SVD of the Jacobian
    (not its normal equations, whose condition is the square: on an arc of 0.01 degree that is
    about 1e15 and the solve fails); a member whose step is already below the tolerance stays put.
    """
    pts = _check_circle_points(points)
    origin, normal = fit_plane(pts, method)
    center0, r0, _ = kasa_circle(pts, method)
    uv = to_plane(pts, origin, normal)
    c = to_plane(center0[..., None, :], origin, normal)[..., 0, :]
    r = r0.copy()
    done = np.zeros(r.shape, dtype=bool)
    for _ in range(iterations):
        diff = uv - c[..., None, :]
        dist = np.linalg.norm(diff, axis=-1)
        res = dist - r[..., None]
        jac = np.concatenate([-diff / dist[..., None], -np.ones(dist.shape + (1,))], axis=-1)
        u, sv, vt = np.linalg.svd(jac, full_matrices=False)
        inv = np.where(sv > 1e-15 * sv[..., :1], 1.0 / np.where(sv > 0, sv, 1.0), 0.0)
        step = -np.einsum("...ji,...j,...kj,...k->...i", vt, inv, u, res)
        step = np.where(done[..., None], 0.0, step)
        c = c + step[..., :2]
        r = r + step[..., 2]
        done |= np.linalg.norm(step, axis=-1) <= 1e-14 * np.abs(r)
        if np.all(done):
            break
    center = from_plane(c[..., None, :], origin, normal)[..., 0, :]
    return center, r, normal


@dataclass(frozen=True)
class ClassicalFit:
    """Result of :func:`classical_fit`; unpacks as ``center, radius = fit``."""

    center: np.ndarray
    radius: np.ndarray
    normal: np.ndarray
    variant: str

    def __iter__(self):
        return iter((self.center, self.radius))


CLASSICAL_VARIANTS = {
    "sphere_plane_eq1": "sphere of eq. 2 through/fitted to all points, cut by the eq.-1 plane: centre = "
                        "foot of the sphere centre on the plane, R = sqrt(R_s^2 - h^2)",
    "sphere_plane_svd": "as sphere_plane_eq1 with the orthogonal (SVD) plane",
    "sphere_center": "sphere of eq. 2 reported as is (its centre and radius)",
    "kasa_plane": "Kasa algebraic circle of all points in the SVD plane",
    "geometric_plane": "orthogonal least-squares circle of all points in the SVD plane",
    "circumcircle_first3": "circle through the first three points only (A, B, C)",
    "circumcircle_last3": "circle through the last three points only (B, C, D)",
}
"""Named readings of the classical space-circle fit (Section II-B-2, eqs. 1-2)."""


def classical_fit(points, variant: str = "sphere_plane_eq1") -> ClassicalFit:
    """Classical space-circle fit (Section II-B-2, eqs. 1-2) under a named reading.

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
        Points on the circle (mm); ``n >= 4`` for the sphere readings, ``n >= 3`` otherwise.
    variant : str
        A key of :data:`CLASSICAL_VARIANTS`. The text describes a sphere fit (eq. 2) intersected with
        the fitted plane (eq. 1): ``'sphere_plane_eq1'`` is that reading. The print's tables are
        explained by ``'circumcircle_first3'`` (see :mod:`rotref.reproduce.circle`).

    Returns
    -------
    ClassicalFit
        ``center`` (..., 3) and ``radius`` (...) in mm, unit ``normal`` (..., 3).
    """
    pts = _check_circle_points(points)
    if variant not in CLASSICAL_VARIANTS:
        raise ValueError(f"unknown classical variant {variant!r}; known: {', '.join(CLASSICAL_VARIANTS)}")
    if variant.startswith("sphere"):
        sc, sr = sphere_fit(pts, singular="raise" if variant == "sphere_center" else "min_norm")
        if variant == "sphere_center":
            _, normal = fit_plane(pts, "svd")
            return ClassicalFit(sc, sr, normal, variant)
        point, normal = fit_plane(pts, "eq1" if variant.endswith("eq1") else "svd")
        h = np.einsum("...i,...i->...", sc - point, normal)
        center = sc - h[..., None] * normal
        r2 = sr**2 - h**2
        if np.any(r2 < 0):
            raise ValueError("points: the fitted sphere does not reach the fitted plane")
        return ClassicalFit(center, np.sqrt(r2), normal, variant)
    if variant == "kasa_plane":
        c, r, n = kasa_circle(pts, "svd")
    elif variant == "geometric_plane":
        c, r, n = geometric_circle(pts, "svd")
    elif variant == "circumcircle_first3":
        c, r, n = circumcircle(pts[..., :3, :])
    else:
        c, r, n = circumcircle(pts[..., -3:, :])
    return ClassicalFit(c, r, _orient(n, pts), variant)


# ----------------------------------------------------------------------------------------------
# equal-weight bisector method


@dataclass(frozen=True)
class EqualWeightVariant:
    """One reading of the equal-weight method (Section II-B, eqs. 1 and 3-7).

    Attributes
    ----------
    name : str
    plane : {'svd', 'eq1'}
        How the plane of the bisectors is fitted (eq. 1).
    through : {'midpoint', 'first_point'}
        Which point each bisector passes through (eq. 3 vs eqs. 4-5 as printed).
    objective : {'squared', 'sum'}
        Sum of squared distances or of distances in eq. 4.
    radius_weights : {'distance', 'inverse_distance', 'equal', 'point_mean'}
        Weights of eq. 7: ``'distance'`` = eq. 6 as printed; ``'point_mean'`` = plain mean of the
        distances from the centre to the points (not eq. 7).
    radius_from : {'points', 'line_points'}
        What the radius of eq. 7 is measured to: the fitting points ``X_g, X_{g+1}`` (eq. 7 as
        printed, a true radius) or each bisector's own point ``P_g`` (:func:`foot_radius`; with
        midpoint bisectors the chord midpoints, which lie *inside* the circle).
    """

    name: str
    plane: str = "svd"
    through: str = "midpoint"
    objective: str = "squared"
    radius_weights: str = "distance"
    radius_from: str = "points"

    def __post_init__(self):
        for attr, allowed in (("plane", PLANE_METHODS), ("through", THROUGH), ("objective", OBJECTIVES),
                              ("radius_weights", RADIUS_WEIGHTS), ("radius_from", RADIUS_FROM)):
            if getattr(self, attr) not in allowed:
                raise ValueError(f"{attr} must be one of {allowed}, got {getattr(self, attr)!r}")


EQUAL_WEIGHT_VARIANTS = {
    "as_printed": EqualWeightVariant("as_printed", plane="eq1", through="first_point", objective="sum",
                                     radius_weights="distance"),
    "geometric": EqualWeightVariant("geometric", plane="svd", through="midpoint", objective="squared",
                                    radius_weights="equal"),
    "midpoint_squared_eq6": EqualWeightVariant("midpoint_squared_eq6", plane="svd", through="midpoint",
                                               objective="squared", radius_weights="distance"),
    "midpoint_squared_eq6_feet": EqualWeightVariant("midpoint_squared_eq6_feet", plane="svd",
                                                    through="midpoint", objective="squared",
                                                    radius_weights="distance", radius_from="line_points"),
}
"""Named readings: ``as_printed`` takes eqs. 1, 4-7 literally; ``geometric`` is the textbook
perpendicular-bisector least squares with the plain mean radius; ``midpoint_squared_eq6`` is the
textbook centre with eqs. 6-7 as printed; ``midpoint_squared_eq6_feet`` measures eq. 7's radius to
the chord midpoints instead of the points: the reading that explains Tables 14 and 21 (found by the
search in :mod:`rotref.reproduce.circle`)."""


@dataclass(frozen=True)
class EqualWeightFit:
    """Result of :func:`equal_weight_fit` (all lengths in mm); unpacks as ``center, radius = fit``.

    ``center`` (..., 3); ``radius`` (...); unit plane ``normal`` (..., 3); the bisectors'
    ``line_points`` and unit ``directions`` (..., n-1, 3); ``distances`` ``dd_g`` of eq. 5 from the
    centre to each bisector (..., n-1); the radius ``weights`` used in eq. 7 (..., n-1, summing to 1);
    the ``variant``.
    """

    center: np.ndarray
    radius: np.ndarray
    normal: np.ndarray
    line_points: np.ndarray
    directions: np.ndarray
    distances: np.ndarray
    weights: np.ndarray
    variant: EqualWeightVariant = field(default=None)

    def __iter__(self):
        return iter((self.center, self.radius))


def _variant(variant) -> EqualWeightVariant:
    if isinstance(variant, EqualWeightVariant):
        return variant
    if variant in EQUAL_WEIGHT_VARIANTS:
        return EQUAL_WEIGHT_VARIANTS[variant]
    raise ValueError(f"unknown equal-weight variant {variant!r}; known: {', '.join(EQUAL_WEIGHT_VARIANTS)}")


def equal_weight_fit(points, variant="midpoint_squared_eq6") -> EqualWeightFit:
    """Equal-weight bisector method (Section II-B, eqs. 1, 3-7).

    Functional model: the points lie on a circle; every perpendicular bisector of a chord between
    adjacent points passes through its centre. Steps: fit the plane (eq. 1); build the ``n - 1``
    bisectors in it (eq. 3); take as centre ``o`` the point minimising the (squared or plain) sum of
    distances to the bisectors with equal weights (eq. 4); compute each line's distance ``dd_g``
    (eq. 5), the radius weights (eq. 6) and the weighted radius (eq. 7).

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
        Points in order around the circle (mm), ``n >= 3``.
    variant : str or EqualWeightVariant

    Returns
    -------
    EqualWeightFit
    """
    v = _variant(variant)
    pts = _check_circle_points(points)
    _, normal = fit_plane(pts, v.plane)
    lp, ld = bisectors(pts, normal, v.through)
    if v.plane == "svd" and v.through == "midpoint" and v.objective == "squared":
        # the core's closed form (the same code as rotref.estimators.paper_equal_weight)
        lead, n = pts.shape[:-2], pts.shape[-2]
        c0, frame, coords, _ = plane_frame(components(pts.reshape((-1, n, 3))))
        centre, _, singular = bisector_centre(c0, frame, coords)
        if np.any(singular):
            raise ValueError("lines: directions (nearly) parallel, no unique meeting point")
        center = centre.T.reshape(lead + (3,))
    else:
        center = meeting_point(lp, ld, None, v.objective)
    dist = line_distances(center, lp, ld)
    if v.radius_weights == "point_mean":
        weights = distance_weights(dist, "equal")
        ref = pts if v.radius_from == "points" else lp
        radius = np.linalg.norm(ref - center[..., None, :], axis=-1).mean(axis=-1)
    else:
        scale = np.linalg.norm(pts - pts.mean(axis=-2, keepdims=True), axis=-1).max(axis=-1)
        exact = dist.max(axis=-1) <= 1e-10 * scale
        if v.radius_weights in ("distance", "inverse_distance") and np.any(exact):
            # lines meet (to rounding): eq. 6 is 0/0 there; every pair radius is then the same, so
            # equal weights give the same radius without amplifying rounding noise
            safe = np.where(exact[..., None], 1.0, dist)
            weights = np.where(exact[..., None], distance_weights(dist, "equal"),
                               distance_weights(safe, v.radius_weights))
        else:
            weights = distance_weights(dist, v.radius_weights)
        if v.radius_from == "points":
            radius = weighted_radius(pts, center, weights)
        else:
            radius = foot_radius(center, lp, weights)
    return EqualWeightFit(center, radius, normal, lp, ld, dist, weights, v)


def with_options(variant, **changes) -> EqualWeightVariant:
    """A copy of a variant with some options changed.

    Parameters
    ----------
    variant : str or EqualWeightVariant
        A key of :data:`EQUAL_WEIGHT_VARIANTS` or a variant.
    **changes
        New values of ``plane``, ``through``, ``objective``, ``radius_weights``, ``radius_from``;
        ``name`` sets the new name (default: the old name with the changes appended).

    Returns
    -------
    EqualWeightVariant
    """
    v = _variant(variant)
    name = changes.pop("name", None) or v.name + "+" + ",".join(f"{k}={val}" for k, val in changes.items())
    return replace(v, name=name, **changes)

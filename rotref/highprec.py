"""High-precision reference computations for the oracle's test vectors (mpmath, 50 digits).

Every function here is written from the mathematics of Section II of the paper, independently of
rotref's float code (:mod:`rotref.circle`, :mod:`rotref.camera`, ...), so that a test vector computed
here certifies that code rather than repeating it. Inputs are plain Python numbers or nested lists
(taken as exact binary values); outputs are nested lists of :class:`mpmath.mpf`. Work precision is set
locally with ``mpmath.workdps`` (never globally); the default is :data:`DIGITS` significant digits.

How each fit is computed here
-----------------------------
The functional models of the fits are not retyped here: they are the texts of
:data:`rotref.fits.models.MODELS` (the same words the vectors and the book carry; a module without
NumPy, so this one stays independent of the float code), listed at the end of this docstring. What
follows says only how this module evaluates them.

plane
    ``svd``: the eigenvector of the smallest eigenvalue of the scatter matrix; ``eq1``: the 3x3 normal
    equations, which a plane through the origin makes singular. Sign convention (as rotref.fits): the
    points run counter-clockwise about ``n``, i.e. ``sum_k (r_k x r_{k+1}) . n > 0``.
classical_circle (variant names of ``rotref.circle.CLASSICAL_VARIANTS``)
    The sphere by its normal equations; for exactly coplanar points the Kasa circle in the plane (every
    sphere that fits equally well cuts the plane in it). ``geometric_plane``: Gauss-Newton to working
    precision.
bisectors, weighted_radius
    Direct evaluation.
meeting_point, ``squared``
    Solve ``sum_g w_g (I - u_g u_g^T) o = sum_g w_g (I - u_g u_g^T) p_g``.
meeting_point, ``sum``
    Convex but not smooth on the lines, where the minimum usually lies; certified by the subgradient
    condition on each line, or by damped Newton when the minimum is a smooth point.
equal_weight (variant names of ``rotref.circle.EQUAL_WEIGHT_VARIANTS``)
    The stages above in turn (plane, bisectors, meeting point, eq. 6 weights, eq. 7 radius).
distortion
    Eqs. 10-11 (``printed``) or the standard Brown model (``brown``), and the first-order inverse of
    eqs. 12-13, ``x_A = x_a - delta(x_a)``.
projection
    Eq. 9: ``x = -f u / w - dx``, ``y = -f v / w - dy`` with ``(u, v, w) = R^T (X - X_S)``, the
    rotation matrix rows ``(a1 a2 a3), (b1 b2 b3), (c1 c2 c3)`` of eq. 9; the sign of the
    principal-point term is a variant (``minus`` as printed, ``plus``, ``none``).
resection
    Space resection of one photo from control points: least squares on eq. 9's image residuals over
    the projection centre and the three angles (Gauss-Newton from a given start, to working
    precision); angles reduced to phi, kappa in (-pi, pi], omega in [-pi/2, pi/2].
circle_fit, circle_fit_2d
    On centred coordinates (every one of the fits is translation invariant). Pratt and Hyper by the
    generalised eigenproblem ``M a = eta N a`` (smallest ``eta >= 0`` with ``a^T N a > 0``), Taubin by
    its 3x3 reduction, geometric by Gauss-Newton from Kasa.
weighting, iteration
    Eqs. 12-15 under the reading ``as_printed`` of :mod:`rotref.weighting` and the loop of Fig. 9
    under the record's readings (:mod:`rotref.reproduce.weighted`); see :mod:`rotref.spec`.
intersection
    Forward intersection of one point from its images in two or more oriented photos: least squares
    on eq. 9's image residuals (Gauss-Newton to working precision), same principal-point variants.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from typing import Any

import mpmath
from mpmath import mp, mpf

from rotref import spec
from rotref.fits.models import models_text as _models_text

__doc__ = (__doc__ or "") + """
Functional models of the fits (:data:`rotref.fits.models.MODELS`)
-----------------------------------------------------------------
""" + _models_text() + "\n"

DIGITS = 50
"""Significant decimal digits of the reference computations."""

__all__ = [
    "DIGITS", "plane_svd", "plane_eq1", "circle_three_points", "sphere_fit", "circle_sphere_plane",
    "bisectors", "meeting_point_squared", "weighted_radius", "line_distances", "equal_weight",
    "distortion_offset", "undistort_first_order", "rotation_matrix", "project", "intersect", "resect", "STAGES",
    "evaluate", "FIT_METHODS", "circle_fit", "circle_fit_2d", "fit_objective", "objective", "bisector_weights",
    "weighted_iteration", "certified_objective", "start_values", "ITERATIVE_GROUPS", "START_RULE",
]

# Types (mpmath has no annotations, so to mypy an mpf is Any): inputs are plain numbers taken as exact
# (floats or ints; mpf from this module's own functions), outputs mpf.
_Vec = Sequence[float]
"""A point or direction (3 or 2 numbers), or a list of weights."""
_Points = Sequence[Sequence[float]]
"""Points or directions, one per row."""
_Fields = dict[str, Any]
"""A stage's output: ``{field: mpf or nested lists of mpf}`` (a tree as :mod:`rotref._tree` walks)."""
_Camera = Mapping[str, Any]
"""One photo's orientation as in the vectors: ``position``, ``angles``, ``focal_length``, ``principal_point``."""


# ----------------------------------------------------------------------------------------------
# small exact-arithmetic helpers (lists of mpf)

def _v(x: Iterable[float]) -> list[mpf]:
    return [mpf(t) for t in x]


def _pts(points: Iterable[Iterable[float]]) -> list[list[mpf]]:
    return [_v(p) for p in points]


def _sub(a: Sequence[mpf], b: Sequence[mpf]) -> list[mpf]:
    return [x - y for x, y in zip(a, b)]


def _add(a: Sequence[mpf], b: Sequence[mpf]) -> list[mpf]:
    return [x + y for x, y in zip(a, b)]


def _scale(s: mpf, a: Sequence[mpf]) -> list[mpf]:
    return [s * x for x in a]


def _dot(a: Sequence[mpf], b: Sequence[mpf]) -> mpf:
    return sum((x * y for x, y in zip(a, b)), mpf(0))


def _cross(a: Sequence[mpf], b: Sequence[mpf]) -> list[mpf]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _norm(a: Sequence[mpf]) -> mpf:
    return mpmath.sqrt(_dot(a, a))


def _unit(a: Sequence[mpf], what: str = "vector") -> list[mpf]:
    n = _norm(a)
    if n == 0:
        raise ValueError(f"{what} has zero length")
    return _scale(1 / n, a)


def _solve(matrix: Sequence[Sequence[mpf]], rhs: Sequence[mpf], what: str) -> list[mpf]:
    """Solve a small dense system by Gaussian elimination with partial pivoting.

    ValueError when a pivot is below ``10^-(dps-5)`` times the largest entry (singular at working
    precision).
    """
    n = len(rhs)
    A = [[mpf(x) for x in row] + [mpf(b)] for row, b in zip(matrix, rhs)]
    scale = max(abs(x) for row in A for x in row[:n])
    tiny = mpf(10) ** (-(mp.dps - 5)) * scale
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(A[r][col]))
        if scale == 0 or abs(A[piv][col]) <= tiny:
            raise ValueError(f"{what}: singular system")
        A[col], A[piv] = A[piv], A[col]
        for r in range(col + 1, n):
            f = A[r][col] / A[col][col]
            if f:
                A[r] = [x - f * y for x, y in zip(A[r], A[col])]
    x = [mpf(0)] * n
    for r in range(n - 1, -1, -1):
        x[r] = (A[r][n] - sum((A[r][c] * x[c] for c in range(r + 1, n)), mpf(0))) / A[r][r]
    return x


def _check_points(points: _Points, minimum: int = 3, repeated: bool = False) -> list[list[mpf]]:
    """The points as mpf, refused when fewer than ``minimum``, not 3D, non-finite or (unless ``repeated``,
    then: fewer than ``minimum`` distinct) two of them equal."""
    pts = _pts(points)
    if len(pts) < minimum:
        raise ValueError(f"need at least {minimum} points, got {len(pts)}")
    for p in pts:
        if len(p) != 3:
            raise ValueError("points must have 3 coordinates")
        if not all(mpmath.isfinite(x) for x in p):
            raise ValueError("points contain NaN or infinite values")
    distinct = {tuple(p) for p in pts}
    if len(distinct) < len(pts) and not repeated:
        raise ValueError("repeated points")
    if len(distinct) < minimum:
        raise ValueError(f"need at least {minimum} distinct points, got {len(distinct)}")
    return pts


def _centroid(pts: Sequence[Sequence[mpf]]) -> list[mpf]:
    n = len(pts)
    return [sum((p[j] for p in pts), mpf(0)) / n for j in range(3)]


def _scatter(pts: Sequence[Sequence[mpf]], centre: Sequence[mpf]) -> list[list[mpf]]:
    d = [_sub(p, centre) for p in pts]
    return [[sum((q[j] * q[k] for q in d), mpf(0)) for k in range(3)] for j in range(3)]


def _orient(n: list[mpf], pts: Sequence[Sequence[mpf]]) -> list[mpf]:
    """Flip ``n`` so that the points run counter-clockwise about it (sum of consecutive cross
    products of the centred points has a positive component along ``n``; ``+`` when it is zero)."""
    c = _centroid(pts)
    r = [_sub(p, c) for p in pts]
    area = [mpf(0)] * 3
    for a, b in zip(r[:-1], r[1:]):
        area = _add(area, _cross(a, b))
    return _scale(-1, n) if _dot(area, n) < 0 else n


# ----------------------------------------------------------------------------------------------
# plane (Section II-B-1, eq. 1)

def plane_svd(points: _Points, repeated: bool = False) -> _Fields:
    """Total-least-squares plane: ``(normal, offset)`` with ``normal . X + offset = 0`` (``repeated``:
    a point given twice counts twice instead of being refused)."""
    key = (tuple(tuple(mpf(x) for x in p) for p in points), mp.dps, repeated)
    if key not in _PLANE_CACHE:
        if len(_PLANE_CACHE) > 4096:
            _PLANE_CACHE.clear()
        try:
            _PLANE_CACHE[key] = _plane_svd(points, repeated)
        except ValueError as exc:
            _PLANE_CACHE[key] = exc
    out = _PLANE_CACHE[key]
    if isinstance(out, ValueError):
        raise ValueError(str(out))
    return {"normal": list(out["normal"]), "offset": out["offset"]}


_PLANE_CACHE: dict[tuple[tuple[tuple[mpf, ...], ...], int, bool], _Fields | ValueError] = {}


def _plane_svd(points: _Points, repeated: bool = False) -> _Fields:
    pts = _check_points(points, repeated=repeated)
    c = _centroid(pts)
    S = mpmath.matrix(_scatter(pts, c))
    evals, evecs = mpmath.eigsy(S)
    order = sorted(range(3), key=lambda j: evals[j])
    lo, mid, hi = (evals[j] for j in order)
    if hi == 0 or mid <= mpf(10) ** (-(mp.dps - 5)) * hi:
        raise ValueError("collinear points: the plane is not determined")
    if mid - lo <= mpf(10) ** (-(mp.dps - 5)) * hi:
        raise ValueError("plane normal not unique (two equal smallest eigenvalues)")
    j = order[0]
    n = _orient(_unit([evecs[0, j], evecs[1, j], evecs[2, j]]), pts)
    return {"normal": n, "offset": -_dot(n, c)}


def plane_eq1(points: _Points) -> _Fields:
    """Eq. 1 (``D = 1``): coefficients ``(a, b, c)`` of ``a X + b Y + c Z + 1 = 0``."""
    pts = _check_points(points)
    M = [[sum((p[j] * p[k] for p in pts), mpf(0)) for k in range(3)] for j in range(3)]
    r = [-sum((p[j] for p in pts), mpf(0)) for j in range(3)]
    plane_svd(points)  # refuses collinear input with the same message
    try:
        coef = _solve(M, r, "eq. 1")
    except ValueError:
        raise ValueError("plane passes through the origin: eq. 1 (D = 1) cannot represent it") from None
    return {"coefficients": coef, "normal": _orient(_unit(coef), pts)}


# ----------------------------------------------------------------------------------------------
# classical circle (Section II-B-2, eq. 2)

def circle_three_points(points: _Points) -> _Fields:
    """Circumcircle of exactly three points: ``{'center', 'radius'}``."""
    pts = _check_points(points)
    if len(pts) != 3:
        raise ValueError(f"the circumcircle needs exactly 3 points, got {len(pts)}")
    a, b, c = pts
    u, v = _sub(b, a), _sub(c, a)
    w = _cross(u, v)
    w2 = _dot(w, w)
    if w2 <= mpf(10) ** (-(mp.dps - 5)) * _dot(u, u) * _dot(v, v):
        raise ValueError("collinear points: no circle passes through them")
    num = _cross(_sub(_scale(_dot(u, u), v), _scale(_dot(v, v), u)), w)
    centre = _add(a, _scale(1 / (2 * w2), num))
    return {"center": centre, "radius": _norm(_sub(a, centre))}


def sphere_fit(points: _Points) -> tuple[list[mpf], mpf]:
    """Eq. 2: linearised least-squares sphere, ``(centre, radius)``; needs non-coplanar points."""
    pts = _check_points(points, 4)
    plane_svd(points)  # refuses collinear points
    # the same least-squares problem written relative to the centroid (a change of variables)
    ref = _centroid(pts)
    q = [_sub(p, ref) for p in pts]
    rows = [[2 * p[0], 2 * p[1], 2 * p[2], mpf(1)] for p in q]
    rhs = [_dot(p, p) for p in q]
    N = [[sum((r[j] * r[k] for r in rows), mpf(0)) for k in range(4)] for j in range(4)]
    v = [sum((r[j] * y for r, y in zip(rows, rhs)), mpf(0)) for j in range(4)]
    try:
        u = _solve(N, v, "eq. 2")
    except ValueError:
        raise ValueError("coplanar points: the sphere of eq. 2 is not determined") from None
    centre = u[:3]
    R2 = u[3] + _dot(centre, centre)
    return _add(ref, centre), mpmath.sqrt(R2)


def circle_sphere_plane(points: _Points, plane: str = "svd") -> _Fields:
    """Eq. 2 sphere cut with the plane (``'svd'`` or ``'eq1'``): ``{'center', 'radius'}``.

    Centre = foot of the sphere centre on the plane, radius ``sqrt(R_s^2 - h^2)``.
    """
    try:
        s, R = sphere_fit(points)
    except ValueError as exc:
        if not str(exc).startswith("coplanar"):
            raise
        # exactly coplanar points: the spheres fitting equally well differ by a shift of the centre
        # along the normal with R^2 - h^2 unchanged, so they all cut the plane in one circle, the
        # Kasa circle of the points in their plane
        return circle_kasa_plane(points)
    if plane == "svd":
        pl = plane_svd(points)
        n, h = pl["normal"], _dot(pl["normal"], s) + pl["offset"]
    else:
        u = plane_eq1(points)["coefficients"]
        un = _norm(u)
        n, h = _scale(1 / un, u), (_dot(u, s) + 1) / un
    centre = _sub(s, _scale(h, n))
    r2 = R * R - h * h
    if r2 <= 0:
        raise ValueError("the fitted sphere does not reach the fitted plane")
    return {"center": centre, "radius": mpmath.sqrt(r2)}


def _plane_frame(points: _Points, repeated: bool = False) -> tuple[list[mpf], list[mpf], list[mpf], list[list[mpf]]]:
    """Centroid, unit normal (svd) and an orthonormal in-plane basis of the points."""
    pts = _pts(points)
    pl = plane_svd(points, repeated)
    n = pl["normal"]
    k = min(range(3), key=lambda j: (abs(n[j]), j))
    axis = [mpf(1) if j == k else mpf(0) for j in range(3)]
    e1 = _unit(_cross(axis, n))
    e2 = _cross(n, e1)
    c = _centroid(pts)
    uv = [[_dot(_sub(p, c), e1), _dot(_sub(p, c), e2)] for p in pts]
    return c, e1, e2, uv


def _kasa_2d(uv: Sequence[Sequence[mpf]]) -> tuple[list[mpf], mpf]:
    rows = [[2 * q[0], 2 * q[1], mpf(1)] for q in uv]
    rhs = [q[0] ** 2 + q[1] ** 2 for q in uv]
    N = [[sum((r[j] * r[k] for r in rows), mpf(0)) for k in range(3)] for j in range(3)]
    v = [sum((r[j] * y for r, y in zip(rows, rhs)), mpf(0)) for j in range(3)]
    sol = _solve(N, v, "Kasa circle")
    return sol[:2], mpmath.sqrt(sol[2] + sol[0] ** 2 + sol[1] ** 2)


def circle_kasa_plane(points: _Points, repeated: bool = False) -> _Fields:
    """Kasa circle (minimise ``sum (|q - c|^2 - R^2)^2``) of the points projected on the svd plane
    (``repeated``: a point given twice counts twice instead of being refused)."""
    _check_points(points, repeated=repeated)
    c, e1, e2, uv = _plane_frame(points, repeated)
    c2, r = _kasa_2d(uv)
    return {"center": _add(c, _add(_scale(c2[0], e1), _scale(c2[1], e2))), "radius": r}


def circle_geometric_plane(points: _Points, max_iter: int = 500, repeated: bool = False) -> _Fields:
    """Orthogonal least-squares circle (minimise ``sum (|q - c| - R)^2``) in the svd plane.

    Gauss-Newton from the Kasa circle at working precision until the step is below
    ``10^-(dps-5)`` of the radius; ValueError if that does not happen. ``repeated``: a point given
    twice counts twice instead of being refused.
    """
    _check_points(points, repeated=repeated)
    c0, e1, e2, uv = _plane_frame(points, repeated)
    c, r = _geometric_2d(uv, max_iter)
    return {"center": _add(c0, _add(_scale(c[0], e1), _scale(c[1], e2))), "radius": r}


CLASSICAL_VARIANTS = ("sphere_plane_eq1", "sphere_plane_svd", "sphere_center", "kasa_plane",
                      "geometric_plane", "circumcircle_first3", "circumcircle_last3")
"""Names as in :data:`rotref.circle.CLASSICAL_VARIANTS`."""


def classical_circle(points: _Points, variant: str) -> _Fields:
    """Classical space circle under a named reading: ``{'center', 'radius'}`` (the readings fitted in the
    svd plane by least squares, :data:`rotref.spec.LSQ_REPEATS`, count a point given twice twice)."""
    repeated = variant in spec.LSQ_REPEATS["classical_circle"]
    pts = _check_points(points, repeated=repeated)
    plane_svd(points, repeated)  # refuses collinear input
    if variant == "sphere_plane_eq1":
        return circle_sphere_plane(points, "eq1")
    if variant == "sphere_plane_svd":
        return circle_sphere_plane(points, "svd")
    if variant == "sphere_center":
        s, R = sphere_fit(points)
        return {"center": s, "radius": R}
    if variant == "kasa_plane":
        return circle_kasa_plane(points, repeated)
    if variant == "geometric_plane":
        return circle_geometric_plane(points, repeated=repeated)
    if variant == "circumcircle_first3":
        return circle_three_points(points[:3])
    if variant == "circumcircle_last3":
        return circle_three_points(points[-3:])
    raise ValueError(f"unknown classical variant {variant!r}")


# ----------------------------------------------------------------------------------------------
# bisectors, meeting point, radius (Section II-B-2 to II-B-4, eqs. 3-8)

def bisectors(points: _Points, normal: _Vec, through: str = "midpoint") -> _Fields:
    """Perpendicular bisectors of adjacent chords: ``{'points', 'directions'}`` (unit directions)."""
    pts = _check_points(points, 2)
    n = _v(normal)
    if through not in ("midpoint", "first_point"):
        raise ValueError(f"through must be 'midpoint' or 'first_point', got {through!r}")
    out_p, out_d = [], []
    for a, b in zip(pts[:-1], pts[1:]):
        d = _cross(_sub(b, a), n)
        out_d.append(_unit(d, "bisector direction (chord parallel to the normal)"))
        out_p.append(_scale(mpf(1) / 2, _add(a, b)) if through == "midpoint" else a)
    return {"points": out_p, "directions": out_d}


def line_distances(center: _Vec, line_points: _Points, directions: _Points) -> list[mpf]:
    """Distances from ``center`` to each line (eq. 5)."""
    o = _v(center)
    out = []
    for p, d in zip(_pts(line_points), _pts(directions)):
        u = _unit(d, "direction")
        r = _sub(o, p)
        out.append(_norm(_sub(r, _scale(_dot(r, u), u))))
    return out


def meeting_point_squared(line_points: _Points, directions: _Points, weights: _Vec | None = None) -> list[mpf]:
    """Point minimising the weighted sum of squared distances to the lines (eq. 8 squared)."""
    P, D = _pts(line_points), _pts(directions)
    w = [mpf(1)] * len(P) if weights is None else _v(weights)
    if len(P) < 2 or len(P) != len(D) or len(w) != len(P):
        raise ValueError("need at least two lines, with one direction and one weight per line")
    if any(x < 0 for x in w) or sum(w) == 0:
        raise ValueError("weights must be non-negative and not all zero")
    A = [[mpf(0)] * 3 for _ in range(3)]
    rhs = [mpf(0)] * 3
    for p, d, wg in zip(P, D, w):
        u = _unit(d, "direction")
        proj = [[(1 if j == k else 0) - u[j] * u[k] for k in range(3)] for j in range(3)]
        for j in range(3):
            for k in range(3):
                A[j][k] += wg * proj[j][k]
            rhs[j] += wg * _dot(proj[j], p)
    try:
        return _solve(A, rhs, "meeting point")
    except ValueError:
        raise ValueError("parallel lines: the meeting point is not determined") from None


def _sum_terms(o: Sequence[mpf], P: Sequence[Sequence[mpf]], U: Sequence[Sequence[mpf]], w: Sequence[mpf],
               skip: int | None = None) -> tuple[mpf, list[mpf], list[list[mpf]]] | None:
    """Value, gradient and Hessian of ``sum_g w_g d_g(o)`` over the lines other than ``skip``."""
    val, grad = mpf(0), [mpf(0)] * 3
    hess = [[mpf(0)] * 3 for _ in range(3)]
    for g, (p, u, wg) in enumerate(zip(P, U, w)):
        if g == skip or wg == 0:
            continue
        q = _sub(o, p)
        r = _sub(q, _scale(_dot(q, u), u))
        d = _norm(r)
        if d == 0:
            return None
        val += wg * d
        for j in range(3):
            grad[j] += wg * r[j] / d
            for k in range(3):
                proj = (1 if j == k else 0) - u[j] * u[k]
                hess[j][k] += wg * (proj - r[j] * r[k] / (d * d)) / d
    return val, grad, hess


def _line_minimum(P: Sequence[Sequence[mpf]], U: Sequence[Sequence[mpf]], w: Sequence[mpf], g: int, t0: mpf,
                  scale: mpf, tol: mpf, max_iter: int = 400) -> mpf | None:
    """Minimiser along line g of the other lines' weighted distances (convex in t): safeguarded
    Newton on the derivative inside a bracket where it changes sign; None if it cannot be found."""
    p, u = P[g], U[g]

    def deriv(t: mpf) -> tuple[mpf, mpf] | None:
        terms = _sum_terms(_add(p, _scale(t, u)), P, U, w, skip=g)
        if terms is None:
            return None
        _, grad, hess = terms
        hu = [sum((hess[j][k] * u[k] for k in range(3)), mpf(0)) for j in range(3)]
        return _dot(grad, u), _dot(u, hu)

    lo, hi, step = t0, t0, scale
    dlo = deriv(lo)
    if dlo is None:
        return None
    if dlo[0] == 0:
        return t0
    direction = -1 if dlo[0] > 0 else 1
    for _ in range(200):  # expand until the derivative changes sign
        hi = t0 + direction * step
        dhi = deriv(hi)
        if dhi is None:
            return None
        if (dhi[0] > 0) != (dlo[0] > 0):
            break
        step *= 2
    else:
        return None
    if lo > hi:
        lo, hi = hi, lo
    t = (lo + hi) / 2
    for _ in range(max_iter):
        d = deriv(t)
        if d is None:
            return None
        g1, h1 = d
        if g1 > 0:
            hi = t
        else:
            lo = t
        new = t - g1 / h1 if h1 > 0 else None
        if new is None or not (lo < new < hi):
            new = (lo + hi) / 2
        if abs(new - t) <= tol * scale or hi - lo <= tol * scale:
            return new
        t = new
    return None


def meeting_point_sum(line_points: _Points, directions: _Points, weights: _Vec | None = None,
                      max_iter: int = 200) -> list[mpf]:
    """Point minimising ``sum_g w_g d_g(o)`` (eqs. 4 and 8 as printed: plain distances).

    The objective is convex but not smooth on the lines themselves, where its minimum often lies.
    Certified by candidates: for each line g, the minimiser of the other terms along line g (1-D
    Newton); it is the minimum when the subgradient condition ``|(I - u_g u_g^T) G| <= w_g`` holds, G
    the gradient of the other terms. Otherwise damped Newton in 3-D from the squared meeting point,
    accepted when the gradient vanishes to working precision away from every line. ValueError when
    neither certifies a minimum.
    """
    P, U = _pts(line_points), [_unit(d, "direction") for d in _pts(directions)]
    w = [mpf(1)] * len(P) if weights is None else _v(weights)
    start = meeting_point_squared(line_points, directions, weights)
    scale = max([_norm(_sub(a, b)) for a in P for b in P] + [mpf(1)])
    tol = mpf(10) ** (-(mp.dps - 8))
    best = None
    for g, (p, u) in enumerate(zip(P, U)):
        t = _line_minimum(P, U, w, g, _dot(_sub(start, p), u), scale, tol)
        if t is None:
            continue
        o = _add(p, _scale(t, u))
        terms = _sum_terms(o, P, U, w, skip=g)
        if terms is None:
            continue
        val, grad, _ = terms
        perp = _sub(grad, _scale(_dot(grad, u), u))
        if _norm(perp) <= w[g] * (1 - mpf(10) ** -20):
            if best is None or val < best[0]:
                best = (val, o)
    if best is not None:
        return best[1]
    o = start
    for _ in range(max_iter):
        terms = _sum_terms(o, P, U, w)
        if terms is None:
            break
        val, grad, hess = terms
        step = _solve(hess, [-x for x in grad], "sum-of-distances Newton step")
        lam = mpf(1)
        while lam > mpf(10) ** -30:
            trial = _add(o, _scale(lam, step))
            tt = _sum_terms(trial, P, U, w)
            if tt is not None and tt[0] <= val:
                break
            lam /= 2
        o = trial
        if _norm(step) * lam <= tol * scale:
            final = _sum_terms(o, P, U, w)  # None when a failed line search ended on a line
            if final is not None and _norm(final[1]) <= mpf(10) ** (-(mp.dps // 2)) * max(w):
                return o
            break

    raise ValueError("sum-of-distances meeting point could not be certified")


def weighted_radius(points: _Points, center: _Vec, weights: _Vec) -> mpf:
    """Eq. 7: ``sum_g w_g (|o - P_g| + |o - P_{g+1}|) / 2`` with ``w`` normalised to sum 1."""
    pts, o, w = _pts(points), _v(center), _v(weights)
    if len(w) != len(pts) - 1:
        raise ValueError("need one weight per adjacent pair of points")
    total = sum(w)
    if any(x < 0 for x in w) or total == 0:
        raise ValueError("weights must be non-negative and not all zero")
    return sum((wg / total * (_norm(_sub(o, a)) + _norm(_sub(o, b))) / 2
                for wg, a, b in zip(w, pts[:-1], pts[1:])), mpf(0))


EQUAL_WEIGHT_VARIANTS = {
    "geometric": {"plane": "svd", "through": "midpoint", "radius_weights": "equal"},
    "midpoint_squared_eq6": {"plane": "svd", "through": "midpoint", "radius_weights": "distance"},
    "as_printed": {"plane": "eq1", "through": "first_point", "objective": "sum", "radius_weights": "distance"},
    "midpoint_squared_eq6_feet": {"plane": "svd", "through": "midpoint", "radius_weights": "distance",
                                  "radius_from": "line_points"},
}
"""Named readings (as in :data:`rotref.circle.EQUAL_WEIGHT_VARIANTS`); objective ``squared`` unless given."""


def equal_weight(points: _Points, variant: str = "midpoint_squared_eq6") -> _Fields:
    """Equal-weight method: centre = squared meeting point of the bisectors (eq. 4 squared), radius
    = eq. 7 with the weights of the variant: ``{'center', 'radius'}``.

    ``radius_weights``: ``equal``; ``distance`` (eq. 6 as printed, ``dd_g / sum dd``);
    ``inverse_distance`` (``dd_g^-1 / sum dd^-1``). When every ``dd_g`` is exactly zero (the lines
    meet) eq. 6 is 0/0 and equal weights are used: every pair radius is then the same, so this is the
    limit of the radius.
    """
    try:
        opts = EQUAL_WEIGHT_VARIANTS[variant]
    except KeyError:
        raise ValueError(f"unknown equal-weight variant {variant!r}") from None
    pts = _check_points(points)
    n = plane_svd(points)["normal"] if opts["plane"] == "svd" else plane_eq1(points)["normal"]
    lines = bisectors(points, n, opts["through"])
    if opts.get("objective", "squared") == "sum":
        o = meeting_point_sum(lines["points"], lines["directions"])
    else:
        o = meeting_point_squared(lines["points"], lines["directions"])
    dd = line_distances(o, lines["points"], lines["directions"])
    rule = opts["radius_weights"]
    if rule == "equal" or all(x == 0 for x in dd):
        w = [mpf(1)] * (len(pts) - 1)
    elif rule == "distance":
        w = dd
    else:
        if any(x == 0 for x in dd):
            raise ValueError("a bisector passes exactly through the centre: inverse weight undefined")
        w = [1 / x for x in dd]
    if opts.get("radius_from", "points") == "line_points":  # distances to the bisectors' own points
        total = sum(w)
        radius = sum((wg / total * _norm(_sub(o, p)) for wg, p in zip(w, _pts(lines["points"]))), mpf(0))
        return {"center": o, "radius": radius}
    return {"center": o, "radius": weighted_radius(points, o, w)}


# ----------------------------------------------------------------------------------------------
# camera (Section II-C-2, eqs. 9-13)

DISTORTION_KEYS = ("k1", "k2", "q1", "q2", "s1", "s2")


def distortion_offset(xy: _Points, coefficients: Mapping[str, float], model: str = "printed") -> list[list[mpf]]:
    """Eqs. 10-11 (``printed``) or the Brown model (``brown``): offsets ``[[dx, dy], ...]``."""
    k1, k2, q1, q2, s1, s2 = (mpf(coefficients.get(k, 0)) for k in DISTORTION_KEYS)
    out = []
    for x, y in (_v(p) for p in xy):
        r2 = x * x + y * y
        if model == "printed":
            dx = k1 * x * r2 + q1 * (3 * x * x + y * y) + 2 * q2 * x * y + s1 * r2
            dy = k2 * y * r2 + q2 * (3 * x * x + y * y) + 2 * q1 * x * y + s2 * r2
        elif model == "brown":
            radial = k1 * r2 + k2 * r2 * r2
            dx = x * radial + q1 * (3 * x * x + y * y) + 2 * q2 * x * y + s1 * r2
            dy = y * radial + q2 * (x * x + 3 * y * y) + 2 * q1 * x * y + s2 * r2
        else:
            raise ValueError(f"unknown distortion model {model!r}")
        out.append([dx, dy])
    return out


def undistort_first_order(xy: _Points, coefficients: Mapping[str, float],
                          model: str = "printed") -> list[list[mpf]]:
    """Eqs. 12-13: ``x_A = x_a - delta(x_a)`` (distortion evaluated at the measured point)."""
    return [_sub(_v(p), d) for p, d in zip(xy, distortion_offset(xy, coefficients, model))]


def rotation_matrix(phi: float, omega: float, kappa: float) -> list[list[mpf]]:
    """Rows ``(a1 a2 a3), (b1 b2 b3), (c1 c2 c3)`` of eq. 9 (angles in rad)."""
    p, o, k = mpf(phi), mpf(omega), mpf(kappa)
    sp, cp = mpmath.sin(p), mpmath.cos(p)
    so, co = mpmath.sin(o), mpmath.cos(o)
    sk, ck = mpmath.sin(k), mpmath.cos(k)
    return [
        [cp * ck - sp * so * sk, -cp * sk - sp * so * ck, -sp * co],
        [co * sk, co * ck, -so],
        [sp * ck + cp * so * sk, -sp * sk + cp * so * ck, cp * co],
    ]


def project(points: _Points, position: _Vec, angles: _Vec, focal_length: float, principal_point: _Vec = (0, 0),
            sign: str = "minus") -> list[list[mpf]]:
    """Eq. 9: image coordinates (mm) ``[[x, y], ...]`` of object points."""
    R = rotation_matrix(*angles)
    S = _v(position)
    f = mpf(focal_length)
    if not f > 0:
        raise ValueError("focal length must be positive")
    s = {"minus": -1, "plus": 1, "none": 0}[sign]
    dx, dy = _v(principal_point)
    out = []
    for P in _pts(points):
        d = _sub(P, S)
        u, v, w = (sum((R[r][c] * d[r] for r in range(3)), mpf(0)) for c in range(3))
        if w == 0:
            raise ValueError("point in the plane of the projection centre")
        out.append([-f * u / w + s * dx, -f * v / w + s * dy])
    return out


def _camera(cam: _Camera, sign: str) -> tuple[list[list[mpf]], list[mpf], mpf, list[mpf]]:
    R = rotation_matrix(*cam["angles"])
    f = mpf(cam["focal_length"])
    if not f > 0:
        raise ValueError("focal length must be positive")
    s = {"minus": -1, "plus": 1, "none": 0}[sign]
    pp = _v(cam["principal_point"])
    return R, _v(cam["position"]), f, [s * pp[0], s * pp[1]]


def _model(R: Sequence[Sequence[mpf]], S: Sequence[mpf], f: mpf, pp: Sequence[mpf], X: Sequence[mpf]
           ) -> tuple[list[mpf], list[list[mpf]]]:
    """Image point of ``X`` (eq. 9) and its Jacobian d(x, y)/dX."""
    d = _sub(X, S)
    cols = [[R[r][c] for r in range(3)] for c in range(3)]  # columns of R
    u, v, w = (_dot(col, d) for col in cols)
    if w == 0:
        raise ValueError("point in the plane of the projection centre")
    xy = [-f * u / w + pp[0], -f * v / w + pp[1]]
    jac = [[-f * (cols[0][j] * w - u * cols[2][j]) / (w * w) for j in range(3)],
           [-f * (cols[1][j] * w - v * cols[2][j]) / (w * w) for j in range(3)]]
    return xy, jac


def intersect(image_points: _Points, cameras: Sequence[_Camera], sign: str = "minus", max_iter: int = 100,
              start: _Vec | None = None) -> _Fields:
    """Forward intersection: the object point minimising the sum of squared image residuals.

    Model: eq. 9 per photo, ``x = -f u / w + s dx`` with ``s`` from ``sign`` (``minus``: -1, as
    printed). Start: the least-squares meeting point of the photos' rays through the measured image
    points (each ray ``S + t R (x - s dx, y - s dy, -f)``); then Gauss-Newton with the analytic
    Jacobian until the step is below ``10^-(dps-5)`` of the base length. Returns ``{'point'}``.
    ``start`` replaces the rays' meeting point as the first iterate.
    """
    if len(cameras) < 2 or len(image_points) != len(cameras):
        raise ValueError("need at least two photos and one image point per photo")
    cams = [_camera(c, sign) for c in cameras]
    obs = _pts2(image_points)
    origins, dirs = [], []
    for (R, S, f, pp), (x, y) in zip(cams, obs):
        c = [x - pp[0], y - pp[1], -f]
        origins.append(S)
        dirs.append([_dot(R[r], c) for r in range(3)])
    X = meeting_point_squared(origins, dirs) if start is None else _v(start)
    base = max(_norm(_sub(a, b)) for a in origins for b in origins) or mpf(1)
    for _ in range(max_iter):
        JTJ = [[mpf(0)] * 3 for _ in range(3)]
        JTr = [mpf(0)] * 3
        for (R, S, f, pp), o in zip(cams, obs):
            xy, J = _model(R, S, f, pp, X)
            r = [o[0] - xy[0], o[1] - xy[1]]
            for j in range(3):
                JTr[j] += J[0][j] * r[0] + J[1][j] * r[1]
                for k in range(3):
                    JTJ[j][k] += J[0][j] * J[0][k] + J[1][j] * J[1][k]
        step = _solve(JTJ, JTr, "intersection")
        X = _add(X, step)
        if max(abs(t) for t in step) <= mpf(10) ** (-(mp.dps - 5)) * base:
            return {"point": X}
    raise ValueError("forward intersection did not converge")


def canonical_angles(angles: _Vec) -> list[mpf]:
    """The same rotation with ``phi, kappa`` in ``(-pi, pi]`` and ``omega`` in ``[-pi/2, pi/2]``
    (``(phi, omega, kappa)`` and ``(phi + pi, pi - omega, kappa + pi)`` give the same matrix)."""
    phi, omega, kappa = (mpf(a) for a in angles)
    pi = mp.pi
    omega = (omega + pi) % (2 * pi) - pi
    if abs(omega) > pi / 2:
        phi, kappa = phi + pi, kappa + pi
        omega = (pi if omega > 0 else -pi) - omega
    phi = pi - (pi - phi) % (2 * pi)
    kappa = pi - (pi - kappa) % (2 * pi)
    return [phi, omega, kappa]


def _matmul(A: Sequence[Sequence[mpf]], B: Sequence[Sequence[mpf]]) -> list[list[mpf]]:
    return [[sum((A[i][k] * B[k][j] for k in range(3)), mpf(0)) for j in range(3)] for i in range(3)]


def _rotation_factors(phi: mpf, omega: mpf, kappa: mpf) -> tuple[list[list[mpf]], list[list[list[mpf]]]]:
    """``R = R_y(phi) R_x(omega) R_z(kappa)`` (equal to the entries of eq. 9) and dR/d(phi, omega, kappa)."""
    sp, cp = mpmath.sin(phi), mpmath.cos(phi)
    so, co = mpmath.sin(omega), mpmath.cos(omega)
    sk, ck = mpmath.sin(kappa), mpmath.cos(kappa)
    z, o = mpf(0), mpf(1)
    Ry, dRy = [[cp, z, -sp], [z, o, z], [sp, z, cp]], [[-sp, z, -cp], [z, z, z], [cp, z, -sp]]
    Rx, dRx = [[o, z, z], [z, co, -so], [z, so, co]], [[z, z, z], [z, -so, -co], [z, co, -so]]
    Rz, dRz = [[ck, -sk, z], [sk, ck, z], [z, z, o]], [[-sk, -ck, z], [ck, -sk, z], [z, z, z]]
    R = _matmul(_matmul(Ry, Rx), Rz)
    dR = [_matmul(_matmul(dRy, Rx), Rz), _matmul(_matmul(Ry, dRx), Rz), _matmul(_matmul(Ry, Rx), dRz)]
    return R, dR


def _resection_rows(params: Sequence[mpf], obj: Sequence[Sequence[mpf]], f: mpf, pp: Sequence[mpf]
                    ) -> tuple[list[list[mpf]], list[list[mpf]]]:
    """Model image points and the Jacobian rows d(x, y)/d(X_S, Y_S, Z_S, phi, omega, kappa)."""
    S, ang = params[:3], params[3:]
    R, dR = _rotation_factors(*ang)
    xy_all, rows = [], []
    for X in obj:
        d = _sub(X, S)
        uvw = [sum((R[r][c] * d[r] for r in range(3)), mpf(0)) for c in range(3)]
        duvw = [[sum((D[r][c] * d[r] for r in range(3)), mpf(0)) for c in range(3)] for D in dR]
        u, v, w = uvw
        if w == 0:
            raise ValueError("control point in the plane of the projection centre")
        xy_all.append([-f * u / w + pp[0], -f * v / w + pp[1]])
        for c, num in ((0, u), (1, v)):
            # d(-f num / w): position part = +f (R[:, c] w - num R[:, 2]) / w^2 (d/dS = -d/dX)
            pos = [f * (R[j][c] * w - num * R[j][2]) / (w * w) for j in range(3)]
            angs = [-f * (du[c] * w - num * du[2]) / (w * w) for du in duvw]
            rows.append(pos + angs)
    return xy_all, rows


def resect(object_points: _Points, image_points: _Points, focal_length: float, principal_point: _Vec,
           initial: _Vec, sign: str = "minus", max_iter: int = 200) -> _Fields:
    """Space resection of one photo: the exterior orientation minimising the sum of squared image
    residuals of the control points (eq. 9), by Gauss-Newton with the analytic Jacobian from
    ``initial`` = (X_S, Y_S, Z_S, phi, omega, kappa) until the step is below ``10^-(dps-5)``
    (position relative to the control points' spread). Returns ``{'position', 'angles'}`` with the
    angles reduced by :func:`canonical_angles`.
    """
    obj = _check_points(object_points)
    obs = _pts2(image_points)
    if len(obs) != len(obj):
        raise ValueError("one image point per control point is needed")
    _, _, f, pp = _camera({"position": [0, 0, 0], "angles": [0, 0, 0], "focal_length": focal_length,
                           "principal_point": principal_point}, sign)
    p = _v(initial)
    spread = max(_norm(_sub(a, b)) for a in obj for b in obj)
    tol = mpf(10) ** (-(mp.dps - 5))
    for _ in range(max_iter):
        xy, rows = _resection_rows(p, obj, f, pp)
        res = [o[c] - m[c] for o, m in zip(obs, xy) for c in range(2)]
        JTJ = [[sum((r[a] * r[b] for r in rows), mpf(0)) for b in range(6)] for a in range(6)]
        JTr = [sum((r[a] * e for r, e in zip(rows, res)), mpf(0)) for a in range(6)]
        step = _solve(JTJ, JTr, "resection")
        p = [x + d for x, d in zip(p, step)]
        if all(abs(d) <= tol * spread for d in step[:3]) and all(abs(d) <= tol for d in step[3:]):
            return {"position": p[:3], "angles": canonical_angles(p[3:])}
    raise ValueError("space resection did not converge")


def _pts2(xy: _Points) -> list[list[mpf]]:
    out = [_v(p) for p in xy]
    if any(len(p) != 2 or not all(mpmath.isfinite(t) for t in p) for p in out):
        raise ValueError("image points must be finite (x, y) pairs")
    return out


# ----------------------------------------------------------------------------------------------
# the field's standard circle fits (Kasa, Pratt, Taubin, Hyper, geometric), 2D and 3D in-plane

FIT_METHODS = ("kasa", "pratt", "taubin", "hyper", "geometric")
"""Names as in :mod:`rotref.estimators`."""


def _check_points_2d(points: _Points) -> tuple[list[mpf], list[list[mpf]]]:
    pts = [_v(p) for p in points]
    if len(pts) < 3:
        raise ValueError(f"need at least 3 points, got {len(pts)}")
    for p in pts:
        if len(p) != 2:
            raise ValueError("points must have 2 coordinates")
        if not all(mpmath.isfinite(x) for x in p):
            raise ValueError("points contain NaN or infinite values")
    if len({tuple(p) for p in pts}) < 3:  # a point given twice counts twice (least squares is defined)
        raise ValueError("need at least 3 distinct points")
    n = len(pts)
    c = [sum((p[j] for p in pts), mpf(0)) / n for j in range(2)]
    q = [_sub(p, c) for p in pts]
    sxx = sum((x * x for x, _ in q), mpf(0))
    syy = sum((y * y for _, y in q), mpf(0))
    sxy = sum((x * y for x, y in q), mpf(0))
    half, root = (sxx + syy) / 2, mpmath.sqrt(((sxx - syy) / 2) ** 2 + sxy * sxy)
    if half + root == 0 or (half - root) <= mpf(10) ** (-(mp.dps - 5)) * (half + root):
        raise ValueError("collinear points: no circle is determined")
    return c, q


def _circle_of(a: Sequence[mpf]) -> tuple[list[mpf], mpf]:
    A, B, C, D = a
    big = max(abs(x) for x in a)
    if abs(A) <= mpf(10) ** (-(mp.dps - 10)) * big:
        raise ValueError("the algebraic fit is a line (infinite radius)")
    disc = B * B + C * C - 4 * A * D
    if disc <= 0:
        raise ValueError("the fitted conic is not a real circle")
    return [-B / (2 * A), -C / (2 * A)], mpmath.sqrt(disc) / (2 * abs(A))


def _constrained(q: Sequence[Sequence[mpf]], kind: str) -> tuple[list[mpf], mpf]:
    """Pratt / Hyper on centred 2D points: ``min a^T M a`` s.t. ``a^T N a = 1`` (generalised eigenproblem)."""
    rows = [[x * x + y * y, x, y, mpf(1)] for x, y in q]
    M = mpmath.matrix([[sum((r[j] * r[k] for r in rows), mpf(0)) for k in range(4)] for j in range(4)])
    zbar = sum((r[0] for r in rows), mpf(0)) / len(rows)
    if kind == "pratt":
        N = [[0, 0, 0, -2], [0, 1, 0, 0], [0, 0, 1, 0], [-2, 0, 0, 0]]
    else:  # hyper: 2 N_Taubin - N_Pratt on centred data
        N = [[8 * zbar, 0, 0, 2], [0, 1, 0, 0], [0, 0, 1, 0], [2, 0, 0, 0]]
    N = mpmath.matrix(N)
    evals, evecs = mpmath.eig(mpmath.inverse(N) * M)
    scale = max(abs(x) for x in M)
    best = None
    for j, lam in enumerate(evals):
        if abs(mpmath.im(lam)) > mpf(10) ** (-(mp.dps - 10)) * scale:
            continue
        a = [mpmath.re(evecs[i, j]) for i in range(4)]
        norm = sum((a[i] * N[i, k] * a[k] for i in range(4) for k in range(4)), mpf(0))
        if norm <= 0:
            continue
        a = [x / mpmath.sqrt(norm) for x in a]
        eta = sum((a[i] * M[i, k] * a[k] for i in range(4) for k in range(4)), mpf(0))
        if best is None or eta < best[0]:
            best = (eta, a)
    if best is None:
        raise ValueError(f"{kind} fit: no admissible eigenvector")
    return _circle_of(best[1])


def _taubin(q: Sequence[Sequence[mpf]]) -> tuple[list[mpf], mpf]:
    """Taubin on centred 2D points: ``D = -A mean(z)``, then the smallest eigenvector of the 3x3
    scatter of ``((z - mean z) / (2 sqrt(mean z)), x, y)``."""
    z = [x * x + y * y for x, y in q]
    zbar = sum(z, mpf(0)) / len(z)
    root = 2 * mpmath.sqrt(zbar)
    rows = [[(zk - zbar) / root, x, y] for zk, (x, y) in zip(z, q)]
    S = mpmath.matrix([[sum((r[j] * r[k] for r in rows), mpf(0)) for k in range(3)] for j in range(3)])
    evals, evecs = mpmath.eigsy(S)
    j = min(range(3), key=lambda i: evals[i])
    a0, b, c = (evecs[i, j] for i in range(3))
    A = a0 / root
    return _circle_of([A, b, c, -zbar * A])


def _geometric_2d(q: Sequence[Sequence[mpf]], max_iter: int = 500,
                  start: tuple[Sequence[mpf], mpf] | None = None) -> tuple[list[mpf], mpf]:
    """Gauss-Newton for ``min sum (|q - c| - R)^2`` from ``start`` (default: the Kasa circle)."""
    c, r = _kasa_2d(q) if start is None else (list(start[0]), mpf(start[1]))
    for _ in range(max_iter):
        J, res = [], []
        for p in q:
            d = [p[0] - c[0], p[1] - c[1]]
            dist = mpmath.sqrt(d[0] ** 2 + d[1] ** 2)
            res.append(dist - r)
            J.append([-d[0] / dist, -d[1] / dist, mpf(-1)])
        JTJ = [[sum((row[j] * row[k] for row in J), mpf(0)) for k in range(3)] for j in range(3)]
        JTr = [-sum((row[j] * e for row, e in zip(J, res)), mpf(0)) for j in range(3)]
        step = _solve(JTJ, JTr, "geometric circle")
        c = [c[0] + step[0], c[1] + step[1]]
        r = r + step[2]
        if max(abs(x) for x in step) <= mpf(10) ** (-(mp.dps - 5)) * abs(r):
            return c, r
    raise ValueError("geometric circle: Gauss-Newton did not converge")


def _fit_centred(q: Sequence[Sequence[mpf]], method: str) -> tuple[list[mpf], mpf]:
    if method == "kasa":
        return _kasa_2d(q)
    if method in ("pratt", "hyper"):
        return _constrained(q, method)
    if method == "taubin":
        return _taubin(q)
    if method == "geometric":
        return _geometric_2d(q)
    raise ValueError(f"unknown circle fit {method!r}")


def fit_objective(q: _Points, center: _Vec, radius: float, method: str) -> mpf | None:
    """The certified objective of a fit at its solution: Kasa ``sum (|q - c|^2 - R^2)^2``, geometric
    ``sum (|q - c| - R)^2``; None for the constrained algebraic fits."""
    if method == "kasa":
        return sum(((_norm(_sub(p, center)) ** 2 - radius ** 2) ** 2 for p in q), mpf(0))
    if method == "geometric":
        return sum(((_norm(_sub(p, center)) - radius) ** 2 for p in q), mpf(0))
    return None


def circle_fit_2d(points: _Points, method: str) -> _Fields:
    """A standard fit of 2D points: ``{'center': [x, y], 'radius'}``."""
    c, q = _check_points_2d(points)
    centre, r = _fit_centred(q, method)
    return {"center": _add(c, centre), "radius": r}


def circle_fit(points: _Points, method: str) -> _Fields:
    """A standard fit of 3D points in their total-least-squares plane: ``{'center', 'radius'}`` (a point
    given twice counts twice)."""
    _check_points(points, repeated=True)
    c, e1, e2, uv = _plane_frame(points, repeated=True)
    centre, r = _fit_centred(uv, method)
    return {"center": _add(c, _add(_scale(centre[0], e1), _scale(centre[1], e2))), "radius": r}


def objective(stage: str, variant: str, inputs: Mapping[str, Any], dps: int = DIGITS) -> mpf | None:
    """Certified objective (residual sum of squares) of a fit's solution, or None when it has none."""
    method = {"kasa_plane": "kasa", "geometric_plane": "geometric"}.get(variant, variant) \
        if stage in ("classical_circle", "circle_fit", "circle_fit_2d") else None
    if method not in ("kasa", "geometric"):
        return None
    with mpmath.workdps(dps):
        out = evaluate(stage, variant, inputs, dps)
        if stage == "circle_fit_2d":
            return fit_objective(_pts2(inputs["points"]), out["center"], out["radius"], method)
        c, e1, e2, uv = _plane_frame(inputs["points"], repeated=True)  # the repeated-point test ran in evaluate
        d = _sub(out["center"], c)
        return fit_objective(uv, [_dot(d, e1), _dot(d, e2)], out["radius"], method)


# ----------------------------------------------------------------------------------------------
# bisector weights (eqs. 12-15, reading 'as_printed') and the weighted iteration (Fig. 9, 'record')

def _angle(u: Sequence[mpf], v: Sequence[mpf]) -> mpf:
    nu, nv = _norm(u), _norm(v)
    if nu == 0 or nv == 0:
        raise ValueError("a direction has zero length (coincident image points)")
    return abs(mpmath.atan2(u[0] * v[1] - u[1] * v[0], _dot(u, v)))


def bisector_weights(images: Sequence[_Points], cameras: Sequence[_Camera], coefficients: Mapping[str, float],
                     center: _Vec) -> _Fields:
    """Weights ``QL_g`` (eq. 15) and offsets ``DOO_gt`` (eq. 14 as the base of Fig. 8's triangle)."""
    if len(images) != len(cameras) or not images:
        raise ValueError("need one camera per photo")
    doo = []
    for img, cam in zip(images, cameras):
        a = _pts2(img)
        if len(a) < 3:
            raise ValueError(f"need at least 3 points, got {len(a)}")
        ideal = undistort_first_order(a, coefficients, "printed")
        h1 = [_scale(mpf(1) / 2, _add(p, q)) for p, q in zip(a[:-1], a[1:])]
        H1 = [_scale(mpf(1) / 2, _add(p, q)) for p, q in zip(ideal[:-1], ideal[1:])]
        o2 = project([center], cam["position"], cam["angles"], cam["focal_length"], cam["principal_point"],
                     "minus")[0]
        row = []
        for h, H in zip(h1, H1):
            measured = _sub(o2, h)
            row.append(2 * _norm(measured) * mpmath.sin(_angle(_sub(h, H), measured) / 2))
        doo.append(row)
    total = [sum((r[g] for r in doo), mpf(0)) for g in range(len(doo[0]))]
    if any(t == 0 for t in total):
        raise ValueError("a bisector has zero offset in every photo: its reciprocal weight is infinite")
    raw = [1 / t for t in total]
    s = sum(raw)
    return {"weights": [x / s for x in raw], "offsets": doo}


def weighted_iteration(points: _Points, images: Sequence[_Points], cameras: Sequence[_Camera],
                       coefficients: Mapping[str, float], center: _Vec, threshold: float,
                       max_iterations: float) -> _Fields:
    """Fig. 9 under the record's readings: ``{'center', 'radius', 'qdyd', 'loop'}`` of the chosen loop.

    Loop k takes the weights QL_g from the previous centre o_{k-1} (the start for k = 1), moves the
    centre to the squared meeting point o_k with those weights, and measures QDYD_k = sum_g QL_g(o_{k-1})
    d_g(o_k) with the same (old) weights and the new centre's distances."""
    out = _iteration_record(points, images, cameras, coefficients, center, threshold, max_iterations)
    return {k: out[k] for k in ("center", "radius", "qdyd", "loop")}


def _iteration_record(points: _Points, images: Sequence[_Points], cameras: Sequence[_Camera],
                      coefficients: Mapping[str, float], center: _Vec, threshold: float,
                      max_iterations: float) -> _Fields:
    """The chosen loop of :func:`weighted_iteration` with its ``objective``, sum_g QL_g(o_{k-1}) d_g(o_k)^2."""
    _check_points(points)
    n = plane_svd(points)["normal"]
    lines = bisectors(points, n, "midpoint")
    feet, dirs = lines["points"], lines["directions"]
    o = _v(center)
    records = []
    for k in range(1, int(max_iterations) + 1):
        w = bisector_weights(images, cameras, coefficients, o)["weights"]
        o = meeting_point_squared(feet, dirs, w)
        dd = line_distances(o, feet, dirs)
        qdyd = sum((wg * d for wg, d in zip(w, dd)), mpf(0))
        w6 = dd if any(d != 0 for d in dd) else [mpf(1)] * len(dd)
        total = sum(w6)
        radius = sum((wg / total * _norm(_sub(o, p)) for wg, p in zip(w6, feet)), mpf(0))
        objective = sum((wg * d * d for wg, d in zip(w, dd)), mpf(0))
        records.append({"center": o, "radius": radius, "qdyd": qdyd, "loop": mpf(k), "objective": objective})
        if qdyd <= threshold:
            break
    else:
        return min(records, key=lambda r: r["qdyd"])
    return records[-1]


# ----------------------------------------------------------------------------------------------
# dispatch used by rotref.vectors: (stage, variant, inputs) -> expected (dict of mpf trees)

def _plane(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return plane_svd(inp["points"], repeated=True) if variant == "svd" else plane_eq1(inp["points"])


def _classical(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return classical_circle(inp["points"], variant)


def _bisectors(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return bisectors(inp["points"], inp["normal"], through=variant)


def _meeting(variant: str, inp: Mapping[str, Any]) -> _Fields:
    fn = meeting_point_squared if variant == "squared" else meeting_point_sum
    return {"center": fn(inp["line_points"], inp["directions"], inp.get("weights"))}


def _radius(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return {"radius": weighted_radius(inp["points"], inp["center"], inp["weights"])}


def _equal(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return equal_weight(inp["points"], variant)


def _distortion(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return {"delta": distortion_offset(inp["xy"], inp["coefficients"], variant),
            "undistorted": undistort_first_order(inp["xy"], inp["coefficients"], variant)}


def _projection(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return {"image": project(inp["points"], inp["position"], inp["angles"], inp["focal_length"],
                             inp["principal_point"], variant)}


def _intersection(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return intersect(inp["image_points"], inp["cameras"], variant)


def _resection(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return resect(inp["object_points"], inp["image_points"], inp["focal_length"], inp["principal_point"],
                  inp["initial"], variant)


def _circle_fit(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return circle_fit(inp["points"], variant)


def _circle_fit_2d(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return circle_fit_2d(inp["points"], variant)


def _weighting(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return bisector_weights(inp["images"], inp["cameras"], inp["coefficients"], inp["center"])


def _iteration(variant: str, inp: Mapping[str, Any]) -> _Fields:
    return weighted_iteration(inp["points"], inp["images"], inp["cameras"], inp["coefficients"], inp["center"],
                              inp["threshold"], inp["max_iterations"])


STAGES = {
    "plane": _plane,
    "classical_circle": _classical,
    "bisectors": _bisectors,
    "meeting_point": _meeting,
    "weighted_radius": _radius,
    "equal_weight": _equal,
    "distortion": _distortion,
    "projection": _projection,
    "intersection": _intersection,
    "resection": _resection,
    "circle_fit": _circle_fit,
    "circle_fit_2d": _circle_fit_2d,
    "weighting": _weighting,
    "iteration": _iteration,
}
"""stage -> function(variant, inputs) -> expected; the stages and their variants are those of
:data:`rotref.spec.STAGES` (the registry)."""


def evaluate(stage: str, variant: str, inputs: Mapping[str, Any], dps: int = DIGITS) -> _Fields:

    """Expected values of one vector at ``dps`` significant digits (dict of nested mpf lists)."""
    try:
        fn = STAGES[stage]
    except KeyError:
        raise ValueError(f"unknown stage {stage!r}") from None
    if variant not in spec.variants(stage):
        raise ValueError(f"unknown variant {variant!r} of stage {stage!r}")
    with mpmath.workdps(dps):
        return fn(variant, inputs)


# ----------------------------------------------------------------------------------------------
# certified objectives, residual standard deviations and degrees of freedom (NIST StRD style), and
# near / far start values of the iterative groups, all at the certified solution


def _residual_stage(stage: str, variant: str, inputs: Mapping[str, Any], out: _Fields
                    ) -> tuple[list[mpf], int | None] | None:
    """What a fit minimises at its solution ``out``: (the terms, the degrees of freedom). The objective is
    the sum of the squared terms when the degrees of freedom are given (least squares), else the sum of
    the terms (a sum of distances). None for a stage or variant that minimises nothing."""
    if stage == "plane":
        pts = _pts(inputs["points"])
        if variant == "svd":
            n, off = out["normal"], out["offset"]
            return [_dot(n, q) + off for q in pts], len(pts) - 3
        a = out["coefficients"]
        return [_dot(a, q) + 1 for q in pts], len(pts) - 3
    if stage == "classical_circle":
        pts = _pts(inputs["points"])
        if variant.startswith("sphere"):
            try:
                sc, R = sphere_fit(inputs["points"])
            except ValueError:  # exactly coplanar: the whole family of spheres has the in-plane Kasa value
                c, e1, e2, uv = _plane_frame(inputs["points"])
                c2, r2 = _kasa_2d(uv)
                return [_norm(_sub(q, c2)) ** 2 - r2 ** 2 for q in uv], len(pts) - 3
            return [_norm(_sub(q, sc)) ** 2 - R ** 2 for q in pts], len(pts) - 4
        if variant in ("kasa_plane", "geometric_plane"):
            method = "kasa" if variant == "kasa_plane" else "geometric"
            return _in_plane_terms(inputs["points"], out, method), len(pts) - 3
        return None
    if stage == "meeting_point":
        d = line_distances(out["center"], inputs["line_points"], inputs["directions"])
        w = [mpf(1)] * len(d) if inputs.get("weights") is None else _v(inputs["weights"])
        if variant == "squared":
            return [mpmath.sqrt(wg) * x for wg, x in zip(w, d)], 2 * len(d) - 3
        return [wg * x for wg, x in zip(w, d)], None
    if stage == "equal_weight":
        opts = EQUAL_WEIGHT_VARIANTS[variant]
        n = plane_svd(inputs["points"])["normal"] if opts["plane"] == "svd" else plane_eq1(inputs["points"])["normal"]
        lines = bisectors(inputs["points"], n, opts["through"])
        d = line_distances(out["center"], lines["points"], lines["directions"])
        return d, (None if opts.get("objective") == "sum" else len(d) - 2)
    if stage == "intersection":
        res = []
        for xy, cam in zip(_pts2(inputs["image_points"]), inputs["cameras"]):
            m = project([out["point"]], cam["position"], cam["angles"], cam["focal_length"], cam["principal_point"],
                        variant)[0]
            res += [xy[0] - m[0], xy[1] - m[1]]
        return res, len(res) - 3
    if stage == "resection":
        model = project(inputs["object_points"], out["position"], out["angles"], inputs["focal_length"],
                        inputs["principal_point"], variant)
        res = [o[c] - m[c] for o, m in zip(_pts2(inputs["image_points"]), model) for c in range(2)]
        return res, len(res) - 6
    if stage in ("circle_fit", "circle_fit_2d"):
        return _in_plane_terms(inputs["points"], out, variant), len(inputs["points"]) - 3
    if stage == "iteration":
        rec = _iteration_record(inputs["points"], inputs["images"], inputs["cameras"], inputs["coefficients"],
                                inputs["center"], inputs["threshold"], inputs["max_iterations"])
        return [mpmath.sqrt(rec["objective"])], len(inputs["points"]) - 3
    return None


def _in_plane_terms(points: _Points, out: _Fields, method: str) -> list[mpf]:
    """The terms a standard circle fit minimises at its solution, in the points' plane (2D points as given).

    kasa ``|q - c|^2 - R^2``; geometric ``|q - c| - R``; the constrained algebraic fits the algebraic
    distance ``A |q|^2 + B x + C y + D = A (|q - c|^2 - R^2)`` under their normalisation: Pratt
    ``4 A^2 R^2 = 1``, Taubin ``4 A^2 mean |q - c|^2 = 1``, Hyper ``4 A^2 (2 mean |q - c|^2 - R^2) = 1``."""
    if len(points[0]) == 2:
        q, c = _pts2(points), list(out["center"])
    else:
        c0, e1, e2, q = _plane_frame(points, repeated=True)  # the repeated-point test ran in evaluate
        d = _sub(out["center"], c0)
        c = [_dot(d, e1), _dot(d, e2)]
    R = mpf(out["radius"])
    dist = [_norm(_sub(p, c)) for p in q]
    alg = [x * x - R * R for x in dist]
    if method == "kasa":
        return alg
    if method == "geometric":
        return [x - R for x in dist]
    mean = sum((x * x for x in dist), mpf(0)) / len(dist)
    norm = {"pratt": 4 * R * R, "taubin": 4 * mean, "hyper": 4 * (2 * mean - R * R)}[method]
    return [t / mpmath.sqrt(norm) for t in alg]


def certified_objective(stage: str, variant: str, inputs: Mapping[str, Any], dps: int = DIGITS
                        ) -> dict[str, Any] | None:
    """``{'objective', 'dof'}`` (and ``'residual_sd'`` = sqrt(objective / dof) for a least-squares fit with
    dof > 0) at the certified solution, or None for a group that minimises nothing."""
    with mpmath.workdps(dps):
        out = evaluate(stage, variant, inputs, dps)
        found = _residual_stage(stage, variant, inputs, out)
        if found is None:
            return None
        terms, dof = found
        if dof is None:
            return {"objective": sum(terms, mpf(0))}
        # as many residuals as parameters: the solution interpolates, and the objective is exactly 0
        rss = sum((t * t for t in terms), mpf(0)) if dof > 0 else mpf(0)
        cert: dict[str, Any] = {"objective": rss, "dof": dof}
        if dof > 0:
            cert["residual_sd"] = mpmath.sqrt(rss / dof)
        return cert


ITERATIVE_GROUPS = {
    "classical_circle": ("geometric_plane",), "circle_fit": ("geometric",), "circle_fit_2d": ("geometric",),
    "meeting_point": ("sum",), "equal_weight": ("as_printed",), "intersection": ("minus", "plus", "none"),
    "resection": ("minus", "plus", "none"),
}
"""The groups solved by iteration, which carry near and far start values (:func:`start_values`)."""

_FAR = (mpf("0.5"), mpf("0.25"), mpf("0.1"))
"""The far start's relative distances, tried in turn until the reference solver reaches the certified
minimum from it."""


START_RULE = (
    "Circles: the centre moved in the plane along the first in-plane axis (2D: along (1, -1)/sqrt 2) by 0.01 R "
    "(near) or f R (far), the radius times 1.01 or 1 + f. Intersection: the point moved along (1, -1, 1)/sqrt 3 "
    "by 1e-3 (near) or f (far) times its distance from the nearest projection centre. Resection: near = the "
    "input 'initial'; far = 'initial' with the position moved along (1, -1, 1)/sqrt 3 by f/10 of the control "
    "points' largest distance apart and every angle by f/10 rad. Sum-of-distances meeting points (convex: "
    "every start reaches the minimum): the centre moved along (1, -1, 1)/sqrt 3 by 0.01 (near) or 1 (far) "
    "times the root-mean-square distance of the line points from it. f is the first of 0.5, 0.25, 0.1 from "
    "which rotref.highprec's Gauss-Newton reaches the certified minimum."
)
"""How :func:`start_values` chooses the starts (the vector file's header carries it)."""


def _close(a: Sequence[mpf], b: Sequence[mpf], scale: mpf) -> bool:
    return all(abs(x - y) <= mpf(10) ** (-(mp.dps - 10)) * scale for x, y in zip(a, b))


def start_values(stage: str, variant: str, inputs: Mapping[str, Any], dps: int = DIGITS) -> dict[str, Any] | None:
    """Near and far starts of an iterative group (:data:`ITERATIVE_GROUPS`), shaped like the output
    fields, by :data:`START_RULE`; None for any other group."""
    if variant not in ITERATIVE_GROUPS.get(stage, ()):
        return None
    with mpmath.workdps(dps):
        out = evaluate(stage, variant, inputs, dps)
        diag = [1 / mpmath.sqrt(3), -1 / mpmath.sqrt(3), 1 / mpmath.sqrt(3)]
        if stage in ("classical_circle", "circle_fit", "circle_fit_2d"):
            R = out["radius"]
            flat = len(inputs["points"][0]) == 2
            if flat:
                axis = [1 / mpmath.sqrt(2), -1 / mpmath.sqrt(2)]
                q, c_in = _pts2(inputs["points"]), list(out["center"])
            else:
                c0, e1, e2, q = _plane_frame(inputs["points"], repeated=True)
                axis = e1
                d = _sub(out["center"], c0)
                c_in = [_dot(d, e1), _dot(d, e2)]

            def moved(f: mpf) -> _Fields:
                return {"center": _add(out["center"], _scale(f * R, axis)), "radius": R * (1 + f)}

            def reaches(f: mpf) -> bool:
                start = ([c_in[0] + f * R / mpmath.sqrt(2), c_in[1] - f * R / mpmath.sqrt(2)] if flat
                         else [c_in[0] + f * R, c_in[1]], R * (1 + f))
                try:
                    c, r = _geometric_2d(q, start=start)
                except ValueError:
                    return False
                return _close(c + [r], c_in + [R], R)

            near = moved(mpf("0.01"))
            far = next((moved(f) for f in _FAR if reaches(f)), None)
        elif stage == "intersection":
            X = out["point"]
            D = min(_norm(_sub(X, _v(c["position"]))) for c in inputs["cameras"])
            near = {"point": _add(X, _scale(D / 1000, diag))}
            far = None
            for f in _FAR:
                start = _add(X, _scale(f * D, diag))
                try:
                    got = intersect(inputs["image_points"], inputs["cameras"], variant, start=start)["point"]
                except ValueError:
                    continue
                if _close(got, X, D):
                    far = {"point": start}
                    break
        elif stage == "resection":
            ini = _v(inputs["initial"])
            near = {"position": ini[:3], "angles": ini[3:]}
            obj = _pts(inputs["object_points"])
            spread = max(_norm(_sub(a, b)) for a in obj for b in obj)
            far = None
            for f in _FAR:
                start = _add(ini[:3], _scale(f / 10 * spread, diag)) + [a + f / 10 for a in ini[3:]]
                try:
                    got = resect(inputs["object_points"], inputs["image_points"], inputs["focal_length"],
                                 inputs["principal_point"], start, variant)
                except ValueError:
                    continue
                if _close(got["position"], out["position"], spread) and _close(got["angles"], out["angles"], mpf(1)):
                    far = {"position": start[:3], "angles": start[3:]}
                    break
        else:  # convex sums of distances
            if stage == "meeting_point":
                P = _pts(inputs["line_points"])
            else:
                opts = EQUAL_WEIGHT_VARIANTS[variant]
                n = (plane_svd(inputs["points"]) if opts["plane"] == "svd" else plane_eq1(inputs["points"]))["normal"]
                P = _pts(bisectors(inputs["points"], n, opts["through"])["points"])
            o = out["center"]
            rms = mpmath.sqrt(sum((_norm(_sub(p, o)) ** 2 for p in P), mpf(0)) / len(P))
            near, far = {"center": _add(o, _scale(rms / 100, diag))}, {"center": _add(o, _scale(rms, diag))}
        if far is None:
            raise ValueError(f"{stage}/{variant}: no far start reaches the certified minimum")
        return {"near": near, "far": far}

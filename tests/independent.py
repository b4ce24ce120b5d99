"""A second implementation of every stage of data/vectors.json, written from the specification text only.

Test-support module (no rotref import): what it was written from is the test groups' model texts in
the vector file (``testGroups[].model``: model, formula, conventions, refusals), the same texts as the
book's Specification chapter and ``python -m rotref vectors --schemas``. It is the "careful outside
implementer" of issue 18: double precision, closed forms where the text gives one, scipy's
``least_squares`` with its finite-difference Jacobian at tight stopping tolerances for the iterative
least-squares stages, and a non-smooth-aware method for sums of distances.

``results(doc, **options)`` answers every vector of a vector file (a refusal as ``{"error": ...}``);
the options select the weaker readings issue 18 reports (scipy's default stopping, a 1-D bounded
minimiser for the sum of distances, the spec's naive meeting-point formula) so that the tests can
reproduce those failures.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy import optimize

__all__ = ["results", "answer", "Options", "DEFAULT", "reduce_angles", "rotation"]

NON_FINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
TIGHT = 1e-15
EPS = np.finfo(float).eps


class Options(dict):
    """Solver choices: ``lsq`` keyword arguments for least_squares, ``sum_method`` ('exact' | 'bounded'),
    ``meeting`` ('centred' | 'naive')."""


DEFAULT = Options(lsq=dict(method="lm", ftol=TIGHT, xtol=TIGHT, gtol=TIGHT, max_nfev=20000),
                  sum_method="exact", meeting="centred")


def decode(tree: Any) -> Any:
    if isinstance(tree, list):
        return [decode(t) for t in tree]
    if isinstance(tree, dict):
        return {k: decode(v) for k, v in tree.items()}
    if isinstance(tree, str):
        return NON_FINITE.get(tree, tree)
    return tree


def arr(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=float)


# --------------------------------------------------------------------------------------------------
# refusals shared by the point-set stages (thresholds are this implementer's choice)

def refuse_points(p: np.ndarray, minimum: int = 3, repeats: bool = False) -> None:
    """The point-set refusals; ``repeats``: the least-squares fits, whose refusals read "fewer than 3
    distinct points" instead of "two points equal" (a point given twice counts twice)."""
    if len(p) < minimum:
        raise ValueError(f"fewer than {minimum} points")
    if not np.all(np.isfinite(p)):
        raise ValueError("a NaN or infinite coordinate")
    if repeats:
        if len(np.unique(p, axis=0)) < 3:
            raise ValueError("fewer than 3 distinct points")
    else:
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
        if np.any(d[np.triu_indices(len(p), 1)] == 0):
            raise ValueError("two points equal")
    s = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
    if s[1] <= 1e-12 * s[0]:
        raise ValueError("all points on one line")


# --------------------------------------------------------------------------------------------------
# planes (plane/svd, plane/eq1) and the sign rule

def sign_rule(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    r = p - p.mean(axis=0)
    s = np.cross(r[:-1], r[1:]).sum(axis=0)
    return -n if s @ n < 0 else n


def plane_svd(p: np.ndarray) -> tuple[np.ndarray, float]:
    c = p.mean(axis=0)
    r = p - c
    n = np.linalg.svd(r)[2][2]
    n = sign_rule(p, n)
    return n, float(-n @ c)


def plane_eq1(p: np.ndarray) -> np.ndarray:
    """(a, b, c) of a X + b Y + c Z + 1 = 0 in least squares; refuses a plane through the origin."""
    n, off = plane_svd(p)
    scale = np.abs(p).max()
    if abs(off) <= 1e-12 * scale:
        raise ValueError("a plane through the origin (D = 1 cannot represent it)")
    coef = np.linalg.lstsq(p, -np.ones(len(p)), rcond=None)[0]
    # one step of iterative refinement (the residual in double)
    coef = coef + np.linalg.lstsq(p, -np.ones(len(p)) - p @ coef, rcond=None)[0]
    return coef


def plane_stage(variant: str, inp: dict) -> dict:
    p = arr(inp["points"])
    refuse_points(p, repeats=variant == "svd")
    if variant == "svd":
        n, off = plane_svd(p)
        return {"normal": n, "offset": off}
    coef = plane_eq1(p)
    return {"coefficients": coef, "normal": sign_rule(p, coef / np.linalg.norm(coef))}


# --------------------------------------------------------------------------------------------------
# circles in 2D: Kasa, Pratt, Taubin, Hyper (generalised eigenproblems), geometric (least squares)

def kasa_2d(q: np.ndarray) -> tuple[np.ndarray, float]:
    m = q.mean(axis=0)
    x = q - m
    a = np.column_stack([2 * x, np.ones(len(x))])
    b = (x * x).sum(axis=1)
    sol = np.linalg.lstsq(a, b, rcond=None)[0]
    sol = sol + np.linalg.lstsq(a, b - a @ sol, rcond=None)[0]
    c = sol[:2]
    return c + m, math.sqrt(sol[2] + c @ c)


def algebraic_2d(q: np.ndarray, kind: str) -> tuple[np.ndarray, float]:
    """min a^T M a subject to a^T N a = 1 (Pratt, Taubin, Hyper), centred and scaled coordinates."""
    m = q.mean(axis=0)
    x = q - m
    s = math.sqrt((x * x).sum(axis=1).mean())
    x = x / s
    zz = (x * x).sum(axis=1)
    z = np.column_stack([zz, x, np.ones(len(x))])
    pratt = np.array([[0, 0, 0, -2], [0, 1, 0, 0], [0, 0, 1, 0], [-2, 0, 0, 0]], dtype=float)
    mz, mx, my = zz.mean(), x[:, 0].mean(), x[:, 1].mean()
    taubin = np.array([[4 * mz, 2 * mx, 2 * my, 0], [2 * mx, 1, 0, 0], [2 * my, 0, 1, 0], [0, 0, 0, 0]])
    n_mat = {"pratt": pratt, "taubin": taubin, "hyper": 2 * taubin - pratt}[kind]
    # M = Z^T Z = V S^2 V^T = Y^2 with Y = V S V^T; for b = Y a the problem M a = eta N a becomes
    # Y^-1 N Y^-1 b = (1 / eta) b (Chernov's trick, no squared matrix): the smallest non-negative eta
    # is the largest positive eigenvalue
    _, sv, vt = np.linalg.svd(z)
    if len(z) < 4 or sv[-1] <= 1e-12 * sv[0]:  # the points are on a circle (three points): eta = 0
        a = vt[3]
    else:
        yinv = vt.T @ np.diag(1 / sv) @ vt
        w, vecs = np.linalg.eigh(yinv @ n_mat @ yinv)
        a = yinv @ vecs[:, int(np.argmax(w))]
    a_, b_, c_, d_ = a
    center = np.array([-b_ / (2 * a_), -c_ / (2 * a_)])
    radius = math.sqrt(b_ * b_ + c_ * c_ - 4 * a_ * d_) / (2 * abs(a_))
    return center * s + m, radius * s


def geometric_2d(q: np.ndarray, opts: Options) -> tuple[np.ndarray, float]:
    m = q.mean(axis=0)
    x = q - m
    c0, r0 = kasa_2d(x)

    def res(t: np.ndarray) -> np.ndarray:
        return np.hypot(x[:, 0] - t[0], x[:, 1] - t[1]) - t[2]

    sol = optimize.least_squares(res, np.array([c0[0], c0[1], r0]), **opts["lsq"])
    return sol.x[:2] + m, float(sol.x[2])


def circle_2d(q: np.ndarray, method: str, opts: Options) -> tuple[np.ndarray, float]:
    if method == "kasa":
        return kasa_2d(q)
    if method == "geometric":
        return geometric_2d(q, opts)
    return algebraic_2d(q, method)


def circle_fit_2d_stage(variant: str, inp: dict, opts: Options) -> dict:
    p = arr(inp["points"])
    refuse_points(p, repeats=True)
    c, r = circle_2d(p, variant, opts)
    return {"center": c, "radius": r}


def in_plane(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """origin (centroid), basis (2, 3) of the TLS plane, in-plane coordinates (n, 2)."""
    c = p.mean(axis=0)
    basis = np.linalg.svd(p - c)[2][:2]
    return c, basis, (p - c) @ basis.T


def circle_fit_stage(variant: str, inp: dict, opts: Options) -> dict:
    p = arr(inp["points"])
    refuse_points(p, repeats=True)
    c, basis, q = in_plane(p)
    cc, r = circle_2d(q, variant, opts)
    return {"center": c + cc @ basis, "radius": r}


# --------------------------------------------------------------------------------------------------
# classical circle: sphere of eq. 2 and its cuts; circumcircles

def sphere(p: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The linearised sphere fit; None for coplanar points (the sphere is not determined)."""
    m = p.mean(axis=0)
    x = p - m
    sv = np.linalg.svd(x, compute_uv=False)
    if sv[2] <= 1e-12 * sv[0]:
        return None
    a = np.column_stack([2 * x, np.ones(len(x))])
    b = (x * x).sum(axis=1)
    sol = np.linalg.lstsq(a, b, rcond=None)[0]
    sol = sol + np.linalg.lstsq(a, b - a @ sol, rcond=None)[0]
    s = sol[:3]
    return s + m, math.sqrt(sol[3] + s @ s)


def circumcircle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    u, v = b - a, c - a
    w = np.cross(u, v)
    o = a + np.cross((u @ u) * v - (v @ v) * u, w) / (2 * (w @ w))
    return o, float(np.linalg.norm(o - a))


def classical_stage(variant: str, inp: dict, opts: Options) -> dict:
    p = arr(inp["points"])
    refuse_points(p, repeats=variant in ("kasa_plane", "geometric_plane"))
    if variant in ("circumcircle_first3", "circumcircle_last3"):
        a, b, c = p[:3] if variant == "circumcircle_first3" else p[-3:]
        s = np.linalg.svd(np.array([b - a, c - a]), compute_uv=False)
        if s[1] <= 1e-12 * s[0]:
            raise ValueError("all points on one line")
        o, r = circumcircle(a, b, c)
        return {"center": o, "radius": r}
    if variant in ("kasa_plane", "geometric_plane"):
        c, basis, q = in_plane(p)
        cc, r = circle_2d(q, variant.split("_")[0], opts)
        return {"center": c + cc @ basis, "radius": r}
    if len(p) < 4:
        raise ValueError("fewer than 4 points")
    sph = sphere(p)
    if variant == "sphere_center":
        if sph is None:
            raise ValueError("coplanar points (the sphere is not determined)")
        return {"center": sph[0], "radius": sph[1]}
    if variant == "sphere_plane_eq1":
        u = plane_eq1(p)
    if sph is None:  # exactly coplanar: every sphere of the family cuts the plane in the Kasa circle
        c, basis, q = in_plane(p)
        cc, r = kasa_2d(q)
        return {"center": c + cc @ basis, "radius": r}
    s, big_r = sph
    if variant == "sphere_plane_svd":
        n, off = plane_svd(p)
        h = n @ s + off
    else:
        nu = np.linalg.norm(u)
        n = u / nu
        h = (u @ s + 1) / nu
    if abs(h) > big_r:
        raise ValueError("a sphere that does not reach the plane")
    return {"center": s - h * n, "radius": math.sqrt((big_r - h) * (big_r + h))}


# --------------------------------------------------------------------------------------------------
# bisectors, meeting points, radius

def bisectors(p: np.ndarray, n: np.ndarray, through: str) -> tuple[np.ndarray, np.ndarray]:
    chord = p[1:] - p[:-1]
    if np.any(np.all(chord == 0, axis=1)):
        raise ValueError("two adjacent points equal")
    d = np.cross(chord, n)
    norm = np.linalg.norm(d, axis=1)
    if np.any(norm <= 1e-14 * np.linalg.norm(chord, axis=1)):
        raise ValueError("a chord parallel to the normal")
    pts = (p[:-1] + p[1:]) / 2 if through == "midpoint" else p[:-1].copy()
    return pts, d / norm[:, None]


def bisectors_stage(variant: str, inp: dict) -> dict:
    pts, dirs = bisectors(arr(inp["points"]), arr(inp["normal"]), variant)
    return {"points": pts, "directions": dirs}


def line_distances(o: np.ndarray, pts: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    r = o - pts
    return np.linalg.norm(r - np.sum(r * dirs, axis=1)[:, None] * dirs, axis=1)


def check_lines(pts: np.ndarray, dirs: np.ndarray, w: np.ndarray) -> np.ndarray:
    if len(pts) < 2:
        raise ValueError("fewer than 2 lines")
    if np.any(w < 0) or not np.any(w > 0):
        raise ValueError("negative or all-zero weights")
    u = dirs / np.linalg.norm(dirs, axis=1)[:, None]
    active = u[w > 0]
    if np.all(np.linalg.norm(np.cross(active[0], active), axis=1) <= 1e-12):
        raise ValueError("parallel lines")
    return u


def complement(u: np.ndarray) -> np.ndarray:
    """(m, 2, 3): two orthonormal vectors perpendicular to each unit u (I - u u^T = V^T V, formed without
    the cancellation of I - u u^T when the lines are nearly parallel)."""
    return np.linalg.svd(u[:, None, :])[2][:, 1:, :]


def meeting_squared(pts: np.ndarray, u: np.ndarray, w: np.ndarray, naive: bool = False) -> np.ndarray:
    """min_o sum_g w_g d_g(o)^2. 'naive': the specification's normal equations
    sum_g w_g (I - u u^T) o = sum_g w_g (I - u u^T) p_g as printed; otherwise d_g(o) = |V_g (o - p_g)|
    with V_g an orthonormal basis of the plane perpendicular to u_g, stacked and solved by least
    squares, relative to the weighted mean of the p_g."""
    if naive:
        a = np.zeros((3, 3))
        b = np.zeros(3)
        for wg, ug, pg in zip(w, u, pts):
            proj = np.eye(3) - np.outer(ug, ug)
            a += wg * proj
            b += wg * proj @ pg
        return np.linalg.solve(a, b)
    keep = w > 0
    pts, u, w = pts[keep], u[keep], w[keep]
    ref = (w[:, None] * pts).sum(axis=0) / w.sum()
    v = complement(u) * np.sqrt(w)[:, None, None]
    a = v.reshape(-1, 3)
    b = np.einsum("mij,mj->mi", v, pts - ref).ravel()
    o = np.linalg.lstsq(a, b, rcond=None)[0]
    o = o + np.linalg.lstsq(a, b - a @ o, rcond=None)[0]
    return o + ref


def _sum_objective(o: np.ndarray, pts: np.ndarray, u: np.ndarray, w: np.ndarray) -> float:
    return float(w @ line_distances(o, pts, u))


def _perp(o: np.ndarray, pts: np.ndarray, u: np.ndarray) -> np.ndarray:
    r = o - pts
    return r - np.sum(r * u, axis=1)[:, None] * u


def _gradient_others(o: np.ndarray, g: int, pts: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The gradient of sum_{h != g} w_h d_h at o (the terms with d_h = 0 left out: their subgradient)."""
    r = _perp(o, pts, u)
    d = np.linalg.norm(r, axis=1)
    keep = (np.arange(len(pts)) != g) & (d > 0) & (w > 0)
    return (w[keep, None] * r[keep] / d[keep, None]).sum(axis=0)


def _min_on_line(g: int, pts: np.ndarray, u: np.ndarray, w: np.ndarray) -> tuple[float, np.ndarray]:
    """The minimum of the (convex) sum of distances restricted to line g: bisection on the sign of its
    slope sum_h w_h r_h . u_g / d_h (monotone, exact to rounding in every term; a kink is a jump of
    the slope through 0, found the same way), down to adjacent doubles."""
    base, dirg = pts[g], u[g]

    def slope(t: float) -> float:
        return float(_gradient_others(base + t * dirg, g, pts, u, w) @ dirg)

    ref = float(np.abs(pts).max()) + 1.0
    lo, hi = -ref, ref
    while slope(lo) > 0 and abs(lo) < 1e15 * ref:
        lo *= 2
    while slope(hi) < 0 and abs(hi) < 1e15 * ref:
        hi *= 2
    for _ in range(2000):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if slope(mid) < 0:
            lo = mid
        else:
            hi = mid
    o = base + 0.5 * (lo + hi) * dirg
    # optimality off the line: the other terms' pull perpendicular to u_g must not exceed w_g
    grad = _gradient_others(o, g, pts, u, w)
    pull = np.linalg.norm(grad - (grad @ dirg) * dirg)
    return pull / w[g], o


def meeting_sum(pts: np.ndarray, u: np.ndarray, w: np.ndarray, method: str) -> np.ndarray:
    """min sum_g w_g d_g(o): the minimum of a convex sum of distances to lines. 'exact': on each line
    the restricted minimum by bisection on the slope, kept when it is a minimum in space (the
    subgradient condition: the other lines' pull across the line is at most its weight); otherwise
    (no line holds the minimum) a Weiszfeld (iteratively reweighted) iteration. 'bounded': a bounded
    1-D minimiser along each line, the best kept (what reaches only about sqrt(eps))."""
    start = meeting_squared(pts, u, np.where(w > 0, 1.0, 0.0))
    if method == "bounded":
        best = None
        for g in range(len(pts)):
            if w[g] == 0:
                continue
            t0 = float((start - pts[g]) @ u[g])
            span = max(1.0, float(np.abs(pts).max()))
            r = optimize.minimize_scalar(lambda t: _sum_objective(pts[g] + t * u[g], pts, u, w),
                                         bounds=(t0 - span, t0 + span), method="bounded",
                                         options={"xatol": 1e-12})
            if best is None or r.fun < best[0]:
                best = (r.fun, pts[g] + r.x * u[g])
        assert best is not None
        return best[1]
    cands = [_min_on_line(g, pts, u, w) for g in range(len(pts)) if w[g] > 0]
    ratio, o = min(cands, key=lambda c: c[0])
    if ratio <= 1:
        return o
    o = start
    for _ in range(10000):  # Weiszfeld for lines
        d = line_distances(o, pts, u)
        new = meeting_squared(pts, u, w / np.maximum(d, 1e-300))
        if np.all(np.abs(new - o) <= 4 * EPS * np.maximum(1.0, np.abs(o))):
            return new
        o = new
    return o


def meeting_stage(variant: str, inp: dict, opts: Options) -> dict:
    pts, dirs = arr(inp["line_points"]), arr(inp["directions"])
    w = arr(inp["weights"]) if inp.get("weights") is not None else np.ones(len(pts))
    u = check_lines(pts, dirs, w)
    if variant == "squared":
        return {"center": meeting_squared(pts, u, w, naive=opts["meeting"] == "naive")}
    return {"center": meeting_sum(pts, u, w, opts["sum_method"])}


def radius_eq7(p: np.ndarray, o: np.ndarray, w: np.ndarray) -> float:
    if len(w) != len(p) - 1:
        raise ValueError("a weight count other than n - 1")
    if np.any(w < 0) or not np.any(w > 0):
        raise ValueError("negative or all-zero weights")
    d = np.linalg.norm(p - o, axis=1)
    return float((w / w.sum()) @ ((d[:-1] + d[1:]) / 2))


def weighted_radius_stage(variant: str, inp: dict) -> dict:
    return {"radius": radius_eq7(arr(inp["points"]), arr(inp["center"]), arr(inp["weights"]))}


def eq6_weights(dd: np.ndarray) -> np.ndarray:
    if np.all(dd == 0):
        return np.full(len(dd), 1 / len(dd))
    return dd / dd.sum()


def equal_weight_stage(variant: str, inp: dict, opts: Options) -> dict:
    p = arr(inp["points"])
    refuse_points(p)
    if variant == "as_printed":
        coef = plane_eq1(p)
        n = sign_rule(p, coef / np.linalg.norm(coef))
        pts, u = bisectors(p, n, "first_point")
        o = meeting_sum(pts, u, np.ones(len(pts)), opts["sum_method"])
    else:
        n, _ = plane_svd(p)
        pts, u = bisectors(p, n, "midpoint")
        o = meeting_squared(pts, u, np.ones(len(pts)), naive=opts["meeting"] == "naive")
    if variant == "geometric":
        return {"center": o, "radius": radius_eq7(p, o, np.ones(len(p) - 1))}
    qo = eq6_weights(line_distances(o, pts, u))
    if variant == "midpoint_squared_eq6_feet":
        mids = (p[:-1] + p[1:]) / 2
        return {"center": o, "radius": float(qo @ np.linalg.norm(o - mids, axis=1))}
    return {"center": o, "radius": radius_eq7(p, o, qo)}


# --------------------------------------------------------------------------------------------------
# camera: rotation, projection, distortion

def rotation(phi: float, omega: float, kappa: float) -> np.ndarray:
    cp, sp, co, so, ck, sk = (math.cos(phi), math.sin(phi), math.cos(omega), math.sin(omega),
                              math.cos(kappa), math.sin(kappa))
    ry = np.array([[cp, 0, -sp], [0, 1, 0], [sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, co, -so], [0, so, co]])
    rz = np.array([[ck, -sk, 0], [sk, ck, 0], [0, 0, 1]])
    return ry @ rx @ rz


SIGN = {"minus": -1.0, "plus": 1.0, "none": 0.0}


def project(x: np.ndarray, position: np.ndarray, angles: np.ndarray, f: float, pp: np.ndarray,
            sign: float) -> np.ndarray:
    uvw = (x - position) @ rotation(*angles)  # (R^T (X - X_S))^T
    w = uvw[..., 2]
    return np.stack([-f * uvw[..., 0] / w + sign * pp[0], -f * uvw[..., 1] / w + sign * pp[1]], axis=-1)


def projection_stage(variant: str, inp: dict) -> dict:
    f = float(inp["focal_length"])
    if not f > 0:
        raise ValueError("f <= 0")
    x, pos, ang = arr(inp["points"]), arr(inp["position"]), arr(inp["angles"])
    w = ((x - pos) @ rotation(*ang))[:, 2]
    if np.any(w == 0):
        raise ValueError("a point with w = 0")
    return {"image": project(x, pos, ang, f, arr(inp["principal_point"]), SIGN[variant])}


def distortion(xy: np.ndarray, k: dict, model: str) -> np.ndarray:
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    if model == "printed":
        dx = k["k1"] * x * r2 + k["q1"] * (3 * x * x + y * y) + 2 * k["q2"] * x * y + k["s1"] * r2
        dy = k["k2"] * y * r2 + k["q2"] * (3 * x * x + y * y) + 2 * k["q1"] * x * y + k["s2"] * r2
    else:
        radial = k["k1"] * r2 + k["k2"] * r2 * r2
        dx = x * radial + k["q1"] * (3 * x * x + y * y) + 2 * k["q2"] * x * y + k["s1"] * r2
        dy = y * radial + k["q2"] * (x * x + 3 * y * y) + 2 * k["q1"] * x * y + k["s2"] * r2
    return np.column_stack([dx, dy])


def distortion_stage(variant: str, inp: dict) -> dict:
    xy = arr(inp["xy"])
    d = distortion(xy, inp["coefficients"], variant)
    return {"delta": d, "undistorted": xy - d}


# --------------------------------------------------------------------------------------------------
# photogrammetry: intersection and resection in least squares

def cam(c: dict) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    return arr(c["position"]), arr(c["angles"]), float(c["focal_length"]), arr(c["principal_point"])


def intersection(images: np.ndarray, cameras: list[dict], sign: float, opts: Options) -> np.ndarray:
    if len(cameras) < 2:
        raise ValueError("fewer than 2 photos")
    if not np.all(np.isfinite(images)):
        raise ValueError("non-finite image points")
    cams = [cam(c) for c in cameras]
    # start: the squared meeting point of the rays (x - s dx, y - s dy, -f) in object space
    pts, dirs = [], []
    for (pos, ang, f, pp), xy in zip(cams, images):
        d = rotation(*ang) @ np.array([xy[0] - sign * pp[0], xy[1] - sign * pp[1], -f])
        pts.append(pos)
        dirs.append(d / np.linalg.norm(d))
    x0 = meeting_squared(np.array(pts), np.array(dirs), np.ones(len(pts)))

    def res(x: np.ndarray) -> np.ndarray:
        return np.concatenate([project(x, pos, ang, f, pp, sign) - xy
                               for (pos, ang, f, pp), xy in zip(cams, images)])

    return optimize.least_squares(res, x0, **opts["lsq"]).x


def intersection_stage(variant: str, inp: dict, opts: Options) -> dict:
    return {"point": intersection(arr(inp["image_points"]), inp["cameras"], SIGN[variant], opts)}


def reduce_angles(a: np.ndarray) -> np.ndarray:
    """omega in [-pi/2, pi/2], phi and kappa in (-pi, pi]: (phi, omega, kappa) ~ (phi+pi, pi-omega, kappa+pi)."""
    def wrap(t: float) -> float:
        t = math.remainder(t, 2 * math.pi)
        return math.pi if t == -math.pi else t

    phi, omega, kappa = (wrap(float(t)) for t in a)
    if abs(omega) > math.pi / 2:
        phi, omega, kappa = wrap(phi + math.pi), wrap(math.pi - omega), wrap(kappa + math.pi)
    return np.array([phi, omega, kappa])


def resection_stage(variant: str, inp: dict, opts: Options) -> dict:
    obj, img = arr(inp["object_points"]), arr(inp["image_points"])
    if len(obj) != len(img):
        raise ValueError("image and object point counts differ")
    if len(obj) < 3:
        raise ValueError("fewer than 3 control points")
    f, pp, sign = float(inp["focal_length"]), arr(inp["principal_point"]), SIGN[variant]

    def res(t: np.ndarray) -> np.ndarray:
        return (project(obj, t[:3], t[3:], f, pp, sign) - img).ravel()

    t = optimize.least_squares(res, arr(inp["initial"]), **opts["lsq"]).x
    return {"position": t[:3], "angles": reduce_angles(t[3:])}


# --------------------------------------------------------------------------------------------------
# weighting (eqs. 12-15) and the weighted iteration (Fig. 9, eq. 16)

def weights_of(images: np.ndarray, cameras: list[dict], coef: dict, center: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    p, n, _ = images.shape
    if n < 3:
        raise ValueError("fewer than 3 points")
    offsets = np.zeros((p, n - 1))
    for t in range(p):
        pos, ang, f, pp = cam(cameras[t])
        a = images[t]
        if np.any(np.all(a[1:] == a[:-1], axis=1)):
            raise ValueError("coincident image points")
        ideal = a - distortion(a, coef, "printed")
        h1 = (a[:-1] + a[1:]) / 2
        big_h1 = (ideal[:-1] + ideal[1:]) / 2
        o2 = project(center, pos, ang, f, pp, -1.0)
        e1 = h1 - big_h1
        e2 = o2 - h1
        leg = np.linalg.norm(e2, axis=1)
        n1 = np.linalg.norm(e1, axis=1)
        # the base of the isosceles triangle, 2 L sin(theta / 2) = | L e1/|e1| - e2 | (no angle needed)
        with np.errstate(invalid="ignore", divide="ignore"):
            base = np.linalg.norm(leg[:, None] * e1 / n1[:, None] - e2, axis=1)
        offsets[t] = np.where(n1 == 0, 0.0, base)
    total = offsets.sum(axis=0)
    if np.any(total == 0):
        raise ValueError("a chord with zero offset in every photo")
    inv = 1 / total
    return inv / inv.sum(), offsets


def weighting_stage(variant: str, inp: dict) -> dict:
    w, off = weights_of(arr(inp["images"]), inp["cameras"], inp["coefficients"], arr(inp["center"]))
    return {"weights": w, "offsets": off}


def iteration_stage(variant: str, inp: dict, opts: Options) -> dict:
    p = arr(inp["points"])
    refuse_points(p)
    n, _ = plane_svd(p)
    pts, u = bisectors(p, n, "midpoint")
    mids = (p[:-1] + p[1:]) / 2
    images, cameras, coef = arr(inp["images"]), inp["cameras"], inp["coefficients"]
    center = arr(inp["center"])
    best = None
    for k in range(1, int(inp["max_iterations"]) + 1):
        ql, _ = weights_of(images, cameras, coef, center)
        center = meeting_squared(pts, u, ql, naive=opts["meeting"] == "naive")
        dd = line_distances(center, pts, u)
        qdyd = float(ql @ dd)
        radius = float(eq6_weights(dd) @ np.linalg.norm(center - mids, axis=1))
        out = {"center": center, "radius": radius, "qdyd": qdyd, "loop": k}
        if qdyd <= float(inp["threshold"]):
            return out
        if best is None or qdyd < best["qdyd"]:
            best = out
    assert best is not None
    return best


# --------------------------------------------------------------------------------------------------
# the whole file

STAGES: dict[str, Callable[[str, dict, Options], dict]] = {
    "plane": lambda v, i, o: plane_stage(v, i),
    "classical_circle": classical_stage,
    "bisectors": lambda v, i, o: bisectors_stage(v, i),
    "equal_weight": equal_weight_stage,
    "meeting_point": meeting_stage,
    "weighted_radius": lambda v, i, o: weighted_radius_stage(v, i),
    "distortion": lambda v, i, o: distortion_stage(v, i),
    "projection": lambda v, i, o: projection_stage(v, i),
    "intersection": intersection_stage,
    "resection": resection_stage,
    "circle_fit_2d": circle_fit_2d_stage,
    "circle_fit": circle_fit_stage,
    "weighting": lambda v, i, o: weighting_stage(v, i),
    "iteration": iteration_stage,
}


def _plain(tree: Any) -> Any:
    if isinstance(tree, dict):
        return {k: _plain(v) for k, v in tree.items()}
    if isinstance(tree, np.ndarray):
        return tree.tolist()
    if isinstance(tree, (np.floating, np.integer)):
        return tree.item()
    return tree


def answer(stage: str, variant: str, inputs: dict, opts: Options = DEFAULT) -> dict:
    """One vector's entry: the output fields, or {"error": message} for a refusal."""
    try:
        with np.errstate(all="ignore"):
            out = STAGES[stage](variant, decode(inputs), opts)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return {"error": str(exc) or type(exc).__name__}
    return _plain(out)


def results(doc: dict, opts: Options = DEFAULT, **changes: Any) -> dict:
    """{"results": {id: entry}} for every vector of a vector file."""
    o = Options(opts, **changes)
    return {"results": {v["id"]: answer(v["stage"], v["variant"], v["inputs"], o) for v in doc["vectors"]}}

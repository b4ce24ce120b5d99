"""Compiled (numba) versions of two batch estimators: the bench's measured limit, never the runtime's.

:func:`paper_equal_weight` and :func:`kasa` implement, member by member in compiled loops, the same
screening and arithmetic as :func:`rotref.fits.equal_weight.paper_equal_weight` and
:func:`rotref.fits.inplane.kasa`: the orthogonal plane of the centred points (closed-form smallest
eigenvector of the 3x3 scatter with one Rayleigh-quotient correction, the in-plane axes from the 2x2
projected scatter; cyclic Jacobi where the two smallest eigenvalues are within 1e-3 of the largest,
and the Jacobi refinement on the projected points where the second spread is below 1e-4 of the
first, as :func:`rotref.fits.frame.plane_frame`), the verdicts of
:func:`rotref.fits.frame.core_degeneracy` (repeated points: the gaps along each in-plane axis as the
certificate, in O(n) where the points run monotonically along it, else by sorting; all pairs only
where it fails; collinear points), then the bisector centre (in-plane 2x2
normal equations, mean normal offset of the chord midpoints) with the equal-weight radius of eq. 7, or
the Kasa circle of the normalised plane coordinates. They agree with rotref to about 1e-12 mm
(``tests/test_bench.py``).

Only :mod:`rotref.bench` imports this module, and only when numba is installed: the runtime never
needs numba. Thread count: ``numba.set_num_threads`` before a call (the bench times 1 and 2 threads).

Reason codes (:data:`REASON_CODES`): 0 a good fit, 1 repeated points, 2 collinear points, 3 no real
circle (singular normal equations or a non-finite result).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numba import njit, prange

__all__ = ["REASON_CODES", "paper_equal_weight", "kasa", "set_threads", "reasons_of"]

REASON_CODES = ("", "repeated points", "collinear points", "no real circle")
"""Reason of each code the kernels return (index = code)."""

_RTOL = 1e-9
_REFINE_BELOW = 1e-4
_GAP_BELOW = 1e-3
_CHUNK = 256  # members per work item (workspace allocated once per item)


@njit(cache=False, inline="always")
def _jacobi3(s: Any, v: Any, sweeps: int) -> None:
    """Cyclic Jacobi on the symmetric 3x3 ``s`` (in place), rotations accumulated into ``v`` (columns)."""
    for _ in range(sweeps):
        for p, q in ((0, 1), (0, 2), (1, 2)):
            apq = s[p, q]
            diff = s[q, q] - s[p, p]
            two = apq + apq
            den = abs(diff) + math.hypot(diff, two)
            t = (-two if diff < 0 else two) / (den if den > 0 else 1.0)
            c = 1.0 / math.sqrt(t * t + 1.0)
            sn = t * c
            r = 3 - p - q
            arp, arq = s[r, p], s[r, q]
            s[r, p] = s[p, r] = c * arp - sn * arq
            s[r, q] = s[q, r] = sn * arp + c * arq
            tapq = t * apq
            s[p, p] -= tapq
            s[q, q] += tapq
            s[p, q] = s[q, p] = 0.0
            for k in range(3):
                vkp, vkq = v[k, p], v[k, q]
                v[k, p] = c * vkp - sn * vkq
                v[k, q] = sn * vkp + c * vkq


@njit(cache=False, inline="always")
def _null3(s: Any, lam: float, out: Any) -> float:
    """Unit null vector of ``s - lam I`` from the largest cross product of two of its rows; returns
    its squared length before normalising (0: none)."""
    a0, a1, a2 = s[0, 0] - lam, s[0, 1], s[0, 2]
    b0, b1, b2 = s[1, 0], s[1, 1] - lam, s[1, 2]
    c0, c1, c2 = s[2, 0], s[2, 1], s[2, 2] - lam
    x0, x1, x2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    y0, y1, y2 = a1 * c2 - a2 * c1, a2 * c0 - a0 * c2, a0 * c1 - a1 * c0
    z0, z1, z2 = b1 * c2 - b2 * c1, b2 * c0 - b0 * c2, b0 * c1 - b1 * c0
    nx, ny, nz = x0 * x0 + x1 * x1 + x2 * x2, y0 * y0 + y1 * y1 + y2 * y2, z0 * z0 + z1 * z1 + z2 * z2
    if nx >= ny and nx >= nz:
        w0, w1, w2, nn = x0, x1, x2, nx
    elif ny >= nz:
        w0, w1, w2, nn = y0, y1, y2, ny
    else:
        w0, w1, w2, nn = z0, z1, z2, nz
    if nn > 0:
        inv = 1.0 / math.sqrt(nn)
        out[0], out[1], out[2] = w0 * inv, w1 * inv, w2 * inv
    return nn


@njit(cache=False)
def _frame(d: Any, n: int, f: Any, q: Any, sp: Any, s: Any, t: Any, w: Any, g: Any, e3: Any) -> None:
    """Plane frame of centred points ``d`` (n, 3): rows of ``f`` (3, 3) e1, e2, normal; coordinates
    ``q`` (n, 3); squared spreads ``sp`` (3,), descending. ``s, t, w, g`` (3, 3) and ``e3`` (3,) are
    workspace."""
    for i in range(3):
        for j in range(i, 3):
            acc = 0.0
            for k in range(n):
                acc += d[k, i] * d[k, j]
            s[i, j] = s[j, i] = acc
    a, b, c = s[0, 0], s[1, 1], s[2, 2]
    tr = (a + b + c) / 3.0
    aa, bb, cc = a - tr, b - tr, c - tr
    p2 = (aa * aa + bb * bb + cc * cc + 2.0 * (s[0, 1] ** 2 + s[0, 2] ** 2 + s[1, 2] ** 2)) / 6.0
    ok = p2 > 0
    if ok:
        p = math.sqrt(p2)
        det = (aa * (bb * cc - s[1, 2] * s[1, 2]) - s[0, 1] * (s[0, 1] * cc - s[1, 2] * s[0, 2])
               + s[0, 2] * (s[0, 1] * s[1, 2] - bb * s[0, 2])) / (p2 * p)
        r = min(max(0.5 * det, -1.0), 1.0)
        phi = math.acos(r) / 3.0
        l1 = tr + 2.0 * p * math.cos(phi)
        l3 = tr + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
        l2 = 3.0 * tr - l1 - l3
        ok = (l2 - l3) > _GAP_BELOW * l1 and _null3(s, l3, e3) > 0
        if ok:  # one Rayleigh-quotient correction of the eigenvalue, then the null vector again
            lam = 0.0
            for i in range(3):
                for j in range(3):
                    lam += e3[i] * s[i, j] * e3[j]
            ok = _null3(s, lam, e3) > 0
    if ok:
        # an in-plane pair (a, b = e3 x a), then the principal axes of the projected 2x2 scatter
        k = 0
        if abs(e3[1]) < abs(e3[k]):
            k = 1
        if abs(e3[2]) < abs(e3[k]):
            k = 2
        x0, x1, x2 = 1.0 if k == 0 else 0.0, 1.0 if k == 1 else 0.0, 1.0 if k == 2 else 0.0
        u0, u1, u2 = x1 * e3[2] - x2 * e3[1], x2 * e3[0] - x0 * e3[2], x0 * e3[1] - x1 * e3[0]
        un = 1.0 / math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        u0, u1, u2 = u0 * un, u1 * un, u2 * un
        w0, w1, w2 = e3[1] * u2 - e3[2] * u1, e3[2] * u0 - e3[0] * u2, e3[0] * u1 - e3[1] * u0
        su0 = s[0, 0] * u0 + s[0, 1] * u1 + s[0, 2] * u2
        su1 = s[1, 0] * u0 + s[1, 1] * u1 + s[1, 2] * u2
        su2 = s[2, 0] * u0 + s[2, 1] * u1 + s[2, 2] * u2
        sw0 = s[0, 0] * w0 + s[0, 1] * w1 + s[0, 2] * w2
        sw1 = s[1, 0] * w0 + s[1, 1] * w1 + s[1, 2] * w2
        sw2 = s[2, 0] * w0 + s[2, 1] * w1 + s[2, 2] * w2
        saa = u0 * su0 + u1 * su1 + u2 * su2
        suu = w0 * sw0 + w1 * sw1 + w2 * sw2
        sab = u0 * sw0 + u1 * sw1 + u2 * sw2
        th = 0.5 * math.atan2(2.0 * sab, saa - suu)
        ct, st = math.cos(th), math.sin(th)
        f[0, 0], f[0, 1], f[0, 2] = ct * u0 + st * w0, ct * u1 + st * w1, ct * u2 + st * w2
        f[1, 0], f[1, 1], f[1, 2] = ct * w0 - st * u0, ct * w1 - st * u1, ct * w2 - st * u2
        f[2, 0], f[2, 1], f[2, 2] = e3[0], e3[1], e3[2]
    else:
        _eye(w)
        _jacobi3(s, w, 4)
        _sorted_rows(s, w, f)
    _project(d, n, f, q, sp)
    if not (sp[1] > _REFINE_BELOW * sp[0]) or not (sp[1] >= sp[2]):
        for i in range(3):
            for j in range(i, 3):
                acc = 0.0
                for k in range(n):
                    acc += q[k, i] * q[k, j]
                t[i, j] = t[j, i] = acc
        _eye(w)
        _jacobi3(t, w, 2)
        _sorted_rows(t, w, g)   # g rows: the new axes in the old frame's coordinates
        for r in range(3):
            for i in range(3):
                s[r, i] = g[r, 0] * f[0, i] + g[r, 1] * f[1, i] + g[r, 2] * f[2, i]
        f[:, :] = s
        _project(d, n, f, q, sp)
        # keep the frame sorted by the recomputed spreads
        for i, j in ((0, 1), (1, 2), (0, 1)):
            if sp[j] > sp[i]:
                sp[i], sp[j] = sp[j], sp[i]
                for m in range(3):
                    f[i, m], f[j, m] = f[j, m], f[i, m]
                for k in range(n):
                    q[k, i], q[k, j] = q[k, j], q[k, i]
    # right-handed
    cx = f[0, 1] * f[1, 2] - f[0, 2] * f[1, 1]
    cy = f[0, 2] * f[1, 0] - f[0, 0] * f[1, 2]
    cz = f[0, 0] * f[1, 1] - f[0, 1] * f[1, 0]
    if cx * f[2, 0] + cy * f[2, 1] + cz * f[2, 2] < 0:
        for m in range(3):
            f[2, m] = -f[2, m]
        for k in range(n):
            q[k, 2] = -q[k, 2]


@njit(cache=False, inline="always")
def _eye(w: Any) -> None:
    for i in range(3):
        for j in range(3):
            w[i, j] = 1.0 if i == j else 0.0


@njit(cache=False, inline="always")
def _sorted_rows(lam_mat: Any, v: Any, f: Any) -> None:
    """Rows of ``f``: the columns of ``v`` ordered by the diagonal of ``lam_mat``, descending (ties
    keep their order, as the sorting swaps of rotref's Jacobi)."""
    o0, o1, o2 = 0, 1, 2
    l0, l1, l2 = lam_mat[0, 0], lam_mat[1, 1], lam_mat[2, 2]
    if l1 > l0:
        o0, o1, l0, l1 = o1, o0, l1, l0
    if l2 > l1:
        o1, o2, l1, l2 = o2, o1, l2, l1
    if l1 > l0:
        o0, o1, l0, l1 = o1, o0, l1, l0
    for i in range(3):
        f[0, i], f[1, i], f[2, i] = v[i, o0], v[i, o1], v[i, o2]


@njit(cache=False, inline="always")
def _project(d: Any, n: int, f: Any, q: Any, sp: Any) -> None:
    sp[0] = sp[1] = sp[2] = 0.0
    for k in range(n):
        for r in range(3):
            x = d[k, 0] * f[r, 0] + d[k, 1] * f[r, 1] + d[k, 2] * f[r, 2]
            q[k, r] = x
            sp[r] += x * x


@njit(cache=False)
def _min_gap(q: Any, n: int, axis: int, y: Any) -> float:
    """Smallest gap between the sorted coordinates ``q[:, axis]``: in O(n) where they run strictly
    monotonically in their order (then that order is the sorted one), else by sorting (as
    :func:`rotref.fits.frame.core_degeneracy`)."""
    lo, hi = np.inf, -np.inf
    for k in range(1, n):
        step = q[k, axis] - q[k - 1, axis]
        lo, hi = min(lo, step), max(hi, step)
    if lo > 0:
        return lo
    if hi < 0:
        return -hi
    for k in range(n):
        y[k] = q[k, axis]
    y.sort()
    best = np.inf
    for k in range(1, y.size):
        best = min(best, y[k] - y[k - 1])
    return best


@njit(cache=False)
def _screen(q: Any, n: int, sp: Any, y: Any) -> int:
    """Reason code of :func:`rotref.fits.frame.core_degeneracy` (0, 1 repeated, 2 collinear)."""
    tiny = 2.2250738585072014e-308
    scale = 0.0
    for k in range(n):
        scale = max(scale, q[k, 0] ** 2 + q[k, 1] ** 2 + q[k, 2] ** 2)
    tol = _RTOL * max(math.sqrt(scale), tiny)
    if not (_min_gap(q, n, 0, y) > tol) and not (_min_gap(q, n, 1, y) > tol):
        best = np.inf
        for i in range(n):
            for j in range(i + 1, n):
                best = min(best, (q[i, 0] - q[j, 0]) ** 2 + (q[i, 1] - q[j, 1]) ** 2 + (q[i, 2] - q[j, 2]) ** 2)
        if math.sqrt(best) <= tol:
            return 1
    if math.sqrt(max(sp[1], 0.0)) <= _RTOL * max(math.sqrt(sp[0]), tiny):
        return 2
    return 0


@njit(cache=False, inline="always")
def _prepare(pts: Any, m: int, n: int, c: Any, d: Any, f: Any, q: Any, sp: Any, s: Any, t: Any, w: Any, g: Any,
             e3: Any, y: Any) -> int:
    """Member ``m``'s centroid ``c``, its plane frame ``f`` and in-frame points ``q``, then the screen's
    reason code (0: fit it): the part both twins share."""
    for i in range(3):
        acc = 0.0
        for k in range(n):
            acc += pts[m, k, i]
        c[i] = acc / n
    for k in range(n):
        for i in range(3):
            d[k, i] = pts[m, k, i] - c[i]
    _frame(d, n, f, q, sp, s, t, w, g, e3)
    return _screen(q, n, sp, y)


@njit(parallel=True, cache=False)
def _equal_weight(pts: Any, centres: Any, radii: Any, codes: Any) -> None:
    b, n = pts.shape[0], pts.shape[1]
    chunks = (b + _CHUNK - 1) // _CHUNK
    for ch in prange(chunks):
        c, d, q, y = np.empty(3), np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
        f, sp, e3 = np.empty((3, 3)), np.empty(3), np.empty(3)
        s, t, w, g = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
        for m in range(ch * _CHUNK, min(b, (ch + 1) * _CHUNK)):
            code = _prepare(pts, m, n, c, d, f, q, sp, s, t, w, g, e3, y)
            cu = cv = cw = np.nan
            r = np.nan
            if code == 0:
                a11 = a12 = a22 = b1 = b2 = 0.0
                mw = 0.0
                for j in range(n - 1):
                    hu, hv = q[j + 1, 0] - q[j, 0], q[j + 1, 1] - q[j, 1]
                    l2 = hu * hu + hv * hv
                    inv = 1.0 / (l2 if l2 > 0 else 1.0)
                    cg = 0.5 * (hu * (q[j + 1, 0] + q[j, 0]) + hv * (q[j + 1, 1] + q[j, 1]))
                    au, av = hu * inv, hv * inv
                    a11 += au * hu
                    a12 += au * hv
                    a22 += av * hv
                    b1 += au * cg
                    b2 += av * cg
                    mw += 0.5 * (q[j + 1, 2] + q[j, 2])
                det = a11 * a22 - a12 * a12
                lam_max = 0.5 * (a11 + a22) + math.sqrt(max(0.25 * (a11 - a22) ** 2 + a12 * a12, 0.0))
                if not (det > 1e-10 * (n - 1) * lam_max):
                    code = 2
                else:
                    cu, cv = (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
                    cw = mw / (n - 1)
                    prev = math.sqrt((cu - q[0, 0]) ** 2 + (cv - q[0, 1]) ** 2 + (cw - q[0, 2]) ** 2)
                    acc = 0.0
                    for k in range(1, n):
                        cur = math.sqrt((cu - q[k, 0]) ** 2 + (cv - q[k, 1]) ** 2 + (cw - q[k, 2]) ** 2)
                        acc += 0.5 * (prev + cur)
                        prev = cur
                    r = acc / (n - 1)
            for i in range(3):
                centres[m, i] = c[i] + cu * f[0, i] + cv * f[1, i] + cw * f[2, i]
            if code == 0 and not (math.isfinite(r) and math.isfinite(centres[m, 0]) and math.isfinite(centres[m, 1])
                                  and math.isfinite(centres[m, 2])):
                code = 3
            if code != 0:
                r = np.nan
                centres[m, 0] = centres[m, 1] = centres[m, 2] = np.nan
            radii[m] = r
            codes[m] = code


@njit(parallel=True, cache=False)
def _kasa(pts: Any, centres: Any, radii: Any, codes: Any) -> None:
    b, n = pts.shape[0], pts.shape[1]
    chunks = (b + _CHUNK - 1) // _CHUNK
    for ch in prange(chunks):
        c, d, q, y = np.empty(3), np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
        f, sp, e3 = np.empty((3, 3)), np.empty(3), np.empty(3)
        s, t, w, g = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
        for m in range(ch * _CHUNK, min(b, (ch + 1) * _CHUNK)):
            code = _prepare(pts, m, n, c, d, f, q, sp, s, t, w, g, e3, y)
            cu = cv = r = np.nan
            if code == 0:
                rx = ry = 0.0
                for k in range(n):
                    rx += q[k, 0]
                    ry += q[k, 1]
                rx, ry = rx / n, ry / n
                ss = 0.0
                for k in range(n):
                    ss += (q[k, 0] - rx) ** 2 + (q[k, 1] - ry) ** 2
                scale = math.sqrt(ss / n)
                scale = scale if scale > 0 else 1.0
                mxx = myy = mxy = mxz = myz = 0.0
                for k in range(n):
                    xx, yy = (q[k, 0] - rx) / scale, (q[k, 1] - ry) / scale
                    z = xx * xx + yy * yy
                    mxx += xx * xx
                    myy += yy * yy
                    mxy += xx * yy
                    mxz += xx * z
                    myz += yy * z
                mxx, myy, mxy, mxz, myz = mxx / n, myy / n, mxy / n, mxz / n, myz / n
                det = mxx * myy - mxy * mxy
                if det > 1e-14 * (mxx + myy) ** 2:
                    dd = -(myy * mxz - mxy * myz) / det
                    ee = -(mxx * myz - mxy * mxz) / det
                    r2 = (dd * dd + ee * ee) / 4.0 + (mxx + myy)
                    if r2 >= 0:
                        cu, cv, r = rx - 0.5 * dd * scale, ry - 0.5 * ee * scale, math.sqrt(r2) * scale
            for i in range(3):
                centres[m, i] = c[i] + cu * f[0, i] + cv * f[1, i]
            if code == 0 and not (math.isfinite(r) and math.isfinite(centres[m, 0]) and math.isfinite(centres[m, 1])
                                  and math.isfinite(centres[m, 2])):
                code = 3
            if code != 0:
                r = np.nan
                centres[m, 0] = centres[m, 1] = centres[m, 2] = np.nan
            radii[m] = r
            codes[m] = code


def _run(kernel: Any, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pts = np.ascontiguousarray(points, dtype=float)
    if pts.ndim != 3 or pts.shape[2] != 3 or pts.shape[1] < 3:
        raise ValueError(f"points must have shape (batch, n >= 3, 3), got {pts.shape}")
    b = pts.shape[0]
    centres, radii, codes = np.empty((b, 3)), np.empty(b), np.empty(b, dtype=np.int8)
    kernel(pts, centres, radii, codes)
    return centres, radii, codes


def paper_equal_weight(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Compiled equal-weight fit of ``(batch, n, 3)`` points: centres (batch, 3), radii (batch,) (mm),
    reason codes (batch,) (:data:`REASON_CODES`)."""
    return _run(_equal_weight, points)


def kasa(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Compiled Kasa fit in the orthogonal plane of ``(batch, n, 3)`` points: centres, radii (mm),
    reason codes (:data:`REASON_CODES`)."""
    return _run(_kasa, points)


def set_threads(count: int) -> int:
    """Set numba's thread count (at most its maximum); returns the count in force."""
    numba.set_num_threads(max(1, min(int(count), getattr(numba.config, "NUMBA_NUM_THREADS"))))
    return int(numba.get_num_threads())


def reasons_of(codes: np.ndarray) -> np.ndarray:
    """Reason strings (object array) of the kernels' codes."""
    return np.asarray(REASON_CODES, dtype=object)[np.asarray(codes, dtype=int)]

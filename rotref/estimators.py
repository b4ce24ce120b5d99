"""Batch circle estimators for 3D points: the paper's methods and the field's standard fits.

Every estimator takes ``points`` of shape ``(batch, n, 3)`` (object-space mm; any number of leading
batch axes is accepted and flattened) and returns ``(centers, radii, reasons)``:

* ``centers`` ``(batch, 3)`` mm, ``radii`` ``(batch,)`` mm;
* ``reasons`` ``(batch,)`` object array of strings, ``''`` for a good fit, otherwise why the member
  has no fit (its centre and radius are then NaN). A degenerate member never fails the batch.

No estimator loops over the batch in Python; the iterative ones (geometric least squares) loop over
iterations on the still-active members only.

The geometry is the one of :mod:`rotref.circle` (its batch core): the plane frame
(:func:`rotref.circle.plane_frame`), the degeneracy verdicts (:func:`rotref.circle.core_degeneracy`,
the same reasons as the reference's ValueErrors) and the bisectors' meeting point
(:func:`rotref.circle.bisector_centre`). Inputs are validated once here, at the public boundary;
the core does not check again. Every step costs O(n) per circle (the repeated-point verdict beyond
16 points sorts, O(n log n)).

Functional model
----------------
The ``n`` points lie near a circle in 3D. All estimators except the paper's two 3D constructions first
fit the orthogonal (total least squares) plane through the points, express them in 2D coordinates of
an orthonormal basis of that plane, fit a circle there and map the centre back (:func:`fit_plane`,
:func:`to_plane`). With isotropic Gaussian noise the out-of-plane and in-plane parameters are
decoupled to first order (see :mod:`rotref.crb`), so fitting the plane first loses nothing.

Estimators (keys of :data:`ESTIMATORS`)
---------------------------------------
``paper_classical``
    The circle through the first three points (the reading that explains Tables 10 and 13; see
    :mod:`rotref.circle`, variant ``circumcircle_first3``).
``paper_sphere_plane``
    Eqs. 1-2 as described in Section II-B-2: the algebraic least-squares sphere through the points
    cut by the fitted plane (needs ``n >= 4`` points not all coplanar; solved in the plane frame).
``paper_equal_weight``
    Section II-B, eqs. 3-7 with equal weights: the point minimising the sum of squared distances to
    the perpendicular bisectors of adjacent chords (lines in the fitted plane through the chord
    midpoints), and the radius of eq. 7 with equal weights (``rotref.circle`` variant ``geometric``).
``paper_equal_weight_eq6``
    As ``paper_equal_weight`` but with the radius weights of eq. 6 as printed (``dd_g / sum dd``),
    the reading that explains Table 14 (``rotref.circle`` variant ``midpoint_squared_eq6``).
``kasa``
    Kasa (1976): minimises ``sum (|x_k - c|^2 - R^2)^2`` (linear least squares).
``pratt``
    Pratt (1987): the algebraic circle ``A z + B x + C y + D = 0`` (``z = x^2 + y^2``) minimising
    ``sum (A z_k + B x_k + C y_k + D)^2`` subject to ``B^2 + C^2 - 4 A D = 1``.
``taubin``
    Taubin (1991): the same algebraic distance subject to the mean squared gradient being 1,
    ``4 A^2 mean(z) + 4 A B mean(x) + 4 A C mean(y) + B^2 + C^2 = 1``.
``hyper``
    Al-Sharadqah and Chernov (2009), "Hyper": constraint matrix ``2 N_Taubin - N_Pratt``, which
    removes the second-order essential bias of the algebraic fits.
``geometric``
    Orthogonal (geometric) least squares, ``sum (|x_k - c| - R)^2``, by a vectorised
    Levenberg-Marquardt from the Taubin fit; the maximum-likelihood estimate in the plane for
    isotropic Gaussian noise.

The paper's weighted iteration (Sections II-C/II-D) needs cameras and is not in the registry:
:func:`paper_weighted` wraps :func:`rotref.iteration.weighted_fit` in a loop over the batch, because
that function fits one point set per call.

Algebraic fits are computed in coordinates centred on the centroid and scaled to unit root-mean-square
distance, which keeps the moment matrices well conditioned.
"""

from __future__ import annotations

import numpy as np

from rotref import circle as C
from rotref._validate import as_points

__all__ = [
    "ESTIMATORS", "PAPER_ESTIMATORS", "fit_plane", "to_plane", "from_plane", "kasa", "pratt", "taubin",
    "hyper", "geometric", "paper_classical", "paper_sphere_plane", "paper_equal_weight",
    "paper_equal_weight_eq6", "bisector_meeting_point", "circle_2d", "REASONS", "measured_images",
    "paper_weighted", "distortion_magnitudes",
]

REASONS = {
    "": "good fit",
    "repeated points": "two points coincide",
    "collinear points": "all points on one line; no circle",
    "fit is a line": "the algebraic fit degenerated to a straight line (infinite radius)",
    "no real circle": "the fitted conic has a negative squared radius",
    "did not converge": "geometric least squares did not converge within the iteration limit",
    "radius diverged": "geometric least squares ran off to an (almost) straight line",
    "nearly collinear points": ("the three points of the circumcircle lie so close to a line that the rounding of "
                                "their coordinates alone may move its centre by more than 1e-4 R"),
    "sphere undetermined": "points coplanar (or fewer than 4): the sphere of eq. 2 is not defined",
    "sphere misses plane": "the fitted sphere does not reach the fitted plane",
}
"""Every reason string an estimator may report, with its meaning."""

# ----------------------------------------------------------------------------------------------
# input handling, the shared geometry core (rotref.circle) and degeneracy


def _flatten(points, min_points: int = 3):
    pts = as_points(points, min_points=min_points)
    lead = pts.shape[:-2]
    return np.ascontiguousarray(pts.reshape((-1,) + pts.shape[-2:])), lead


def _unflatten(lead, centers, radii, reasons):
    return centers.reshape(lead + (3,)), radii.reshape(lead), reasons.reshape(lead)


def _sym3_cofactors(a11, a12, a13, a22, a23, a33):
    """Cofactors ``(c11, c12, c13, c22, c23, c33)`` and determinant of the symmetric 3x3 matrix
    ``[[a11, a12, a13], [a12, a22, a23], [a13, a23, a33]]``, elementwise over a batch."""
    c11 = a22 * a33 - a23 * a23
    c12 = a13 * a23 - a12 * a33
    c13 = a12 * a23 - a22 * a13
    c22 = a11 * a33 - a13 * a13
    c23 = a12 * a13 - a11 * a23
    c33 = a11 * a22 - a12 * a12
    return (c11, c12, c13, c22, c23, c33), a11 * c11 + a12 * c12 + a13 * c13


def _sym3_apply(cofactors, b1, b2, b3, det):
    """``A^-1 b`` from the cofactors and determinant of :func:`_sym3_cofactors` (Cramer's rule)."""
    c11, c12, c13, c22, c23, c33 = cofactors
    return ((c11 * b1 + c12 * b2 + c13 * b3) / det,
            (c12 * b1 + c22 * b2 + c23 * b3) / det,
            (c13 * b1 + c23 * b2 + c33 * b3) / det)


def fit_plane(points):
    """Orthogonal least-squares plane of each batch member (Section II-B-1, eq. 1 in TLS form).

    Minimises the sum of squared distances of the points to the plane; the plane passes through the
    centroid and its normal is the direction of smallest spread. Computed by the geometry core
    (:func:`rotref.circle.plane_frame`: Jacobi on the scatter, refined on the projected points), the
    same code as :func:`rotref.circle.fit_plane`.

    Parameters
    ----------
    points : array_like, shape (batch, n, 3)

    Returns
    -------
    centroid : numpy.ndarray, shape (batch, 3)
    normal : numpy.ndarray, shape (batch, 3)
        Unit normal (sign arbitrary).
    basis : numpy.ndarray, shape (batch, 2, 3)
        Orthonormal in-plane vectors ``e1`` (direction of largest spread) and ``e2 = normal x e1``.
    """
    pts, lead = _flatten(points)
    centroid, frame, _, _ = C.plane_frame(C.components(pts))
    frame = np.transpose(frame, (2, 0, 1))
    return (centroid.T.reshape(lead + (3,)), frame[:, 2].reshape(lead + (3,)),
            frame[:, :2].reshape(lead + (2, 3)))


def to_plane(points, centroid, basis) -> np.ndarray:
    """2D plane coordinates (mm) ``((X - centroid) . e1, (X - centroid) . e2)``, shape (batch, n, 2)."""
    return np.einsum("...ni,...ki->...nk", np.asarray(points) - centroid[..., None, :], basis)


def from_plane(uv, centroid, basis) -> np.ndarray:
    """3D points (mm) from plane coordinates: ``centroid + u e1 + v e2``; ``uv`` (batch, 2) -> (batch, 3)."""
    return centroid + np.einsum("...k,...ki->...i", uv, basis)


def _finish(centers, radii, reasons, extra_bad=None, extra_reason=""):
    """Apply reasons: NaN where a reason is set; ``extra_bad`` adds ``extra_reason`` to good members."""
    reasons = reasons.copy()
    if extra_bad is not None:
        add = extra_bad & (reasons == "")
        reasons[add] = extra_reason
    bad = reasons != ""
    bad |= ~np.isfinite(radii) | ~np.all(np.isfinite(centers), axis=-1)
    reasons[bad & (reasons == "")] = "no real circle"
    centers = np.where(bad[:, None], np.nan, centers)
    radii = np.where(bad, np.nan, radii)
    return centers, radii, reasons


def _harmless(n: int) -> np.ndarray:
    """``n`` points on the unit circle in the plane z = 0 (stand-ins for degenerate members)."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=-1)


def _safe(pts: np.ndarray, reasons: np.ndarray) -> np.ndarray:
    """Replace degenerate members by a harmless polygon so the vectorised algebra cannot fail on them."""
    bad = reasons != ""
    if not np.any(bad):
        return pts
    return np.where(bad[:, None, None], _harmless(pts.shape[-2]), pts)


def _prepare(points):
    """Validated points -> flat points (batch, n, 3), the core's plane frame ``(centroid, frame,
    coords)`` (component layout; degenerate members' coordinates replaced by a harmless polygon),
    the reasons of :func:`rotref.circle.core_degeneracy`, and the leading batch shape."""
    pts, lead = _flatten(points)
    comp = C.components(pts)
    centroid, frame, coords, spread2 = C.plane_frame(comp)
    reasons = C.core_degeneracy(comp, spread2, coords=coords)
    bad = reasons != ""
    if np.any(bad):
        coords = coords.copy()
        coords[:, :, bad] = _harmless(pts.shape[1]).T[:, :, None]
    return pts, (centroid, frame, coords), reasons, lead



# 2D fits on components qx, qy of shape (n, batch), centred on the centroid and scaled to unit RMS


def _normalise_2d(qx, qy):
    rx, ry = qx.mean(0), qy.mean(0)
    qx, qy = qx - rx, qy - ry
    scale = np.sqrt((qx * qx + qy * qy).mean(0))
    scale = np.where(scale > 0, scale, 1.0)
    return qx / scale, qy / scale, (rx, ry), scale


def _moments(qx, qy):
    z = qx * qx + qy * qy
    return ((qx * qx).mean(0), (qy * qy).mean(0), (qx * qy).mean(0), (qx * z).mean(0), (qy * z).mean(0),
            (z * z).mean(0))


def _kasa_2d(qx, qy):
    """Kasa on centred data: ``min sum (z + D x + E y + F)^2`` gives ``F = -mean z`` and
    ``[Mxx Mxy; Mxy Myy] [D E]^T = -[Mxz Myz]^T``; centre ``-(D, E) / 2``, ``R^2 = (D^2 + E^2) / 4 - F``."""
    mxx, myy, mxy, mxz, myz, _ = _moments(qx, qy)
    det = mxx * myy - mxy * mxy
    ok = det > 1e-14 * (mxx + myy) ** 2
    det = np.where(ok, det, 1.0)
    dd = -(myy * mxz - mxy * myz) / det
    ee = -(mxx * myz - mxy * mxz) / det
    r2 = (dd * dd + ee * ee) / 4.0 + (mxx + myy)
    r = np.sqrt(np.where(ok & (r2 >= 0), r2, np.nan))
    return np.where(ok, -dd / 2.0, np.nan), np.where(ok, -ee / 2.0, np.nan), r


def _taubin_newton(qx, qy, iterations: int = 20):
    """Taubin fit by Newton's method on its characteristic polynomial from 0 (Chernov's
    ``TaubinNewton``), vectorised with a fixed number of steps; a cheap start for geometric LS."""
    mxx, myy, mxy, mxz, myz, mzz = _moments(qx, qy)
    mz = mxx + myy
    cov = mxx * myy - mxy * mxy
    var_z = mzz - mz * mz
    a3 = 4.0 * mz
    a2 = -3.0 * mz * mz - mzz
    a1 = var_z * mz + 4.0 * cov * mz - mxz * mxz - myz * myz
    a0 = mxz * (mxz * myy - myz * mxy) + myz * (myz * mxx - mxz * mxy) - var_z * cov
    x = np.zeros_like(mz)
    y = a0.copy()
    for _ in range(iterations):
        dy = a1 + x * (2.0 * a2 + 3.0 * a3 * x)
        xn = x - y / np.where(dy != 0, dy, 1.0)
        yn = a0 + xn * (a1 + xn * (a2 + xn * a3))
        keep = (np.abs(yn) <= np.abs(y)) & np.isfinite(xn) & (xn >= 0)
        x = np.where(keep, xn, x)
        y = np.where(keep, yn, y)
    det = x * x - x * mz + cov
    det = np.where(det != 0, det, np.nan)
    cx = (mxz * (myy - x) - myz * mxy) / det / 2.0
    cy = (myz * (mxx - x) - mxz * mxy) / det / 2.0
    return cx, cy, np.sqrt(cx * cx + cy * cy + mz)


def _conic_to_circle(a):
    """Circle of the algebraic parameters ``a = (A, B, C, D)`` (batch, 4) of ``A z + B x + C y + D = 0``."""
    big = np.max(np.abs(a), axis=-1)
    line = np.abs(a[..., 0]) <= 1e-12 * big
    a0 = np.where(line, 1.0, a[..., 0])
    cx, cy = -a[..., 1] / (2.0 * a0), -a[..., 2] / (2.0 * a0)
    disc = a[..., 1] ** 2 + a[..., 2] ** 2 - 4.0 * a[..., 0] * a[..., 3]
    r = np.sqrt(np.where(disc >= 0, disc, np.nan)) / (2.0 * np.abs(a0))
    return np.where(line, np.nan, cx), np.where(line, np.nan, cy), np.where(line, np.nan, r), line


def _constrained_algebraic(qx, qy, kind: str):
    """Pratt or Hyper: ``min a^T M a`` subject to ``a^T N a = 1``, by the batched SVD method of Chernov's
    ``HyperSVD``: with ``Z = U S V^T`` the design matrix ``[z x y 1]`` and ``W = V S V^T``, the wanted
    eigenvector of ``W N^-1 W`` is the one of the second-smallest eigenvalue (``N`` has exactly one
    negative eigenvalue), and ``a = W^-1 a*``. Exact data (``S_4 = 0``) gives ``a = V_4``."""
    x, y = qx.T, qy.T
    zmat = np.stack([x * x + y * y, x, y, np.ones_like(x)], axis=-1)
    b, n, _ = zmat.shape
    if n < 4:  # pad with zero rows so that V is 4x4; zero rows do not change Z^T Z
        zmat = np.concatenate([zmat, np.zeros((b, 4 - n, 4))], axis=1)
    _, s, vt = np.linalg.svd(zmat, full_matrices=False)
    v = np.swapaxes(vt, -1, -2)
    exact = s[:, 3] <= 1e-12 * s[:, 0]
    ninv = np.zeros((b, 4, 4))
    ninv[:, 1, 1] = ninv[:, 2, 2] = 1.0
    if kind == "hyper":  # inverse of [[8 zbar, 0, 0, 2], [0, 1, 0, 0], [0, 0, 1, 0], [2, 0, 0, 0]]
        ninv[:, 0, 3] = ninv[:, 3, 0] = 0.5
        ninv[:, 3, 3] = -2.0 * zmat[:, :n, 0].mean(-1)
    elif kind == "pratt":  # inverse of [[0, 0, 0, -2], [0, 1, 0, 0], [0, 0, 1, 0], [-2, 0, 0, 0]]
        ninv[:, 0, 3] = ninv[:, 3, 0] = -0.5
    else:
        raise ValueError(f"unknown constrained algebraic fit {kind!r}")
    a = v[:, :, 3].copy()
    reg = ~exact
    if np.any(reg):
        vr, sr = v[reg], s[reg]
        w = np.einsum("bij,bj,bkj->bik", vr, sr, vr)
        mat = w @ ninv[reg] @ w
        _, evec = np.linalg.eigh(0.5 * (mat + np.swapaxes(mat, -1, -2)))
        a[reg] = np.einsum("bij,bj,bkj,bk->bi", vr, 1.0 / sr, vr, evec[:, :, 1])
    return _conic_to_circle(a)


def _taubin_2d(qx, qy):
    """Taubin's fit by Chernov's ``TaubinSVD``: smallest right singular vector of ``[z0 x y]`` with
    ``z0 = (z - mean z) / (2 sqrt(mean z))`` (centred data), then ``A = a_1 / (2 sqrt(mean z))``,
    ``D = -mean(z) A``."""
    x, y = qx.T, qy.T
    z = x * x + y * y
    zbar = z.mean(-1)
    root = 2.0 * np.sqrt(zbar)
    z0 = (z - zbar[:, None]) / root[:, None]
    _, _, vt = np.linalg.svd(np.stack([z0, x, y], axis=-1), full_matrices=False)
    a = vt[:, 2, :]
    a0 = a[:, 0] / root
    return _conic_to_circle(np.stack([a0, a[:, 1], a[:, 2], -zbar * a0], axis=-1))


def _geometric_2d(qx, qy, max_iter: int = 500, tol: float = 1e-10):
    """Levenberg-Marquardt for ``min sum_k (|q_k - c| - R)^2`` on normalised coordinates (unit RMS).

    Starts from Taubin (Newton form; Kasa where that fails), which is within O(sigma^2) of the
    solution, so the first steps are plain Gauss-Newton (``lam = 0``). Each step solves
    ``(J^T J + lam diag(J^T J)) delta = -J^T r`` in closed form; a step is kept only if it lowers the
    cost (then ``lam`` is divided by 10), otherwise ``lam`` becomes ``max(10 lam, 1e-3)``, at most
    1e12. A member stops when a kept step is below ``tol (1 + R)``, the cost is zero to rounding, or a
    rejected step changes the cost by less than 1e-12 of it; one whose radius passes 1e7 spreads is
    reported as diverged. Finished members are dropped from the arrays once they are half of them.
    Near-collinear draws on short arcs can need a few hundred iterations, hence ``max_iter = 500``
    (only the unfinished members are iterated).

    Returns ``cx, cy, r`` (batch,) and reasons (batch,) ('' or 'did not converge' / 'radius diverged').
    """
    n, b = qx.shape
    cx, cy, r = _taubin_newton(qx, qy)
    kx, ky, kr = _kasa_2d(qx, qy)
    fallback = ~(np.isfinite(cx) & np.isfinite(cy) & np.isfinite(r))
    cx, cy, r = np.where(fallback, kx, cx), np.where(fallback, ky, cy), np.where(fallback, kr, r)
    no_start = ~(np.isfinite(cx) & np.isfinite(cy) & np.isfinite(r))
    cx, cy, r = np.where(no_start, 0.0, cx), np.where(no_start, 0.0, cy), np.where(no_start, 1.0, r)
    converged = np.zeros(b, dtype=bool)
    diverged = np.zeros(b, dtype=bool)
    idx = np.flatnonzero(~no_start)
    ax, ay = qx[:, idx], qy[:, idx]
    acx, acy, ar = cx[idx], cy[idx], r[idx]
    alam = np.zeros(idx.size)
    live = np.ones(idx.size, dtype=bool)
    dx, dy = ax - acx, ay - acy
    d = np.sqrt(dx * dx + dy * dy)
    res = d - ar
    cost = (res * res).sum(0)
    nf = float(n)
    for _ in range(max_iter):
        if idx.size == 0:
            break
        d_safe = np.where(d > 0, d, 1e-300)
        jx, jy = -dx / d_safe, -dy / d_safe
        a11, a22, a12 = (jx * jx).sum(0), (jy * jy).sum(0), (jx * jy).sum(0)
        a13, a23 = -jx.sum(0), -jy.sum(0)
        g1, g2, g3 = (jx * res).sum(0), (jy * res).sum(0), -res.sum(0)
        damp = 1.0 + alam
        m11, m22, m33 = a11 * damp, a22 * damp, nf * damp
        cof, det = _sym3_cofactors(m11, a12, a13, m22, a23, m33)
        s1, s2, s3 = _sym3_apply(cof, -g1, -g2, -g3, np.where(det != 0, det, 1e-300))
        ncx, ncy, nr = acx + s1, acy + s2, ar + s3
        ndx, ndy = ax - ncx, ay - ncy
        nd = np.sqrt(ndx * ndx + ndy * ndy)
        nres = nd - nr
        ncost = (nres * nres).sum(0)
        better = ncost < cost
        step = np.sqrt(s1 * s1 + s2 * s2 + s3 * s3)
        done = (better & (step <= tol * (1.0 + np.abs(nr)))) | (cost <= 1e-28 * nf) \
            | (~better & (np.abs(cost - ncost) <= 1e-12 * cost))
        acx, acy, ar = np.where(better, ncx, acx), np.where(better, ncy, acy), np.where(better, nr, ar)
        dx, dy = np.where(better, ndx, dx), np.where(better, ndy, dy)
        d, res = np.where(better, nd, d), np.where(better, nres, res)
        cost = np.where(better, ncost, cost)
        alam = np.where(better, alam * 0.1, np.minimum(np.maximum(alam * 10.0, 1e-3), 1e12))
        runaway = np.abs(ar) > 1e7
        finished = live & (done | runaway)
        if np.any(finished):
            fi = idx[finished]
            cx[fi], cy[fi], r[fi] = acx[finished], acy[finished], ar[finished]
            converged[fi] = done[finished] & ~runaway[finished]
            diverged[fi] = runaway[finished]
            live &= ~finished
            if not np.any(live):
                idx = idx[:0]
                break
            if live.sum() < 0.5 * live.size:
                keep = live
                idx = idx[keep]
                ax, ay, dx, dy, d, res = (arr[:, keep] for arr in (ax, ay, dx, dy, d, res))
                acx, acy, ar, alam, cost = (arr[keep] for arr in (acx, acy, ar, alam, cost))
                live = np.ones(idx.size, dtype=bool)
    if idx.size:
        li = idx[live]
        cx[li], cy[li], r[li] = acx[live], acy[live], ar[live]
    # still walking away at the iteration limit with a radius 1000 times the spread: the cost has
    # no finite minimum (the best "circle" is a straight line)
    diverged |= ~converged & ~no_start & (np.abs(r) > 1e3)
    reasons = np.full(b, "", dtype=object)
    reasons[~converged] = "did not converge"
    reasons[diverged] = "radius diverged"
    reasons[no_start] = "no real circle"
    bad = reasons != ""
    return np.where(bad, np.nan, cx), np.where(bad, np.nan, cy), np.where(bad, np.nan, np.abs(r)), reasons


def _fit_2d(qx, qy, method: str):
    """Dispatch a 2D fit on normalised components; returns cx, cy, r and reasons ('' where fine)."""
    b = qx.shape[1]
    reasons = np.full(b, "", dtype=object)
    if method == "kasa":
        cx, cy, r = _kasa_2d(qx, qy)
    elif method in ("pratt", "hyper"):
        cx, cy, r, line = _constrained_algebraic(qx, qy, method)
        reasons[line] = "fit is a line"
    elif method == "taubin":
        cx, cy, r, line = _taubin_2d(qx, qy)
        reasons[line] = "fit is a line"
    elif method == "geometric":
        with np.errstate(over="ignore", invalid="ignore"):  # runaway members overflow; flagged below
            cx, cy, r, reasons = _geometric_2d(qx, qy)
    else:
        raise ValueError(f"unknown 2D circle method {method!r}; choose kasa, pratt, taubin, hyper, geometric")
    return cx, cy, r, reasons


def circle_2d(q, method: str):
    """Circle fit to 2D points: centre (batch, 2) and radius (batch,) in the units of ``q``.

    Parameters
    ----------
    q : array_like, shape (batch, n, 2)
    method : {'kasa', 'pratt', 'taubin', 'hyper', 'geometric'}

    Returns
    -------
    center, radius, reasons
        NaN and a reason (see :data:`REASONS`) for members without a fit.
    """
    pts = as_points(q, min_points=3, name="q", dim=2)
    lead = pts.shape[:-2]
    pts = pts.reshape((-1,) + pts.shape[-2:])
    qx, qy, (rx, ry), scale = _normalise_2d(np.ascontiguousarray(pts[..., 0].T),
                                            np.ascontiguousarray(pts[..., 1].T))
    cx, cy, r, reasons = _fit_2d(qx, qy, method)
    center = np.stack([rx + cx * scale, ry + cy * scale], axis=-1)
    return center.reshape(lead + (2,)), (r * scale).reshape(lead), reasons.reshape(lead)


# ----------------------------------------------------------------------------------------------
# public estimators


def _in_plane(points, method: str):
    _, (centroid, frame, coords), reasons, lead = _prepare(points)
    qx, qy, (rx, ry), scale = _normalise_2d(coords[0], coords[1])
    cx, cy, r, fit_reasons = _fit_2d(qx, qy, method)
    cu, cv = rx + cx * scale, ry + cy * scale
    center = (centroid + cu * frame[0] + cv * frame[1]).T
    reasons = np.where(reasons == "", fit_reasons, reasons).astype(object)
    return _unflatten(lead, *_finish(center, r * scale, reasons))


def kasa(points):
    """Kasa fit in the fitted plane: minimises ``sum (|x_k - c|^2 - R^2)^2``. See module docstring."""
    return _in_plane(points, "kasa")


def pratt(points):
    """Pratt fit in the fitted plane (algebraic distance, constraint ``B^2 + C^2 - 4AD = 1``)."""
    return _in_plane(points, "pratt")


def taubin(points):
    """Taubin fit in the fitted plane (algebraic distance normalised by its mean squared gradient)."""
    return _in_plane(points, "taubin")


def hyper(points):
    """Hyper fit (Al-Sharadqah & Chernov 2009) in the fitted plane: no essential bias to second order."""
    return _in_plane(points, "hyper")


def geometric(points):
    """Geometric least squares ``min sum (|x_k - c| - R)^2`` in the fitted plane (vectorised LM)."""
    return _in_plane(points, "geometric")


def paper_classical(points):
    """Circle through the first three points (the reading of Tables 10/13).

    In the core's plane frame of the three points (:func:`rotref.circle.plane_frame`, relative to
    their centroid) the circumcentre of ``a, b, c`` is ``a + (|u|^2 J v - |v|^2 J u) / (2 u x v)``
    with ``u = b - a``, ``v = c - a`` and ``J`` the quarter turn; ``R = |o - a|``. Points after the
    third are ignored. As the reference (:func:`rotref.circle.classical_fit`, variant
    ``circumcircle_first3``), all points are screened first and then the three, by
    :func:`rotref.circle.core_degeneracy`. A member whose three points are so nearly collinear that
    the rounding of their coordinates may move the centre by more than
    :data:`rotref.circle.CIRCUMCENTRE_RTOL` of the radius
    (:func:`rotref.circle.circumcentre_rounding_bound`: short arcs far from the origin, e.g. three of
    14 points on 0.01 degree at 1e4 mm) is flagged ``'nearly collinear points'``.
    """
    pts, lead = _flatten(points)
    tri = np.ascontiguousarray(pts[:, :3, :])
    comp = C.components(tri)
    centroid, frame, coords, spread2 = C.plane_frame(comp)
    reasons = C.core_degeneracy(comp, spread2, coords=coords)
    if pts.shape[1] > 3:
        first = C.core_degeneracy(C.components(pts))
        reasons = np.where(first == "", reasons, first).astype(object)
    bad = reasons != ""
    if np.any(bad):
        coords = coords.copy()
        coords[:, :, bad] = _harmless(3).T[:, :, None]
    ux, uy = coords[0][1] - coords[0][0], coords[1][1] - coords[1][0]
    vx, vy = coords[0][2] - coords[0][0], coords[1][2] - coords[1][0]
    uu, vv = ux * ux + uy * uy, vx * vx + vy * vy
    den = 2.0 * (ux * vy - uy * vx)
    den = np.where(den != 0, den, np.nan)
    ox, oy = (vy * uu - uy * vv) / den, (ux * vv - vx * uu) / den
    cu, cv = coords[0][0] + ox, coords[1][0] + oy
    centre = (centroid + cu * frame[0] + cv * frame[1]).T
    # the circle through three close points of a short arc far from the origin is not determined by
    # their float coordinates: flag it rather than return a centre off by more than 1e-4 R
    ill = ~(C.circumcentre_rounding_bound((ux, uy), (vx, vy), np.abs(tri).max(axis=(1, 2)))
            <= C.CIRCUMCENTRE_RTOL)
    return _unflatten(lead, *_finish(centre, np.sqrt(ox * ox + oy * oy), reasons, ill, "nearly collinear points"))


def paper_sphere_plane(points):
    """Eqs. 1-2: algebraic least-squares sphere ``|X|^2 = 2 c.X + e`` cut by the orthogonal plane.

    The circle's centre is the foot of the sphere centre on the plane and ``R = sqrt(R_s^2 - h^2)``
    with ``h`` the distance of the sphere centre from the plane. Four points give the sphere through
    them; it is undetermined when the points are coplanar (smallest singular value of the design
    matrix ``[2 q, 1]`` at most 1e-10 of the largest), which makes this fit unstable for points that
    lie close to a plane (they always do on a circle).

    Solved in the core's plane frame (:func:`rotref.circle.plane_frame`), with ``q`` the centred
    points scaled to unit RMS: there the columns of ``q`` are orthogonal to the column of ones, so
    ``e = mean |q|^2`` and ``2 (q^T q) c = q^T |q|^2``, a 3x3 system that the frame makes diagonal to
    rounding (solved by cofactors); the singular values of the design matrix are
    ``2 sqrt(spread)`` and ``sqrt(n)``. With ``h = c_3`` the circle's radius is
    ``sqrt(e + c_1^2 + c_2^2)`` (no cancellation). No LAPACK call per member; an undetermined member
    is flagged and never fails the batch.
    """
    pts, (centroid, frame, coords), reasons, lead = _prepare(points)
    b, n, _ = pts.shape
    scale = np.sqrt((coords * coords).sum(axis=(0, 1)) / n)
    scale = np.where(scale > 0, scale, 1.0)
    q = coords / scale
    q2 = (q * q).sum(axis=0)
    e = q2.mean(axis=0)
    qq = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            qq[i][j] = qq[j][i] = (q[i] * q[j]).sum(axis=0)
    rhs = [0.5 * (q[i] * q2).sum(axis=0) for i in range(3)]
    sv2 = np.stack([4.0 * qq[0][0], 4.0 * qq[1][1], 4.0 * qq[2][2], np.full(b, float(n))])
    und = ~(np.sqrt(sv2.min(axis=0)) > 1e-10 * np.sqrt(sv2.max(axis=0))) if n >= 4 else np.ones(b, dtype=bool)
    reasons = reasons.copy()
    reasons[und & (reasons == "")] = "sphere undetermined"
    cof, det = _sym3_cofactors(qq[0][0], qq[0][1], qq[0][2], qq[1][1], qq[1][2], qq[2][2])
    c1, c2, _ = _sym3_apply(cof, *rhs, np.where(und | (det == 0), 1.0, det))
    r2 = e + c1 * c1 + c2 * c2
    miss = r2 < 0
    reasons[miss & (reasons == "")] = "sphere misses plane"
    center = (centroid + (c1 * scale) * frame[0] + (c2 * scale) * frame[1]).T
    radius = np.sqrt(np.where(miss, np.nan, r2)) * scale
    return _unflatten(lead, *_finish(center, radius, reasons))


def bisector_meeting_point(points, normal=None, weights=None):
    """Least-squares meeting point of the adjacent-chord perpendicular bisectors (eqs. 3-4, squared).

    Bisector ``g`` passes through the chord midpoint ``m_g = (X_g + X_{g+1}) / 2`` with unit direction
    ``u_g = normal x (X_{g+1} - X_g) / |...|`` (in the plane, perpendicular to the chord). The point
    minimises ``sum_g w_g |(I - u_g u_g^T)(o - m_g)|^2``. With the default normal (the orthogonal
    plane's) this is the core's :func:`rotref.circle.bisector_centre` (in-plane 2x2 normal
    equations plus the mean normal offset); with a given ``normal`` the general 3D form
    :func:`rotref.circle.meeting_core`.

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
    center : numpy.ndarray, shape (batch, 3)
    singular : numpy.ndarray of bool, shape (batch,)
        Members whose bisectors are all parallel (no meeting point); their centre is NaN.
    """
    pts, lead = _flatten(points)
    b, n, _ = pts.shape
    w = None if weights is None else np.ascontiguousarray(
        np.broadcast_to(np.asarray(weights, dtype=float).reshape(-1, n - 1), (b, n - 1)))
    if normal is None:
        centroid, frame, coords, _ = C.plane_frame(C.components(pts))
        o, _, singular = C.bisector_centre(centroid, frame, coords, None if w is None else w.T)
        o = np.where(singular, np.nan, o).T
    else:
        nn = np.broadcast_to(np.asarray(normal, dtype=float).reshape(-1, 3), (b, 3))
        chord = pts[:, 1:] - pts[:, :-1]
        u = np.cross(nn[:, None, :], chord)
        u = u / np.where((norm := np.linalg.norm(u, axis=-1, keepdims=True)) > 0, norm, 1.0)
        o, singular = C.meeting_core(0.5 * (pts[:, 1:] + pts[:, :-1]), u, np.ones((b, n - 1)) if w is None else w)
    return o.reshape(lead + (3,)), singular.reshape(lead)


def _equal_weight(points, radius_rule: str):
    pts, (centroid, frame, coords), reasons, lead = _prepare(points)
    centre, (cu, cv, cw), singular = C.bisector_centre(centroid, frame, coords)
    du, dv, dw = coords[0] - cu, coords[1] - cv, coords[2] - cw
    r_pts = np.sqrt(du * du + dv * dv + dw * dw)
    pair = 0.5 * (r_pts[1:] + r_pts[:-1])
    if radius_rule == "equal":
        radius = pair.mean(0)
    else:  # eq. 6 as printed: weights proportional to the distance of the centre from each bisector
        hu, hv = coords[0][1:] - coords[0][:-1], coords[1][1:] - coords[1][:-1]
        mu, mv = 0.5 * (du[1:] + du[:-1]), 0.5 * (dv[1:] + dv[:-1])   # midpoint - centre, in plane
        l2 = hu * hu + hv * hv
        inplane = (hu * mu + hv * mv) / np.sqrt(np.where(l2 > 0, l2, 1.0))
        off = 0.5 * (dw[1:] + dw[:-1])
        dist = np.sqrt(inplane * inplane + off * off)
        tot = dist.sum(0)
        spread = np.sqrt(np.einsum("knb,knb->nb", coords, coords).max(0))
        exact = dist.max(0) <= 1e-10 * spread  # lines meet: eq. 6 is 0/0, every pair radius agrees
        wts = np.where(exact, 1.0 / dist.shape[0], dist / np.where(tot > 0, tot, 1.0))
        radius = (wts * pair).sum(0)
    return _unflatten(lead, *_finish(centre.T, radius, reasons, singular, "collinear points"))


def paper_equal_weight(points):
    """Equal-weight bisector method, eqs. 3-7 with equal weights (``rotref.circle`` variant ``geometric``).

    Centre: :func:`rotref.circle.bisector_centre` (the core's closed form, also used by
    :func:`rotref.circle.equal_weight_fit`). Radius (eq. 7, equal weights):
    ``R = mean_g (|o - X_g| + |o - X_{g+1}|) / 2``.
    """
    return _equal_weight(points, "equal")


def paper_equal_weight_eq6(points):
    """Equal-weight centre with eq. 6's printed radius weights ``dd_g / sum dd`` (explains Table 14)."""
    return _equal_weight(points, "eq6")



ESTIMATORS = {
    "paper_classical": paper_classical,
    "paper_sphere_plane": paper_sphere_plane,
    "paper_equal_weight": paper_equal_weight,
    "paper_equal_weight_eq6": paper_equal_weight_eq6,
    "kasa": kasa,
    "pratt": pratt,
    "taubin": taubin,
    "hyper": hyper,
    "geometric": geometric,
}
"""Name -> estimator ``f(points (batch, n, 3)) -> (centers (batch, 3), radii (batch,), reasons (batch,))``."""

PAPER_ESTIMATORS = ("paper_classical", "paper_sphere_plane", "paper_equal_weight", "paper_equal_weight_eq6")
"""The keys of :data:`ESTIMATORS` that implement the paper's own constructions."""


# ----------------------------------------------------------------------------------------------
# the paper's weighted method (needs cameras; not vectorised)


def measured_images(points, cameras, distortion, model: str = "printed") -> np.ndarray:
    """Image points (image-plane mm) a camera would measure: eq. 9 projection plus the distortion
    offset of eqs. 10-11 (``measured = ideal + delta(ideal)``, coefficients applied in mm).

    Parameters
    ----------
    points : array_like, shape (batch, n, 3)
    cameras : sequence of p mappings with ``position``, ``angles``, ``focal_length``, ``principal_point``
    distortion : mapping ``k1 .. s2``

    Returns
    -------
    numpy.ndarray, shape (batch, p, n, 2)
    """
    from rotref.camera import distortion_offset, project

    pts = as_points(points)
    out = []
    for cam in cameras:
        xy = project(pts, cam["position"], cam["angles"], cam["focal_length"],
                     cam.get("principal_point", (0.0, 0.0)))
        out.append(xy + distortion_offset(xy, model=model, **distortion))
    return np.stack(out, axis=-3)


def distortion_magnitudes(points, cameras, distortion, model: str = "printed") -> np.ndarray:
    """Sum over the photos of the length of the distortion offset ``|delta|`` (eqs. 10-11, image-plane
    mm) at each point's ideal image (eq. 9): shape (batch, n). The paper's premise is that this size
    tells how far a point is off."""
    from rotref.camera import distortion_offset, project

    pts = as_points(points)
    total = np.zeros(pts.shape[:-1])
    for cam in cameras:
        xy = project(pts, cam["position"], cam["angles"], cam["focal_length"],
                     cam.get("principal_point", (0.0, 0.0)))
        total += np.linalg.norm(distortion_offset(xy, model=model, **distortion), axis=-1)
    return total


def paper_weighted(points, image_points, cameras, distortion, threshold: float = 4.0, max_iterations: int = 10,
                   variant=None):
    """The weighted iteration of Sections II-C/II-D (eqs. 8-16) for a batch, one member at a time.

    :func:`rotref.iteration.weighted_fit` takes one point set, so this wrapper loops over the batch in
    Python (about 10 ms per member); it starts every member from its own :func:`paper_equal_weight`
    centre. ``variant`` defaults to the reading the reproduction records
    (:data:`rotref.weighting.WEIGHTING` with :data:`rotref.iteration.MEETING`).

    Parameters
    ----------
    points : array_like, shape (batch, n, 3)
    image_points : array_like, shape (batch, p, n, 2)
    cameras, distortion
        As for :func:`measured_images`.

    Returns
    -------
    centers (batch, 3), radii (batch,), reasons (batch,)
        A member whose loop raises ValueError gets NaN and the error message as its reason.
    """
    from rotref.iteration import IterationVariant, weighted_fit

    if variant is None:
        from rotref.iteration import MEETING
        from rotref.weighting import WEIGHTING
        variant = IterationVariant(WEIGHTING, *MEETING)
    pts, lead = _flatten(points)
    img = np.asarray(image_points, dtype=float).reshape((pts.shape[0],) + np.shape(image_points)[-3:])
    start, _, reasons = paper_equal_weight(pts)
    centers = np.full((pts.shape[0], 3), np.nan)
    radii = np.full(pts.shape[0], np.nan)
    for k in np.flatnonzero(reasons == ""):
        try:
            res = weighted_fit(pts[k], img[k], cameras, distortion, start[k], threshold=threshold,
                               max_iterations=max_iterations, variant=variant).result
        except ValueError as exc:
            reasons[k] = str(exc)
            continue
        centers[k], radii[k] = res.centre, res.radius
    return _unflatten(lead, centers, radii, reasons)

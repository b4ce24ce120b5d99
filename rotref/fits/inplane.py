"""The field's standard circle fits in the fitted plane: Kasa, Pratt, Taubin, Hyper, geometric least squares.

Every fit here projects the points on the orthogonal (total least squares) plane
(:func:`rotref.fits.frame.plane_frame`), fits a circle to the 2D coordinates ``q_k`` and maps the centre
back. With isotropic Gaussian noise the out-of-plane and in-plane parameters are decoupled to first
order (see :mod:`rotref.crb`), so fitting the plane first loses nothing. The fits are computed in
coordinates centred on the centroid and scaled to unit root-mean-square distance, which keeps the
moment matrices well conditioned.

Functional models (texts: :data:`MODELS`; objectives: :func:`objective`)
-----------------------------------------------------------------------
``kasa``
    Kasa (1976): minimises ``sum_k (|q_k - c|^2 - R^2)^2`` (mm^4; residuals ``|q_k - c|^2 - R^2``),
    linear least squares.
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
    Orthogonal (geometric) least squares, ``sum_k (|q_k - c| - R)^2`` (mm^2; residuals
    ``|q_k - c| - R``), by Newton's method from the Taubin fit (:func:`_geometric_clean_2d`) and, for
    the members it does not settle cleanly, a vectorised Levenberg-Marquardt (:func:`_geometric_2d`);
    the maximum-likelihood estimate in the plane for isotropic Gaussian noise.

Faces: :func:`kasa` ... :func:`geometric` and :func:`circle_2d` flag (batch API, reasons of
:data:`rotref.fits.frame.REASONS`); :func:`kasa_circle` and :func:`geometric_circle` are strict
(reference API); all over :func:`fit_in_plane`. Adding a fit: a 2D kernel here, a branch of
:func:`_fit_2d`, a face, its :data:`MODELS` entry, and its key in :data:`rotref.fits.ESTIMATORS`.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotref._validate import as_points
from rotref.fits.frame import (CHUNK_POINTS, MAX_CHUNK_MEMBERS, MIN_CHUNK_MEMBERS, finish, flatten, frame_and_reasons,
                               in_chunks, orient, refuse, sym3_apply, sym3_cofactors, unflatten)
from rotref.fits.models import ALGEBRAIC, IN_PLANE, IN_PLANE_FITS as MODELS, REFUSAL_THRESHOLD
from rotref.fits.plane import PLANE_METHODS, _plane, plane_basis, to_plane

__all__ = ["METHODS", "ALGEBRAIC", "IN_PLANE", "MODELS", "residuals", "objective", "objective_rounding",
           "SOLVERS", "fit_in_plane", "circle_2d", "kasa", "pratt", "taubin", "hyper", "geometric", "kasa_circle",
           "geometric_circle"]

METHODS = ("kasa", "pratt", "taubin", "hyper", "geometric")
"""The in-plane fits, in the order of the specification."""

_Floats: TypeAlias = NDArray[np.float64]
"""A float array of the 2D kernels (components (n, B) in, (B,) out)."""
_Flags: TypeAlias = NDArray[np.bool_]
"""A boolean array (B,): the members whose algebraic fit is a straight line."""
_Reasons: TypeAlias = NDArray[np.object_]
"""An object array of str (B,): the reasons of :data:`rotref.fits.frame.REASONS` ('' for a good fit)."""






def residuals(method: str, q: ArrayLike, centre: ArrayLike, radius: ArrayLike) -> np.ndarray:
    """The residuals of a fit with an objective: Kasa ``|q_k - c|^2 - R^2`` (mm^2), geometric
    ``|q_k - c| - R`` (mm); ``q`` (..., n, d), ``centre`` (..., d), ``radius`` (...)."""
    q, c, r = np.asarray(q, float), np.asarray(centre, float), np.asarray(radius, float)
    d = np.linalg.norm(q - c[..., None, :], axis=-1)
    if method == "kasa":
        return d * d - r[..., None] ** 2
    if method == "geometric":
        return d - r[..., None]
    raise ValueError(f"{method!r} has no residuals of its own (only 'kasa' and 'geometric' do)")


def objective(method: str, q: ArrayLike, centre: ArrayLike, radius: ArrayLike) -> np.ndarray:
    """The objective of a fit (the sum of its squared :func:`residuals`): Kasa mm^4, geometric mm^2."""
    res = residuals(method, q, centre, radius)
    return (res * res).sum(axis=-1)


def objective_rounding(method: str, q: ArrayLike, centre: ArrayLike, radius: ArrayLike) -> np.ndarray:
    """A bound of the rounding error of :func:`objective` evaluated in double precision."""
    q, c, r = np.asarray(q, float), np.asarray(centre, float), np.asarray(radius, float)
    d = np.linalg.norm(q - c[..., None, :], axis=-1)
    res = residuals(method, q, c, r)
    size = d * d + r[..., None] ** 2 if method == "kasa" else d + np.abs(r)[..., None]
    return 16 * 2.0 ** -53 * ((2 * np.abs(res) * size).sum(axis=-1) + (size * size).sum(axis=-1) * 2.0 ** -53)

def _mean0(x: _Floats) -> _Floats:
    """``x.mean(0)`` (the same sum and division) without numpy's Python wrapper."""
    return np.add.reduce(x, axis=0) / x.shape[0]


def _rms_scale(qx: _Floats, qy: _Floats) -> _Floats:
    """RMS distance of centred components (n, B) from their origin (B,), 1 where it is 0."""
    tmp = qx * qx
    tmp += np.multiply(qy, qy, out=np.empty_like(tmp))
    scale = np.sqrt(_mean0(tmp))
    return np.where(scale > 0, scale, 1.0)


def _normalise_2d(qx: _Floats, qy: _Floats) -> tuple[_Floats, _Floats, tuple[_Floats, _Floats], _Floats]:
    rx, ry = _mean0(qx), _mean0(qy)
    qx, qy = qx - rx, qy - ry
    scale = _rms_scale(qx, qy)
    qx /= scale
    qy /= scale
    return qx, qy, (rx, ry), scale


def _moments3(qx: _Floats, qy: _Floats) -> tuple[_Floats, _Floats, _Floats, _Floats, _Floats, _Floats]:
    """Mean second and third moments ``Mxx, Myy, Mxy, Mxz, Myz`` of the normalised coordinates, and
    ``z = x^2 + y^2`` (n, B)."""
    xx = qx * qx
    yy = qy * qy
    z = xx + yy
    tmp = np.multiply(qx, qy, out=np.empty_like(z))
    mxx, myy = _mean0(xx), _mean0(yy)
    mxy = _mean0(tmp)
    mxz = _mean0(np.multiply(qx, z, out=tmp))
    myz = _mean0(np.multiply(qy, z, out=tmp))
    return mxx, myy, mxy, mxz, myz, z


def _moments(qx: _Floats, qy: _Floats) -> tuple[_Floats, _Floats, _Floats, _Floats, _Floats, _Floats]:
    """:func:`_moments3` and the fourth moment ``Mzz`` in place of ``z``."""
    mxx, myy, mxy, mxz, myz, z = _moments3(qx, qy)
    return mxx, myy, mxy, mxz, myz, _mean0(np.multiply(z, z, out=z))


def _kasa_2d(qx: _Floats, qy: _Floats) -> tuple[_Floats, _Floats, _Floats]:
    """Kasa on centred data: ``min sum (z + D x + E y + F)^2`` gives ``F = -mean z`` and
    ``[Mxx Mxy; Mxy Myy] [D E]^T = -[Mxz Myz]^T``; centre ``-(D, E) / 2``, ``R^2 = (D^2 + E^2) / 4 - F``."""
    return _kasa_from_moments(*_moments3(qx, qy)[:5])


def _kasa_from_moments(mxx: _Floats, myy: _Floats, mxy: _Floats, mxz: _Floats, myz: _Floats
                       ) -> tuple[_Floats, _Floats, _Floats]:
    """:func:`_kasa_2d` from the moments of :func:`_moments3`."""
    det = mxx * myy - mxy * mxy
    ok = det > 1e-14 * (mxx + myy) ** 2
    det = np.where(ok, det, 1.0)
    dd = -(myy * mxz - mxy * myz) / det
    ee = -(mxx * myz - mxy * mxz) / det
    r2 = (dd * dd + ee * ee) / 4.0 + (mxx + myy)
    r = np.sqrt(np.where(ok & (r2 >= 0), r2, np.nan))
    return np.where(ok, -dd / 2.0, np.nan), np.where(ok, -ee / 2.0, np.nan), r


def _taubin_newton(qx: _Floats, qy: _Floats, iterations: int = 20) -> tuple[_Floats, _Floats, _Floats]:
    """Taubin fit by Newton's method on its characteristic polynomial from 0 (Chernov's
    ``TaubinNewton``), vectorised with at most ``iterations`` steps; a cheap start for geometric LS."""
    return _taubin_from_moments(_moments(qx, qy), iterations)


def _taubin_from_moments(moments: tuple[_Floats, ...], iterations: int = 20) -> tuple[_Floats, _Floats, _Floats]:
    """:func:`_taubin_newton` from the moments of :func:`_moments`. The loop stops early once a step
    changes no member (every later step would repeat it: the same numbers as all ``iterations``)."""
    mxx, myy, mxy, mxz, myz, mzz = moments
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
        if not np.any(keep & ((xn != x) | (yn != y))):
            break
        x = np.where(keep, xn, x)
        y = np.where(keep, yn, y)
    det = x * x - x * mz + cov
    det = np.where(det != 0, det, np.nan)
    cx = (mxz * (myy - x) - myz * mxy) / det / 2.0
    cy = (myz * (mxx - x) - mxz * mxy) / det / 2.0
    return cx, cy, np.sqrt(cx * cx + cy * cy + mz)


def _conic_to_circle(a: _Floats) -> tuple[_Floats, _Floats, _Floats, _Flags]:
    """Circle of the algebraic parameters ``a = (A, B, C, D)`` (batch, 4) of ``A z + B x + C y + D = 0``."""
    big = np.max(np.abs(a), axis=-1)
    line = np.abs(a[..., 0]) <= 1e-12 * big
    a0 = np.where(line, 1.0, a[..., 0])
    cx, cy = -a[..., 1] / (2.0 * a0), -a[..., 2] / (2.0 * a0)
    disc = a[..., 1] ** 2 + a[..., 2] ** 2 - 4.0 * a[..., 0] * a[..., 3]
    r = np.sqrt(np.where(disc >= 0, disc, np.nan)) / (2.0 * np.abs(a0))
    return np.where(line, np.nan, cx), np.where(line, np.nan, cy), np.where(line, np.nan, r), line


def _constrained_algebraic(qx: _Floats, qy: _Floats, kind: str) -> tuple[_Floats, _Floats, _Floats, _Flags]:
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


_NEWTON_MIN_SPREAD = 1e-2  # the moment (Newton) path of Pratt/Hyper only where the smaller normalised
# in-plane spread is at least this (of the unit mean square): shorter arcs take the SVD path
_NEWTON_TOL = 1e-15        # Newton's last step at most this of Mz (about 1): the root to rounding


def _algebraic_newton(qx: _Floats, qy: _Floats, kind: str) -> tuple[_Floats, _Floats, _Floats, _Flags]:
    """Pratt or Hyper from the moments of centred data, by Newton's method on the characteristic
    polynomial (Chernov's ``PrattNewton``), and the members where that is to full accuracy.

    For centred coordinates (``mean x = mean y = 0``) both constraint matrices give the same
    polynomial ``P(eta) = det(M - eta N)``:
    ``(Mzz - Mz^2 - 4 Mz eta - 4 eta^2) (eta^2 - Mz eta + Cov) - q0 + q1 eta`` with
    ``Cov = Mxx Myy - Mxy^2``, ``q0 = Mxz^2 Myy + Myz^2 Mxx - 2 Mxz Myz Mxy``, ``q1 = Mxz^2 + Myz^2``;
    its smallest non-negative root (Newton from 0) is the wanted eigenvalue. The centre solves the
    rows of ``x`` and ``y``: ``c = (Mxz (Myy - eta) - Myz Mxy, Myz (Mxx - eta) - Mxz Mxy) / (2 DET)``,
    ``DET = eta^2 - Mz eta + Cov``; from the row of ``1``, ``R^2 = |c|^2 + Mz + 2 eta`` (Pratt) or
    ``|c|^2 + Mz - 2 eta`` (Hyper). ``ok``: converged (last step at most 1e-15 of ``Mz``, the
    rounding level of the polynomial; the centre and radius then move by a few 1e-17 relative) to a
    non-negative root, on a set whose smaller normalised in-plane spread is at least 1e-2 of ``Mz``
    (so that the 2x2 system is well conditioned); elsewhere :func:`_constrained_algebraic` is used
    (the SVD of the design matrix keeps the digits that the moments lose on short arcs)."""
    mxx, myy, mxy, mxz, myz, mzz = _moments(qx, qy)
    mz = mxx + myy
    cov = mxx * myy - mxy * mxy
    f0 = mzz - mz * mz
    q0 = mxz * mxz * myy + myz * myz * mxx - 2.0 * mxz * myz * mxy
    q1 = mxz * mxz + myz * myz
    eta = np.zeros_like(mz)
    step = np.ones_like(mz)
    for _ in range(30):
        f = f0 - eta * (4.0 * mz + 4.0 * eta)
        g = eta * eta - mz * eta + cov
        p = f * g - q0 + q1 * eta
        dp = -(4.0 * mz + 8.0 * eta) * g + f * (2.0 * eta - mz) + q1
        step = p / np.where(dp != 0, dp, 1.0)
        eta = eta - step
        if np.all(np.abs(step) <= _NEWTON_TOL * mz):
            break
    det = eta * eta - eta * mz + cov
    safe = np.where(det != 0, det, 1.0)
    cx = (mxz * (myy - eta) - myz * mxy) / safe / 2.0
    cy = (myz * (mxx - eta) - mxz * mxy) / safe / 2.0
    r2 = cx * cx + cy * cy + mz + (2.0 * eta if kind == "pratt" else -2.0 * eta)
    small = 0.5 * (mz - np.sqrt((mxx - myy) ** 2 + 4.0 * mxy * mxy))
    ok = ((np.abs(step) <= _NEWTON_TOL * mz) & (eta >= -_NEWTON_TOL * mz) & (small >= _NEWTON_MIN_SPREAD * mz)
          & (det != 0) & (r2 > 0) & np.isfinite(cx) & np.isfinite(cy) & (cx * cx + cy * cy < 1e12))
    return cx, cy, np.sqrt(np.where(ok, r2, 1.0)), ok


def _pratt_hyper_2d(qx: _Floats, qy: _Floats, kind: str) -> tuple[_Floats, _Floats, _Floats, _Flags]:
    """Pratt or Hyper on normalised data: the moment path (:func:`_algebraic_newton`) where it is to
    full accuracy, the SVD path (:func:`_constrained_algebraic`) for the others."""
    cx, cy, r, ok = _algebraic_newton(qx, qy, kind)
    line = np.zeros(cx.shape, dtype=bool)
    hard = np.flatnonzero(~ok)
    if hard.size:
        hx, hy, hr, hl = _constrained_algebraic(np.ascontiguousarray(qx[:, hard]), np.ascontiguousarray(qy[:, hard]),
                                                kind)
        cx[hard], cy[hard], r[hard], line[hard] = hx, hy, hr, hl
    return cx, cy, r, line


def _taubin_2d(qx: _Floats, qy: _Floats) -> tuple[_Floats, _Floats, _Floats, _Flags]:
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


def _geometric_2d(qx: _Floats, qy: _Floats, max_iter: int = 500, tol: float = 1e-10
                  ) -> tuple[_Floats, _Floats, _Floats, _Reasons]:
    """Levenberg-Marquardt for ``min sum_k (|q_k - c| - R)^2`` on normalised coordinates (unit RMS).

    Starts from Taubin (Newton form; Kasa where that fails), which is within O(sigma^2) of the
    solution, so the first steps are plain Gauss-Newton (``lam = 0``). Each step solves
    ``(J^T J + lam diag(J^T J)) delta = -J^T r`` in closed form; a step is kept only if it lowers the
    cost (then ``lam`` is divided by 10), otherwise ``lam`` becomes ``max(10 lam, 1e-3)``, at most
    1e12. A member stops when a kept step is below ``tol (1 + R)``, the cost is zero to rounding, or a
    rejected step changes the cost by less than 1e-12 of it; one whose radius passes 1e7 spreads is
    reported as diverged. Finished members are dropped from the arrays once they are half of them.
    Near-collinear draws on short arcs can need a few hundred iterations, hence ``max_iter = 500``
    (only the unfinished members are iterated). The arrays are updated without temporaries where
    every member's step was kept (the usual Gauss-Newton phase); the arithmetic is that of the
    textbook loop, number for number. The gathered copies are member-major in memory (numpy's layout
    of ``qx[:, idx]``), so that every sum over the points runs along contiguous memory (numpy's
    pairwise summation), as the Monte Carlo record was computed.

    The rule that ends a fit on a rejected step whose cost change is below 1e-12 of the cost stops,
    on noisy short arcs, up to a few 1e-9 R from the minimum (the cost cannot tell such steps apart):
    this solver is kept for the members the batch API cannot fit cleanly
    (:func:`_geometric_clean_2d`), whose recorded answers are its own.

    Returns ``cx, cy, r`` (batch,) and reasons (batch,) ('' or 'did not converge' / 'radius diverged').
    """
    n, b = qx.shape
    moments = _moments(qx, qy)
    cx, cy, r = _taubin_from_moments(moments)
    fallback = ~(np.isfinite(cx) & np.isfinite(cy) & np.isfinite(r))
    if np.any(fallback):
        kx, ky, kr = _kasa_from_moments(*moments[:5])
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
    d = dx * dx
    d += np.multiply(dy, dy, out=np.empty_like(d))
    np.sqrt(d, out=d)
    res = d - ar
    tmp = np.empty_like(d)
    cost = np.add.reduce(np.multiply(res, res, out=tmp), axis=0)
    nf = float(n)
    add = np.add.reduce
    for it in range(max_iter):
        if idx.size == 0:
            break
        d_safe = d if d.min() > 0 else np.where(d > 0, d, 1e-300)
        # jx, jy: minus the Jacobian's columns; every sum below is the textbook loop's, its sign
        # exact (negation commutes with rounding)
        jx, jy = np.divide(dx, d_safe), np.divide(dy, d_safe)
        a11 = add(np.multiply(jx, jx, out=tmp), axis=0)
        a22 = add(np.multiply(jy, jy, out=tmp), axis=0)
        a12 = add(np.multiply(jx, jy, out=tmp), axis=0)
        a13, a23 = add(jx, axis=0), add(jy, axis=0)
        h1 = add(np.multiply(jx, res, out=tmp), axis=0)      # -g1
        h2 = add(np.multiply(jy, res, out=tmp), axis=0)      # -g2
        h3 = add(res, axis=0)                                # -g3
        damp = 1.0 + alam
        m11, m22, m33 = a11 * damp, a22 * damp, nf * damp
        cof, det = sym3_cofactors(m11, a12, a13, m22, a23, m33)
        s1, s2, s3 = sym3_apply(cof, h1, h2, h3, np.where(det != 0, det, 1e-300))
        ncx, ncy, nr = acx + s1, acy + s2, ar + s3
        ndx, ndy = np.subtract(ax, ncx, out=jx), np.subtract(ay, ncy, out=jy)
        nd = np.multiply(ndx, ndx)
        nd += np.multiply(ndy, ndy, out=tmp)
        np.sqrt(nd, out=nd)
        nres = nd - nr
        ncost = add(np.multiply(nres, nres, out=tmp), axis=0)
        better = ncost < cost
        step = np.sqrt(s1 * s1 + s2 * s2 + s3 * s3)
        done = (better & (step <= tol * (1.0 + np.abs(nr)))) | (cost <= 1e-28 * nf) \
            | (~better & (np.abs(cost - ncost) <= 1e-12 * cost))
        if np.all(better):
            acx, acy, ar = ncx, ncy, nr
            dx, dy, d, res, cost = ndx, ndy, nd, nres, ncost
            alam = alam * 0.1
        else:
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
                tmp = np.empty_like(d)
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


_CLEAN_STEPS = 10
"""Newton steps within which a member of :func:`_geometric_clean_2d` counts as clean."""
_CLEAN_RADIUS = 5.0
"""Largest radius of a clean geometric fit, in units of the points' RMS distance from their centroid
(about ``3.5 / span`` for points spread evenly over an arc of ``span`` radians: arcs of more than
about 40 degrees); a longer radius is ill-conditioned (:func:`_geometric_clean_2d`)."""
_CLEAN_TOL = 1e-10
"""Step (normalised units, relative to ``1 + R``) at which :func:`_geometric_clean_2d` stops: Newton
converges quadratically, so what is left after such a step is of order its square (rounding)."""
_START_STEPS = 6
"""Newton steps on Taubin's characteristic polynomial for :func:`_geometric_clean_2d`'s start (it
converges quadratically from 0; 3 steps bring the bench's circles to 1e-15, and a start less exact
only costs the fit a step)."""


def _geometric_clean_2d(qx: _Floats, qy: _Floats) -> tuple[_Floats, _Floats, _Floats, _Flags]:
    """Geometric least squares ``min F = 1/2 sum_k (d_k - R)^2``, ``d_k = |q_k - c|``, by Newton's
    method, for the members that need nothing more: the batch API's fast path (normalised, centred
    coordinates (n, B)).

    From the Taubin circle (within O(sigma^2) of the minimum), each step solves ``H delta = -g`` with
    the exact Hessian, in closed form. With ``j_k = (q_k - c) / d_k`` (so ``|j_k| = 1``) and
    ``w_k = 1 / d_k``: ``-g = (sum (q_k - c) - R sum j_k, sum d_k - n R)`` and
    ``H = [[(n - R sum w_k) I + R sum w_k j_k j_k^T, sum j_k], [sum j_k^T, n]]`` (the Gauss-Newton
    matrix plus ``sum_k (d_k - R) (I - j_k j_k^T) / d_k``), so each step forms only ``sum d_k``,
    ``sum w_k``, ``sum j_k``, ``sum w_k j_x^2`` and ``sum w_k j_x j_y`` over the points. A member is
    *clean* when at every step the Hessian is positive definite and the step shorter than the one
    before, and a step of at most :data:`_CLEAN_TOL` ``(1 + R)`` comes within :data:`_CLEAN_STEPS`
    steps, at a radius of at most :data:`_CLEAN_RADIUS`; its answer is the point after that step
    (the minimum to rounding: ``tests/test_estimators.py`` compares it with the strict face's
    Gauss-Newton to rounding, at 1e-9 mm on R = 125 mm). Every other member
    (no Taubin circle, an indefinite Hessian, a step that grows, slow convergence, a long radius) is
    left to the damped solver :func:`_geometric_2d`, which also names the failures.

    Returns ``cx, cy, r`` (B,) (meaningful where clean) and ``clean`` (B,).
    """
    n, b = qx.shape
    nf = float(n)
    add = np.add.reduce
    cx, cy, r = _taubin_from_moments(_moments(qx, qy), iterations=_START_STEPS)
    live = np.isfinite(cx) & np.isfinite(cy) & np.isfinite(r)
    cx, cy, r = np.where(live, cx, 0.0), np.where(live, cy, 0.0), np.where(live, r, 1.0)
    sx, sy = add(qx, axis=0), add(qy, axis=0)
    dx, dy, d, tmp = (np.empty_like(qx) for _ in range(4))
    n33 = np.full(b, nf)
    clean = np.zeros(b, dtype=bool)
    ox, oy, orad = cx, cy, r
    previous = np.full(b, np.inf)
    for _ in range(_CLEAN_STEPS):
        np.subtract(qx, cx, out=dx)
        np.subtract(qy, cy, out=dy)
        np.multiply(dx, dx, out=d)
        np.add(d, np.multiply(dy, dy, out=tmp), out=d)
        np.sqrt(d, out=d)
        sum_d = add(d, axis=0)
        w = np.divide(1.0, d, out=d)
        sum_w = add(w, axis=0)
        jx, jy = np.multiply(dx, w, out=dx), np.multiply(dy, w, out=dy)
        sum_jx, sum_jy = add(jx, axis=0), add(jy, axis=0)
        wjx = np.multiply(jx, w, out=w)
        sum_wxx = add(np.multiply(jx, wjx, out=tmp), axis=0)
        sum_wxy = add(np.multiply(jy, wjx, out=tmp), axis=0)
        diagonal = nf - r * sum_w
        h11, h22, h12 = diagonal + r * sum_wxx, diagonal + r * (sum_w - sum_wxx), r * sum_wxy
        cof, det = sym3_cofactors(h11, h12, sum_jx, h22, sum_jy, n33)
        s1, s2, s3 = sym3_apply(cof, sx - nf * cx - r * sum_jx, sy - nf * cy - r * sum_jy, sum_d - nf * r,
                                np.where(det != 0, det, 1e-300))
        size = np.sqrt(s1 * s1 + s2 * s2 + s3 * s3)
        good = (h11 > 0) & (cof[5] > 0) & (det > 0) & (size < previous)   # cof[5]: the leading 2x2 minor
        cx, cy, r = cx + s1, cy + s2, r + s3
        done = live & good & (size <= _CLEAN_TOL * (1.0 + np.abs(r)))
        ox, oy, orad = np.where(done, cx, ox), np.where(done, cy, oy), np.where(done, r, orad)
        clean |= done
        live &= good & ~done
        if not np.any(live):
            break
        previous = size
    clean &= np.abs(orad) <= _CLEAN_RADIUS
    return ox, oy, np.abs(orad), clean


def _fit_2d(qx: _Floats, qy: _Floats, method: str) -> tuple[_Floats, _Floats, _Floats, _Reasons]:
    """Dispatch a 2D fit on normalised components; returns cx, cy, r and reasons ('' where fine)."""
    b = qx.shape[1]
    reasons = np.full(b, "", dtype=object)
    if method == "kasa":
        cx, cy, r = _kasa_2d(qx, qy)
    elif method in ("pratt", "hyper"):
        cx, cy, r, line = _pratt_hyper_2d(qx, qy, method)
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


def _collinear_2d(qx: _Floats, qy: _Floats) -> _Flags:
    """Members (components (n, B), centred) whose points lie on one line by the specification's test,
    ``sigma_2 <= REFUSAL_THRESHOLD sigma_1`` with ``sigma_1 >= sigma_2`` the singular values of the centred
    points (fewer than 2 distinct points included). The spreads are measured along the principal axes
    (angle ``atan2(2 Mxy, Mxx - Myy) / 2``) from the rotated points themselves, not from the moments'
    determinant, which cancels: an error of the axis of order eps leaves the minor spread in error by about
    eps times the major one, far below the threshold."""
    mxx, myy, mxy = (qx * qx).mean(0), (qy * qy).mean(0), (qx * qy).mean(0)
    phi = 0.5 * np.arctan2(2.0 * mxy, mxx - myy)
    c, s = np.cos(phi), np.sin(phi)
    major, minor = c * qx + s * qy, c * qy - s * qx
    return np.sqrt((minor * minor).mean(0)) <= REFUSAL_THRESHOLD * np.sqrt((major * major).mean(0))


def circle_2d(q: ArrayLike, method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circle fit to 2D points: centre (batch, 2) and radius (batch,) in the units of ``q``.

    Parameters
    ----------
    q : array_like, shape (batch, n, 2)
    method : {'kasa', 'pratt', 'taubin', 'hyper', 'geometric'}

    Returns
    -------
    center, radius, reasons
        NaN and a reason (see :data:`REASONS`) for members without a fit; ``'collinear points'`` for
        points on one line (:func:`_collinear_2d`, the specification's threshold). A point given twice
        counts twice.
    """
    pts = as_points(q, min_points=3, name="q", dim=2)
    lead = pts.shape[:-2]
    pts = pts.reshape((-1,) + pts.shape[-2:])
    qx, qy, (rx, ry), scale = _normalise_2d(np.ascontiguousarray(pts[..., 0].T),
                                            np.ascontiguousarray(pts[..., 1].T))
    collinear = _collinear_2d(qx, qy)
    with np.errstate(divide="ignore", invalid="ignore"):  # the collinear members are overwritten below
        cx, cy, r, reasons = _fit_2d(qx, qy, method)
    reasons = np.where(collinear, "collinear points", reasons).astype(object)
    cx, cy, r = (np.where(collinear, np.nan, x) for x in (cx, cy, r))
    center = np.stack([rx + cx * scale, ry + cy * scale], axis=-1)
    return center.reshape(lead + (2,)), (r * scale).reshape(lead), reasons.reshape(lead)

SOLVERS = ("levenberg_marquardt", "gauss_newton")
"""The two solvers of the geometric fit (one model, one objective; see :func:`fit_in_plane`)."""


def _gauss_newton_2d(u: np.ndarray, v: np.ndarray, iterations: int = 50
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Geometric least squares by Gauss-Newton from the Kasa circle, to rounding.

    ``u, v`` (n, B) plane coordinates (mm). Each step is the least-squares solution of the linearised
    problem by the SVD of the Jacobian (not its normal equations, whose condition is the square: on
    an arc of 0.01 degree that is about 1e15 and the solve fails); at most ``iterations`` steps, a
    member stops when its step is below 1e-14 of the radius. No damping and no divergence test: the
    strict face's solver. Returns ``cu, cv, r`` (B,) and reasons (B,) (those of the Kasa start)."""
    cu, cv, r, reasons = fit_in_plane(u, v, "kasa")
    uv = np.stack([u.T, v.T], axis=-1)
    c = np.stack([cu, cv], axis=-1)
    r = r.copy()
    done = reasons != ""
    c = np.where(done[:, None], 0.0, c)
    r = np.where(done, 1.0, r)
    for _ in range(iterations):
        diff = uv - c[..., None, :]
        dist = np.linalg.norm(diff, axis=-1)
        res = dist - r[..., None]
        jac = np.concatenate([-diff / dist[..., None], -np.ones(dist.shape + (1,))], axis=-1)
        uu, sv, vt = np.linalg.svd(jac, full_matrices=False)
        inv = np.where(sv > 1e-15 * sv[..., :1], 1.0 / np.where(sv > 0, sv, 1.0), 0.0)
        step = -np.einsum("...ji,...j,...kj,...k->...i", vt, inv, uu, res)
        step = np.where(done[..., None], 0.0, step)
        c = c + step[..., :2]
        r = r + step[..., 2]
        done |= np.linalg.norm(step, axis=-1) <= 1e-14 * np.abs(r)
        if np.all(done):
            break
    return c[:, 0], c[:, 1], r, reasons


def fit_in_plane(u: np.ndarray, v: np.ndarray, method: str, solver: str = "levenberg_marquardt"
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kernel of every in-plane fit: plane coordinates ``u, v`` (n, B) (mm) -> centre ``(cu, cv)``
    (B,) each, radius (B,) and the fit's reasons (B,), computed normalised to unit RMS about the centroid.

    ``solver`` (geometric fit only): ``'levenberg_marquardt'`` (:func:`_geometric_2d`: damped, from
    Taubin, flags members that do not converge or run off to a line; stops at a step of 1e-10 (1 + R) in
    the normalised coordinates, which on noisy short arcs leaves up to a few 1e-9 R: 4e-7 mm at
    R = 125 mm on 4 points over 86 degrees with sigma 0.5 mm; the batch API :func:`geometric` uses it
    only for the members its Newton fast path :func:`_geometric_clean_2d` does not fit cleanly) or
    ``'gauss_newton'`` (the strict face's: SVD
    Gauss-Newton from Kasa to rounding, 4e-11 mm there against the 50-digit fit of
    :mod:`rotref.highprec`; no damping, no flags). Two solvers of one objective are kept because
    either alone would change one API's numbers: the batch's (and the Monte Carlo record built on it)
    or the reference's accuracy.
    """
    if method == "geometric" and solver == "gauss_newton":
        return _gauss_newton_2d(u, v)
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    qx, qy, (rx, ry), scale = _normalise_2d(u, v)
    cx, cy, r, reasons = _fit_2d(qx, qy, method)
    return rx + cx * scale, ry + cy * scale, r * scale, reasons


def _in_plane_kernel(pts: np.ndarray, method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat validated points (B, n, 3) -> centre (B, 3), radius (B,), reasons (B,) before :func:`finish`.
    Not the geometric fit's (:func:`_geometric_kernel`)."""
    (centroid, frame, coords), reasons = frame_and_reasons(pts)
    cu, cv, r, fit_reasons = fit_in_plane(coords[0], coords[1], method)
    centre = (centroid + cu * frame[0] + cv * frame[1]).T
    return centre, r, np.where(reasons == "", fit_reasons, reasons).astype(object)


def _geometric_kernel(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The geometric fit's flagging kernel in the closed-form plane frame: centre, radius, reasons and
    ``redo`` (B,), the members that are not *clean* there (flagged, no Taubin circle, an indefinite
    Hessian or a growing step, more than :data:`_CLEAN_STEPS` steps or a radius over
    :data:`_CLEAN_RADIUS`: see :func:`_geometric_clean_2d`), which :func:`_in_plane` fits again, from
    scratch, in the Jacobi frame (``plane_frame(closed_form=False)``) with the damped solver
    (:func:`_geometric_jacobi`); that answer is theirs.

    Why two frames: the two agree to rounding, and a clean fit is at the minimum to rounding in
    either, but on ill-posed members (a few points on 30 degree arcs at 5 mm noise) the
    iterations turn rounding-level changes of the coordinates into different answers, and the Monte
    Carlo record's heavy-tailed statistics of those members were computed in the Jacobi frame. Those
    members keep exactly their recorded answers; the others (nearly all) get the faster frame."""
    (centroid, frame, coords), reasons = frame_and_reasons(pts)
    # the frame's coordinates are centred on the centroid already: only scaled to unit RMS here
    u, v = coords[0], coords[1]
    scale = _rms_scale(u, v)
    inv = 1.0 / scale
    with np.errstate(all="ignore"):  # members without a Taubin circle or running off: not clean
        cx, cy, r, clean = _geometric_clean_2d(u * inv, v * inv)
    centre = (centroid + (cx * scale) * frame[0] + (cy * scale) * frame[1]).T
    return centre, r * scale, reasons.astype(object), ~clean | (reasons != "")


def _geometric_jacobi(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The geometric fit in the Jacobi plane frame (the members :func:`_geometric_kernel` redoes)."""
    (centroid, frame, coords), reasons = frame_and_reasons(pts, closed_form=False)
    cu, cv, r, fit_reasons = fit_in_plane(coords[0], coords[1], "geometric")
    centre = (centroid + cu * frame[0] + cv * frame[1]).T
    return centre, r, np.where(reasons == "", fit_reasons, reasons).astype(object)


def _in_plane(points: ArrayLike, method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pts, lead = flatten(points)
    if method == "geometric":
        centre, r, reasons, redo = in_chunks(_geometric_kernel, pts)
        idx = np.flatnonzero(redo)
        if idx.size:   # the damped solver holds about twice the arrays of the closed forms: half the chunk
            centre[idx], r[idx], reasons[idx] = in_chunks(
                _geometric_jacobi, np.ascontiguousarray(pts[idx]), CHUNK_POINTS // 2,
                (MIN_CHUNK_MEMBERS, MAX_CHUNK_MEMBERS // 2))
    else:
        centre, r, reasons = in_chunks(lambda chunk: _in_plane_kernel(chunk, method), pts)
    return unflatten(lead, *finish(centre, r, reasons))


def kasa(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kasa fit in the fitted plane: minimises ``sum (|x_k - c|^2 - R^2)^2`` (flagging face)."""
    return _in_plane(points, "kasa")


def pratt(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pratt fit in the fitted plane (algebraic distance, constraint ``B^2 + C^2 - 4AD = 1``)."""
    return _in_plane(points, "pratt")


def taubin(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Taubin fit in the fitted plane (algebraic distance normalised by its mean squared gradient)."""
    return _in_plane(points, "taubin")


def hyper(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hyper fit (Al-Sharadqah & Chernov 2009) in the fitted plane: no essential bias to second order."""
    return _in_plane(points, "hyper")


def geometric(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geometric least squares ``min sum (|x_k - c| - R)^2`` in the fitted plane (flagging face):
    Newton from Taubin where it settles cleanly (:func:`_geometric_clean_2d`), else the damped
    solver :func:`_geometric_2d` in the Jacobi frame (:func:`_geometric_kernel`)."""
    return _in_plane(points, "geometric")



def _strict(points: ArrayLike, method: str, fit: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The strict face of an in-plane fit in the ``'svd'`` or ``'eq1'`` plane."""
    pts = as_points(points)
    if method not in PLANE_METHODS:
        raise ValueError(f"method must be one of {PLANE_METHODS}, got {method!r}")
    lead, n = pts.shape[:-2], pts.shape[-2]
    flat = np.ascontiguousarray(pts.reshape((-1, n, 3)))
    (centroid, frame, coords), reasons = frame_and_reasons(flat)
    refuse(reasons)
    if method == "svd":
        origin, e1, e2, u, v = centroid.T, frame[0].T, frame[1].T, coords[0], coords[1]
        normal = orient(frame[2].T, flat)
    else:
        origin, normal = _plane(flat, "eq1")
        e1, e2 = plane_basis(normal)
        uv = to_plane(flat, origin, np.stack([e1, e2], axis=-2))
        u, v = np.ascontiguousarray(uv[..., 0].T), np.ascontiguousarray(uv[..., 1].T)
    cu, cv, r, fit_reasons = fit_in_plane(u, v, fit, solver="gauss_newton")
    refuse(fit_reasons)
    centre = origin + cu[:, None] * e1 + cv[:, None] * e2
    return centre.reshape(lead + (3,)), r.reshape(lead), normal.reshape(lead + (3,))


def kasa_circle(points: ArrayLike, method: str = "svd") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kasa (algebraic) circle in the fitted plane: centre (..., 3), radius (...), normal (..., 3); strict.

    Minimises ``sum_k (|x_k - c|^2 - R^2)^2`` in the 2D coordinates of the plane of
    :func:`rotref.fits.plane.fit_plane` (``method``); the kernel of :func:`kasa`. The normal is signed
    by the points' sense of rotation.
    """
    return _strict(points, method, "kasa")


def geometric_circle(points: ArrayLike, method: str = "svd") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthogonal (geometric) least-squares circle in the fitted plane: centre, radius, normal; strict.

    Minimises ``sum_k (|x_k - c| - R)^2`` over the in-plane centre and ``R``: the model of
    :func:`geometric`, solved by Gauss-Newton from the Kasa circle to rounding (the ``'gauss_newton'``
    solver of :func:`fit_in_plane`; why two solvers: there).
    """
    return _strict(points, method, "geometric")

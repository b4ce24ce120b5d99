"""Cramér-Rao lower bound for a circle's centre and radius from n noisy points (Chernov & Lesort 2004).

Functional model
----------------
Point ``k`` (k = 1..n) is observed as ``x_k = c + R (cos phi_k e1 + sin phi_k e2) + eps_k`` with
independent isotropic Gaussian noise ``eps_k ~ N(0, sigma^2 I)`` (mm). The parameters of interest are
the centre ``c`` and radius ``R``; the angular positions ``phi_k`` are unknown nuisance parameters (the
"functional" model of Chernov & Lesort 2004, Section 2), as is the orientation of the plane in 3D.

Fisher information
------------------
In the plane, the Jacobian of point ``k`` with respect to ``(a, b, R, phi_1..phi_n)`` is
``[I_2, u_k, R t_k e_k^T]`` with ``u_k = (cos phi_k, sin phi_k)`` and ``t_k = (-sin phi_k, cos phi_k)``,
so the full information is ``J^T J / sigma^2`` (:func:`full_fisher_information`). Each ``phi_k``
column is ``R t_k``, orthogonal to ``u_k``; eliminating the nuisance parameters (Schur complement)
projects every point's rows onto its radial direction and leaves::

    F = (1 / sigma^2) sum_k w_k w_k^T,    w_k = (cos phi_k, sin phi_k, 1)          (reduced, 3x3)

(:func:`fisher_information`); the bound is ``cov(a, b, R) >= F^-1``. The test suite re-derives the
Schur complement with SymPy; the runtime does not import SymPy.

In 3D the plane adds three parameters: the centre's component along the normal and two tilts. Their
score directions are along the normal (a tilt about ``e2`` moves point ``k`` by ``-R cos phi_k`` along
the normal, one about ``e1`` by ``R sin phi_k``), orthogonal to every in-plane direction, so with
isotropic noise the in-plane and out-of-plane blocks decouple exactly: the bound for ``R`` and the
in-plane centre is the 2D one, and the out-of-plane centre component has the bound
``sigma^2 [ (sum_k v_k v_k^T)^-1 ]_00`` with ``v_k = (1, R cos phi_k, R sin phi_k)``.

The bound is attained to first order in ``sigma`` by the geometric (maximum-likelihood) fit and by the
algebraic fits of :mod:`rotref.estimators` (Chernov & Lesort 2004; Al-Sharadqah & Chernov 2009), so a
Monte Carlo of those estimators at small noise must give ``RMSE / sqrt(CRB) -> 1``; at larger noise
and on short arcs second-order bias and heavy tails take over.

This module also holds the small helpers that sample points for such Monte Carlo checks and
summarise their errors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from rotref._validate import as_finite

__all__ = [
    "fisher_information", "full_fisher_information", "normal_information", "CircleCRB", "circle_crb",
    "arc_angles", "chord_angles", "sample_arc_points", "error_summary", "paper_geometry", "monte_carlo",
]


def _angles_radius(radius, angles, min_points=3):
    phi = as_finite(angles, "angles")
    if phi.ndim < 1 or phi.shape[-1] < min_points:
        raise ValueError(f"angles must have shape (..., n) with n >= {min_points}, got {phi.shape}")
    r = as_finite(radius, "radius")
    if np.any(r <= 0):
        raise ValueError("radius must be positive")
    return phi, r


def _sigma(sigma, phi=None):
    """Positive noise level(s) shaped to broadcast over the points: ``(..., 1)`` for one value per
    geometry, ``(..., n)`` when ``sigma`` has one value per point (same number of axes as the angles)."""
    s = as_finite(sigma, "sigma")
    if np.any(s <= 0):
        raise ValueError("sigma must be positive")
    if phi is None:
        return s
    if s.ndim == phi.ndim and s.ndim >= 1 and s.shape[-1] == phi.shape[-1]:
        return s
    return s[..., None]


def fisher_information(radius: float, angles: ArrayLike, sigma: float = 1.0) -> np.ndarray:
    """Reduced Fisher information of ``(a, b, R)`` with the angles eliminated (units 1/mm^2).

    Parameters
    ----------
    radius : float or array_like, shape (...)
        True radius ``R`` (mm). It does not enter the reduced information (kept for a uniform API).
    angles : array_like, shape (..., n)
        True angular positions ``phi_k`` (rad) of the ``n >= 3`` points.
    sigma : float or array_like, shape (...) or (..., n)
        Noise standard deviation per coordinate (mm), one per geometry or one per point (then the
        information is ``sum_k w_k w_k^T / sigma_k^2``).

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        ``sum_k w_k w_k^T / sigma^2`` with ``w_k = (cos phi_k, sin phi_k, 1)``.
    """
    phi, _ = _angles_radius(radius, angles)
    s = _sigma(sigma, phi)
    w = np.stack([np.cos(phi), np.sin(phi), np.ones_like(phi)], axis=-1) / s[..., None]
    return np.einsum("...ki,...kj->...ij", w, w)


def full_fisher_information(radius: float, angles: ArrayLike, sigma: float = 1.0) -> np.ndarray:
    """Fisher information of ``(a, b, R, phi_1, ..., phi_n)`` in the plane, shape (..., 3 + n, 3 + n).

    ``J^T J / sigma^2`` with the ``2n x (3 + n)`` Jacobian of the stacked point coordinates; singular
    structure free for ``n >= 3`` points on at least three distinct angles. Used to check the Schur
    complement behind :func:`fisher_information`.
    """
    phi, r = _angles_radius(radius, angles)
    s = _sigma(sigma, phi)
    n = phi.shape[-1]
    c, sn = np.cos(phi), np.sin(phi)
    jac = np.zeros(phi.shape[:-1] + (n, 2, 3 + n))
    jac[..., :, 0, 0] = 1.0
    jac[..., :, 1, 1] = 1.0
    jac[..., :, 0, 2] = c
    jac[..., :, 1, 2] = sn
    k = np.arange(n)
    rr = np.asarray(r)[..., None]
    jac[..., k, 0, 3 + k] = -rr * sn
    jac[..., k, 1, 3 + k] = rr * c
    jac = jac / s[..., :, None, None]
    jac = jac.reshape(phi.shape[:-1] + (2 * n, 3 + n))
    return np.einsum("...ki,...kj->...ij", jac, jac)


def normal_information(radius: float, angles: ArrayLike, sigma: float = 1.0) -> np.ndarray:
    """Fisher information of (out-of-plane centre component, tilt about e2, tilt about e1), (..., 3, 3).

    ``sum_k v_k v_k^T / sigma^2`` with ``v_k = (1, R cos phi_k, R sin phi_k)`` (signs of the tilts do
    not matter for the bound).
    """
    phi, r = _angles_radius(radius, angles)
    s = _sigma(sigma, phi)
    rr = np.asarray(r)[..., None]
    v = np.stack([np.ones_like(phi), rr * np.cos(phi), rr * np.sin(phi)], axis=-1) / s[..., None]
    return np.einsum("...ki,...kj->...ij", v, v)


def _inplane_covariance(radius, angles, sigma) -> np.ndarray:
    """Inverse of :func:`fisher_information`, computed so that short arcs keep their digits.

    On an arc of small span the columns ``cos phi`` and ``1`` of the information's factor are nearly
    equal (the centre along the arc's middle direction and the radius are nearly confounded), and a
    direct inverse loses about four digits per factor ten of span. With the angles measured from the
    arc's middle direction ``m`` and the parameters ``(p, q, R)`` = (centre along ``m`` plus ``R``,
    centre across ``m``, ``R``), the factor's columns become ``cos t``, ``sin t`` and
    ``1 - cos t = 2 sin^2(t / 2)`` (no cancellation); they are equilibrated and inverted, and the
    covariance is mapped back to ``(a, b, R)`` exactly (``a`` along ``m`` is ``p - R``)."""
    phi, _ = _angles_radius(radius, angles)
    s = _sigma(sigma, phi)
    m = np.arctan2(np.sin(phi).mean(axis=-1), np.cos(phi).mean(axis=-1))[..., None]
    t = phi - m
    w = np.stack([np.cos(t), np.sin(t), 2.0 * np.sin(0.5 * t) ** 2], axis=-1) / s[..., None]
    scale = np.sqrt((w * w).sum(axis=-2))                      # column norms (..., 3)
    if np.any(scale[..., 1:] <= 1e-300):
        raise ValueError("angles: the Fisher information is singular (fewer than 3 distinct angles)")
    ws = w / scale[..., None, :]
    info = np.einsum("...ki,...kj->...ij", ws, ws)
    if np.any(np.linalg.cond(info) > 1e14):
        raise ValueError("angles: the Fisher information is singular (fewer than 3 distinct angles)")
    cov_pqr = np.linalg.inv(info) / (scale[..., :, None] * scale[..., None, :])
    # (a_m, b_m, R) = (p - R, q, R), then rotate (a_m, b_m) back by m
    mm = np.zeros(cov_pqr.shape)
    c, sn = np.cos(m[..., 0]), np.sin(m[..., 0])
    mm[..., 0, 0], mm[..., 0, 1], mm[..., 0, 2] = c, -sn, -c
    mm[..., 1, 0], mm[..., 1, 1], mm[..., 1, 2] = sn, c, -sn
    mm[..., 2, 2] = 1.0
    return np.einsum("...ij,...jk,...lk->...il", mm, cov_pqr, mm)


@dataclass(frozen=True)
class CircleCRB:
    """Cramér-Rao bounds (mm^2) for one geometry or a batch of them.

    Attributes
    ----------
    covariance : numpy.ndarray, shape (..., 3, 3)
        Lower bound of the covariance of the in-plane centre ``(a, b)`` and ``R``.
    radius_var : numpy.ndarray, shape (...)
    centre_var : numpy.ndarray, shape (...)
        In-plane centre, ``var(a) + var(b)``.
    normal_var : numpy.ndarray, shape (...)
        Out-of-plane centre component (3D only; NaN for ``dim=2``).
    """

    covariance: np.ndarray
    radius_var: np.ndarray
    centre_var: np.ndarray
    normal_var: np.ndarray

    @property
    def radius_std(self) -> np.ndarray:
        """Square root of :attr:`radius_var` (mm)."""
        return np.sqrt(self.radius_var)

    @property
    def centre_var_3d(self) -> np.ndarray:
        """Bound on the expected squared 3D distance of the centre estimate from the truth (mm^2)."""
        return self.centre_var + self.normal_var


def circle_crb(radius: float, angles: ArrayLike, sigma: float, dim: int = 3) -> CircleCRB:
    """Cramér-Rao lower bound for the centre and radius (Chernov & Lesort 2004), see module docstring.

    Parameters
    ----------
    radius : float or array_like
        True radius (mm).
    angles : array_like, shape (..., n)
        True angular positions of the points (rad), ``n >= 3``, not all equal.
    sigma : float or array_like
        Noise standard deviation per coordinate (mm): one per geometry, or one per point (same shape
        as ``angles``).
    dim : {2, 3}
        3 adds the out-of-plane centre bound (the in-plane bounds are the same in 2D and 3D).

    Returns
    -------
    CircleCRB
    """
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    cov = _inplane_covariance(radius, angles, sigma)
    if dim == 3:
        ninfo = normal_information(radius, angles, sigma)
        normal_var = np.linalg.inv(ninfo)[..., 0, 0]
    else:
        normal_var = np.full(cov.shape[:-2], np.nan)
    return CircleCRB(cov, cov[..., 2, 2], cov[..., 0, 0] + cov[..., 1, 1], normal_var)


def arc_angles(span: float, n: int) -> np.ndarray:
    """``n`` equally spaced angles (rad) covering ``span`` (rad), centred on 0: shape (n,)."""
    span = float(as_finite(span, "span"))
    if not (0 < span <= 2 * np.pi) or int(n) != n or n < 3:
        raise ValueError(f"need 0 < span <= 2 pi and integer n >= 3, got span={span}, n={n}")
    if np.isclose(span, 2 * np.pi):
        return np.linspace(-np.pi, np.pi, int(n), endpoint=False)
    return np.linspace(-span / 2, span / 2, int(n))


def chord_angles(points: ArrayLike, radius: float) -> np.ndarray:
    """Angular positions (rad, first at 0) of ordered points with the given radius, from chord lengths.

    Adjacent points ``k, k+1`` at distance ``c_k`` subtend ``2 arcsin(c_k / (2 R))``; returns the
    cumulative sum, shape (..., n). Used to take a geometry's spacing from a table of points.
    """
    pts = as_finite(points, "points")
    r = float(as_finite(radius, "radius"))
    chords = np.linalg.norm(np.diff(pts, axis=-2), axis=-1)
    if np.any(chords > 2 * r):
        raise ValueError("points: a chord is longer than the diameter 2R")
    steps = 2.0 * np.arcsin(chords / (2.0 * r))
    return np.concatenate([np.zeros(steps.shape[:-1] + (1,)), np.cumsum(steps, axis=-1)], axis=-1)


def sample_arc_points(radius: float, angles: ArrayLike, sigma: float, batch: int, rng: np.random.Generator,
                      centre: ArrayLike = (0.0, 0.0, 0.0),
                      normal: ArrayLike = (0.0, 0.0, 1.0), e1: ArrayLike | None = None) -> np.ndarray:
    """Noisy 3D points on a circle: ``c + R (cos phi e1 + sin phi e2) + N(0, sigma^2 I_3)``.

    Parameters
    ----------
    radius : float
    angles : array_like, shape (n,)
    sigma : float or array_like, shape (n,)
        Per-coordinate noise (mm), isotropic in 3D; one value, or one per point.
    batch : int
    rng : numpy.random.Generator
    centre, normal : array_like, shape (3,)
        Position and orientation of the circle (any non-zero normal).
    e1 : array_like, shape (3,), optional
        Direction of angle 0 (made orthogonal to ``normal``); default an arbitrary in-plane direction.

    Returns
    -------
    numpy.ndarray, shape (batch, n, 3)
    """
    phi, r = _angles_radius(radius, angles)
    nrm = as_finite(normal, "normal")
    nrm = nrm / np.linalg.norm(nrm)
    if e1 is None:
        helper = np.array([1.0, 0.0, 0.0]) if abs(nrm[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(nrm, helper)
    else:
        e1 = as_finite(e1, "e1")
        e1 = e1 - (e1 @ nrm) * nrm
        if np.linalg.norm(e1) == 0:
            raise ValueError("e1 must not be parallel to the normal")
    e1 = e1 / np.linalg.norm(e1)
    e2 = np.cross(nrm, e1)
    clean = as_finite(centre, "centre") + float(r) * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    s = _sigma(sigma)
    if s.ndim not in (0, 1) or (s.ndim == 1 and s.shape != phi.shape):
        raise ValueError(f"sigma must be a number or have shape {phi.shape}, got {s.shape}")
    s = s[:, None] if s.ndim == 1 else s
    return clean + s * rng.standard_normal((int(batch),) + clean.shape)


def error_summary(estimates: ArrayLike, truth: float, crb_std: float | None = None, trim: float = 0.05) -> dict:
    """Bias, RMSE, median absolute error and trimmed RMSE of scalar estimates (NaN = failed fit).

    Parameters
    ----------
    estimates : array_like, shape (m,)
    truth : float
    crb_std : float, optional
        Square root of the Cramér-Rao bound; adds ``efficiency = rmse / crb_std`` and
        ``trimmed_efficiency``.
    trim : float
        Fraction of the largest absolute errors left out of ``trimmed_rmse``.

    Returns
    -------
    dict
        ``bias, rmse, median_abs, trimmed_rmse, failures`` (fraction of NaN) and, with ``crb_std``,
        ``efficiency, trimmed_efficiency``. All Python floats.
    """
    est = np.asarray(estimates, dtype=float).ravel()
    ok = np.isfinite(est)
    err = est[ok] - float(truth)
    out = {"failures": float(1.0 - ok.mean()) if est.size else float("nan")}
    if err.size == 0:
        out.update(bias=float("nan"), rmse=float("nan"), median_abs=float("nan"), trimmed_rmse=float("nan"))
    else:
        a = np.abs(err)
        keep = np.sort(a)[: max(1, int(np.floor((1.0 - trim) * a.size)))]
        out.update(bias=float(err.mean()), rmse=float(np.sqrt(np.mean(err**2))),
                   median_abs=float(np.median(a)), trimmed_rmse=float(np.sqrt(np.mean(keep**2))))
    if crb_std is not None:
        out["efficiency"] = out["rmse"] / float(crb_std)
        out["trimmed_efficiency"] = out["trimmed_rmse"] / float(crb_std)
    return out


def paper_geometry(points: ArrayLike, radius: float) -> dict:
    """A test geometry taken from a table of ordered points (Tables 9 and 12) and the true radius.

    The circle gets the plane and centre of the geometric fit to the points (so it sits where the
    paper's cameras look), the true ``radius``, and the points' angular spacing from their chord
    lengths (:func:`chord_angles`), the first point at angle 0 and the second at a positive angle.

    Returns
    -------
    dict
        ``centre`` (3,), ``normal`` (3,), ``e1`` (3,), ``angles`` (n,) rad, ``span_deg``, ``radius``,
        ``spacing_mm`` (n - 1,) chord lengths.
    """
    from rotref.estimators import fit_plane, geometric

    pts = as_finite(points, "points")
    centre, _, why = geometric(pts[None])
    if why[0]:
        raise ValueError(f"points: {why[0]}")
    _, normal, _ = fit_plane(pts[None])
    centre, normal = centre[0], normal[0]
    e1 = pts[0] - centre
    e1 = e1 - (e1 @ normal) * normal
    e1 /= np.linalg.norm(e1)
    if np.cross(e1, pts[1] - centre) @ normal < 0:
        normal = -normal
    phi = chord_angles(pts, radius)
    return {"centre": centre, "normal": normal, "e1": e1, "angles": phi, "span_deg": float(np.degrees(phi[-1])),
            "radius": float(radius), "spacing_mm": np.linalg.norm(np.diff(pts, axis=0), axis=1)}


def monte_carlo(radius: float, angles: ArrayLike, sigma: float, trials: int, seed: int,
                estimators: Sequence[str] | None = None, centre: ArrayLike = (0.0, 0.0, 0.0),
                normal: ArrayLike = (0.0, 0.0, 1.0), e1: ArrayLike | None = None, trim: float = 0.05) -> list:
    """Radius errors of batch estimators on ``trials`` noisy draws of one geometry, against the CRB.

    Draws :func:`sample_arc_points` with a generator seeded by ``seed``, runs every estimator of
    ``estimators`` (default :data:`rotref.estimators.ESTIMATORS`) on the same draws, and summarises
    the radius error by :func:`error_summary` with the CRB of :func:`circle_crb`.

    Returns
    -------
    list of dict
        One per estimator: ``estimator, radius, sigma, n, span_deg, crb_std`` and the
        :func:`error_summary` fields (all Python scalars).
    """
    from rotref.estimators import ESTIMATORS

    names = list(ESTIMATORS) if estimators is None else list(estimators)
    phi = as_finite(angles, "angles")
    rng = np.random.default_rng(seed)
    pts = sample_arc_points(radius, phi, sigma, trials, rng, centre, normal, e1)
    bound = float(circle_crb(radius, phi, sigma).radius_std)
    rows = []
    for name in names:
        _, r, _ = ESTIMATORS[name](pts)
        row = {"estimator": name, "radius": float(radius), "sigma": float(sigma), "n": int(phi.size),
               "span_deg": float(np.degrees(phi.max() - phi.min())), "crb_std": bound}
        row.update(error_summary(r, radius, bound, trim))
        rows.append(row)
    return rows

"""The sphere of eq. 2 and its cut with the fitted plane (the classical fit as the text describes it).

Functional model: the algebraic least-squares sphere ``|X|^2 = 2 s . X + e`` (eq. 2 linearised,
``e = R_s^2 - |s|^2``) minimising ``sum_k (|X_k|^2 - 2 s . X_k - e)^2`` (mm^4; residuals
``|X_k|^2 - 2 s . X_k - e``), cut with the orthogonal plane: centre = foot of ``s`` on the plane,
``R = sqrt(R_s^2 - h^2)``, ``h`` the distance of ``s`` from the plane. Four points give the sphere
through them; nearly coplanar noisy points give a large, ill-determined sphere (Tables 9, 12: R_s
1449 and 3486 mm), which is why the cut matters. Texts: :data:`MODELS`.

One kernel (:func:`sphere_kernel`), solved in the core's plane frame (:func:`rotref.fits.frame.plane_frame`)
with ``q`` the centred points scaled to unit RMS: there the columns of ``q`` are orthogonal to the
column of ones, so ``e = mean |q|^2`` and ``2 (q^T q) s = q^T |q|^2``, a 3x3 system that the frame
makes diagonal to rounding (solved by cofactors); the singular values of the design matrix
``[2 q, 1]`` are ``2 sqrt(spread)`` and ``sqrt(n)``. With ``h = s_3`` the circle's radius is
``sqrt(e + s_1^2 + s_2^2)`` (no cancellation). No LAPACK call per member.

Undetermined spheres (the smallest singular value of the design matrix at most ``rcond`` of the
largest): the flagging face :func:`paper_sphere_plane` flags them ``'sphere undetermined'`` (``rcond``
1e-10); the strict :func:`sphere_fit` either refuses (``singular='raise'``) or returns the smallest
member of the family of equally good spheres (``'min_norm'``: ``s_3 = 0``, centred in the points'
plane; every member cuts the plane in the same circle, the Kasa circle of the points), with ``rcond``
1e-7, below which the sphere's own centre and radius lose their accuracy in float arithmetic.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rotref._validate import as_points
from rotref.fits.frame import (finish, flatten, frame_and_reasons, in_chunks, refuse, sym3_apply,
                               sym3_cofactors, unflatten)
from rotref.fits.models import SPHERE as MODELS

__all__ = ["MODELS", "SPHERE_RCOND", "sphere_kernel", "sphere_fit", "paper_sphere_plane"]

SPHERE_RCOND = {"flag": 1e-10, "raise": 1e-7, "min_norm": 1e-7}
"""``rcond`` of the undetermined-sphere test per policy (see the module docstring)."""




def _sphere_svd(pts: np.ndarray, centroid: np.ndarray, frame: np.ndarray, scale: np.ndarray,
                policy: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The strict face's solver: the design matrix ``[2 q, 1]`` of the centred points (mm) by its SVD,
    singular values below 1e-7 of the largest dropped (min-norm) or reported; returns ``s`` (3, B) and
    ``e`` (B,) in the kernel's scaled frame, and the undetermined mask."""
    q = pts - centroid.T[:, None, :]
    a = np.concatenate([2.0 * q, np.ones(q.shape[:-1] + (1,))], axis=-1)
    rhs = np.einsum("bki,bki->bk", q, q)
    u, sv, vt = np.linalg.svd(a, full_matrices=False)
    keep = sv > SPHERE_RCOND[policy] * sv[:, :1]
    inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    sol = np.einsum("bji,bj,bkj,bk->bi", vt, inv, u, rhs)
    s = np.einsum("bi,kib->kb", sol[:, :3], frame) / scale
    return s, sol[:, 3] / (scale * scale), ~np.all(keep, axis=-1)


def sphere_kernel(pts: np.ndarray, policy: str, solver: str = "frame") -> tuple[np.ndarray, ...]:
    """The sphere of eq. 2 of validated flat points (B, n, 3) in their plane frame, no checks.

    ``policy`` in ``('flag', 'raise', 'min_norm')``: undetermined members get reason ``'sphere
    undetermined'`` (``'flag'``, ``'raise'``) or ``s_3 = 0`` (``'min_norm'``). ``solver``: ``'frame'``
    (the batch API's: the 3x3 system in the frame by cofactors, no LAPACK call per member) or ``'svd'``
    (the strict face's: the SVD of the design matrix per member). They agree on the cut circle to
    rounding (1e-11 mm on Tables 9/12), but the sphere's own centre of nearly coplanar points is
    ill-conditioned and the frame solve leaves up to 2e-7 mm there (Table 12, R_s 3486 mm) against
    4e-12 mm by the SVD (both against the 50-digit sphere of :mod:`rotref.highprec`): the reference
    keeps the SVD, the batch its speed. Returns ``(centroid (3, B), frame (3, 3, B), scale (B,),
    s (3, B), e (B,), reasons (B,))``: the sphere centre is ``centroid + scale * sum_k s_k frame[k]``
    and ``R_s^2 = scale^2 (e + |s|^2)``."""
    (centroid, frame, coords), reasons = frame_and_reasons(pts)
    b, n, _ = pts.shape
    scale = np.sqrt((coords * coords).sum(axis=(0, 1)) / n)
    scale = np.where(scale > 0, scale, 1.0)
    q = coords / scale
    q2 = (q * q).sum(axis=0)
    e = q2.mean(axis=0)
    upper = {(i, j): (q[i] * q[j]).sum(axis=0) for i in range(3) for j in range(i, 3)}
    qq = [[upper[min(i, j), max(i, j)] for j in range(3)] for i in range(3)]
    rhs = [0.5 * (q[i] * q2).sum(axis=0) for i in range(3)]
    sv2 = np.stack([4.0 * qq[0][0], 4.0 * qq[1][1], 4.0 * qq[2][2], np.full(b, float(n))])
    rcond = SPHERE_RCOND[policy]
    und = ~(np.sqrt(sv2.min(axis=0)) > rcond * np.sqrt(sv2.max(axis=0))) if n >= 4 else np.ones(b, dtype=bool)
    reasons = reasons.copy()
    cof, det = sym3_cofactors(qq[0][0], qq[0][1], qq[0][2], qq[1][1], qq[1][2], qq[2][2])
    s1, s2, s3 = sym3_apply(cof, rhs[0], rhs[1], rhs[2], np.where(und | (det == 0), 1.0, det))
    if solver == "svd":
        sv_s, sv_e, sv_und = _sphere_svd(pts, centroid, frame, scale, policy)
        s1, s2, s3, e, und = sv_s[0], sv_s[1], sv_s[2], sv_e, sv_und
        if policy != "min_norm":
            reasons[und & (reasons == "")] = "sphere undetermined"
        return centroid, frame, scale, np.stack([s1, s2, s3]), e, reasons
    if policy == "min_norm" and np.any(und):
        # the smallest sphere of the family: no component along the normal, the in-plane 2x2 system
        d2 = qq[0][0] * qq[1][1] - qq[0][1] * qq[0][1]
        d2 = np.where(d2 != 0, d2, 1.0)
        m1 = (qq[1][1] * rhs[0] - qq[0][1] * rhs[1]) / d2
        m2 = (qq[0][0] * rhs[1] - qq[0][1] * rhs[0]) / d2
        s1, s2, s3 = np.where(und, m1, s1), np.where(und, m2, s2), np.where(und, 0.0, s3)
    else:
        reasons[und & (reasons == "")] = "sphere undetermined"
    return centroid, frame, scale, np.stack([s1, s2, s3]), e, reasons


def sphere_fit(points: ArrayLike, singular: str = "min_norm") -> tuple[np.ndarray, np.ndarray]:
    """Algebraic least-squares sphere (eq. 2): centre (..., 3) and radius (...) in mm; strict face.

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
        ``n >= 4`` points, not collinear.
    singular : {'min_norm', 'raise'}
        For coplanar points (smallest singular value of the design matrix below 1e-7 of the largest)
        the spheres through their circle form a family: ``'min_norm'`` returns its smallest member
        relative to the centroid (centred in the points' plane), ``'raise'`` raises ValueError.
    """
    if singular not in ("min_norm", "raise"):
        raise ValueError(f"singular must be 'min_norm' or 'raise', got {singular!r}")
    pts = as_points(points, min_points=4)
    lead, n = pts.shape[:-2], pts.shape[-2]
    centroid, frame, scale, s, e, reasons = sphere_kernel(np.ascontiguousarray(pts.reshape((-1, n, 3))), singular,
                                                          solver="svd")
    if singular == "raise" and np.any(reasons == "sphere undetermined"):
        refuse(np.where(reasons == "sphere undetermined", "", reasons))
        raise ValueError("points: coplanar points (on one circle) do not determine a sphere")
    refuse(reasons)
    centre = centroid + scale * np.einsum("kb,kib->ib", s, frame)
    radius = scale * np.sqrt(np.maximum(e + (s * s).sum(axis=0), 0.0))
    return centre.T.reshape(lead + (3,)), radius.reshape(lead)


def paper_sphere_plane(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eqs. 1-2: the sphere of eq. 2 cut by the orthogonal plane; flagging face (see the module docstring).

    Needs ``n >= 4`` points not all coplanar; an undetermined member is flagged ``'sphere
    undetermined'``, one whose sphere does not reach the plane ``'sphere misses plane'``.

    Returns
    -------
    centres (batch, 3), radii (batch,), reasons (batch,)
    """
    pts, lead = flatten(points)
    centre, radius, reasons = in_chunks(_sphere_plane_kernel, pts)
    return unflatten(lead, *finish(centre, radius, reasons))


def _sphere_plane_kernel(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    centroid, frame, scale, s, e, reasons = sphere_kernel(pts, "flag")
    r2 = e + s[0] * s[0] + s[1] * s[1]
    miss = r2 < 0
    reasons[miss & (reasons == "")] = "sphere misses plane"
    centre = (centroid + (s[0] * scale) * frame[0] + (s[1] * scale) * frame[1]).T
    radius = np.sqrt(np.where(miss, np.nan, r2)) * scale
    return centre, radius, reasons

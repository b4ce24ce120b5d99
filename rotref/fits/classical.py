"""The classical space-circle fit (Section II-B-2, eqs. 1-2) under its named readings.

Functional model of the text: a sphere fitted to the points (eq. 2) intersected with the fitted plane
(eq. 1) (:mod:`rotref.fits.sphere`). The print's tables are explained by the circle through the first
three points (:mod:`rotref.fits.circumcircle`; see :mod:`rotref.reproduce.circle`); the search also
considers the standard in-plane fits (:mod:`rotref.fits.inplane`). Each reading is one of those
fits' kernels; this module only names them (:data:`CLASSICAL_VARIANTS`, texts :data:`MODELS`) and is
their strict face (:func:`classical_fit`, ValueError naming the reason).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
from numpy.typing import ArrayLike

from rotref._validate import as_points
from rotref.fits import circumcircle as _circ, inplane as _inplane, sphere as _sphere
from rotref.fits.frame import orient, refuse
from rotref.fits.models import CLASSICAL as MODELS
from rotref.fits.plane import _plane

__all__ = ["ClassicalFit", "CLASSICAL_VARIANTS", "MODELS", "classical_fit"]


@dataclass(frozen=True)
class ClassicalFit:
    """Result of :func:`classical_fit` (mm); unpacks as ``centre, radius = fit``."""

    centre: np.ndarray
    radius: np.ndarray
    normal: np.ndarray
    variant: str

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter((self.centre, self.radius))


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





_IN_PLANE_FITS = {"kasa_plane": "kasa", "geometric_plane": "geometric"}


def classical_fit(points: ArrayLike, variant: str = "sphere_plane_eq1") -> ClassicalFit:
    """Classical space-circle fit (Section II-B-2, eqs. 1-2) under a named reading; strict face.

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
        ``centre`` (..., 3) and ``radius`` (...) in mm, unit ``normal`` (..., 3) signed by the points'
        sense of rotation.

    Raises
    ------
    ValueError
        Bad points (fewer than 3, or 4 for the spheres; repeated, collinear, non-finite); unknown
        variant; a sphere that is not determined (``sphere_center``) or does not reach the plane.
    """
    if variant not in CLASSICAL_VARIANTS:
        raise ValueError(f"unknown classical variant {variant!r}; known: {', '.join(CLASSICAL_VARIANTS)}")
    if variant in _IN_PLANE_FITS:
        c, r, n = _inplane._strict(points, "svd", _IN_PLANE_FITS[variant])
        return ClassicalFit(c, r, n, variant)
    pts = as_points(points, min_points=4 if variant.startswith("sphere") else 3)
    lead, k = pts.shape[:-2], pts.shape[-2]
    flat = np.ascontiguousarray(pts.reshape((-1, k, 3)))
    if variant.startswith("circumcircle"):
        c, r, n, reasons, _ = _circ.three_point_circle(flat, "first" if variant.endswith("first3") else "last")
        refuse(reasons)
        return ClassicalFit(c.reshape(lead + (3,)), r.reshape(lead), orient(n, flat).reshape(lead + (3,)), variant)
    policy = "raise" if variant == "sphere_center" else "min_norm"
    centroid, frame, scale, s, e, reasons = _sphere.sphere_kernel(flat, policy, solver="svd")
    if np.any(reasons == "sphere undetermined"):
        refuse(np.where(reasons == "sphere undetermined", "", reasons))
        raise ValueError("points: coplanar points (on one circle) do not determine a sphere")
    refuse(reasons)
    normal = orient(frame[2].T, flat)
    if variant == "sphere_center":
        centre = centroid + scale * np.einsum("kb,kib->ib", s, frame)
        r2 = scale * scale * (e + (s * s).sum(axis=0))
    elif variant == "sphere_plane_svd":
        centre = centroid + scale * (s[0] * frame[0] + s[1] * frame[1])
        r2 = scale * scale * (e + s[0] * s[0] + s[1] * s[1])
    else:
        sc = (centroid + scale * np.einsum("kb,kib->ib", s, frame)).T
        point, normal = _plane(flat, "eq1")
        h = np.einsum("...i,...i->...", sc - point, normal)
        centre = (sc - h[..., None] * normal).T
        r2 = scale * scale * (e + (s * s).sum(axis=0)) - h * h
    if np.any(r2 < 0):
        raise ValueError("points: the fitted sphere does not reach the fitted plane")
    return ClassicalFit(centre.T.reshape(lead + (3,)), np.sqrt(r2).reshape(lead), normal.reshape(lead + (3,)),
                        variant)

"""The plane through the points (Section II-B-1, eq. 1) and the plane's 2D coordinates.

Functional model (``'svd'``, every fit's first step): the plane through the centroid ``c`` whose unit
normal ``n`` minimises the sum of squared orthogonal distances ``sum_k (n . (P_k - c))^2`` (mm^2);
residuals ``n . (P_k - c)``. ``'eq1'``: eq. 1 with ``D = 1``, the coefficients of
``a X + b Y + c Z + 1 = 0`` minimising the algebraic residuals ``(a X_k + b Y_k + c Z_k + 1)^2``
(dimensionless); it cannot represent a plane through the origin. Texts: :data:`MODELS`.

Faces: :func:`fit_plane` (strict; both methods, the normal signed by the points' sense of rotation)
and :func:`plane_frames` (flagging boundary of the batch API: centroid, normal, in-plane basis). Both
are the core's :func:`rotref.fits.frame.plane_frame`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rotref._validate import as_finite
from rotref.fits.frame import circle_points, components, flatten, frame_of, orient, plane_frame, unit
from rotref.fits.models import NORMAL_SIGN, PLANE as MODELS, SVD_PLANE

__all__ = ["PLANE_METHODS", "NORMAL_SIGN", "SVD_PLANE", "MODELS", "fit_plane", "plane_frames", "plane_basis",
           "to_plane", "from_plane"]

PLANE_METHODS = ("svd", "eq1")





def _plane(pts: np.ndarray, method: str, svd_normal: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`fit_plane` on points already validated (no checks); ``svd_normal`` (..., 3), the normal of
    the core's plane frame when the caller has it."""
    centroid = pts.mean(axis=-2)
    normal = frame_of(pts)[1][..., 2, :] if svd_normal is None else svd_normal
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
    return point, orient(normal, pts)


def fit_plane(points: ArrayLike, method: str = "svd") -> tuple[np.ndarray, np.ndarray]:
    """Plane through 3D points (Section II-B-1, eq. 1); the strict face.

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
    pts = circle_points(points)
    if method not in PLANE_METHODS:
        raise ValueError(f"method must be one of {PLANE_METHODS}, got {method!r}")
    return _plane(pts, method)


def plane_frames(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthogonal least-squares plane of each batch member (the ``'svd'`` model), with its basis.

    Minimises the sum of squared distances of the points to the plane; the plane passes through the
    centroid and its normal is the direction of smallest spread (:func:`rotref.fits.frame.plane_frame`:
    Jacobi on the scatter, refined on the projected points). Not signed (unlike :func:`fit_plane`);
    degenerate members are not screened.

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
    pts, lead = flatten(points)
    centroid, frame, _, _ = plane_frame(components(pts))
    frame = np.transpose(frame, (2, 0, 1))
    return (centroid.T.reshape(lead + (3,)), frame[:, 2].reshape(lead + (3,)),
            frame[:, :2].reshape(lead + (2, 3)))


def plane_basis(normal: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``(e1, e2)`` spanning the plane with unit ``normal``, ``e1 x e2 = normal``."""
    n = unit(as_finite(normal, "normal"), "normal")
    # the coordinate axis least aligned with n
    k = np.argmin(np.abs(n), axis=-1)
    axis = np.eye(3)[k]
    e1 = unit(np.cross(axis, n), "normal")
    e2 = np.cross(n, e1)
    return e1, e2


def to_plane(points: ArrayLike, origin: ArrayLike, basis: ArrayLike) -> np.ndarray:
    """2D plane coordinates (mm) ``((X - origin) . e1, (X - origin) . e2)`` of ``points`` (..., m, 3);
    ``basis`` (..., 2, 3) holds ``e1, e2`` as rows. Shape (..., m, 2)."""
    return np.einsum("...ni,...ki->...nk", np.asarray(points, float) - np.asarray(origin, float)[..., None, :],
                     np.asarray(basis, float))


def from_plane(uv: ArrayLike, origin: ArrayLike, basis: ArrayLike) -> np.ndarray:
    """3D points (mm) ``origin + u e1 + v e2`` from plane coordinates ``uv`` (..., m, 2); inverse of
    :func:`to_plane`. Shape (..., m, 3)."""
    return np.asarray(origin, float)[..., None, :] + np.einsum("...mk,...ki->...mi", np.asarray(uv, float),
                                                               np.asarray(basis, float))

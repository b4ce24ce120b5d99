"""Camera model of the paper: phi-omega-kappa rotation, collinearity (eq. 9), lens distortion (eqs. 10-13).

Conventions (Section II-C-2 of the paper, after Li Deren's *Analytical Photogrammetry*):

* object space in mm; image plane in mm, origin at the image centre;
* the rotation matrix ``R`` has rows ``(a1, a2, a3)``, ``(b1, b2, b3)``, ``(c1, c2, c3)`` and equals
  ``R_y(phi) @ R_x(omega) @ R_z(kappa)``; camera coordinates of an object point are
  ``R.T @ (X - X_S)`` and the image point is ``x = -f * u / w``, ``y = -f * v / w`` (eq. 9);
* angles in radians.

All functions broadcast over leading batch axes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotref import _generated
from rotref._validate import as_finite

__all__ = [
    "rotation_matrix", "camera_coordinates", "project", "distortion_offset", "undistort_first_order",
    "undistort", "undistort_members", "PRINCIPAL_POINT_SIGNS", "DISTORTION_MODELS",
]

PRINCIPAL_POINT_SIGNS = ("minus", "plus", "none")
"""How the principal-point offset (Δx, Δy) of Table 4 enters eq. 9: ``minus`` as printed
(``x = -f u/w - Δx``), ``plus`` (``x = -f u/w + Δx``, the image centre shifted the other way), or
``none`` (ignored)."""

DISTORTION_MODELS = ("printed", "brown", "none")
"""``printed``: eqs. 10-11 as printed (``k1`` acts on x, ``k2`` on y); ``brown``: the standard radial
model ``x (k1 r^2 + k2 r^4)`` with decentering and thin-prism terms; ``none``."""


def rotation_matrix(phi: ArrayLike, omega: ArrayLike, kappa: ArrayLike) -> np.ndarray:
    """Rotation matrix of eq. 9 from the angles phi, omega, kappa (rad).

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 3, 3)``; ``R[..., 0, :] = (a1, a2, a3)``, ``R[..., 1, :] = (b1, b2, b3)``,
        ``R[..., 2, :] = (c1, c2, c3)``.
    """
    phi, omega, kappa = np.broadcast_arrays(*(as_finite(a, "angles") for a in (phi, omega, kappa)))
    return _rotation_unchecked(phi, omega, kappa)


def _rotation_unchecked(phi: Any, omega: Any, kappa: Any) -> np.ndarray:
    """:func:`rotation_matrix` without input checks (generated from :mod:`rotref.symbolic.camera`)."""
    return _generated.rotation_matrix(phi, omega, kappa)


def camera_coordinates(points: ArrayLike, position: ArrayLike, angles: ArrayLike) -> np.ndarray:
    """Coordinates ``(u, v, w) = R.T (X - X_S)`` of object points in the camera frame (mm).

    Parameters
    ----------
    points : array_like, shape (..., 3)
    position : array_like, shape (..., 3)
        Projection centre ``(X_S, Y_S, Z_S)`` (mm).
    angles : array_like, shape (..., 3)
        ``(phi, omega, kappa)`` (rad).
    """
    points = as_finite(points, "points")
    position = as_finite(position, "position")
    angles = as_finite(angles, "angles")
    R = rotation_matrix(angles[..., 0], angles[..., 1], angles[..., 2])
    d = points - position
    return np.einsum("...ji,...j->...i", R, d)


def project(points: ArrayLike, position: ArrayLike, angles: ArrayLike, focal_length: ArrayLike,
            principal_point: ArrayLike = (0.0, 0.0), principal_point_sign: str = "minus") -> np.ndarray:
    """Ideal image coordinates (mm) of object points by the collinearity equations (eq. 9).

    ``x = -f u / w  (-|+) Δx``, ``y = -f v / w  (-|+) Δy`` with ``(u, v, w)`` from
    :func:`camera_coordinates`. No distortion is applied (see :func:`distortion_offset`).

    Parameters
    ----------
    points : array_like, shape (..., 3)
        Object points (mm).
    position, angles : array_like, shape (..., 3)
        Exterior orientation: projection centre (mm) and (phi, omega, kappa) (rad).
    focal_length : float
        Principal distance ``f`` (mm), Table 5.
    principal_point : array_like, shape (2,)
        ``(Δx, Δy)`` (mm), Table 4.
    principal_point_sign : {'minus', 'plus', 'none'}
        See :data:`PRINCIPAL_POINT_SIGNS`.

    Returns
    -------
    numpy.ndarray, shape (..., 2)
    """
    if principal_point_sign not in PRINCIPAL_POINT_SIGNS:
        raise ValueError(f"principal_point_sign must be one of {PRINCIPAL_POINT_SIGNS}, got {principal_point_sign!r}")
    f = as_finite(focal_length, "focal_length")
    if np.any(f <= 0):
        raise ValueError("focal_length must be positive")
    points = as_finite(points, "points")
    position = as_finite(position, "position")
    angles = as_finite(angles, "angles")
    pp = as_finite(principal_point, "principal_point")
    return _project_unchecked(points, position, angles, f, pp, _PP_SIGN[principal_point_sign])


_PP_SIGN = {"minus": -1.0, "plus": 1.0, "none": 0.0}


def _project_unchecked(points: np.ndarray, position: np.ndarray, angles: np.ndarray, f: Any, pp: np.ndarray,
                       sign: float) -> np.ndarray:
    """:func:`project` of float arrays already checked (the ``w = 0`` refusal kept)."""
    R = _rotation_unchecked(*np.broadcast_arrays(angles[..., 0], angles[..., 1], angles[..., 2]))
    uvw = np.einsum("...ji,...j->...i", R, points - position)
    if np.any(uvw[..., 2] == 0):
        raise ValueError("a point lies in the plane of the projection centre (w = 0): it has no image")
    f = np.asarray(f, dtype=float)
    xy = -f[..., None] * uvw[..., :2] / uvw[..., 2:3] if f.ndim else -f * uvw[..., :2] / uvw[..., 2:3]
    return xy + sign * pp


def distortion_offset(xy: ArrayLike, k1: float = 0.0, k2: float = 0.0, q1: float = 0.0, q2: float = 0.0,
                      s1: float = 0.0, s2: float = 0.0, model: str = "printed") -> np.ndarray:
    """Image-point offset ``(δx, δy)`` caused by lens distortion (eqs. 10-11).

    ``printed`` (eqs. 10-11 as printed, with ``r^2 = x^2 + y^2``)::

        δx = k1 x r^2 + q1 (3x^2 + y^2) + 2 q2 x y + s1 r^2
        δy = k2 y r^2 + q2 (3x^2 + y^2) + 2 q1 x y + s2 r^2

    ``brown`` (the standard model; ``k1, k2`` radial of orders r^2 and r^4, ``q1, q2`` decentering,
    ``s1, s2`` thin prism)::

        δx = x (k1 r^2 + k2 r^4) + q1 (3x^2 + y^2) + 2 q2 x y + s1 r^2
        δy = y (k1 r^2 + k2 r^4) + q2 (x^2 + 3y^2) + 2 q1 x y + s2 r^2

    Parameters
    ----------
    xy : array_like, shape (..., 2)
        Image coordinates in the units the coefficients were calibrated for (mm for the paper's
        eqs.; normalised coordinates ``x / f`` for MATLAB's coefficients).

    Returns
    -------
    numpy.ndarray, shape (..., 2)
    """
    xy = as_finite(xy, "xy")
    if xy.shape[-1:] != (2,):
        raise ValueError(f"xy must have shape (..., 2), got {xy.shape}")
    x, y = xy[..., 0], xy[..., 1]
    if model == "printed":
        dx, dy = _generated.distortion_offset_printed(x, y, k1, k2, q1, q2, s1, s2)
    elif model == "brown":
        dx, dy = _generated.distortion_offset_brown(x, y, k1, k2, q1, q2, s1, s2)
    elif model == "none":
        dx, dy = np.zeros_like(x), np.zeros_like(y)
    else:
        raise ValueError(f"model must be one of {DISTORTION_MODELS}, got {model!r}")
    return np.stack([dx, dy], axis=-1)


def undistort_first_order(xy: ArrayLike, model: str = "printed", **coefficients: float) -> np.ndarray:
    """Eqs. 12-13: ideal image point ``xy - δ(xy)``, the distortion evaluated at the *measured* point.

    This is one fixed-point step of the exact inverse (see :func:`undistort`); its error is of the
    order of ``|δ| * |∂δ/∂xy|``.
    """
    xy = as_finite(xy, "xy")
    return xy - distortion_offset(xy, model=model, **coefficients)


def undistort(xy: ArrayLike, model: str = "printed", iterations: int = 50, tol: float = 1e-13,
              **coefficients: float) -> np.ndarray:
    """Exact inverse of the distortion model: solve ``x0 + δ(x0) = xy`` by fixed-point iteration.

    Converges when the distortion's Jacobian has norm below one (small distortion); raises
    ValueError when it does not converge. (The whole array is one problem: the iteration stops when
    every point has converged; :func:`undistort_members` solves independent problems side by side.)
    """
    xy = as_finite(xy, "xy")
    out, ok = undistort_members(xy, 0, model, iterations, tol, **coefficients)
    if not ok:
        raise ValueError("inverse distortion did not converge (distortion too strong for these coordinates)")
    return out


def undistort_members(xy: ArrayLike, members: int, model: str = "printed", iterations: int = 50, tol: float = 1e-13,
                      **coefficients: Any) -> tuple[np.ndarray, np.ndarray]:
    """:func:`undistort` for independent problems along the leading ``members`` axes of ``xy``.

    ``xy`` has shape ``lead + (..., 2)`` with ``lead = xy.shape[:members]``; each member is one problem
    of :func:`undistort` (its fixed-point iteration stops when all its points have converged, exactly as
    :func:`undistort` of that member alone). The coefficients broadcast against ``x`` (shape
    ``xy.shape[:-1]``), e.g. one value per member of shape ``lead + (1,) * (xy.ndim - 1 - members)``.

    Returns ``(points, ok)``: the ideal points, NaN for a member that did not converge, and ``ok``
    (shape ``lead``) whether each member converged.
    """
    xy = np.asarray(xy, dtype=float)
    lead = xy.shape[:members]
    axes = tuple(range(members, xy.ndim))
    x0 = xy.copy()
    out = np.full(xy.shape, np.nan)
    active = np.ones(lead, dtype=bool)
    ok: np.ndarray = np.zeros(lead, dtype=bool)
    bound = tol * np.maximum(1.0, np.abs(xy))
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(iterations):
            new = xy - distortion_offset(x0, model=model, **coefficients)
            finite = np.all(np.isfinite(new), axis=axes)
            conv = finite & np.all(np.abs(new - x0) <= bound, axis=axes) & active
            out[conv] = new[conv]
            ok |= conv
            active &= finite & ~conv
            if not active.any():
                break
            x0 = np.where(active.reshape(lead + (1,) * len(axes)), new, x0)
    return out, ok

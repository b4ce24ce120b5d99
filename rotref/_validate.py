"""Input checks shared by every public function of rotref.

Each check raises :class:`ValueError` with a message that names the argument and the problem, so that
a caller (or the command line, which prints the message as one line) knows what to fix.
"""

from __future__ import annotations

import numpy as np

__all__ = ["as_points", "check_distinct", "check_not_collinear", "degeneracy", "as_finite"]


def as_finite(x, name: str = "value") -> np.ndarray:
    """``x`` as a float array; ValueError if it is not numeric or holds NaN or infinity."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {type(x).__name__}") from None
    if not np.all(np.isfinite(arr)):
        bad = "NaN" if np.isnan(arr).any() else "infinite"
        raise ValueError(f"{name} contains {bad} values")
    return arr


def as_points(x, min_points: int = 3, name: str = "points", dim: int = 3) -> np.ndarray:
    """Validate an array of points with shape ``(..., n, dim)``.

    Parameters
    ----------
    x : array_like
        Points, last axis the coordinates (mm), second-to-last the points; leading axes are a batch.
    min_points : int
        Smallest acceptable ``n``.
    name : str
        Name used in error messages.
    dim : int
        Number of coordinates per point (3 for object space, 2 for the image plane).

    Returns
    -------
    numpy.ndarray
        Float array of shape ``(..., n, dim)``.

    Raises
    ------
    ValueError
        Wrong number of dimensions, wrong last axis, fewer than ``min_points`` points, NaN or
        infinite coordinates.
    """
    arr = as_finite(x, name)
    if arr.ndim < 2:
        raise ValueError(f"{name} must have shape (..., n, {dim}), got shape {arr.shape}")
    if arr.shape[-1] != dim:
        raise ValueError(f"{name} must have {dim} coordinates per point (shape (..., n, {dim})), got shape {arr.shape}")
    if arr.shape[-2] < min_points:
        raise ValueError(f"{name}: need at least {min_points} points, got {arr.shape[-2]}")
    return arr


def degeneracy(points: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """Per batch member, why a set of points cannot define a circle ('' when it can).

    Returns an array of strings of the batch shape: ``'repeated points'`` when two points coincide
    (closer than ``rtol`` times the spread of the set, its largest distance from the centroid),
    ``'collinear points'`` when all points lie on one line (second singular value of the centred set
    below ``rtol`` times the first). The verdicts are those of the geometry core
    (:func:`rotref.circle.core_degeneracy`), which every fit of rotref uses, so a set refused here is
    flagged with the same reason by the batch estimators. Points may have 2 or 3 coordinates.
    """
    from rotref.circle import degeneracy as core

    pts = np.asarray(points, dtype=float)
    if pts.shape[-1] == 2:
        pts = np.concatenate([pts, np.zeros(pts.shape[:-1] + (1,))], axis=-1)
    if pts.shape[-1] != 3:
        raise ValueError(f"points must have 2 or 3 coordinates, got shape {pts.shape}")
    return core(pts, rtol)


def check_distinct(points: np.ndarray, name: str = "points", rtol: float = 1e-9) -> None:
    """ValueError if any two points of any batch member coincide."""
    reasons = degeneracy(points, rtol)
    if np.any(reasons == "repeated points"):
        raise ValueError(f"{name}: repeated points (two points coincide)")


def check_not_collinear(points: np.ndarray, name: str = "points", rtol: float = 1e-9) -> None:
    """ValueError if the points of any batch member are collinear (or repeated)."""
    reasons = degeneracy(points, rtol)
    if np.any(reasons == "repeated points"):
        raise ValueError(f"{name}: repeated points (two points coincide)")
    if np.any(reasons == "collinear points"):
        raise ValueError(f"{name}: collinear points (no unique circle passes through them)")

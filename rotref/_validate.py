"""Input checks shared by every public function of rotref.

The geometric verdicts (repeated or collinear points) belong to the geometry core,
:func:`rotref.circle.degeneracy`. Each check raises :class:`ValueError` with a message that names the argument and the problem, so that
a caller (or the command line, which prints the message as one line) knows what to fix.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["as_points", "as_finite"]


def as_finite(x: Any, name: str = "value") -> np.ndarray:
    """``x`` as a float array; ValueError if it is not numeric or holds NaN or infinity."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {type(x).__name__}") from None
    if not np.all(np.isfinite(arr)):
        bad = "NaN" if np.isnan(arr).any() else "infinite"
        raise ValueError(f"{name} contains {bad} values")
    return arr


def as_points(x: Any, min_points: int = 3, name: str = "points", dim: int = 3) -> np.ndarray:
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

"""The circle through three points (the classical fit's reading ``circumcircle_first3``, Tables 10 and 13).

Functional model: the circle through ``A, B, C`` (no fitting; exact for three non-collinear points).
In the plane of the three points, with ``u = B - A`` and ``v = C - A``, the centre is
``A + (|u|^2 J v - |v|^2 J u) / (2 u x v)`` (``J`` the quarter turn), the same point as the 3D form
``A + ((|u|^2 v - |v|^2 u) x w) / (2 |w|^2)``, ``w = u x v``, of :data:`MODELS`; ``R = |o - A|``.
No residuals (three points, three parameters in the plane).

One kernel (:func:`_circumcircle`, in the core's plane frame of the three points, relative to their
centroid) under two faces: :func:`circumcircle` (strict: refuses repeated or collinear points) and
:func:`paper_classical` (flagging; first three points of each member, all points screened first).
A member whose three points are so nearly collinear that the rounding of their coordinates may move
the centre by more than :data:`rotref.fits.frame.CIRCUMCENTRE_RTOL` of the radius
(:func:`rotref.fits.frame.circumcentre_rounding_bound`: short arcs far from the origin, e.g. three of
14 points on 0.01 degree at 1e4 mm) is flagged ``'nearly collinear points'`` by the flagging face;
the strict face returns the circle through the points as given.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rotref._validate import as_points
from rotref.fits.frame import (CHUNK_POINTS, CIRCUMCENTRE_RTOL, circumcentre_rounding_bound, components,
                               core_degeneracy, finish, flatten, frame_and_reasons, in_chunks, orient, refuse,
                               unflatten)
from rotref.fits.models import CIRCUMCIRCLE as MODELS

__all__ = ["MODELS", "circumcircle", "three_point_circle", "paper_classical"]




def _circumcircle(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Flat triples (B, 3, 3), validated -> centre (B, 3), radius (B,), unsigned normal (B, 3), the
    degeneracy reasons (B,) and the rounding flag (B,) (``True``: nearly collinear)."""
    (centroid, frame, coords), reasons = frame_and_reasons(tri)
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
    ill = ~(circumcentre_rounding_bound((ux, uy), (vx, vy), np.abs(tri).max(axis=(1, 2))) <= CIRCUMCENTRE_RTOL)
    return centre, np.sqrt(ox * ox + oy * oy), frame[2].T, reasons, ill


def three_point_circle(pts: np.ndarray, which: str = "first"
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kernel of both faces: the circle through the ``'first'`` or ``'last'`` three points of
    validated flat points (B, n, 3), every point screened first (when ``n > 3``). Returns the outputs of
    :func:`_circumcircle` (centre, radius, normal signed by the three points, reasons, rounding flag)."""
    tri = np.ascontiguousarray(pts[:, :3, :] if which == "first" else pts[:, -3:, :])
    centre, radius, normal, reasons, ill = _circumcircle(tri)
    if pts.shape[1] > 3:
        every = core_degeneracy(components(pts))
        reasons = np.where(every == "", reasons, every).astype(object)
    return centre, radius, orient(normal, tri), reasons, ill


def circumcircle(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circle through three points (mm): centre (..., 3), radius (...), unit normal (..., 3); strict face.

    The normal is signed so that ``A, B, C`` run counter-clockwise about it (the direction of
    ``(B - A) x (C - A)``). Raises ValueError for fewer or more than 3 points, repeated or collinear
    points, non-finite coordinates.
    """
    pts = as_points(points)
    if pts.shape[-2] != 3:
        raise ValueError(f"circumcircle needs exactly 3 points, got {pts.shape[-2]}")
    lead = pts.shape[:-2]
    centre, radius, normal, reasons, _ = three_point_circle(np.ascontiguousarray(pts.reshape((-1, 3, 3))))
    refuse(reasons)
    return centre.reshape(lead + (3,)), radius.reshape(lead), normal.reshape(lead + (3,))


def paper_classical(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circle through the first three points (the reading of Tables 10/13); flagging face.

    Points after the third are ignored. As the strict reference
    (:func:`rotref.fits.classical.classical_fit`, variant ``circumcircle_first3``), all points are
    screened first and then the three, by :func:`rotref.fits.frame.core_degeneracy`; nearly collinear
    triples are flagged (see the module docstring).

    Returns
    -------
    centres (batch, 3), radii (batch,), reasons (batch,)
    """
    pts, lead = flatten(points)
    centre, radius, _, reasons, ill = in_chunks(three_point_circle, pts, CHUNK_POINTS // 2)
    return unflatten(lead, *finish(centre, radius, reasons, ill, "nearly collinear points"))

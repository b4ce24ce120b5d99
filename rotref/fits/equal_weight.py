"""The equal-weight bisector method (Section II-B, eqs. 1 and 3-7) under its named readings.

Functional model: the points lie on a circle; every perpendicular bisector of a chord between
adjacent points passes through its centre. Steps: fit the plane (eq. 1, :mod:`rotref.fits.plane`);
build the ``n - 1`` bisectors in it (eq. 3); take as centre ``o`` the point minimising the (squared or
plain) sum of distances to the bisectors with equal weights (eq. 4; residuals ``d_g(o)``, the
distances ``dd_g`` of eq. 5); the radius weights of eq. 6 and the weighted radius of eq. 7
(:mod:`rotref.fits.bisector`). A reading (:class:`EqualWeightVariant`) picks the plane, the lines'
points, the objective and the radius rule. Texts: :data:`MODELS`.

One pipeline (:func:`_pipeline`) under two faces: :func:`equal_weight_fit` (strict, any reading;
ValueError naming the reason) and :func:`paper_equal_weight` / :func:`paper_equal_weight_eq6`
(flagging, batch API: the readings ``geometric`` and ``midpoint_squared_eq6``). The input is
validated once; for the squared meeting point of bisectors through the chord midpoints in the
orthogonal plane the centre is the core's closed form (:func:`rotref.fits.bisector.bisector_centre`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Iterator

import numpy as np
from numpy.typing import ArrayLike

from rotref._validate import as_points
from rotref.fits.bisector import (OBJECTIVES, THROUGH, _bisectors, _distance_weights, _foot_radius,
                                  _line_distances, _meeting, _weighted_radius, bisector_centre)
from rotref.fits.frame import (finish, flatten, frame_and_reasons, harmless, in_chunks, orient, refuse,
                               unflatten)
from rotref.fits.models import EQUAL_WEIGHT as MODELS, EQUAL_WEIGHT_CONVENTIONS as CONVENTIONS
from rotref.fits.plane import PLANE_METHODS, _plane

__all__ = ["RADIUS_WEIGHTS", "RADIUS_FROM", "EqualWeightVariant", "EqualWeightFit", "EQUAL_WEIGHT_VARIANTS",
           "MODELS", "CONVENTIONS", "equal_weight_fit", "with_options", "paper_equal_weight",
           "paper_equal_weight_eq6"]

RADIUS_WEIGHTS = ("distance", "inverse_distance", "equal", "point_mean")
RADIUS_FROM = ("points", "line_points")


@dataclass(frozen=True)
class EqualWeightVariant:
    """One reading of the equal-weight method (Section II-B, eqs. 1 and 3-7).

    Attributes
    ----------
    name : str
    plane : {'svd', 'eq1'}
        How the plane of the bisectors is fitted (eq. 1).
    through : {'midpoint', 'first_point'}
        Which point each bisector passes through (eq. 3 vs eqs. 4-5 as printed).
    objective : {'squared', 'sum'}
        Sum of squared distances or of distances in eq. 4.
    radius_weights : {'distance', 'inverse_distance', 'equal', 'point_mean'}
        Weights of eq. 7: ``'distance'`` = eq. 6 as printed; ``'point_mean'`` = plain mean of the
        distances from the centre to the points (not eq. 7).
    radius_from : {'points', 'line_points'}
        What the radius of eq. 7 is measured to: the fitting points ``X_g, X_{g+1}`` (eq. 7 as
        printed, a true radius) or each bisector's own point ``P_g``
        (:func:`rotref.fits.bisector.foot_radius`; with midpoint bisectors the chord midpoints, which
        lie *inside* the circle).
    """

    name: str
    plane: str = "svd"
    through: str = "midpoint"
    objective: str = "squared"
    radius_weights: str = "distance"
    radius_from: str = "points"

    def __post_init__(self) -> None:
        for attr, allowed in (("plane", PLANE_METHODS), ("through", THROUGH), ("objective", OBJECTIVES),
                              ("radius_weights", RADIUS_WEIGHTS), ("radius_from", RADIUS_FROM)):
            if getattr(self, attr) not in allowed:
                raise ValueError(f"{attr} must be one of {allowed}, got {getattr(self, attr)!r}")


EQUAL_WEIGHT_VARIANTS = {
    "as_printed": EqualWeightVariant("as_printed", plane="eq1", through="first_point", objective="sum",
                                     radius_weights="distance"),
    "geometric": EqualWeightVariant("geometric", plane="svd", through="midpoint", objective="squared",
                                    radius_weights="equal"),
    "midpoint_squared_eq6": EqualWeightVariant("midpoint_squared_eq6", plane="svd", through="midpoint",
                                               objective="squared", radius_weights="distance"),
    "midpoint_squared_eq6_feet": EqualWeightVariant("midpoint_squared_eq6_feet", plane="svd",
                                                    through="midpoint", objective="squared",
                                                    radius_weights="distance", radius_from="line_points"),
}
"""Named readings: ``as_printed`` takes eqs. 1, 4-7 literally; ``geometric`` is the textbook
perpendicular-bisector least squares with the plain mean radius; ``midpoint_squared_eq6`` is the
textbook centre with eqs. 6-7 as printed; ``midpoint_squared_eq6_feet`` measures eq. 7's radius to
the chord midpoints instead of the points: the reading that explains Tables 14 and 21 (found by the
search in :mod:`rotref.reproduce.circle`)."""




@dataclass(frozen=True)
class EqualWeightFit:
    """Result of :func:`equal_weight_fit` (all lengths in mm); unpacks as ``centre, radius = fit``.

    ``centre`` (..., 3); ``radius`` (...); unit plane ``normal`` (..., 3); the bisectors'
    ``line_points`` and unit ``directions`` (..., n-1, 3); ``distances`` ``dd_g`` of eq. 5 from the
    centre to each bisector (..., n-1); the radius ``weights`` used in eq. 7 (..., n-1, summing to 1);
    the ``variant``.
    """

    centre: np.ndarray
    radius: np.ndarray
    normal: np.ndarray
    line_points: np.ndarray
    directions: np.ndarray
    distances: np.ndarray
    weights: np.ndarray
    variant: Any = field(default=None)

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter((self.centre, self.radius))


def _variant(variant: str | EqualWeightVariant) -> EqualWeightVariant:
    if isinstance(variant, EqualWeightVariant):
        return variant
    if variant in EQUAL_WEIGHT_VARIANTS:
        return EQUAL_WEIGHT_VARIANTS[variant]
    raise ValueError(f"unknown equal-weight variant {variant!r}; known: {', '.join(EQUAL_WEIGHT_VARIANTS)}")


def _pipeline(pts: np.ndarray, v: EqualWeightVariant, strict: bool) -> tuple[np.ndarray, ...]:
    """The method on validated flat points (B, n, 3): ``(centre, radius, normal, line_points, directions,
    distances, weights, reasons)``. ``strict``: raise ValueError naming the first reason; else degenerate
    members are computed on a harmless polygon and reported in ``reasons`` (their results are junk)."""
    b, n, _ = pts.shape
    (centroid, frame, coords), reasons = frame_and_reasons(pts)
    if strict:
        refuse(reasons)
    bad = reasons != ""
    if np.any(bad):
        pts = np.where(bad[:, None, None], harmless(n), pts)
    normal = orient(np.where(bad[:, None], (0.0, 0.0, 1.0), frame[2].T), pts)
    if v.plane == "eq1":
        _, normal = _plane(pts, "eq1", normal)
    lp, ld = _bisectors(pts, normal, v.through, check=strict)
    if v.plane == "svd" and v.through == "midpoint" and v.objective == "squared":
        # the core's closed form in the plane frame (no second frame, no 3x3 solve per member)
        centre, _, singular = bisector_centre(centroid, frame, coords)
        if strict and np.any(singular):
            raise ValueError("lines: directions (nearly) parallel, no unique meeting point")
        centre = centre.T
        reasons = reasons.copy()
        reasons[singular & ~bad] = "collinear points"
    else:
        centre = _meeting(lp, ld, np.ones((b, n - 1)), v.objective)
    dist = _line_distances(centre, lp, ld)
    if v.radius_weights == "point_mean":
        weights = _distance_weights(dist, "equal")
        ref = pts if v.radius_from == "points" else lp
        radius = np.linalg.norm(ref - centre[..., None, :], axis=-1).mean(axis=-1)
    else:
        scale = np.linalg.norm(pts - pts.mean(axis=-2, keepdims=True), axis=-1).max(axis=-1)
        exact = dist.max(axis=-1) <= 1e-10 * scale
        if v.radius_weights in ("distance", "inverse_distance") and np.any(exact):
            # lines meet (to rounding): eq. 6 is 0/0 there; every pair radius is then the same, so
            # equal weights give the same radius without amplifying rounding noise
            safe = np.where(exact[..., None], 1.0, dist)
            weights = np.where(exact[..., None], _distance_weights(dist, "equal"),
                               _distance_weights(safe, v.radius_weights))
        else:
            weights = _distance_weights(dist, v.radius_weights)
        if v.radius_from == "points":
            radius = _weighted_radius(pts, centre, weights)
        else:
            radius = _foot_radius(centre, lp, weights)
    return centre, radius, normal, lp, ld, dist, weights, reasons


def equal_weight_fit(points: ArrayLike, variant: str | EqualWeightVariant = "midpoint_squared_eq6"
                     ) -> EqualWeightFit:
    """Equal-weight bisector method (Section II-B, eqs. 1, 3-7); strict face (see the module docstring).

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
        Points in order around the circle (mm), ``n >= 3``.
    variant : str or EqualWeightVariant

    Returns
    -------
    EqualWeightFit

    Raises
    ------
    ValueError
        Bad points (fewer than 3, repeated, collinear, non-finite), an unknown variant, bisectors
        that do not fix a point, eq. 1's plane through the origin.
    """
    v = _variant(variant)
    pts = as_points(points)
    lead, n = pts.shape[:-2], pts.shape[-2]
    centre, radius, normal, lp, ld, dist, weights, _ = _pipeline(
        np.ascontiguousarray(pts.reshape((-1, n, 3))), v, strict=True)
    m = n - 1
    return EqualWeightFit(centre.reshape(lead + (3,)), radius.reshape(lead), normal.reshape(lead + (3,)),
                          lp.reshape(lead + (m, 3)), ld.reshape(lead + (m, 3)), dist.reshape(lead + (m,)),
                          weights.reshape(lead + (m,)), v)


def with_options(variant: str | EqualWeightVariant, **changes: str) -> EqualWeightVariant:
    """A copy of a variant with some options changed.

    Parameters
    ----------
    variant : str or EqualWeightVariant
        A key of :data:`EQUAL_WEIGHT_VARIANTS` or a variant.
    **changes
        New values of ``plane``, ``through``, ``objective``, ``radius_weights``, ``radius_from``;
        ``name`` sets the new name (default: the old name with the changes appended).

    Returns
    -------
    EqualWeightVariant
    """
    v = _variant(variant)
    name = changes.pop("name", None) or v.name + "+" + ",".join(f"{k}={val}" for k, val in changes.items())
    return replace(v, name=name, **changes)


def _in_frame(pts: np.ndarray, weights: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The flagging faces' kernel of the readings with the orthogonal plane, midpoint bisectors, the
    squared meeting point and eq. 7's radius to the points (``weights`` ``'equal'`` or ``'distance'``,
    eq. 6), all in the core's plane frame: the centre of :func:`rotref.fits.bisector.bisector_centre`;
    the distances to the points and to the bisectors from the frame coordinates (a bisector lies at
    its midpoint's normal coordinate, perpendicular to its chord in the plane). The same numbers as
    :func:`_pipeline` (to rounding) without building the 3D lines. Returns centre (B, 3), radius (B,),
    reasons (B,) (degenerate members junk, flagged)."""
    (centroid, frame, coords), reasons = frame_and_reasons(pts)
    centre, (cu, cv, cw), singular = bisector_centre(centroid, frame, coords)
    reasons = reasons.copy()
    reasons[singular & (reasons == "")] = "collinear points"
    u, v, w = coords
    du, dv, dw = cu - u, cv - v, cw - w
    r = np.sqrt(du * du + dv * dv + dw * dw)
    pair = 0.5 * (r[1:] + r[:-1])
    if weights == "equal":
        return centre.T, pair.mean(axis=0), reasons
    hu, hv = u[1:] - u[:-1], v[1:] - v[:-1]
    l2 = hu * hu + hv * hv
    along = (hu * (cu - 0.5 * (u[1:] + u[:-1])) + hv * (cv - 0.5 * (v[1:] + v[:-1]))) ** 2
    off = cw - 0.5 * (w[1:] + w[:-1])
    dist = np.sqrt(along / np.where(l2 > 0, l2, 1.0) + off * off)
    scale = np.sqrt((u * u + v * v + w * w).max(axis=0))
    total = dist.sum(axis=0)
    # lines meet (to rounding): eq. 6 is 0/0 there; every pair radius is then the same, so equal
    # weights give the same radius without amplifying rounding noise (as _pipeline)
    exact = dist.max(axis=0) <= 1e-10 * scale
    radius = np.where(exact, pair.mean(axis=0),
                      (dist * pair).sum(axis=0) / np.where(exact | (total == 0), 1.0, total))
    return centre.T, radius, reasons


_IN_FRAME = {"geometric": "equal", "midpoint_squared_eq6": "distance"}


def _flagging(points: ArrayLike, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pts, lead = flatten(points)
    weights = _IN_FRAME[name]
    centre, radius, reasons = in_chunks(lambda chunk: _in_frame(chunk, weights), pts)
    return unflatten(lead, *finish(centre, radius, reasons))


def paper_equal_weight(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Equal-weight bisector method, eqs. 3-7 with equal weights (reading ``geometric``); flagging face.

    Centre: the least-squares meeting point of the bisectors through the chord midpoints
    (:func:`rotref.fits.bisector.bisector_centre`). Radius (eq. 7, equal weights):
    ``R = mean_g (|o - X_g| + |o - X_{g+1}|) / 2``.

    Returns
    -------
    centres (batch, 3), radii (batch,), reasons (batch,)
    """
    return _flagging(points, "geometric")


def paper_equal_weight_eq6(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Equal-weight centre with eq. 6's printed radius weights ``dd_g / sum dd`` (reading
    ``midpoint_squared_eq6``, explains Table 14); flagging face."""
    return _flagging(points, "midpoint_squared_eq6")

"""The weighted iteration of Section II-D (Fig. 9): eq. 8 objective, eq. 16 stopping rule, eq. 7 radius.

Functional model. The ``n`` fitting points ``P_g`` (mm) define ``n - 1`` perpendicular bisectors
(through the chord midpoint, in the fitted plane, perpendicular to the chord; Section II-B). With
bisector weights ``QL_g`` (eq. 15, :mod:`rotref.weighting`) the weighted centre minimises

* ``objective='sum'`` (eq. 8 as printed): ``QDYD(O) = sum_g QL_g d_g(O)``, or
* ``objective='squared'``: ``sum_g QL_g d_g(O)^2`` (closed form; the reading that reproduces the
  X, Y of Table 17 loops 1-2 from the printed weights),

``d_g`` the distance (mm) from ``O`` to bisector ``g``. The radius is eq. 7, as printed with the same
weights ``R = sum_g QL_g (|O P_g| + |O P_{g+1}|) / 2``, or by another reading (:func:`radius_reading`).
The loop of Fig. 9 starts from the equal-weight centre, recomputes the weights from the current
centre, refits the centre, and stops when the eq. 16 value ``QDYD(O) <= threshold``; when the cap is
reached first it returns the iteration with the smallest ``QDYD``. ``QDYD`` is always the printed
eq. 8/16 quantity (weighted sum of distances).

The geometry (plane, bisectors, distances, meeting point, eq. 7 radius) is :mod:`rotref.circle`'s;
this module adds the reading of eq. 7's weights, the eq. 16 objective and the loop of Fig. 9.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotref import circle
from rotref._validate import as_finite, as_points
from rotref.readings import Space
from rotref.weighting import AS_PRINTED, WeightingVariant, _bisector_weights_many, _coefficients

__all__ = ["IterationVariant", "IterationRecord", "FitResult", "weighted_meeting_point", "weighted_objective",
           "weighted_fit", "OBJECTIVES", "PLANE_METHODS", "RADIUS_FROM", "RADIUS_WEIGHTS",
           "radius_reading", "MEETING", "MEETING_SPACE", "RADIUS_SPACE", "plane_bisectors", "weighted_loops",
           "weighted_fit_batch"]

OBJECTIVES = circle.OBJECTIVES          # ("squared", "sum")
RADIUS_FROM = ("points", "midpoints")
RADIUS_WEIGHTS = ("iteration", "distance", "inverse_distance", "equal")
PLANE_METHODS = circle.PLANE_METHODS    # ("svd", "eq1")

# The meeting-point reading that wins the search of Table 19 (and Table 17 loops 1-2 in X, Y) in
# rotref.reproduce.weighted.search_meeting.
MEETING_SPACE = Space("meeting", (("objective", OBJECTIVES), ("plane", PLANE_METHODS)),
                      doc="The weighted meeting point of eq. 8: its objective and the plane the bisectors lie in.")
"""The meeting-point readings searched (:func:`rotref.reproduce.weighted.search_meeting`)."""
RADIUS_SPACE = Space("radius", (("radius_from", RADIUS_FROM), ("radius_weights", RADIUS_WEIGHTS)),
                     doc="The radius of eq. 7 in the loop: what it is measured to, and with which weights.")
"""The radius readings searched (:func:`rotref.reproduce.weighted.search_radius`)."""

MEETING = ("squared", "svd")
"""``(objective, plane)`` of the weighted meeting point the reproduction records."""


@dataclass(frozen=True)
class IterationVariant:
    """Reading of the loop: the weighting reading, the eq. 8 objective and the plane fit."""

    weighting: WeightingVariant = AS_PRINTED
    objective: str = "squared"
    plane: str = "svd"
    radius_from: str = "points"
    radius_weights: str = "iteration"

    def __post_init__(self) -> None:
        for key, allowed in RADIUS_SPACE.options + MEETING_SPACE.options:
            value = getattr(self, key)
            if value not in allowed:
                raise ValueError(f"{key} must be one of {allowed}, got {value!r}")

    @property
    def name(self) -> str:
        return (f"{self.weighting.name}|{self.objective}|plane-{self.plane}|"
                f"R-to-{self.radius_from}-{self.radius_weights}")


def _checked_points(points: ArrayLike) -> np.ndarray:
    P = as_points(points, min_points=3)
    if P.ndim != 2:
        raise ValueError(f"points must have shape (n, 3), got {P.shape}")
    why = _degeneracy(P.tobytes(), P.shape)
    if why:
        raise ValueError(f"points cannot define a circle: {why}")
    return P


# The loop, its radius readings and the record's propagations ask for the plane, the bisectors and
# the degeneracy screen of the same point set many times (every loop, every radius, every design point
# that moves only the weights or the cameras). They are pure functions of the points' values, so they
# are computed once per value (keyed by the points' bytes and shape) and handed out read-only.
_CACHE_SIZE = 4096


@lru_cache(maxsize=_CACHE_SIZE)
def _degeneracy(key: bytes, shape: tuple[int, ...]) -> str:
    return str(circle.degeneracy(np.frombuffer(key, dtype=float).reshape(shape)))


@lru_cache(maxsize=_CACHE_SIZE)
def _plane_bisectors(key: bytes, shape: tuple[int, ...], plane: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    P = np.frombuffer(key, dtype=float).reshape(shape)
    _, normal = circle.fit_plane(P, plane)
    feet, dirs = circle.bisectors(P, normal, through="midpoint")
    out = (np.array(normal), np.array(feet), np.array(dirs))
    for a in out:
        a.flags.writeable = False
    return out


def plane_bisectors(points: ArrayLike, plane: str = "svd") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(normal, feet, directions)``: the fitted plane's unit normal (3,) and the bisectors of the
    chords (Section II-B, eq. 3; through the chord midpoints, in that plane), feet and unit directions
    (n-1, 3), mm (:func:`rotref.circle.fit_plane`, :func:`rotref.circle.bisectors`).

    Computed once per value of ``points`` (n, 3) and ``plane``; the arrays returned are read-only.
    """
    P = _checked_points(points)
    if plane not in PLANE_METHODS:
        raise ValueError(f"plane must be one of {PLANE_METHODS}, got {plane!r}")
    return _plane_bisectors(P.tobytes(), P.shape, plane)


def _weights(weights, m):
    w = as_finite(weights, "weights")
    if w.shape != (m,):
        raise ValueError(f"weights must have shape ({m},), got {w.shape}")
    if np.any(w < 0) or w.sum() <= 0:
        raise ValueError("weights must be non-negative and not all zero")
    return w


def weighted_meeting_point(line_points: ArrayLike, directions: ArrayLike, weights: ArrayLike,
                           objective: str = "squared") -> np.ndarray:
    """Centre (mm) minimising the weighted distances to the bisectors (eq. 8).

    ``squared``: ``sum_g w_g d_g(O)^2``, closed form; ``sum``: ``sum_g w_g d_g(O)`` (eq. 8 as printed),
    re-weighted least squares polished by an exact search along each line (both
    :func:`rotref.circle.meeting_point`). ``weights`` has shape (m,).
    """
    w = _weights(weights, len(np.asarray(line_points)))
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    return circle.meeting_point(line_points, directions, w, objective)


def radius_reading(points: ArrayLike, centre: ArrayLike, weights: ArrayLike, radius_from: str = "points",
                   radius_weights: str = "iteration", plane: str = "svd") -> float:
    """Radius (mm) by one reading of eq. 7.

    ``radius_from='points'``: eq. 7 as printed, the mean of ``|O P_g|`` and ``|O P_{g+1}|`` per bisector
    (:func:`rotref.circle.weighted_radius`); ``'midpoints'``: the distance ``|O M_g|`` to the chord
    midpoint (the foot of bisector ``g``; :func:`rotref.circle.foot_radius`), the reading that explains
    the equal-weight radii of Tables 14 and 21 (register C01).
    ``radius_weights``: ``iteration`` (the bisector weights ``QL_g``), or eq. 6's rules of
    :func:`rotref.circle.distance_weights` on ``dd_g``, the distance from ``O`` to bisector ``g``:
    ``distance`` (eq. 6 as printed, ``dd_g / sum dd``), ``inverse_distance`` (``dd_g^-1`` normalised;
    a bisector through ``O`` takes all the weight), ``equal``. When every ``dd_g`` is 0 the
    ``distance`` rule falls back to equal weights (all pair radii are then the same).
    """
    P = _checked_points(points)
    O = as_finite(centre, "centre")
    w = _weights(weights, P.shape[0] - 1)
    if radius_from not in RADIUS_FROM:
        raise ValueError(f"radius_from must be one of {RADIUS_FROM}, got {radius_from!r}")
    if radius_weights not in RADIUS_WEIGHTS:
        raise ValueError(f"radius_weights must be one of {RADIUS_WEIGHTS}, got {radius_weights!r}")
    feet = dirs = None
    if radius_weights != "iteration":
        if plane not in PLANE_METHODS:
            raise ValueError(f"plane must be one of {PLANE_METHODS}, got {plane!r}")
        _, feet, dirs = _plane_bisectors(P.tobytes(), P.shape, plane)
    return float(_radius(P, O, w, radius_from, radius_weights, feet, dirs))


def _radius(P: np.ndarray, O: np.ndarray, w: np.ndarray, radius_from: str, radius_weights: str,
            feet: np.ndarray | None, dirs: np.ndarray | None) -> np.ndarray:
    """:func:`radius_reading` of checked points (..., n, 3), centres (..., 3) and weights (..., n-1), with
    the bisectors ``feet``, ``dirs`` (..., n-1, 3) of the reading's plane; leading axes independent."""
    if radius_weights != "iteration":
        if feet is None or dirs is None:
            raise ValueError(f"radius_weights={radius_weights!r} needs the bisectors")
        dd = circle.line_distances(O, feet, dirs)
        if radius_weights == "distance":
            flat: np.ndarray = np.asarray(~dd.any(axis=-1))  # every dd_g is 0: the distance rule falls back to equal weights
            with np.errstate(invalid="ignore", divide="ignore"):
                w = np.where(flat[..., None], circle.distance_weights(dd, "equal"),
                             circle.distance_weights(np.where(flat[..., None], 1.0, dd), "distance"))
        else:
            w = circle.distance_weights(dd, radius_weights)
    if radius_from == "points":
        return np.asarray(circle.weighted_radius(P, O, w))
    return np.asarray(circle.foot_radius(O, 0.5 * (P[..., :-1, :] + P[..., 1:, :]), w))


def weighted_objective(centre: ArrayLike, line_points: ArrayLike, directions: ArrayLike, weights: ArrayLike) -> float:
    """Eq. 8 / eq. 16 left side: ``QDYD = sum_g w_g d_g(O)`` (mm).

    ``d_g`` by :func:`rotref.circle.line_distances`; ``weights`` has shape (m,) and is used as given
    (the printed ``QL_g`` sum to 1).
    """
    w = _weights(weights, len(np.asarray(line_points)))
    return float((w * circle.line_distances(centre, line_points, directions)).sum())


@dataclass
class IterationRecord:
    """One loop of Fig. 9."""

    loop: int
    weights: np.ndarray
    offsets: np.ndarray
    centre: np.ndarray
    radius: float
    objective: float


@dataclass
class FitResult:
    """All loops, the one chosen by Fig. 9, and why the loop stopped."""

    records: list = field(default_factory=list)
    chosen: int = 0
    stopped: str = "threshold"
    threshold: float = 4.0

    @property
    def result(self) -> IterationRecord:
        return self.records[self.chosen]

    @property
    def first_below_threshold(self) -> int | None:
        """Loop number (1-based) at which eq. 16 first holds, or None."""
        for r in self.records:
            if r.objective <= self.threshold:
                return r.loop
        return None


def weighted_fit(points: ArrayLike, image_points: ArrayLike, cameras: Sequence[Mapping[str, Any]],
                 distortion: Mapping[str, float] | None, start_center: ArrayLike, threshold: float = 4.0,
                 max_iterations: int = 10, variant: IterationVariant = IterationVariant(),
                 run_all: bool = False) -> FitResult:
    """Weighted iterative radius prediction (Fig. 9).

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Fitting points in object space (mm), in order around the circle.
    image_points : array_like, shape (p, n, 2)
        Their measured image points in each photo (mm).
    cameras : sequence of p mappings
        Exterior and interior orientation (see :func:`rotref.weighting.bisector_offsets`).
    distortion : mapping
        ``k1 .. s2``.
    start_center : array_like, shape (3,)
        Equal-weight centre (mm) the loop starts from.
    threshold : float
        ``YZ_RD`` of eq. 16 (mm); the paper uses 4 mm.
    max_iterations : int
        Cap ``n`` of Fig. 9 (the paper: 10).
    variant : IterationVariant
    run_all : bool
        Keep looping to the cap even after eq. 16 holds (to compare with the paper's three loops);
        the chosen loop is still the one Fig. 9 would output.

    Returns
    -------
    FitResult
    """
    P = _checked_points(points)
    centre = as_finite(start_center, "start_center")
    if centre.shape != (3,):
        raise ValueError(f"start_center must have shape (3,), got {centre.shape}")
    if not (np.isfinite(threshold) and threshold >= 0):
        raise ValueError("threshold must be a non-negative number (mm)")
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ValueError("max_iterations must be a positive integer")
    xy, cams, coeff = _loop_inputs(P, image_points, cameras, distortion)
    _, feet, dirs = _plane_bisectors(P.tobytes(), P.shape, variant.plane)
    out = FitResult(threshold=float(threshold))
    stop_at = None
    for k in range(1, int(max_iterations) + 1):
        w, doo, c, radius, objective = _loop_step(P[None], feet[None], dirs[None], xy[None], cams, coeff,
                                                  centre[None], variant)
        centre = c[0]
        rec = IterationRecord(loop=k, weights=w[0], offsets=doo[0], centre=centre, radius=float(radius[0]),
                              objective=float(objective[0]))
        out.records.append(rec)
        if stop_at is None and rec.objective <= threshold:
            stop_at = k - 1
            if not run_all:
                break
    if stop_at is not None:
        out.chosen, out.stopped = stop_at, "threshold"
    else:
        out.chosen = int(np.argmin([r.objective for r in out.records]))
        out.stopped = "cap"
    return out


def _loop_inputs(P: np.ndarray, image_points: ArrayLike, cameras: Sequence[Mapping[str, Any]],
                 distortion: Mapping[str, float] | None) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, float]]:
    """The checked inputs of one loop (as :func:`rotref.weighting.bisector_weights` checks them): image
    points (p, n, 2), the cameras as arrays with a batch axis of one, the distortion coefficients."""
    xy = as_points(image_points, min_points=3, name="image_points", dim=2)
    if xy.ndim != 3:
        raise ValueError(f"image_points must have shape (photos, n, 2), got {xy.shape}")
    if len(cameras) != xy.shape[0]:
        raise ValueError(f"got {len(cameras)} cameras for {xy.shape[0]} photos")
    if xy.shape[1] != P.shape[0]:
        raise ValueError(f"image_points have {xy.shape[1]} points per photo for {P.shape[0]} points")
    cams = {"position": np.array([as_finite(c["position"], "position") for c in cameras])[None],
            "angles": np.array([as_finite(c["angles"], "angles") for c in cameras])[None],
            "focal_length": np.array([float(c["focal_length"]) for c in cameras])[None],
            "principal_point": np.array([as_finite(c.get("principal_point", (0.0, 0.0)), "principal_point")
                                         for c in cameras])[None]}
    return xy, cams, _coefficients(distortion)


def _loop_step(P: np.ndarray, feet: np.ndarray, dirs: np.ndarray, image_points: np.ndarray,
               cameras: Mapping[str, np.ndarray], coeff: Mapping[str, Any], centre: np.ndarray,
               variant: IterationVariant) -> tuple[np.ndarray, ...]:
    """One loop of Fig. 9 for ``B`` independent problems: the bisector weights (eq. 15) from the current
    centres (B, 3), the weighted meeting point (eq. 8), the radius (eq. 7 by the variant's reading) and the
    eq. 16 value. ``P`` (B, n, 3), ``feet``, ``dirs`` (B, n-1, 3), ``image_points`` (B, p, n, 2), the
    cameras as arrays (B, p, ...), the coefficients floats or (B,). Returns ``(weights, offsets, centres,
    radii, objectives)``."""
    w, doo = _bisector_weights_many(P, image_points, cameras, coeff, centre, variant.weighting)
    c = circle.meeting_point(feet, dirs, w, variant.objective)
    radius = _radius(P, c, w, variant.radius_from, variant.radius_weights, feet, dirs)
    objective = (w * circle.line_distances(c, feet, dirs)).sum(axis=-1)
    return w, doo, c, radius, objective


def weighted_loops(points: ArrayLike, image_points: ArrayLike, positions: ArrayLike, angles: ArrayLike,
                   focal_length: ArrayLike, principal_point: ArrayLike, distortion: Mapping[str, ArrayLike] | None,
                   start_center: ArrayLike, loops: int, variant: IterationVariant = IterationVariant()) -> dict:
    """The first ``loops`` loops of Fig. 9 (:func:`weighted_fit` with ``run_all``) for ``B`` independent
    problems in one vectorised run.

    Parameters
    ----------
    points : array_like, shape (B, n, 3)
        Fitting points (mm) of each problem.
    image_points : array_like, shape (B, p, n, 2)
        Their image points in each photo (mm).
    positions, angles : array_like, shape (B, p, 3)
        Each photo's projection centre (mm) and ``(phi, omega, kappa)`` (rad).
    focal_length : array_like, shape (B,) or (B, p)
        ``f`` (mm).
    principal_point : array_like, shape (B, 2) or (B, p, 2)
        ``(Δx, Δy)`` (mm).
    distortion : mapping of float or (B,) arrays, or None
    start_center : array_like, shape (B, 3)
        The centre each problem's loop starts from (mm).
    loops : int
    variant : IterationVariant
        With ``objective='squared'`` every problem is computed as :func:`weighted_fit` computes it alone
        (to rounding: the planes of all problems are fitted in one batch); the ``'sum'`` objective's
        re-weighting stops when every problem of the batch has converged.

    Returns
    -------
    dict
        ``weights`` (B, loops, n-1), ``offsets`` (B, loops, p, n-1), ``centres`` (B, loops, 3) mm,
        ``radii`` (B, loops) mm, ``objectives`` (B, loops) mm (eq. 16), loop k at index k - 1.
    """
    P = as_finite(points, "points")
    if P.ndim != 3 or P.shape[-1] != 3:
        raise ValueError(f"points must have shape (B, n, 3), got {P.shape}")
    B, n = P.shape[:2]
    if n < 3:
        raise ValueError(f"need at least 3 points, got {n}")
    why = np.asarray(circle.degeneracy(P), dtype=object).reshape(B)
    bad = [str(t) for t in why if t]
    if bad:
        raise ValueError(f"points cannot define a circle: {bad[0]}")
    xy = as_finite(image_points, "image_points")
    if xy.ndim != 4 or xy.shape[0] != B or xy.shape[2:] != (n, 2):
        raise ValueError(f"image_points must have shape ({B}, p, {n}, 2), got {xy.shape}")
    p = xy.shape[1]
    f = as_finite(focal_length, "focal_length")
    pp = as_finite(principal_point, "principal_point")
    cams = {"position": np.broadcast_to(as_finite(positions, "positions"), (B, p, 3)),
            "angles": np.broadcast_to(as_finite(angles, "angles"), (B, p, 3)),
            "focal_length": np.broadcast_to(f[:, None] if f.ndim == 1 else f, (B, p)),
            "principal_point": np.broadcast_to(pp[:, None] if pp.ndim == 2 else pp, (B, p, 2))}
    coeff = {k: np.broadcast_to(as_finite(distortion.get(k, 0.0) if distortion else 0.0, k), (B,))
             for k in _coefficients(None)}
    centre = as_finite(start_center, "start_center")
    if centre.shape != (B, 3):
        raise ValueError(f"start_center must have shape ({B}, 3), got {centre.shape}")
    if variant.plane not in PLANE_METHODS:
        raise ValueError(f"plane must be one of {PLANE_METHODS}, got {variant.plane!r}")
    # the plane and the bisectors of every problem at once (rotref.circle, as plane_bisectors computes
    # them for one point set, to rounding)
    _, normal = circle.fit_plane(P, variant.plane)
    feet, dirs = circle.bisectors(P, normal, through="midpoint")
    out: dict[str, list] = {k: [] for k in ("weights", "offsets", "centres", "radii", "objectives")}
    for _ in range(int(loops)):
        w, doo, centre, radius, objective = _loop_step(P, feet, dirs, xy, cams, coeff, centre, variant)
        for k, v in zip(out, (w, doo, centre, radius, objective)):
            out[k].append(v)
    return {k: np.stack(v, axis=1) for k, v in out.items()}


def weighted_fit_batch(points: ArrayLike, image_points: ArrayLike, cameras: Sequence[Mapping[str, Any]],
                       distortion: Mapping[str, float] | None, start_center: ArrayLike, threshold: float = 4.0,
                       max_iterations: int = 10, variant: IterationVariant = IterationVariant()
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What Fig. 9 outputs (:func:`weighted_fit`'s ``result``) for ``B`` point sets seen by the same cameras.

    Every member runs :func:`weighted_loops` to the cap; its chosen loop is the first at which eq. 16
    holds, else the one with the smallest eq. 16 value, exactly as :func:`weighted_fit` chooses (the
    loops after the chosen one do not change it). ``points`` (B, n, 3), ``image_points`` (B, p, n, 2),
    ``cameras`` p mappings as for :func:`weighted_fit`, ``start_center`` (B, 3).

    Returns
    -------
    centres (B, 3) mm, radii (B,) mm, chosen (B,) the 0-based index of the chosen loop
    """
    P = as_finite(points, "points")
    B = P.shape[0]
    if not (np.isfinite(threshold) and threshold >= 0):
        raise ValueError("threshold must be a non-negative number (mm)")
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ValueError("max_iterations must be a positive integer")
    p = len(cameras)
    cams = {"position": np.array([as_finite(c["position"], "position") for c in cameras]),
            "angles": np.array([as_finite(c["angles"], "angles") for c in cameras]),
            "focal_length": np.array([float(c["focal_length"]) for c in cameras]),
            "principal_point": np.array([as_finite(c.get("principal_point", (0.0, 0.0)), "principal_point")
                                         for c in cameras])}
    out = weighted_loops(P, image_points, np.broadcast_to(cams["position"], (B, p, 3)),
                         np.broadcast_to(cams["angles"], (B, p, 3)), np.broadcast_to(cams["focal_length"], (B, p)),
                         np.broadcast_to(cams["principal_point"], (B, p, 2)), distortion, start_center,
                         int(max_iterations), variant)
    obj = out["objectives"]
    below = obj <= threshold
    chosen = np.where(below.any(axis=1), below.argmax(axis=1), obj.argmin(axis=1))
    rows = np.arange(B)
    return out["centres"][rows, chosen], out["radii"][rows, chosen], chosen

"""Weights of the perpendicular bisectors from the lens-distortion model (Section II-C-2, eqs. 12-15).

For every photo ``t`` and every bisector ``g`` (the chord between fitting points ``g`` and ``g + 1``)
the paper builds, in the image plane (Figs. 7-8):

* ``a, b``  the measured image points of the two fitting points (Tables 6/7, distorted);
* ``A, B``  the ideal (distortion-free) image points, ``A = a - δ(a)`` (eqs. 12-13);
* ``h1 = (a + b) / 2`` and ``H1 = (A + B) / 2``, the images of the foot of the bisector;
* ``o2``  the image of the current circle centre by the collinearity equations (eq. 9);
* ``o1``  a point at the same distance from ``h1`` as ``o2`` but along the *ideal* bisector direction.

The triangle ``h1 o1 o2`` is isosceles with apex ``h1`` (Fig. 8), so its base is::

    DOO_gt = |o1 o2| = 2 |h1 o2| sin(theta / 2)                                     (eq. 14, derived)

with ``theta`` the angle at ``h1`` between the ideal bisector direction and the measured direction
``h1 -> o2``. (The printed eq. 14 takes the arccos of a ratio whose numerator and denominator are the
same product of norms, which is identically 1; it is garbled. Read as a dot product of the vectors
``H1 -> h1`` and ``h1 -> o2`` it becomes the ``distortion_shift`` reading below.) Eq. 15 then
normalises the reciprocal sums over the photos::

    QL_g = (sum_t DOO_gt)^-1 / sum_g (sum_t DOO_gt)^-1                               (eq. 15)

What the paper leaves open is a set of named choices, collected in :class:`WeightingVariant`:

``direction`` (the "ideal bisector" in the image)
    ``distortion_shift``: the line through ``H1`` and ``h1`` (Fig. 8 puts ``h1`` on the line
    ``H1 o1``; the dot-product reading of the printed eq. 14);
    ``ideal_perpendicular``: the perpendicular to ``AB`` (the image-plane bisector of the ideal chord),
    oriented towards ``o2``;
    ``ideal_midpoint_to_centre``: the line ``H1 -> o2``;
    ``ideal_centre``: ``H1 -> o1`` with ``o1`` the ideal projection of the centre and ``o2 = o1 +
    δ(o1)`` its distorted image (the labels of Fig. 7 taken literally);
    ``chord_rotation``: ``theta`` is the angle between the chords ``ab`` and ``AB`` (equal to the
    angle between their perpendiculars);
    ``projected_bisector``: the image of the 3-D bisector (eq. 3 reading: in the fitted plane,
    perpendicular to the chord, through its midpoint), projected by eq. 9.
``distortion_model``
    ``printed`` (eqs. 10-11 as printed, ``k1`` on x and ``k2`` on y) or ``brown`` (standard radial
    model); see :mod:`rotref.camera`.
``distortion_units``
    ``mm``: coefficients applied to image coordinates in mm (as eqs. 12-13 are written);
    ``focal``: applied to coordinates normalised by the focal length (``x / f``), as the MATLAB
    calibrator that produced Table 4 defines them.
``principal_point_sign``
    how Table 4's ``(Δx, Δy)`` enters eq. 9 (``minus`` as printed, ``plus``, ``none``).
``weight_sense``
    ``inverse`` (eq. 15: a larger offset gives a smaller weight) or ``direct`` (proportional).

All lengths are image-plane mm unless said otherwise.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotref import _generated, circle, paper
from rotref._validate import as_finite, as_points
from rotref.camera import (PRINCIPAL_POINT_SIGNS, _PP_SIGN, _project_unchecked, distortion_offset,
                           undistort_first_order)
from rotref.readings import Reading, Space

__all__ = [
    "DIRECTIONS", "DISTORTION_UNITS", "WEIGHT_SENSES", "WeightingVariant", "AS_PRINTED", "variants",
    "ideal_image_points", "chord_midpoints", "angle_between", "centre_offset", "bisector_offsets",
    "normalised_weights", "bisector_weights", "DISTORTION_KEYS", "WEIGHTING", "EXPERIMENTS",
    "printed_inputs", "printed_vector", "WEIGHTING_SPACE",
]

DIRECTIONS = ("distortion_shift", "ideal_perpendicular", "ideal_midpoint_to_centre", "ideal_centre",
              "chord_rotation", "projected_bisector")
DISTORTION_UNITS = ("mm", "focal")
WEIGHT_SENSES = ("inverse", "direct")
DISTORTION_KEYS = paper.DISTORTION_KEYS
WEIGHTING_SPACE = Space("weighting", (("direction", DIRECTIONS), ("distortion_model", ("printed", "brown")),
                                      ("distortion_units", DISTORTION_UNITS),
                                      ("principal_point_sign", PRINCIPAL_POINT_SIGNS),
                                      ("weight_sense", WEIGHT_SENSES)),
                        doc="The readings of Section II-C-2 (the fields of WeightingVariant).")
"""The weighting readings searched (:func:`variants`); the first value of each option is the literal one."""


@dataclass(frozen=True)
class WeightingVariant:
    """One reading of Section II-C-2 (see the module docstring for every field)."""

    direction: str = "distortion_shift"
    distortion_model: str = "printed"
    distortion_units: str = "mm"
    principal_point_sign: str = "minus"
    weight_sense: str = "inverse"

    def __post_init__(self) -> None:
        for key, allowed in WEIGHTING_SPACE.options:
            value = getattr(self, key)
            if value not in allowed:
                raise ValueError(f"{key} must be one of {allowed}, got {value!r}")

    @property
    def reading(self) -> Reading:
        """This variant as a reading of :data:`WEIGHTING_SPACE`."""
        return WEIGHTING_SPACE.reading(**{f.name: getattr(self, f.name) for f in fields(self)})

    @property
    def name(self) -> str:
        """Short label used in the reproduction record."""
        return (f"{self.direction}|{self.distortion_model}-{self.distortion_units}|"
                f"pp-{self.principal_point_sign}|{self.weight_sense}")


AS_PRINTED = WeightingVariant()
"""Closest to the print: eq. 14 as a dot product (``distortion_shift``), eqs. 10-13 in mm, eq. 9's
minus sign, eq. 15's reciprocal."""

# No weighting reading reproduces Table 16 or 18 (best of the search in rotref.reproduce.weighted: worst
# weight difference 0.21), so the record uses the reading closest to the print; the search result is
# reported beside it.
WEIGHTING = AS_PRINTED
"""The weighting reading the reproduction records (:mod:`rotref.reproduce.weighted` imports it)."""


def variants() -> list[WeightingVariant]:
    """Every reading of :data:`WEIGHTING_SPACE` (the search space of the reproduction): 6*2*2*3*2 = 144."""
    return [WeightingVariant(**r.as_dict()) for r in WEIGHTING_SPACE.readings()]


def _coefficients(distortion: Mapping[str, float] | None) -> dict[str, float]:
    if distortion is None:
        return {k: 0.0 for k in DISTORTION_KEYS}
    unknown = set(distortion) - set(DISTORTION_KEYS)
    if unknown:
        raise ValueError(f"unknown distortion coefficients {sorted(unknown)}; expected {DISTORTION_KEYS}")
    return {k: float(as_finite(distortion.get(k, 0.0), k)) for k in DISTORTION_KEYS}


def _scale(units: str, focal_length: float) -> float:
    if units not in DISTORTION_UNITS:
        raise ValueError(f"distortion_units must be one of {DISTORTION_UNITS}, got {units!r}")
    return float(focal_length) if units == "focal" else 1.0


def ideal_image_points(image_points: ArrayLike, distortion: Mapping[str, float] | None, model: str = "printed",
                       units: str = "mm", focal_length: float = 1.0) -> np.ndarray:
    """Distortion-free image points ``A = a - δ(a)`` by eqs. 12-13 (image-plane mm).

    Parameters
    ----------
    image_points : array_like, shape (..., n, 2)
        Measured (distorted) image points ``a`` (mm).
    distortion : mapping
        Coefficients ``k1, k2, q1, q2, s1, s2`` (Table 4); missing ones are 0.
    model : {'printed', 'brown'}
    units : {'mm', 'focal'}
        ``focal``: the model is applied to ``a / f`` and the result scaled back by ``f``.
    focal_length : float
        ``f`` (mm), used only when ``units='focal'``.
    """
    xy = as_points(image_points, min_points=1, name="image_points", dim=2)
    s = _scale(units, focal_length)
    return s * undistort_first_order(xy / s, model=model, **_coefficients(distortion))


def chord_midpoints(image_points: ArrayLike) -> np.ndarray:
    """Midpoints of consecutive image points, shape (..., n-1, 2) (``h1`` or ``H1`` of Fig. 7)."""
    xy = as_points(image_points, min_points=2, name="image_points", dim=2)
    return 0.5 * (xy[..., :-1, :] + xy[..., 1:, :])


def angle_between(u: ArrayLike, v: ArrayLike) -> np.ndarray:
    """Unsigned angle (rad, in [0, pi]) between 2-D vectors ``u`` and ``v`` (last axis)."""
    return _angle(as_finite(u, "u"), as_finite(v, "v"))


def centre_offset(apex_to_centre_length: ArrayLike, theta: ArrayLike) -> np.ndarray:
    """Eq. 14 as derived from Fig. 8: base ``|o1 o2| = 2 |h1 o2| sin(theta / 2)`` of the isosceles triangle.

    Parameters
    ----------
    apex_to_centre_length : array_like
        ``|h1 o2|`` (image-plane mm).
    theta : array_like
        Apex angle (rad) between the ideal and the measured bisector direction.
    """
    length = as_finite(apex_to_centre_length, "apex_to_centre_length")
    theta = as_finite(theta, "theta")
    if np.any(length < 0):
        raise ValueError("apex_to_centre_length must be non-negative")
    return 2.0 * length * np.sin(0.5 * theta)


def _perpendicular(v):
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _towards(d, target):
    sign = np.where((d * target).sum(axis=-1, keepdims=True) < 0, -1.0, 1.0)
    return d * sign


def bisector_offsets(image_points: ArrayLike, centre: ArrayLike, camera: Mapping[str, Any],
                     distortion: Mapping[str, float] | None, variant: WeightingVariant = AS_PRINTED,
                     points: ArrayLike | None = None) -> np.ndarray:
    """``DOO_gt`` of one photo for every bisector (eq. 14), image-plane mm.

    Parameters
    ----------
    image_points : array_like, shape (n, 2)
        Measured image points of the ``n`` fitting points in this photo (mm), in fitting order.
    centre : array_like, shape (3,)
        Current circle centre in object space (mm); its image is ``o2`` (eq. 9).
    camera : mapping
        ``position`` (3,) mm, ``angles`` (phi, omega, kappa) rad, ``focal_length`` mm,
        ``principal_point`` (Δx, Δy) mm.
    distortion : mapping
        ``k1 .. s2`` (Table 4).
    variant : WeightingVariant
    points : array_like, shape (n, 3), optional
        Object coordinates of the fitting points; required for ``projected_bisector``.

    Returns
    -------
    numpy.ndarray, shape (n - 1,)
    """
    a = as_points(image_points, min_points=3, name="image_points", dim=2)
    if a.ndim != 2:
        raise ValueError(f"image_points of one photo must have shape (n, 2), got {a.shape}")
    centre = as_finite(centre, "centre")
    if centre.shape != (3,):
        raise ValueError(f"centre must have shape (3,), got {centre.shape}")
    return _offsets(a, centre, camera, _coefficients(distortion), variant, points)


def _first_order_ideal(a: np.ndarray, coeff: Mapping[str, Any], model: str, s: Any) -> np.ndarray:
    """:func:`ideal_image_points` of checked points (..., n, 2) with checked coefficients (eqs. 12-13); the
    coefficients floats or arrays of the leading axes, ``s`` a float or broadcast against ``a``."""
    xy = a / s
    if model not in ("printed", "brown"):
        raise ValueError(f"distortion_model must be 'printed' or 'brown', got {model!r}")
    kernel = _generated.distortion_offset_printed if model == "printed" else _generated.distortion_offset_brown
    c = {k: np.asarray(v, dtype=float)[..., None] for k, v in coeff.items()}
    dx, dy = kernel(xy[..., 0], xy[..., 1], c["k1"], c["k2"], c["q1"], c["q2"], c["s1"], c["s2"])
    return s * (xy - np.stack([dx, dy], axis=-1))


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`angle_between` of float arrays already checked."""
    nu = np.linalg.norm(u, axis=-1)
    nv = np.linalg.norm(v, axis=-1)
    if np.any(nu == 0) or np.any(nv == 0):
        raise ValueError("angle_between: a direction vector has zero length (coincident image points)")
    cross = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    dot = (u * v).sum(axis=-1)
    return np.abs(np.arctan2(cross, dot))


def _offsets(a: np.ndarray, centre: np.ndarray, camera: Mapping[str, Any], coeff: Mapping[str, Any],
             variant: WeightingVariant, points: ArrayLike | None) -> np.ndarray:
    """:func:`bisector_offsets` of checked image points (..., n, 2), centre (..., 3) and coefficients.

    Leading axes are independent problems: the camera's ``position``, ``angles`` (..., 3), ``focal_length``
    (...) and ``principal_point`` (..., 2), the coefficients floats or (...) arrays, ``points``
    (..., n, 3); one problem has none. Returns (..., n - 1).
    """
    f = np.asarray(camera["focal_length"], dtype=float)
    model, units = variant.distortion_model, variant.distortion_units
    if units not in DISTORTION_UNITS:
        raise ValueError(f"distortion_units must be one of {DISTORTION_UNITS}, got {units!r}")
    s = f if units == "focal" else np.ones_like(f)
    ideal = _first_order_ideal(a, coeff, model, s[..., None, None])
    h1 = 0.5 * (a[..., :-1, :] + a[..., 1:, :])
    H1 = 0.5 * (ideal[..., :-1, :] + ideal[..., 1:, :])
    if variant.principal_point_sign not in _PP_SIGN:
        raise ValueError(f"principal_point_sign must be one of {PRINCIPAL_POINT_SIGNS}, "
                         f"got {variant.principal_point_sign!r}")
    if not np.all(f > 0):
        raise ValueError("focal_length must be positive")
    position, angles = as_finite(camera["position"], "position"), as_finite(camera["angles"], "angles")
    pp = as_finite(camera.get("principal_point", (0.0, 0.0)), "principal_point")
    sign = _PP_SIGN[variant.principal_point_sign]
    o = _project_unchecked(centre, position, angles, f, pp, sign)
    o2 = np.broadcast_to(o[..., None, :], h1.shape)
    measured = o2 - h1
    d = variant.direction
    if d == "ideal_centre":
        sc = s[..., None]
        o_d = o + sc * distortion_offset(o / sc, model=model, **coeff)
        o2 = np.broadcast_to(o_d[..., None, :], h1.shape)
        measured = o2 - h1
        theta = _angle(o[..., None, :] - H1, measured)
    elif d == "distortion_shift":
        theta = _angle(h1 - H1, measured)
    elif d == "ideal_perpendicular":
        theta = _angle(_towards(_perpendicular(ideal[..., 1:, :] - ideal[..., :-1, :]), measured), measured)
    elif d == "ideal_midpoint_to_centre":
        theta = _angle(o2 - H1, measured)
    elif d == "chord_rotation":
        u, v = ideal[..., 1:, :] - ideal[..., :-1, :], a[..., 1:, :] - a[..., :-1, :]
        theta = _angle(u, v)
    else:  # projected_bisector
        if points is None:
            raise ValueError("the projected_bisector reading needs the object points of the fitting points")
        P = as_points(points, min_points=a.shape[-2], name="points")
        if P.shape != a.shape[:-1] + (3,):
            raise ValueError(f"points must have shape ({a.shape[-2]}, 3) to match image_points, got {P.shape}")
        _, normal = circle.fit_plane(P, method="svd")
        foot, along = circle.bisectors(P, normal, through="midpoint")
        span = np.linalg.norm(P[..., 1:, :] - P[..., :-1, :], axis=-1, keepdims=True)
        cam = (position[..., None, :], angles[..., None, :], f[..., None], pp[..., None, :], sign)
        ends = [_project_unchecked(x, *cam) for x in (foot, foot + along * span)]  # eq. 9 of each problem
        theta = _angle(_towards(ends[1] - ends[0], measured), measured)
    return 2.0 * np.linalg.norm(measured, axis=-1) * np.sin(0.5 * theta)  # centre_offset (eq. 14)


def normalised_weights(offsets: ArrayLike, sense: str = "inverse") -> np.ndarray:
    """Eq. 15: weights of the bisectors from ``DOO_gt``, shape (p, n-1) -> (n-1,), summing to 1.

    ``inverse`` (as printed): ``QL_g = (sum_t DOO_gt)^-1 / sum_g (sum_t DOO_gt)^-1``;
    ``direct``: ``QL_g = sum_t DOO_gt / sum_g sum_t DOO_gt``.
    """
    doo = as_finite(offsets, "offsets")
    if doo.ndim != 2 or doo.shape[1] < 1:
        raise ValueError(f"offsets must have shape (photos, bisectors), got {doo.shape}")
    if sense not in WEIGHT_SENSES:
        raise ValueError(f"sense must be one of {WEIGHT_SENSES}, got {sense!r}")
    if np.any(doo < 0):
        raise ValueError("offsets must be non-negative")
    return _normalised(doo, sense)


def _normalised(doo: np.ndarray, sense: str) -> np.ndarray:
    """:func:`normalised_weights` of checked offsets (..., p, n-1), leading axes independent."""
    total = doo.sum(axis=-2)
    if sense == "inverse":
        if np.any(total == 0):
            raise ValueError("a bisector has zero offset in every photo: its reciprocal weight is infinite")
        raw = 1.0 / total
    else:
        if np.any(total.sum(axis=-1) == 0):
            raise ValueError("every offset is zero: direct weights are undefined")
        raw = total
    return raw / raw.sum(axis=-1, keepdims=True)


def bisector_weights(points: ArrayLike, image_points: ArrayLike, cameras: Sequence[Mapping[str, Any]],
                     distortion: Mapping[str, float] | None, centre: ArrayLike,
                     variant: WeightingVariant = AS_PRINTED) -> tuple[np.ndarray, np.ndarray]:
    """Weights ``QL_g`` (eq. 15) of the ``n - 1`` bisectors and the offsets ``DOO_gt`` behind them.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Object coordinates of the fitting points (mm), used by ``projected_bisector`` only.
    image_points : array_like, shape (p, n, 2)
        Measured image points in each of the ``p`` photos (mm).
    cameras : sequence of mappings, length p
        See :func:`bisector_offsets`.
    distortion : mapping
    centre : array_like, shape (3,)
    variant : WeightingVariant

    Returns
    -------
    weights : numpy.ndarray, shape (n-1,)
    offsets : numpy.ndarray, shape (p, n-1)
    """
    xy = as_points(image_points, min_points=3, name="image_points", dim=2)
    if xy.ndim != 3:
        raise ValueError(f"image_points must have shape (photos, n, 2), got {xy.shape}")
    if len(cameras) != xy.shape[0]:
        raise ValueError(f"got {len(cameras)} cameras for {xy.shape[0]} photos")
    centre = as_finite(centre, "centre")
    if centre.shape != (3,):
        raise ValueError(f"centre must have shape (3,), got {centre.shape}")
    coeff = _coefficients(distortion)
    doo = np.stack([_offsets(xy[t], centre, cameras[t], coeff, variant, points) for t in range(xy.shape[0])])
    return normalised_weights(doo, variant.weight_sense), doo


def _bisector_weights_many(points: np.ndarray | None, image_points: np.ndarray, cameras: Mapping[str, np.ndarray],
                           coeff: Mapping[str, Any], centre: np.ndarray,
                           variant: WeightingVariant) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bisector_weights` of ``B`` checked problems at once: ``image_points`` (B, p, n, 2), the
    cameras' ``position`` and ``angles`` (B, p, 3), ``focal_length`` (B, p), ``principal_point`` (B, p, 2),
    the coefficients floats or (B,), ``centre`` (B, 3), ``points`` (B, n, 3). Returns weights (B, n-1)
    and offsets (B, p, n-1), each problem's as :func:`bisector_weights` gives them."""
    doo = np.stack([_offsets(image_points[:, t], centre, {k: v[:, t] for k, v in cameras.items()}, coeff, variant,
                             points) for t in range(image_points.shape[1])], axis=1)
    if np.any(doo < 0) or not np.all(np.isfinite(doo)):
        raise ValueError("offsets must be finite and non-negative")
    return _normalised(doo, variant.weight_sense), doo


# ----------------------------------------------------------------------------------------------
# the paper's printed inputs of this stage (Tables 4-9, 11, 12)

EXPERIMENTS = paper.EXPERIMENTS
"""The two experiments (their printed tables: :func:`rotref.paper.experiment`)."""


def printed_vector(experiment: str) -> tuple[paper.Vector, Callable[[Any], tuple]]:
    """The printed inputs of the weighting stage as a named :class:`rotref.paper.Vector` and its unpacker.

    Parts, in order: ``image_points`` (2 photos x 4 points x 2, Table 6/7), ``orientation`` (2 photos x
    (X, Y, Z, ψ, ω, κ), Table 8/11), ``focal_length`` (Table 5), ``calibration`` (Table 4: Δx, Δy, k1,
    k2, q1, q2, s1, s2; the exact zeros q1 .. s2 carry no rounding), ``points`` (4 x 3, Table 9/12).
    ``unpack(values) -> (points (4,3), image_points (2,4,2), cameras, distortion)``, the cameras
    :class:`rotref.paper.Camera`.
    """
    e = paper.experiment(experiment)
    t4 = np.concatenate([e.principal_point.values[:, 0], e.distortion.values[:, 0]])
    t4_h = np.concatenate([e.principal_point.half_units[:, 0], e.distortion.half_units[:, 0]])
    # Table 4 prints q1, q2, s1, s2 as "0": coefficients not estimated (exact zeros), not numbers
    # rounded to an integer, so they carry no rounding error.
    t4_h = np.where(t4 == 0, 0.0, t4_h)
    vec = paper.Vector.of(
        ("image_points", e.test_images.values.transpose(1, 0, 2), e.test_images.half_units.transpose(1, 0, 2)),
        ("orientation", e.orientation.values.T, e.orientation.half_units.T),
        ("focal_length", e.focal_length.values, e.focal_length.half_units),
        ("calibration", t4, t4_h),
        ("points", e.test_points.values, e.test_points.half_units))
    get = vec.layout.get

    def unpack(v: Any) -> tuple:
        v = np.asarray(v, dtype=float)
        c = get(v, "orientation")
        cal = get(v, "calibration")
        focal = float(get(v, "focal_length"))
        distortion = dict(zip(DISTORTION_KEYS, cal[2:]))
        cameras = [paper.Camera(c[t, :3], c[t, 3:], focal, cal[:2], distortion) for t in range(2)]
        return get(v, "points"), get(v, "image_points"), cameras, distortion

    return vec, unpack


def printed_inputs(experiment: str) -> tuple[np.ndarray, np.ndarray, Callable[[Any], tuple]]:
    """The printed inputs of the weighting stage as one flat vector with its rounding half-units.

    Returns
    -------
    values, half_units : numpy.ndarray
        Flat, as :func:`printed_vector`: image points (2 photos x 4 points x 2), camera positions and
        angles (2 x 6), focal length, Table 4 (Δx, Δy, k1, k2, q1, q2, s1, s2), object points (4 x 3).
    unpack : callable
        ``unpack(values) -> (points (4,3), image_points (2,4,2), cameras, distortion)``.
    """
    vec, unpack = printed_vector(experiment)
    return vec.values.copy(), vec.half_units.copy(), unpack

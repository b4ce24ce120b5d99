"""The reference API of the circle fits (Section II-B): the strict faces of :mod:`rotref.fits`.

Every function here validates its input once and raises ``ValueError`` naming the problem; all of
them broadcast over leading batch axes (``points`` of shape ``(..., n, 3)``, object-space mm, the
``n`` points in their order around the circle: A, B, C, D in Tables 9 and 12). The models, their
texts and the code live in :mod:`rotref.fits` (one module per fit); this module only gathers the
strict faces under the names the stages, the reproduction and the book use.

Stages
------
plane (eq. 1)
    :func:`fit_plane` (:mod:`rotref.fits.plane`).
classical space circle (eqs. 1-2)
    :func:`classical_fit` (:mod:`rotref.fits.classical`) over :func:`circumcircle`,
    :func:`sphere_fit`, :func:`kasa_circle`, :func:`geometric_circle`.
perpendicular bisectors, meeting point, radius (eqs. 3-8)
    :func:`bisectors`, :func:`meeting_point`, :func:`line_distances`, :func:`distance_weights`,
    :func:`weighted_radius`, :func:`foot_radius` (:mod:`rotref.fits.bisector`).
whole method
    :func:`equal_weight_fit` with a named :class:`EqualWeightVariant` (:mod:`rotref.fits.equal_weight`).

The batch core (:func:`components`, :func:`plane_frame`, :func:`core_degeneracy`,
:func:`bisector_centre`, :func:`meeting_core`) is :mod:`rotref.fits.frame` and
:mod:`rotref.fits.bisector`.

Accuracy: every estimator recovers a noise-free circle to better than 1e-9 relative at coordinates of
1e4 mm (tests/test_circle.py), except readings that are wrong on an exact circle by construction
(bisectors through the first point of the chord; radius measured to the chord midpoints).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rotref.fits import plane as _plane
from rotref.fits.bisector import (OBJECTIVES, THROUGH, bisector_centre, bisector_centre_2d, bisectors,
                                  distance_weights, foot_radius, line_distances, meeting_core, meeting_point,
                                  weighted_radius)
from rotref.fits.circumcircle import circumcircle
from rotref.fits.classical import CLASSICAL_VARIANTS, ClassicalFit, classical_fit
from rotref.fits.equal_weight import (EQUAL_WEIGHT_VARIANTS, RADIUS_FROM, RADIUS_WEIGHTS, EqualWeightFit,
                                      EqualWeightVariant, equal_weight_fit, with_options)
from rotref.fits.frame import (CIRCUMCENTRE_RTOL, RTOL, check_distinct, check_not_collinear,
                               circumcentre_rounding_bound, components, core_degeneracy, degeneracy, plane_frame)
from rotref.fits.inplane import geometric_circle, kasa_circle
from rotref.fits.plane import PLANE_METHODS, fit_plane, plane_basis
from rotref.fits.sphere import sphere_fit

__all__ = [
    "fit_plane", "plane_basis", "to_plane", "from_plane", "bisectors", "line_distances",
    "meeting_point", "distance_weights", "weighted_radius", "circumcircle", "sphere_fit",
    "kasa_circle", "geometric_circle", "classical_fit", "equal_weight_fit", "EqualWeightVariant",
    "EqualWeightFit", "ClassicalFit", "EQUAL_WEIGHT_VARIANTS", "CLASSICAL_VARIANTS",
    "PLANE_METHODS", "THROUGH", "OBJECTIVES", "RADIUS_WEIGHTS", "RADIUS_FROM", "foot_radius",
    "with_options", "degeneracy", "check_distinct", "check_not_collinear", "components", "plane_frame",
    "core_degeneracy", "bisector_centre", "bisector_centre_2d", "meeting_core", "RTOL",
    "circumcentre_rounding_bound", "CIRCUMCENTRE_RTOL",
]


def _basis(normal: ArrayLike) -> np.ndarray:
    return np.stack(plane_basis(normal), axis=-2)


def to_plane(points: ArrayLike, origin: ArrayLike, normal: ArrayLike) -> np.ndarray:
    """2D coordinates (mm) of ``points`` (..., m, 3) in the plane frame ``(origin, e1, e2)`` of
    :func:`plane_basis` (``normal``): :func:`rotref.fits.plane.to_plane`."""
    return _plane.to_plane(points, origin, _basis(normal))


def from_plane(uv: ArrayLike, origin: ArrayLike, normal: ArrayLike) -> np.ndarray:
    """3D points (mm) from plane coordinates ``uv`` (..., m, 2); inverse of :func:`to_plane`."""
    return _plane.from_plane(uv, origin, _basis(normal))

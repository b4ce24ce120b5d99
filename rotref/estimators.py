"""The batch API of the circle fits: the flagging faces of :mod:`rotref.fits`, and the weighted method.

Every estimator takes ``points`` of shape ``(batch, n, 3)`` (object-space mm; any number of leading
batch axes is accepted and flattened) and returns ``(centers, radii, reasons)``:

* ``centers`` ``(batch, 3)`` mm, ``radii`` ``(batch,)`` mm;
* ``reasons`` ``(batch,)`` object array of strings, ``''`` for a good fit, otherwise why the member
  has no fit (one of :data:`REASONS`; its centre and radius are then NaN). A degenerate member never
  fails the batch.

No estimator loops over the batch in Python; the iterative ones (geometric least squares) loop over
iterations on the still-active members only. The models, their texts and the code live in
:mod:`rotref.fits` (one module per fit, each with a strict face in :mod:`rotref.circle`); the
registry is :data:`ESTIMATORS` (:data:`rotref.fits.ESTIMATORS`). Inputs are validated once, at the
face.

``paper_classical`` (:mod:`rotref.fits.circumcircle`), ``paper_sphere_plane``
(:mod:`rotref.fits.sphere`), ``paper_equal_weight`` and ``paper_equal_weight_eq6``
(:mod:`rotref.fits.equal_weight`), ``kasa``, ``pratt``, ``taubin``, ``hyper``, ``geometric``
(:mod:`rotref.fits.inplane`).

The paper's weighted iteration (Sections II-C/II-D) needs cameras and is not in the registry:
:func:`paper_weighted` wraps :func:`rotref.iteration.weighted_fit` in a loop over the batch, because
that function fits one point set per call.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from rotref._validate import as_points
from rotref.fits import ESTIMATORS, PAPER_ESTIMATORS, REASONS
from rotref.fits.bisector import bisector_meeting_point
from rotref.fits.circumcircle import paper_classical
from rotref.fits.equal_weight import paper_equal_weight, paper_equal_weight_eq6
from rotref.fits.frame import flatten, unflatten
from rotref.fits.inplane import circle_2d, geometric, hyper, kasa, pratt, taubin
from rotref.fits.plane import from_plane, plane_frames as fit_plane, to_plane
from rotref.fits.sphere import paper_sphere_plane

__all__ = [
    "ESTIMATORS", "PAPER_ESTIMATORS", "fit_plane", "to_plane", "from_plane", "kasa", "pratt", "taubin",
    "hyper", "geometric", "paper_classical", "paper_sphere_plane", "paper_equal_weight",
    "paper_equal_weight_eq6", "bisector_meeting_point", "circle_2d", "REASONS", "measured_images",
    "paper_weighted", "distortion_magnitudes",
]


# ----------------------------------------------------------------------------------------------
# the paper's weighted method (needs cameras; not vectorised)


def measured_images(points: ArrayLike, cameras: Sequence[Mapping[str, Any]], distortion: Mapping[str, float],
                    model: str = "printed") -> np.ndarray:
    """Image points (image-plane mm) a camera would measure: eq. 9 projection plus the distortion
    offset of eqs. 10-11 (``measured = ideal + delta(ideal)``, coefficients applied in mm).

    Parameters
    ----------
    points : array_like, shape (batch, n, 3)
    cameras : sequence of p mappings with ``position``, ``angles``, ``focal_length``, ``principal_point``
    distortion : mapping ``k1 .. s2``

    Returns
    -------
    numpy.ndarray, shape (batch, p, n, 2)
    """
    from rotref.camera import distortion_offset, project

    pts = as_points(points)
    out = []
    for cam in cameras:
        xy = project(pts, cam["position"], cam["angles"], cam["focal_length"],
                     cam.get("principal_point", (0.0, 0.0)))
        out.append(xy + distortion_offset(xy, model=model, **distortion))
    return np.stack(out, axis=-3)


def distortion_magnitudes(points: ArrayLike, cameras: Sequence[Mapping[str, Any]], distortion: Mapping[str, float],
                          model: str = "printed") -> np.ndarray:
    """Sum over the photos of the length of the distortion offset ``|delta|`` (eqs. 10-11, image-plane
    mm) at each point's ideal image (eq. 9): shape (batch, n). The paper's premise is that this size
    tells how far a point is off."""
    from rotref.camera import distortion_offset, project

    pts = as_points(points)
    total = np.zeros(pts.shape[:-1])
    for cam in cameras:
        xy = project(pts, cam["position"], cam["angles"], cam["focal_length"],
                     cam.get("principal_point", (0.0, 0.0)))
        total += np.linalg.norm(distortion_offset(xy, model=model, **distortion), axis=-1)
    return total


def paper_weighted(points: ArrayLike, image_points: ArrayLike, cameras: Sequence[Mapping[str, Any]],
                   distortion: Mapping[str, float], threshold: float = 4.0, max_iterations: int = 10,
                   variant: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The weighted iteration of Sections II-C/II-D (eqs. 8-16) for a batch, one member at a time.

    Every member in one batch (:func:`rotref.iteration.weighted_fit_batch`, each member as
    :func:`rotref.iteration.weighted_fit` computes it alone; one member at a time if one fails); it
    starts every member from its own :func:`paper_equal_weight` centre. ``variant`` defaults to the reading the reproduction records
    (:data:`rotref.weighting.WEIGHTING` with :data:`rotref.iteration.MEETING`).

    Parameters
    ----------
    points : array_like, shape (batch, n, 3)
    image_points : array_like, shape (batch, p, n, 2)
    cameras, distortion
        As for :func:`measured_images`.

    Returns
    -------
    centers (batch, 3), radii (batch,), reasons (batch,)
        A member whose loop raises ValueError gets NaN and the error message as its reason.
    """
    from rotref.iteration import IterationVariant, weighted_fit, weighted_fit_batch

    if variant is None:
        from rotref.iteration import MEETING
        from rotref.weighting import WEIGHTING
        variant = IterationVariant(WEIGHTING, *MEETING)
    pts, lead = flatten(points)
    img = np.asarray(image_points, dtype=float).reshape((pts.shape[0],) + np.shape(image_points)[-3:])
    start, _, reasons = paper_equal_weight(pts)
    centers = np.full((pts.shape[0], 3), np.nan)
    radii = np.full(pts.shape[0], np.nan)
    ok = np.flatnonzero(reasons == "")
    try:  # every member in one batch (rotref.iteration.weighted_fit_batch, each as weighted_fit alone)
        if ok.size:
            centers[ok], radii[ok], _ = weighted_fit_batch(pts[ok], img[ok], cameras, distortion, start[ok],
                                                           threshold, max_iterations, variant)
    except ValueError:  # a member fails: one at a time, to name it
        for k in ok:
            try:
                res = weighted_fit(pts[k], img[k], cameras, distortion, start[k], threshold=threshold,
                                   max_iterations=max_iterations, variant=variant).result
            except ValueError as exc:
                reasons[k] = str(exc)
                continue
            centers[k], radii[k] = res.centre, res.radius
    return unflatten(lead, centers, radii, reasons)

"""The whole measurement simulated: from image noise in two photographs to the circle's centre and radius.

The Monte Carlo study (:mod:`rotref.study`) perturbs 3D points with isotropic noise. In the paper's
measurement (Section III) every 3D point comes from intersecting two photographs whose exterior
orientations were themselves resected from four control points; its error is anisotropic, correlated
between points through the shared orientations, and shaped by where the point falls on the sensor.
This module simulates that chain, batched over trials (leading axis ``B``; no Python loop over trials):

1. **configuration** (:func:`configuration`), built at run time from :func:`rotref.paper.experiment`
   and the stage functions: each photo resected (:func:`rotref.photogrammetry.resection`) from the
   control points 1-4 of Table 1/2 and their image points of Table 6/7 with the fitted focal length
   (``experiment.fitted_focal_length``; the reading the record chooses: no principal-point term, no
   distortion correction, either side of the camera), the test points intersected
   (:func:`rotref.photogrammetry.intersect`), and the true circle of radius
   ``experiment.true_radius`` (125 mm, 550 mm) in the test points' plane around the centre of their
   geometric fit (:func:`rotref.crb.paper_geometry`). The pixel pitch is Table 3's.
2. **the chain** (:func:`simulate`): project the control and arc points by eq. 9, optionally add the
   residual lens distortion of Table 4 (``k1, k2`` of the standard radial model on normalised
   coordinates ``x / f``; not corrected afterwards, as in the record's reading), add Gaussian image
   noise (pixels) and optional control-point noise (mm); resect both photos (batched Gauss-Newton on
   eq. 9, from the true orientation), intersect every arc point, and propagate to first order the joint
   covariance of all arc points (image noise on the test and control images and control-point noise,
   through the shared orientations).
3. **the estimators** (:func:`estimate`): the batch faces of :data:`rotref.estimators.ESTIMATORS`
   (``paper_classical``, ``paper_equal_weight``, ``kasa``, ``pratt``, ``taubin``, ``hyper``,
   ``geometric``), the paper's weighted iteration as the record reads eqs. 8-16 (:func:`paper_weighted`,
   batched), and two optimal by construction: the covariance-weighted (Mahalanobis) geometric circle fit
   in 3D (:func:`mahalanobis_fit`) and the circle-constrained adjustment in image space
   (:func:`image_adjustment`, maximum likelihood under the image noise model).
4. **the bound** (:func:`bound`): the Cramer-Rao bound of centre and radius from the Jacobian of the
   maximum-likelihood model of step 3 at the truth.
5. **the sweep** (:func:`sweep_tasks`, :func:`run_task`, :func:`run_sweep`): a grid of independent,
   seeded tasks, run in a local process pool or on a ``dask.distributed`` cluster with identical
   results.

Units: object space mm, image plane mm (noise knobs in pixels), angles rad (spans in degrees, as named).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rotref import _generated, crb, paper
from rotref import estimators as E
from rotref.fits.bisector import bisectors, line_distances, meeting_point, weighted_radius
from rotref.photogrammetry import intersect, resection

__all__ = ["CONTROL", "BATCH_ESTIMATORS", "ESTIMATOR_NAMES", "Setup", "Knobs", "Chain", "configuration",
           "pixel_size", "arc_angles", "true_points", "simulate", "paper_weighted", "mahalanobis_fit",
           "image_adjustment", "bound", "estimate", "summarise", "Task", "sweep_tasks", "quick_tasks",
           "run_task", "run_sweep", "trial_loop", "CHUNK", "UNITS", "COLUMNS", "rows_csv", "read_csv",
           "SWEEPS"]

CONTROL = ("1", "2", "3", "4")
"""The control points each photo is resected from: the record's chosen resection reading (``control=1-4``)."""

BATCH_ESTIMATORS = ("paper_classical", "paper_equal_weight", "kasa", "pratt", "taubin", "hyper", "geometric")
"""The batch faces of :data:`rotref.estimators.ESTIMATORS` run on the intersected points."""

ESTIMATOR_NAMES = BATCH_ESTIMATORS + ("paper_weighted", "mahalanobis", "image_ml")
"""Every estimator of the chain, in the order of the committed tables."""


# ----------------------------------------------------------------------------------------------
# configuration


@dataclass(frozen=True, eq=False)
class Setup:
    """One experiment's simulated configuration (arrays read-only in spirit; see :func:`configuration`).

    Attributes
    ----------
    experiment : name of the experiment
    radius : true radius (mm)
    focal_length : principal distance (mm), fitted
    orientation : (2, 6) exterior orientation ``(X_S, Y_S, Z_S, phi, omega, kappa)`` of each photo (mm, rad)
    control : (m, 3) control points (mm)
    centre, normal, e1 : (3,) true circle: centre (mm), unit plane normal, unit direction of angle 0
    angles : (4,) rad, the angles of the paper's test points on the true circle
    pixel : pixel pitch (mm), Table 3
    principal_point : (2,) Table 4's offset (mm), used by the paper's weighting only
    resection_sigma0 : (2,) image residual sigma of each photo's resection from the printed images (mm)
    distortion : Table 4's coefficients ``k1 .. s2``
    """

    experiment: str
    radius: float
    focal_length: float
    orientation: np.ndarray
    control: np.ndarray
    centre: np.ndarray
    normal: np.ndarray
    e1: np.ndarray
    angles: np.ndarray
    pixel: float
    principal_point: np.ndarray
    resection_sigma0: np.ndarray
    distortion: Mapping[str, float] = field(default_factory=dict)

    @property
    def implied_sigma_px(self) -> float:
        """The image noise (pixels) the printed images imply: the root mean square of both photos'
        resection residual sigmas (:attr:`resection_sigma0`, redundancy 2 each) over the pixel pitch."""
        return float(np.sqrt(np.mean(self.resection_sigma0**2)) / self.pixel)

    @property
    def e2(self) -> np.ndarray:
        """Unit direction of angle pi/2 in the circle's plane, ``normal x e1``."""
        return np.cross(self.normal, self.e1)

    @property
    def span_deg(self) -> float:
        """The arc the paper's test points span (degrees)."""
        return float(np.degrees(self.angles[-1] - self.angles[0]))


def pixel_size() -> float:
    """Pixel pitch of the sensor (mm): Table 3's single pixel size (micrometres) / 1000."""
    t = paper.table(3)
    return float(t.loc["Single pixel size (μm)"].iloc[0]) / 1000.0


_SETUPS: dict[str, Setup] = {}


def configuration(name: str) -> Setup:
    """The simulated configuration of experiment ``name``, from the printed inputs and the stages.

    Each photo is resected from the control points :data:`CONTROL` (Table 1/2 with Table 6/7) at the
    fitted focal length, without principal-point term or distortion correction and on either side of
    the camera (the reading the record chooses); the paper's test images (Table 6/7) are intersected
    with these orientations; the true circle has the experiment's true radius, lies in the plane of the
    intersected points and is centred where their geometric fit is (:func:`rotref.crb.paper_geometry`).

    Raises
    ------
    ValueError
        ``name`` is not an experiment, or the focal length has not been fitted yet.
    """
    if name in _SETUPS:
        return _SETUPS[name]
    e = paper.experiment(name)
    if e.fitted_focal_length is None:
        raise ValueError(f"{name}: no fitted focal length in data/fitted_parameters.csv (run rotref reproduce)")
    f = float(e.fitted_focal_length.value)
    obj = e.control_points(CONTROL)
    img = e.control_image_points(CONTROL)
    eo, s0 = [], []
    for side in range(2):
        r = resection(obj, img[:, side], f, principal_point_sign="none", in_front=False)
        eo.append(np.concatenate([r.position, r.angles]))
        s0.append(r.sigma0)
    orientation = np.array(eo)
    cams = [{"position": o[:3], "angles": o[3:], "focal_length": f} for o in orientation]
    pts = intersect(e.test_images.values, cams, principal_point_sign="none").points
    g = crb.paper_geometry(pts, e.true_radius)
    setup = Setup(experiment=name, radius=float(e.true_radius), focal_length=f, orientation=orientation,
                  control=np.array(obj, dtype=float), centre=g["centre"], normal=g["normal"], e1=g["e1"],
                  angles=np.asarray(g["angles"], dtype=float), pixel=pixel_size(),
                  principal_point=np.array(e.principal_point.values[:, 0], dtype=float),
                  resection_sigma0=np.array(s0), distortion=e.distortion_coefficients())
    _SETUPS[name] = setup
    return setup


@dataclass(frozen=True)
class Knobs:
    """What a simulated measurement varies.

    Attributes
    ----------
    sigma_px : image noise, standard deviation of each image coordinate (pixels)
    control_sigma : noise of each control-point coordinate (mm)
    distortion : residual lens distortion on (Table 4's ``k1, k2``, normalised units) or off
    n : number of marked points on the arc (3-32)
    span_deg : arc span (degrees); ``None``: the paper's test points' span (and, at ``n = 4``, their
        own angles)
    """

    sigma_px: float = 0.5
    control_sigma: float = 0.0
    distortion: bool = False
    n: int = 4
    span_deg: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sigma_px) and self.sigma_px >= 0):
            raise ValueError(f"sigma_px must be a non-negative number of pixels, got {self.sigma_px!r}")
        if not (math.isfinite(self.control_sigma) and self.control_sigma >= 0):
            raise ValueError(f"control_sigma must be a non-negative length (mm), got {self.control_sigma!r}")
        if int(self.n) != self.n or not 3 <= self.n <= 32:
            raise ValueError(f"n must be an integer number of arc points in 3-32, got {self.n!r}")
        if self.span_deg is not None and not (math.isfinite(self.span_deg) and 0 < self.span_deg <= 360):
            raise ValueError(f"span_deg must be in (0, 360] degrees, got {self.span_deg!r}")


def arc_angles(setup: Setup, n: int = 4, span_deg: float | None = None) -> np.ndarray:
    """Angles (rad) of ``n`` points on the true circle: the paper's test points' own angles when ``n``
    is their number and no span is given, else equally spaced over ``span_deg`` (default the paper's
    span) around the middle of the paper's arc."""
    a = setup.angles
    if span_deg is None and n == a.size:
        return a.copy()
    span = np.radians(setup.span_deg if span_deg is None else span_deg)
    mid = 0.5 * (a[0] + a[-1])
    if span >= 2 * np.pi - 1e-12:  # a full circle: n distinct points
        return mid - np.pi + 2 * np.pi * np.arange(n) / n
    return mid + np.linspace(-span / 2, span / 2, int(n))


def true_points(setup: Setup, angles: np.ndarray) -> np.ndarray:
    """Points (mm) at ``angles`` (rad) on the true circle, shape ``angles.shape + (3,)``."""
    t = np.asarray(angles, dtype=float)[..., None]
    return setup.centre + setup.radius * (np.cos(t) * setup.e1 + np.sin(t) * setup.e2)


# ----------------------------------------------------------------------------------------------
# collinearity kernels (eq. 9, generated from rotref.symbolic.camera), batched


def _project(X: np.ndarray, eo: np.ndarray, f: float) -> np.ndarray:
    """Image points (mm) of ``X`` (..., 3) in cameras ``eo`` (..., 6), broadcast: shape (..., 2)."""
    x, y = _generated.collinearity_xy(X[..., 0], X[..., 1], X[..., 2], eo[..., 0], eo[..., 1], eo[..., 2],
                                      eo[..., 3], eo[..., 4], eo[..., 5], f)
    return np.stack(np.broadcast_arrays(x, y), axis=-1)


def _jacobian(X: np.ndarray, eo: np.ndarray, f: float) -> np.ndarray:
    """d(x, y)/d(X_S, Y_S, Z_S, phi, omega, kappa, X, Y, Z), shape (..., 2, 9)."""
    J = _generated.collinearity_jacobian(X[..., 0], X[..., 1], X[..., 2], eo[..., 0], eo[..., 1], eo[..., 2],
                                         eo[..., 3], eo[..., 4], eo[..., 5], f)
    shape = np.broadcast_shapes(X.shape[:-1], eo.shape[:-1]) + (2, 9)
    return np.broadcast_to(J, shape)


def _solve_scaled(N: np.ndarray, g: np.ndarray) -> np.ndarray:
    """``N^-1 g`` for a batch of symmetric positive definite ``N``, solved with Jacobi scaling."""
    d = np.sqrt(np.maximum(np.einsum("...ii->...i", N), 1e-300))
    Ns = N / (d[..., :, None] * d[..., None, :])
    try:
        return np.linalg.solve(Ns, (g / d)[..., None])[..., 0] / d
    except np.linalg.LinAlgError:  # a (rare) singular member must not fail the batch: least norm step
        return (np.linalg.pinv(Ns) @ (g / d)[..., None])[..., 0] / d


def _distort(xy: np.ndarray, f: float, distortion: Mapping[str, float]) -> np.ndarray:
    """Measured image points ``x + f delta(x / f)``: Table 4's ``k1, k2`` in the standard radial model on
    normalised coordinates (MATLAB's convention, :data:`rotref.photogrammetry.DISTORTION_UNITS`)."""
    u = xy / f
    dx, dy = _generated.distortion_offset_brown(u[..., 0], u[..., 1], distortion["k1"], distortion["k2"],
                                                0.0, 0.0, 0.0, 0.0)
    return xy + f * np.stack([dx, dy], axis=-1)


_ITERATIONS = 30
_TOL = 1e-12


def _still_active(act: np.ndarray, size: np.ndarray, prev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The members of ``act`` whose Gauss-Newton iteration goes on, and their step sizes.

    ``size`` (relative to the parameters' scale) is each active member's last step, ``prev`` the one
    before (``inf`` at first). A member stops when its step is below 1e-12, or when the next step of its
    linearly converging sequence is predicted to be, ``size^2 / (prev - size)`` (Aitken's estimate of the
    remaining error, taken only where the steps shrink at least twofold). Stopped members are left alone,
    so a member's result does not depend on the others in its batch.
    """
    shrinks = np.isfinite(prev) & (size < 0.5 * prev)
    done = (size <= _TOL) | (shrinks & (size * size <= _TOL * (prev - size)))
    return act[~done], size[~done]


def _resect(obs: np.ndarray, control: np.ndarray, eo0: np.ndarray, f: float, shared: bool = False
            ) -> tuple[np.ndarray, np.ndarray]:
    """Batched space resection (eq. 9): ``obs`` (B, 2, m, 2) mm, ``control`` (B, m, 3) mm, start ``eo0``
    (B, 2, 6). Minimises the squared image residuals of each photo by Gauss-Newton (each member until its
    steps are below 1e-12 of the parameters' scale, :func:`_still_active`). ``shared``: every member has
    the same control points and start, so that the first iteration's Jacobian is computed once.

    Returns
    -------
    eo (B, 2, 6), and the Jacobian of the last iteration (B, 2, m, 2, 9) (:func:`_jacobian`)
    """
    eo = np.array(eo0, dtype=float)
    B, m = eo.shape[0], control.shape[1]
    scale = np.array([1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3]) * np.max(np.ptp(control, axis=-2), axis=-1)[:, None, None]
    act, prev = np.arange(B), np.full(B, np.inf)
    last = np.empty((B, 2, m, 2, 9))
    for it in range(_ITERATIONS):
        sel = slice(None) if act.size == B else act  # views while every member is active
        one = shared and it == 0
        ctrl, e = (control[:1], eo[:1]) if one else (control[sel], eo[sel])
        r = obs[sel] - _project(ctrl[:, None], e[:, :, None], f)           # (b, 2, m, 2)
        Jf = _jacobian(ctrl[:, None], e[:, :, None], f)
        last[sel] = Jf
        J = np.ascontiguousarray(Jf[..., :6]).reshape(Jf.shape[0], 2, -1, 6)
        Jt = J.swapaxes(-1, -2)
        if one:  # one normal matrix for the batch: its (Jacobi-scaled) inverse for every right-hand side
            N = Jt @ J
            d = np.sqrt(np.einsum("...ii->...i", N))
            Ninv = np.linalg.inv(N / (d[..., :, None] * d[..., None, :])) / (d[..., :, None] * d[..., None, :])
            step = (Ninv @ (Jt @ r.reshape(act.size, 2, -1, 1)))[..., 0]
        else:
            step = _solve_scaled(Jt @ J, (Jt @ r.reshape(act.size, 2, -1, 1))[..., 0])
        eo[sel] += step
        size = (np.abs(step) / np.maximum(scale[sel], np.abs(eo[sel]))).max(axis=(-1, -2))
        act, prev = _still_active(act, size, prev)
        if act.size == 0:
            break
    return eo, last


def _inverse3(M: np.ndarray) -> np.ndarray:
    """Inverse of a batch of 3 x 3 matrices (..., 3, 3) by the adjugate (no per-matrix call)."""
    a, b, c = M[..., 0, 0], M[..., 0, 1], M[..., 0, 2]
    d, e, g = M[..., 1, 0], M[..., 1, 1], M[..., 1, 2]
    h, i, k = M[..., 2, 0], M[..., 2, 1], M[..., 2, 2]
    A, B, C = e * k - g * i, g * h - d * k, d * i - e * h
    adj = np.stack([A, c * i - b * k, b * g - c * e, B, a * k - c * h, c * d - a * g, C, b * h - a * i, a * e - b * d],
                   axis=-1)
    return (adj / (a * A + b * B + c * C)[..., None]).reshape(M.shape)


def _intersect(obs: np.ndarray, eo: np.ndarray, X0: np.ndarray, f: float) -> tuple[np.ndarray, np.ndarray]:
    """Batched forward intersection (eq. 9): ``obs`` (B, 2, n, 2) mm, cameras ``eo`` (B, 2, 6), start
    ``X0`` (B, n, 3). Minimises each point's squared image residuals in both photos by Gauss-Newton (each
    member until its steps are below 1e-12 of its coordinates, :func:`_still_active`).

    Returns
    -------
    X (B, n, 3), and the Jacobian of the last iteration (B, 2, n, 2, 9) (:func:`_jacobian`)
    """
    X = np.array(X0, dtype=float)
    B, n = X.shape[:2]
    act, prev = np.arange(B), np.full(B, np.inf)
    last = np.empty((B, 2, n, 2, 9))
    for _ in range(_ITERATIONS):
        sel = slice(None) if act.size == B else act  # views while every member is active
        Xa, e = X[sel][:, None], eo[sel][:, :, None]
        r = obs[sel] - _project(Xa, e, f)                                  # (b, 2, n, 2)
        Jf = _jacobian(Xa, e, f)
        last[sel] = Jf
        A = np.ascontiguousarray(Jf[..., 6:].transpose(0, 2, 1, 3, 4)).reshape(act.size, n, 4, 3)
        At = A.swapaxes(-1, -2)
        g = At @ r.transpose(0, 2, 1, 3).reshape(act.size, n, 4, 1)
        step = (_inverse3(At @ A) @ g)[..., 0]
        X[sel] += step
        size = (np.abs(step) / np.maximum(1.0, np.abs(X[sel]))).max(axis=(-1, -2))
        act, prev = _still_active(act, size, prev)
        if act.size == 0:
            break
    return X, last


# ----------------------------------------------------------------------------------------------
# the chain


@dataclass(frozen=True, eq=False)
class Chain:
    """One batch of simulated measurements (``B`` trials).

    Attributes
    ----------
    setup, knobs : what was simulated
    angles : (n,) rad, the arc points' angles; ``truth`` (n, 3) mm, their true positions
    control_images : (B, 2, m, 2) measured image points of the control points (mm)
    test_images : (B, 2, n, 2) measured image points of the arc points (mm)
    control : (B, m, 3) the control-point coordinates the resection used (mm)
    orientation : (B, 2, 6) resected exterior orientations (mm, rad)
    points : (B, n, 3) intersected arc points (mm)
    covariance : (B, 3n, 3n) their joint first-order covariance (mm^2), rows ``(point, xyz)``
    sigma : image noise (mm); ``weight_sigma``: the image sigma the covariance was computed with
    """

    setup: Setup
    knobs: Knobs
    angles: np.ndarray
    truth: np.ndarray
    control_images: np.ndarray
    test_images: np.ndarray
    control: np.ndarray
    orientation: np.ndarray
    points: np.ndarray
    covariance: np.ndarray
    sigma: float
    weight_sigma: float


def _weight_sigma(sigma: float, pixel: float) -> float:
    """The image sigma (mm) the weights use: the noise itself, or a thousandth of a pixel at zero noise
    (the weights' scale does not move a weighted fit; only their ratios do)."""
    return sigma if sigma > 0 else 1e-3 * pixel


def _covariance(Jc: np.ndarray, Jt: np.ndarray, sigma: float, control_sigma: float) -> np.ndarray:
    """Joint first-order covariance (B, 3n, 3n) of the intersected points.

    Resection: ``d eo_c = N_c^-1 J_c^T (d x_c - J_C,c d C)``; intersection of point ``i``:
    ``d X_i = M_i^-1 A_i^T (d x_i - E_i d eo)``; image noise ``sigma`` (mm) on every image coordinate,
    ``control_sigma`` (mm) on every control coordinate, both photos sharing the control points. ``Jc``
    (B, 2, m, 2, 9) and ``Jt`` (B, 2, n, 2, 9) are eq. 9's Jacobians (:func:`_jacobian`) of the control
    and the intersected points at the solution (the last Gauss-Newton iterations', within their
    convergence tolerance).
    """
    B, m = Jc.shape[0], Jc.shape[2]
    n = Jt.shape[2]
    Je = Jc[..., :6].reshape(B, 2, 2 * m, 6)
    Nc_inv = np.linalg.inv(Je.swapaxes(-1, -2) @ Je)                       # (B, 2, 6, 6)
    cov_eo = np.zeros((B, 12, 12))
    for c in range(2):
        cov_eo[:, 6 * c:6 * c + 6, 6 * c:6 * c + 6] = sigma**2 * Nc_inv[:, c]
    if control_sigma > 0:
        JtJC = (Jc[..., :6].swapaxes(-1, -2) @ Jc[..., 6:]).transpose(0, 1, 3, 2, 4).reshape(B, 2, 6, 3 * m)
        G = -(Nc_inv @ JtJC).reshape(B, 12, 3 * m)
        cov_eo += control_sigma**2 * (G @ G.swapaxes(-1, -2))
    A = Jt[..., 6:].transpose(0, 2, 1, 3, 4)                                 # (B, n, 2, 2, 3)
    M_inv = _inverse3(A.reshape(B, n, 4, 3).swapaxes(-1, -2) @ A.reshape(B, n, 4, 3))      # (B, n, 3, 3)
    AtE = (A.swapaxes(-1, -2) @ Jt[..., :6].transpose(0, 2, 1, 3, 4))                   # (B, n, 2, 3, 6)
    AtE = AtE.transpose(0, 1, 3, 2, 4).reshape(B, n, 3, 12)
    H = -(M_inv @ AtE).reshape(B, 3 * n, 12)
    cov = H @ cov_eo @ H.swapaxes(-1, -2)
    idx = np.arange(n)
    blocks = cov.reshape(B, n, 3, n, 3)
    blocks[:, idx, :, idx, :] += sigma**2 * M_inv.transpose(1, 0, 2, 3)
    return blocks.reshape(B, 3 * n, 3 * n)


def simulate(setup: Setup, knobs: Knobs, trials: int, rng: np.random.Generator) -> Chain:
    """Simulate ``trials`` measurements of the true circle, batched over trials (no Python loop).

    Per trial: the control and arc points are projected into both photos (eq. 9), optionally distorted
    (:func:`_distort`), perturbed by ``knobs.sigma_px`` pixels of Gaussian noise per coordinate; the
    control points' coordinates by ``knobs.control_sigma`` mm; each photo is resected from its control
    images (Gauss-Newton from the true orientation, converged to 1e-12, :func:`_still_active`), every arc
    point intersected, and their joint covariance propagated (:func:`_covariance`). Draws: control-point noise, then image
    noise of the control images, then of the arc images, all from ``rng``.

    Returns
    -------
    Chain
    """
    if int(trials) != trials or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    B = int(trials)
    f, eo_true = setup.focal_length, setup.orientation
    angles = arc_angles(setup, knobs.n, knobs.span_deg)
    truth = true_points(setup, angles)
    sigma = knobs.sigma_px * setup.pixel
    ctrl_true = setup.control
    m, n = ctrl_true.shape[0], truth.shape[0]
    ideal_c = _project(ctrl_true[None], eo_true[:, None], f)               # (2, m, 2)
    ideal_t = _project(truth[None], eo_true[:, None], f)                    # (2, n, 2)
    if knobs.distortion:
        ideal_c, ideal_t = _distort(ideal_c, f, setup.distortion), _distort(ideal_t, f, setup.distortion)
    ctrl = ctrl_true + knobs.control_sigma * rng.standard_normal((B, m, 3))
    obs_c = ideal_c + sigma * rng.standard_normal((B, 2, m, 2))
    obs_t = ideal_t + sigma * rng.standard_normal((B, 2, n, 2))
    eo, Jc = _resect(obs_c, ctrl, np.broadcast_to(eo_true, (B, 2, 6)), f, shared=knobs.control_sigma == 0)
    X, Jt = _intersect(obs_t, eo, np.broadcast_to(truth, (B, n, 3)), f)
    ws = _weight_sigma(sigma, setup.pixel)
    cov = _covariance(Jc, Jt, ws, knobs.control_sigma)
    return Chain(setup=setup, knobs=knobs, angles=angles, truth=truth, control_images=obs_c, test_images=obs_t,
                 control=ctrl, orientation=eo, points=X, covariance=cov, sigma=sigma, weight_sigma=ws)


# ----------------------------------------------------------------------------------------------
# the paper's weighted iteration, batched


def paper_weighted(points: np.ndarray, images: np.ndarray, orientation: np.ndarray, focal_length: float,
                   principal_point: np.ndarray, distortion: Mapping[str, float], start: np.ndarray,
                   threshold: float | None = None, max_iterations: int | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The weighted iteration of Sections II-C/II-D (Fig. 9) as the record reads it, for a batch at once.

    The reading is :data:`rotref.weighting.WEIGHTING` with :data:`rotref.iteration.MEETING` and the
    radius of eq. 7 as printed (the defaults of :func:`rotref.estimators.paper_weighted`, which runs the
    same loop one member at a time): per photo ``t`` and bisector ``g``, ``DOO_gt = 2 |h1 o2| sin(theta
    / 2)`` (eq. 14 read from Fig. 8, ``theta`` between ``h1 - H1`` and ``o2 - h1``; ``H1`` from eqs. 12-13
    with Table 4's coefficients in mm, ``o2`` the image of the current centre by eq. 9 with the
    principal point's minus sign); eq. 15's normalised reciprocal weights; the centre minimising
    ``sum_g QL_g d_g^2`` over the bisectors in the plane of the points; eq. 7's weighted radius; the
    loop of Fig. 9 from ``start`` (the equal-weight centre), stopping when eq. 16's ``sum_g QL_g d_g``
    is below the threshold (4 mm) or returning the loop with the smallest value after the cap (10).

    Parameters
    ----------
    points : (B, n, 3) mm
    images : (B, 2, n, 2) measured image points (mm)
    orientation : (B, 2, 6) exterior orientation of the photos (mm, rad)
    focal_length : mm; principal_point : (2,) mm; distortion : Table 4's ``k1 .. s2``
    start : (B, 3) mm

    Returns
    -------
    centres (B, 3) mm, radii (B,) mm
    """
    from rotref.iteration import MEETING
    from rotref.weighting import WEIGHTING, angle_between, centre_offset, chord_midpoints, ideal_image_points

    if (WEIGHTING.direction, WEIGHTING.weight_sense, MEETING) != ("distortion_shift", "inverse", ("squared", "svd")):
        raise ValueError("the batched weighted iteration implements only the record's reading "
                         "(distortion_shift, inverse weights, squared meeting in the svd plane)")
    threshold = float(paper.fact("termination_threshold")) if threshold is None else float(threshold)
    cap = int(paper.fact("max_iterations")) if max_iterations is None else int(max_iterations)
    sign = {"minus": -1.0, "plus": 1.0, "none": 0.0}[WEIGHTING.principal_point_sign]
    B = points.shape[0]
    _, normal, _ = E.fit_plane(points)
    feet, dirs = bisectors(points, normal)
    ideal = ideal_image_points(images, distortion, WEIGHTING.distortion_model, WEIGHTING.distortion_units,
                               focal_length)
    h1, H1 = chord_midpoints(images), chord_midpoints(ideal)                  # (B, 2, n-1, 2)
    centre = np.array(start, dtype=float)
    best_c, best_r = np.full((B, 3), np.nan), np.full(B, np.nan)
    best_q = np.full(B, np.inf)
    done = np.zeros(B, dtype=bool)
    for _ in range(cap):
        o2 = _project(centre[:, None], orientation, focal_length) + sign * principal_point   # (B, 2, 2)
        measured = o2[:, :, None, :] - h1
        doo = centre_offset(np.linalg.norm(measured, axis=-1), angle_between(h1 - H1, measured))
        raw = 1.0 / doo.sum(axis=1)
        w = raw / raw.sum(axis=-1, keepdims=True)                              # (B, n-1), eq. 15
        centre = meeting_point(feet, dirs, w, "squared")
        radius = weighted_radius(points, centre, w)
        q = (w * line_distances(centre, feet, dirs)).sum(axis=-1)              # eq. 16
        take = ~done & ((q <= threshold) | (q < best_q))
        best_c[take], best_r[take], best_q[take] = centre[take], radius[take], q[take]
        done |= q <= threshold
        if done.all():
            break
    return best_c, best_r


# ----------------------------------------------------------------------------------------------
# the two optimal estimators


def _frame(points: np.ndarray, centre: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal ``(u, v, n)`` with ``u`` towards the first point, and the points' angles (B, n)."""
    n = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
    d = points[:, 0] - centre
    u = d - np.einsum("bi,bi->b", d, n)[:, None] * n
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    v = np.cross(n, u)
    rel = points - centre[:, None]
    t = np.arctan2(np.einsum("bki,bi->bk", rel, v), np.einsum("bki,bi->bk", rel, u))
    return u, v, t


def _on_circle(c: np.ndarray, u: np.ndarray, v: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    return c[:, None] + R[:, None, None] * (np.cos(t)[..., None] * u[:, None] + np.sin(t)[..., None] * v[:, None])


def _circle_jacobian(u: np.ndarray, v: np.ndarray, R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(point on circle)/d(c (3), a, b, R) (B, n, 3, 6) and d/d(t_i) (B, n, 3).

    The plane's tilt is ``(a, b)``: ``u -> u + a n``, ``v -> v + b n`` (re-orthonormalised after each step).
    """
    n = np.cross(u, v)
    ct, st = np.cos(t)[..., None], np.sin(t)[..., None]
    B, k = t.shape
    J = np.zeros((B, k, 3, 6))
    J[..., :3] = np.eye(3)
    J[..., 3] = R[:, None, None] * ct * n[:, None]
    J[..., 4] = R[:, None, None] * st * n[:, None]
    J[..., 5] = ct * u[:, None] + st * v[:, None]
    Jt = R[:, None, None] * (-st * u[:, None] + ct * v[:, None])
    return J, Jt


def _tilt(u: np.ndarray, v: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.cross(u, v)
    u2 = u + a[:, None] * n
    v2 = v + b[:, None] * n
    u2 /= np.linalg.norm(u2, axis=-1, keepdims=True)
    v2 = v2 - np.einsum("bi,bi->b", v2, u2)[:, None] * u2
    v2 /= np.linalg.norm(v2, axis=-1, keepdims=True)
    return u2, v2


def _start(points: np.ndarray, geometric: tuple[np.ndarray, np.ndarray] | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The geometric fit (:func:`rotref.estimators.geometric`, or its result ``geometric``) in the points'
    plane, with the points' angles."""
    c, R = E.geometric(points)[:2] if geometric is None else (np.array(geometric[0]), np.array(geometric[1]))
    _, normal, _ = E.fit_plane(points)
    u, v, t = _frame(points, c, normal)
    return c, u, v, R, t


def _circle_step(step: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Per member (B,): its centre and radius step relative to its centre's size (mm)."""
    return (np.abs(step) / np.maximum(1.0, np.abs(c).max(-1, keepdims=True))).max(-1)


_Circle = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""A batch of circles with their points' angles: ``(c (B, 3), u (B, 3), v (B, 3), R (B,), t (B, n))``."""


def _mahalanobis(points: np.ndarray, covariance: np.ndarray, iterations: int = _ITERATIONS,
                 geometric: tuple[np.ndarray, np.ndarray] | None = None) -> _Circle:
    """:func:`mahalanobis_fit` with its plane and angles: Gauss-Newton from the geometric fit (or its
    result ``geometric``), each member until its own steps are small (:func:`_still_active`)."""
    X = np.asarray(points, dtype=float)
    B, k = X.shape[:2]
    W = np.linalg.inv(covariance)
    c, u, v, R, t = _start(X, geometric)
    act, prev = np.arange(B), np.full(B, np.inf)
    diag = (np.arange(k), slice(None), 6 + np.arange(k))
    for _ in range(iterations):
        sel = slice(None) if act.size == B else act  # views while every member is active
        ca, ua, va, Ra, ta = c[sel], u[sel], v[sel], R[sel], t[sel]
        r = (X[sel] - _on_circle(ca, ua, va, Ra, ta)).reshape(act.size, 3 * k)
        Jc, Jt = _circle_jacobian(ua, va, Ra, ta)
        J = np.zeros((act.size, k, 3, 6 + k))
        J[..., :6] = Jc
        J.transpose(1, 2, 3, 0)[diag] = Jt.transpose(1, 2, 0)
        J = J.reshape(act.size, 3 * k, 6 + k)
        WJ = W[sel] @ J
        step = _solve_scaled(J.swapaxes(-1, -2) @ WJ, (WJ.swapaxes(-1, -2) @ r[..., None])[..., 0])
        c[sel], R[sel], t[sel] = ca + step[:, :3], Ra + step[:, 5], ta + step[:, 6:]
        u[sel], v[sel] = _tilt(ua, va, step[:, 3], step[:, 4])
        act, prev = _still_active(act, _circle_step(step[:, [0, 1, 2, 5]], c[sel]), prev)
        if act.size == 0:
            break
    return c, u, v, R, t


def mahalanobis_fit(points: np.ndarray, covariance: np.ndarray, iterations: int = _ITERATIONS
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Covariance-weighted geometric circle fit in 3D (generalised least squares).

    Functional model: ``X_i = c + R (cos t_i u + sin t_i v) + e``, ``e ~ N(0, Sigma)`` with ``Sigma`` the
    joint covariance of all points (B, 3n, 3n); minimised over the centre ``c``, the plane (unit ``u, v``),
    the radius ``R`` and every point's angle ``t_i``: ``(X - P)^T Sigma^-1 (X - P)`` (mm^2 / mm^2). Gauss-
    Newton from the geometric fit (:func:`rotref.estimators.geometric`), each member until its centre and
    radius steps are below 1e-12 of its centre's size or the next is predicted to be
    (:func:`_still_active`).

    Optimal given the points alone. The points are not a sufficient statistic of the measurement: under
    the circle constraint the arc images also inform the orientations, which only
    :func:`image_adjustment` uses; where the orientations' error dominates (noisy control points) this
    fit stays above the bound.

    Returns
    -------
    centres (B, 3) mm, radii (B,) mm
    """
    c, _, _, R, _ = _mahalanobis(points, covariance, iterations)
    return c, R


def _ml_normal(eo: np.ndarray, circle: _Circle, ctrl: np.ndarray, obs_c: np.ndarray, obs_t: np.ndarray,
               ctrl_obs: np.ndarray, f: float, weight: float | None
               ) -> tuple[np.ndarray, np.ndarray, Any]:
    """The circle-constrained adjustment's normal equations, reduced to its 18 global parameters.

    Parameters ``(eo_1 (6), eo_2 (6), c (3), a, b, R)`` (global) and, per arc point, its angle ``t_i``
    (and, with ``weight``, per control point its coordinates ``C_j``). Observations: the control and arc
    images ``obs_c`` (B, 2, m, 2), ``obs_t`` (B, 2, n, 2) mm with unit weight, and with ``weight =
    (sigma / control_sigma)^2`` the control coordinates ``ctrl_obs`` (B, m, 3) too. Every row of the
    Jacobian is analytic (eq. 9 by :func:`_jacobian` and the circle by :func:`_circle_jacobian`), and
    block-sparse: an angle enters the four image coordinates of its point, a control point those of
    its images and itself. Those blocks are eliminated (Schur complement, ``S = U - W V^-1 W^T``), so
    that the system solved per member is 18 x 18 whatever ``n``.

    Returns
    -------
    S (B, 18, 18), its right-hand side (B, 18), and ``back(step) -> (dt (B, n), dC (B, m, 3) or None)``
    the eliminated parameters' steps given the global step.
    """
    c, u, v, R, t = circle
    B, k = t.shape
    m = ctrl.shape[1]
    P = _on_circle(c, u, v, R, t)                                              # (B, k, 3)
    pts = np.concatenate([ctrl, P], axis=1)[:, None]                          # (B, 1, m + k, 3)
    r = np.concatenate([obs_c, obs_t], axis=2) - _project(pts, eo[:, :, None], f)   # (B, 2, m + k, 2)
    Jf = _jacobian(pts, eo[:, :, None], f)                                    # (B, 2, m + k, 2, 9)
    # each arc point's four image coordinates (photo 1 x, y, photo 2 x, y) against the global
    # parameters, K (B, k, 4, 18), and its angle, h (B, k, 4)
    JX = Jf[:, :, m:, :, 6:].transpose(0, 2, 1, 3, 4).reshape(B, k, 4, 3)
    dP, dPt = _circle_jacobian(u, v, R, t)                                     # (B, k, 3, 6), (B, k, 3)
    K = np.zeros((B, k, 4, 18))
    Jet = Jf[:, :, m:, :, :6]                                                  # (B, 2, k, 2, 6)
    K[:, :, :2, :6] = Jet[:, 0]
    K[:, :, 2:, 6:12] = Jet[:, 1]
    K[..., 12:] = JX @ dP
    h = (JX @ dPt[..., None])[..., 0]
    rt = r[:, :, m:].transpose(0, 2, 1, 3).reshape(B, k, 4)
    # the angles eliminated: V_i = h_i . h_i, W_i = K_i^T h_i; the rows projected off h_i
    V = np.einsum("bkr,bkr->bk", h, h)
    Wt = (h[:, :, None, :] @ K)[:, :, 0]                                       # (B, k, 18)
    bt = np.einsum("bkr,bkr->bk", h, rt)
    K -= h[..., None] * (Wt / V[..., None])[:, :, None, :]
    Kp = K.reshape(B, 4 * k, 18)
    rp = (rt - h * (bt / V)[..., None]).reshape(B, 4 * k, 1)
    S = Kp.swapaxes(-1, -2) @ Kp
    b = (Kp.swapaxes(-1, -2) @ rp)[..., 0]
    Jc = np.ascontiguousarray(Jf[:, :, :m, :, :6]).reshape(B, 2, 2 * m, 6)    # the control images
    rc = r[:, :, :m].reshape(B, 2, 2 * m, 1)
    Jct = Jc.swapaxes(-1, -2)
    Ucc = Jct @ Jc
    bc = (Jct @ rc)[..., 0]
    S[:, :6, :6] += Ucc[:, 0]
    S[:, 6:12, 6:12] += Ucc[:, 1]
    b[:, :12] += bc.reshape(B, 12)
    if weight is None:
        def back(step: np.ndarray) -> tuple[np.ndarray, None]:
            return (bt - np.einsum("bkx,bx->bk", Wt, step)) / V, None
        return S, b, back
    # the control points: V_j = sum JX^T JX + w I (3 x 3), W_j = sum Je^T JX (12 x 3)
    JXc = Jf[:, :, :m, :, 6:]                                                  # (B, 2, m, 2, 3)
    Jec = Jf[:, :, :m, :, :6]
    rc = r[:, :, :m]
    VC = np.einsum("bcjrx,bcjry->bjxy", JXc, JXc) + weight * np.eye(3)
    WC = np.einsum("bcjrx,bcjry->bjcxy", Jec, JXc).reshape(B, m, 12, 3)
    bC = np.einsum("bcjrx,bcjr->bjx", JXc, rc) + weight * (ctrl_obs - ctrl)
    VCi = np.linalg.inv(VC)
    WVC = WC @ VCi                                                             # (B, m, 12, 3)
    S[:, :12, :12] -= np.einsum("bjxy,bjzy->bxz", WVC, WC)
    b[:, :12] -= np.einsum("bjxy,bjy->bx", WVC, bC)

    def back_c(step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dt = (bt - np.einsum("bkx,bx->bk", Wt, step)) / V
        dC = (VCi @ (bC - np.einsum("bjxy,bx->bjy", WC, step[:, :12]))[..., None])[..., 0]
        return dt, dC
    return S, b, back_c


def image_adjustment(chain: Chain, start: tuple[np.ndarray, np.ndarray] | None = None,
                     iterations: int = _ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """Circle-constrained adjustment in image space: maximum likelihood under the image noise model.

    Functional model: every image coordinate (control points and arc points, both photos) is eq. 9 of
    its object point plus independent Gaussian noise of sigma ``chain.sigma`` (mm); the arc points lie on
    the circle, ``X_i = c + R (cos t_i u + sin t_i v)``; with control-point noise the control
    coordinates are parameters too, observed with sigma ``knobs.control_sigma`` (mm). Minimised, over
    both exterior orientations, the circle (``c``, plane, ``R``), the angles ``t_i`` (and the control
    points), the sum of squared whitened residuals. Gauss-Newton on the reduced normal equations
    (:func:`_ml_normal`) from the resected orientations and :func:`mahalanobis_fit` (its centre, plane,
    radius and angles; or ``start``'s centre and radius in the points' plane), each member until its
    centre and radius steps are below 1e-12 of its centre's size or the next is predicted to be
    (:func:`_still_active`). Residual lens distortion is not in the
    model (it is what the model does not know).

    Returns
    -------
    centres (B, 3) mm, radii (B,) mm
    """
    X = chain.points
    if start is None:
        circle = _mahalanobis(X, chain.covariance)
    else:
        _, normal, _ = E.fit_plane(X)
        c0 = np.array(start[0], dtype=float)
        u, v, t = _frame(X, c0, normal)
        circle = (c0, u, v, np.array(start[1], dtype=float), t)
    c, _, _, R, _ = _image_ml(chain, circle, iterations)
    return c, R


def _image_ml(chain: Chain, circle: _Circle, iterations: int = _ITERATIONS) -> _Circle:
    B = chain.points.shape[0]
    cs = chain.knobs.control_sigma
    weight = (chain.weight_sigma / cs) ** 2 if cs > 0 else None
    c, u, v, R, t = (np.array(a, dtype=float) for a in circle)
    eo = chain.orientation.copy()
    ctrl = chain.control.copy()
    f = chain.setup.focal_length
    act, prev = np.arange(B), np.full(B, np.inf)
    for _ in range(iterations):
        sel = slice(None) if act.size == B else act  # views while every member is active
        ca, ua, va, Ra, ta = c[sel], u[sel], v[sel], R[sel], t[sel]
        S, g, back = _ml_normal(eo[sel], (ca, ua, va, Ra, ta), ctrl[sel], chain.control_images[sel],
                                chain.test_images[sel], chain.control[sel], f, weight)
        step = _solve_scaled(S, g)
        dt, dC = back(step)
        eo[sel] += step[:, :12].reshape(-1, 2, 6)
        c[sel], R[sel], t[sel] = ca + step[:, 12:15], Ra + step[:, 17], ta + dt
        u[sel], v[sel] = _tilt(ua, va, step[:, 15], step[:, 16])
        if dC is not None:
            ctrl[sel] += dC
        act, prev = _still_active(act, _circle_step(step[:, [12, 13, 14, 17]], c[sel]), prev)
        if act.size == 0:
            break
    return c, u, v, R, t


def bound(setup: Setup, knobs: Knobs) -> dict[str, float]:
    """Cramer-Rao bound of the centre and radius from image noise (and control-point noise).

    The Fisher information of the circle-constrained image-space model (:func:`image_adjustment`) at the
    truth, ``J^T J / sigma^2`` of its Jacobian, reduced to the global parameters (:func:`_ml_normal`, the
    Schur complement: its inverse is the global block of the full inverse); its radius entry and the
    trace of its centre block. Distortion is not noise and has no bound.

    Returns
    -------
    dict
        ``radius_std`` (mm), ``centre_std`` (mm, the root of the summed variances of the three
        coordinates), both 0 without noise.
    """
    sigma = knobs.sigma_px * setup.pixel
    if sigma == 0:
        return {"radius_std": 0.0, "centre_std": 0.0}
    angles = arc_angles(setup, knobs.n, knobs.span_deg)
    cs = knobs.control_sigma
    eo = setup.orientation[None]
    ctrl = setup.control[None]
    circle = (setup.centre[None], setup.e1[None], setup.e2[None], np.array([setup.radius]), angles[None])
    f = setup.focal_length
    obs_c = _project(ctrl[:, None], eo[:, :, None], f)
    obs_t = _project(true_points(setup, angles)[None, None], eo[:, :, None], f)
    S, _, _ = _ml_normal(eo, circle, ctrl, obs_c, obs_t, ctrl, f, (sigma / cs) ** 2 if cs > 0 else None)
    F = S[0] / sigma**2
    d = np.sqrt(np.diag(F))
    cov = np.linalg.inv(F / np.outer(d, d)) / np.outer(d, d)
    return {"radius_std": float(np.sqrt(cov[17, 17])), "centre_std": float(np.sqrt(np.trace(cov[12:15, 12:15])))}



# every estimator, and the summary


def estimate(chain: Chain) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every estimator of :data:`ESTIMATOR_NAMES` on one batch: ``{name: (centres (B, 3), radii (B,))}``."""
    X = chain.points
    out = {}
    for name in BATCH_ESTIMATORS:
        c, r, _ = E.ESTIMATORS[name](X)
        out[name] = (c, r)
    s = chain.setup
    out["paper_weighted"] = paper_weighted(X, chain.test_images, chain.orientation, s.focal_length,
                                           s.principal_point, s.distortion, out["paper_equal_weight"][0])
    circle = _mahalanobis(X, chain.covariance, geometric=out["geometric"])
    out["mahalanobis"] = (circle[0], circle[3])
    c, _, _, R, _ = _image_ml(chain, circle)
    out["image_ml"] = (c, R)
    return out


def summarise(results: Mapping[str, tuple[np.ndarray, np.ndarray]], setup: Setup,
              crb_bound: Mapping[str, float]) -> list[dict[str, Any]]:
    """Bias and RMSE of radius and centre of every estimator, with Monte Carlo standard errors, as
    ratios to the bound.

    Per estimator: ``trials`` (finite ones), ``failures`` (fraction), ``radius_bias``, its standard error
    ``radius_bias_se``, ``radius_rmse``, ``radius_rmse_se`` (delta method: ``sd(e^2) / (2 rmse sqrt N)``),
    ``centre_rmse`` (of ``|c - c_true|``) and ``centre_rmse_se`` (mm); ``radius_ratio = rmse / bound``
    with ``radius_ratio_se``, ``centre_ratio`` likewise (NaN at zero noise).
    """
    rows = []
    for name, (c, r) in results.items():
        ok = np.isfinite(r) & np.all(np.isfinite(c), axis=-1)
        N = int(ok.sum())
        e = r[ok] - setup.radius
        d2 = np.sum((c[ok] - setup.centre) ** 2, axis=-1)
        row: dict[str, Any] = {"estimator": name, "trials": N, "failures": float(1 - ok.mean())}
        if N >= 2:
            rmse, crmse = float(np.sqrt(np.mean(e**2))), float(np.sqrt(np.mean(d2)))
            row.update(radius_bias=float(e.mean()), radius_bias_se=float(e.std(ddof=1) / math.sqrt(N)),
                       radius_rmse=rmse,
                       radius_rmse_se=float(np.std(e**2, ddof=1) / (2 * rmse * math.sqrt(N))) if rmse > 0 else 0.0,
                       centre_rmse=crmse,
                       centre_rmse_se=float(np.std(d2, ddof=1) / (2 * crmse * math.sqrt(N))) if crmse > 0 else 0.0)
        else:
            row.update({k: math.nan for k in ("radius_bias", "radius_bias_se", "radius_rmse", "radius_rmse_se",
                                              "centre_rmse", "centre_rmse_se")})
        rb, cb = crb_bound["radius_std"], crb_bound["centre_std"]
        row["radius_ratio"] = row["radius_rmse"] / rb if rb > 0 else math.nan
        row["radius_ratio_se"] = row["radius_rmse_se"] / rb if rb > 0 else math.nan
        row["centre_ratio"] = row["centre_rmse"] / cb if cb > 0 else math.nan
        row["centre_ratio_se"] = row["centre_rmse_se"] / cb if cb > 0 else math.nan
        rows.append(row)
    return rows


# ----------------------------------------------------------------------------------------------
# the sweep: independent seeded tasks


@dataclass(frozen=True)
class Task:
    """One cell of a sweep: an experiment, its knobs, the number of trials and the cell's seed."""

    experiment: str
    knobs: Knobs
    trials: int
    seed: int


SWEEP_SIGMAS = (0.05, 0.2, 0.5, 1.0, 2.0)
SWEEP_NS = (3, 4, 6, 8, 16, 32)
SWEEP_SPANS = (None, 30.0, 90.0, 180.0)
SWEEP_TRIALS = 500
QUICK_SIGMAS = (0.1, 1.0)
QUICK_NS = (4, 8)
QUICK_SPANS: tuple[float | None, ...] = (None,)
QUICK_TRIALS = 400


def sweep_tasks(sigmas: Sequence[float] = SWEEP_SIGMAS, ns: Sequence[int] = SWEEP_NS,
                spans: Sequence[float | None] = SWEEP_SPANS, trials: int = SWEEP_TRIALS, seed: int = 21,
                experiments: Sequence[str] = paper.EXPERIMENTS, distortion: bool = False,
                control_sigma: float = 0.0) -> list[Task]:
    """The grid image noise x number of points x arc span (``None``: the paper's span), per experiment.

    Cell ``i`` (counting from 0 in the order experiment, sigma, n, span) is seeded ``seed * 100000 + i``
    (:class:`numpy.random.SeedSequence` of that entropy), so every task is independent and reproducible
    wherever it runs.
    """
    tasks, i = [], 0
    for name in experiments:
        for s in sigmas:
            for n in ns:
                for span in spans:
                    knobs = Knobs(sigma_px=float(s), control_sigma=control_sigma, distortion=distortion, n=int(n),
                                  span_deg=None if span is None else float(span))
                    tasks.append(Task(name, knobs, int(trials), seed * 100000 + i))
                    i += 1
    return tasks


def quick_tasks(seed: int = 21) -> list[Task]:
    """A small grid (both experiments, 2 noise levels x 2 point counts at the paper's span, 400 trials)."""
    return sweep_tasks(QUICK_SIGMAS, QUICK_NS, QUICK_SPANS, QUICK_TRIALS, seed)


CHUNK = 2000
"""Trials simulated in one batch by :func:`run_task` (a task of more runs in chunks of this size)."""


def _sweeps() -> dict[str, list[Task]]:
    return {"sweep.csv": sweep_tasks(),
            "distortion.csv": sweep_tasks(SWEEP_SIGMAS, SWEEP_NS, (None,), SWEEP_TRIALS, seed=22, distortion=True),
            "control.csv": [Task(t.experiment, Knobs(t.knobs.sigma_px, cs, False, t.knobs.n, None), t.trials,
                                 t.seed + 1000 * j)
                            for j, cs in enumerate((0.5, 2.0))
                            for t in sweep_tasks(SWEEP_SIGMAS, (4,), (None,), SWEEP_TRIALS, seed=23)]}


SWEEPS = _sweeps
"""``SWEEPS() -> {file name: tasks}``: the committed sweeps of ``data/pipeline/`` (``study pipeline``):
``sweep.csv`` the grid noise x points x span without distortion, ``distortion.csv`` with the residual
lens distortion at the paper's span, ``control.csv`` with control-point noise of 0.5 and 2 mm at 4 points."""


def run_task(task: Task) -> list[dict[str, Any]]:
    """Simulate one task (in chunks of at most 2000 trials, all from the task's own generator) and
    summarise every estimator (:func:`summarise`). A top-level function: a process pool or a Dask
    worker runs it."""
    setup = configuration(task.experiment)
    rng = np.random.default_rng(np.random.SeedSequence(task.seed))
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    left = task.trials
    while left > 0:
        chain = simulate(setup, task.knobs, min(left, CHUNK), rng)
        for name, res in estimate(chain).items():
            parts.setdefault(name, []).append(res)
        left -= min(left, CHUNK)
    results = {k: (np.concatenate([p[0] for p in v]), np.concatenate([p[1] for p in v])) for k, v in parts.items()}
    b = bound(setup, task.knobs)
    k = task.knobs
    head = {"experiment": task.experiment, "sigma_px": k.sigma_px, "control_sigma": k.control_sigma,
            "distortion": "on" if k.distortion else "off", "n": k.n,
            "span_deg": setup.span_deg if k.span_deg is None else k.span_deg,
            "span": "paper" if k.span_deg is None else "set", "seed": task.seed,
            "crb_radius": b["radius_std"], "crb_centre": b["centre_std"]}
    return [{**head, **row} for row in summarise(results, setup, b)]


def run_sweep(tasks: Sequence[Task], scheduler: str | None = None, workers: int = 2) -> list[dict[str, Any]]:
    """Every task's rows, in task order: in a local process pool of ``workers`` processes (``workers=1``:
    in this process), or on the ``dask.distributed`` scheduler at ``scheduler`` (``tcp://host:port``) or
    a :class:`distributed.Client`-compatible address. The rows do not depend on where a task ran."""
    if scheduler is not None:
        from distributed import Client

        with Client(scheduler, timeout="10s") as client:
            futures = client.map(run_task, list(tasks), pure=False)
            out = client.gather(futures)
    elif workers <= 1:
        out = [run_task(t) for t in tasks]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            out = list(pool.map(run_task, tasks))
    return [row for rows in out for row in rows]


def trial_loop(setup: Setup, knobs: Knobs, trials: int, rng: np.random.Generator,
               estimators: bool = True) -> list[Any]:
    """The same chain one trial at a time (a Python loop over batches of one), for the benchmark: each
    trial's estimates (:func:`estimate`), or with ``estimators=False`` its :class:`Chain` alone."""
    if not estimators:
        return [simulate(setup, knobs, 1, rng) for _ in range(int(trials))]
    return [estimate(simulate(setup, knobs, 1, rng)) for _ in range(int(trials))]


UNITS = {"sigma_px": "px", "control_sigma": "mm", "span_deg": "deg", "crb_radius": "mm", "crb_centre": "mm",
         "radius_bias": "mm", "radius_bias_se": "mm", "radius_rmse": "mm", "radius_rmse_se": "mm",
         "centre_rmse": "mm", "centre_rmse_se": "mm"}
"""The unit of each column of :func:`run_task`'s rows that has one (the CSV header says ``name (unit)``)."""

COLUMNS = ("experiment", "sigma_px", "control_sigma", "distortion", "n", "span_deg", "span", "seed", "crb_radius",
           "crb_centre", "estimator", "trials", "failures", "radius_bias", "radius_bias_se", "radius_rmse",
           "radius_rmse_se", "centre_rmse", "centre_rmse_se", "radius_ratio", "radius_ratio_se", "centre_ratio",
           "centre_ratio_se")


def _cell(x: Any) -> str:
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.10g}"
    return str(x)


def rows_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """Rows of :func:`run_task` as tidy CSV text (columns :data:`COLUMNS`, units in their names, floats
    with 10 significant digits)."""
    head = ",".join(f"{c} ({UNITS[c]})" if c in UNITS else c for c in COLUMNS)
    return "\n".join([head] + [",".join(_cell(r[c]) for c in COLUMNS) for r in rows]) + "\n"


def read_csv(path: Any) -> Any:
    """A committed table of :func:`rows_csv` as a :class:`pandas.DataFrame` with the unit suffixes removed."""
    import re

    import pandas as pd

    frame = pd.read_csv(path)
    return frame.rename(columns=lambda c: re.sub(r" \([^)]*\)$", "", c))

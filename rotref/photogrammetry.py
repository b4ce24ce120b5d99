"""Classical photogrammetry of the paper's Section III-B: space resection and forward intersection.

The paper computes its Tables 8, 9, 11 and 12 "by the method of Li Deren's *Analytical
Photogrammetry*" (its ref. [19]) without further detail. The textbook method is least squares on the
collinearity equations (the paper's eq. 9, see :mod:`rotref.camera`):

* **space resection** -- the six exterior-orientation parameters ``(X_S, Y_S, Z_S, phi, omega, kappa)``
  of one photo from ``n >= 3`` control points with known object coordinates; the redundancy is
  ``2 n - 6``;
* **forward intersection** -- the object coordinates of a point from its images in ``p >= 2`` photos of
  known exterior orientation; the redundancy is ``2 p - 3``.

Both minimise the sum of squared image residuals ``(x_measured - x_model)^2 + (y_measured - y_model)^2``
(mm in the image plane) by Gauss-Newton iteration with a central-difference Jacobian, from a starting
value found without any prior knowledge (see :func:`initial_orientation` and
:func:`linear_intersection`).

Image observations may first be corrected for lens distortion (:func:`ideal_image_points`); the
principal-point offset enters the model exactly as in :func:`rotref.camera.project`.

Units: object space mm, image plane mm, angles rad.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypedDict, cast

import numpy as np
from numpy.typing import ArrayLike

from rotref import _generated

from rotref._validate import as_finite, as_points
from rotref.camera import PRINCIPAL_POINT_SIGNS, rotation_matrix, undistort_members

__all__ = [
    "DISTORTION_UNITS", "ResectionResult", "IntersectionResult", "ideal_image_points",
    "initial_orientation", "resection", "resection_batch", "ResectionBatch", "linear_intersection", "intersect",
    "intersect_batch", "IntersectionBatch", "canonical_angles",
    "wrap_to_reference",
]

DISTORTION_UNITS = ("none", "normalised", "mm")
"""How the distortion coefficients of Table 4 are applied to the measured image points:

``none``
    not applied (the paper's Section II-C says the simple calibration is too rough to correct with;
    it uses the distortion only for weights);
``normalised``
    MATLAB's convention: the standard radial model (:func:`rotref.camera.distortion_offset`,
    ``model='brown'``) acts on normalised coordinates ``x / f``; the offset is scaled back by ``f``;
``mm``
    eqs. 10-11 as printed, with image coordinates in mm (``model='printed'``). With ``k1 = -0.1097``
    this moves a point 5 mm off-centre by several mm, so it is expected to fail.
"""

_SIGN = {"minus": -1.0, "plus": 1.0, "none": 0.0}


def _check_sign(principal_point_sign: str) -> float:
    if principal_point_sign not in PRINCIPAL_POINT_SIGNS:
        raise ValueError(f"principal_point_sign must be one of {PRINCIPAL_POINT_SIGNS}, got {principal_point_sign!r}")
    return _SIGN[principal_point_sign]


def _focal(focal_length: ArrayLike) -> float:
    f = float(as_finite(focal_length, "focal_length"))
    if f <= 0:
        raise ValueError(f"focal_length must be positive, got {f}")
    return f


class _Distortion(TypedDict, total=False):
    """Lens-distortion coefficients of :func:`rotref.camera.distortion_offset` (Table 4)."""

    k1: float
    k2: float
    q1: float
    q2: float
    s1: float
    s2: float


def _coefficients(distortion: Mapping[str, Any]) -> dict[str, Any]:
    """The distortion coefficients as floats or float arrays, unknown names refused."""
    given = {k: np.asarray(v, dtype=float) for k, v in dict(distortion).items()}
    unknown = set(given) - set(_Distortion.__annotations__)
    if unknown:
        raise ValueError(f"unknown distortion coefficients: {sorted(unknown)}")
    for k, v in given.items():
        if not np.all(np.isfinite(v)):
            raise ValueError(f"distortion coefficient {k} must be finite")
    return given


def _ideal_members(xy: np.ndarray, f: np.ndarray, coeff: Mapping[str, np.ndarray] | None,
                   units: str) -> tuple[np.ndarray, np.ndarray]:
    """Distortion correction of independent problems along the first axis of ``xy`` (B, ..., 2).

    ``f`` (B,) mm; each coefficient a float or (B,). Returns the ideal points (NaN for a problem whose
    inverse distortion did not converge) and ``ok`` (B,): :func:`rotref.camera.undistort_members`.
    """
    B = xy.shape[0]
    if coeff is None or units == "none":
        return xy, np.ones(B, dtype=bool)
    shape = (B,) + (1,) * (xy.ndim - 2)
    c: dict[str, Any] = {k: np.broadcast_to(v, (B,)).reshape(shape) for k, v in coeff.items()}
    with np.errstate(over="ignore", invalid="ignore"):
        if units == "normalised":
            fs = np.asarray(f, dtype=float).reshape(shape + (1,))
            out, ok = undistort_members(xy / fs, 1, model="brown", **c)
            return fs * out, ok
        return undistort_members(xy, 1, model="printed", **c)


def ideal_image_points(image_points: ArrayLike, focal_length: float, distortion: Mapping[str, float] | None = None,
                       units: str = "normalised") -> np.ndarray:
    """Measured image points (mm) corrected for lens distortion: solve ``x0 + δ(x0) = x`` exactly.

    Parameters
    ----------
    image_points : array_like, shape (..., 2)
        Measured image coordinates (mm).
    focal_length : float
        ``f`` (mm), used for normalisation when ``units='normalised'``.
    distortion : dict or None
        Coefficients ``k1, k2, q1, q2, s1, s2`` (Table 4); ``None`` returns the points unchanged.
    units : {'none', 'normalised', 'mm'}
        See :data:`DISTORTION_UNITS`.
    """
    xy = as_finite(image_points, "image_points")
    if units not in DISTORTION_UNITS:
        raise ValueError(f"units must be one of {DISTORTION_UNITS}, got {units!r}")
    if distortion is None or units == "none":
        return xy
    coeff = _coefficients(distortion)
    f = _focal(focal_length)
    out, ok = _ideal_members(xy[None], np.array([f]), coeff, units)
    if not ok[0]:
        raise ValueError("inverse distortion did not converge (distortion too strong for these coordinates)")
    return out[0]


def _project(points: np.ndarray, position: np.ndarray, angles: np.ndarray, f: float | np.ndarray,
             pp_term: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Collinearity (eq. 9) without input checks: the generated kernels of :mod:`rotref.symbolic.camera`.

    ``points`` (..., n, 3) object mm; ``position`` and ``angles`` (..., 3), one camera per leading index
    (mm, rad); ``f`` (mm), a float or an array broadcast against (..., n); ``pp_term`` the signed
    principal-point term, broadcast against (..., n, 2). Returns the image points ``xy`` (..., n, 2),
    image mm, and the depths ``w`` (..., n), negative in front of the camera.
    """
    X = np.moveaxis(np.asarray(points), -1, 0)
    S = np.moveaxis(np.asarray(position)[..., None, :], -1, 0)
    a = np.moveaxis(np.asarray(angles)[..., None, :], -1, 0)
    x, y = _generated.collinearity_xy(X[0], X[1], X[2], S[0], S[1], S[2], a[0], a[1], a[2], f)
    return np.stack([x, y], axis=-1) + pp_term, _generated.collinearity_depth(*X, *S, *a)


def canonical_angles(angles: ArrayLike) -> np.ndarray:
    """The same rotation with ``phi, kappa`` in ``(-pi, pi]`` and ``omega`` in ``[-pi/2, pi/2]``.

    ``(phi, omega, kappa)`` and ``(phi + pi, pi - omega, kappa + pi)`` give the same rotation matrix of
    eq. 9, and every angle is defined only modulo ``2 pi``; this picks the representative above.
    """
    a = np.array(as_finite(angles, "angles"), dtype=float, copy=True)
    omega = (a[..., 1] + np.pi) % (2 * np.pi) - np.pi
    flip = np.abs(omega) > np.pi / 2
    a[..., 0] = np.where(flip, a[..., 0] + np.pi, a[..., 0])
    a[..., 1] = np.where(flip, np.sign(omega) * np.pi - omega, omega)
    a[..., 2] = np.where(flip, a[..., 2] + np.pi, a[..., 2])
    a[..., 0] = np.pi - (np.pi - a[..., 0]) % (2 * np.pi)
    a[..., 2] = np.pi - (np.pi - a[..., 2]) % (2 * np.pi)
    return a


def wrap_to_reference(angles: ArrayLike, reference: ArrayLike) -> np.ndarray:
    """``angles + 2 pi k`` with integer ``k`` chosen per angle to lie nearest ``reference`` (rad).

    The rotation is unchanged; this is how an angle printed outside ``(-pi, pi]`` is compared.
    """
    a = as_finite(angles, "angles")
    ref = as_finite(reference, "reference")
    return a + 2 * np.pi * np.round((ref - a) / (2 * np.pi))


@dataclass
class ResectionResult:
    """Exterior orientation of one photo from space resection.

    Attributes
    ----------
    position : (3,) projection centre ``(X_S, Y_S, Z_S)`` (mm)
    angles : (3,) ``(phi, omega, kappa)`` (rad), canonical (:func:`canonical_angles`)
    residuals : (n, 2) measured minus modelled image coordinates (mm)
    sigma0 : RMS residual per redundant observation, ``sqrt(sum r^2 / (2n - 6))`` (mm); NaN if 2n = 6
    redundancy : ``2 n - 6``
    iterations : Gauss-Newton iterations used
    converged : bool
    """

    position: np.ndarray
    angles: np.ndarray
    residuals: np.ndarray
    sigma0: float
    redundancy: int
    iterations: int
    converged: bool = True
    parameters: np.ndarray | None = field(default=None, repr=False)

    def as_dict(self) -> dict:
        return {"position": self.position, "angles": self.angles, "residuals": self.residuals,
                "sigma0": self.sigma0, "redundancy": self.redundancy, "iterations": self.iterations,
                "converged": self.converged}


@dataclass
class IntersectionResult:
    """Object points from forward intersection.

    Attributes
    ----------
    points : (..., 3) object coordinates (mm)
    residuals : (..., p, 2) measured minus modelled image coordinates in each photo (mm)
    sigma0 : (...) ``sqrt(sum r^2 / (2p - 3))`` per point (mm)
    redundancy : ``2 p - 3``
    iterations : (...) iterations used per point
    """

    points: np.ndarray
    residuals: np.ndarray
    sigma0: np.ndarray
    redundancy: int
    iterations: np.ndarray


def _orientation_grid(steps: int = 12) -> np.ndarray:
    phi = np.linspace(-np.pi, np.pi, steps, endpoint=False)
    omega = np.linspace(-np.pi / 2, np.pi / 2, steps // 2 + 1)
    kappa = np.linspace(-np.pi, np.pi, steps, endpoint=False)
    return np.stack(np.meshgrid(phi, omega, kappa, indexing="ij"), axis=-1).reshape(-1, 3)


def _linear_position(R: np.ndarray, obj: np.ndarray, img_reduced: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Projection centres minimising the linearised collinearity residuals for given rotations.

    For a fixed rotation, ``x' w + f u = 0`` and ``y' w + f v = 0`` (``x' = x - pp term``) are linear in
    ``X_S``: ``a . X_S = a . X`` with ``a = x' R[:, 2] + f R[:, 0]`` (and likewise for y).
    ``R`` (m, 3, 3); ``obj`` (B, n, 3); ``img_reduced`` (B, n, 2); ``f`` (B,). Returns (B, m, 3).
    """
    fb = f[:, None, None, None]
    ax = img_reduced[:, None, :, 0, None] * R[None, :, None, :, 2] + fb * R[None, :, None, :, 0]
    ay = img_reduced[:, None, :, 1, None] * R[None, :, None, :, 2] + fb * R[None, :, None, :, 1]
    A = np.concatenate([ax, ay], axis=2)  # (B, m, 2n, 3)
    o = obj[:, None]
    b = np.concatenate([(ax * o).sum(-1), (ay * o).sum(-1)], axis=2)
    AtA = np.einsum("bmki,bmkj->bmij", A, A)
    Atb = np.einsum("bmki,bmk->bmi", A, b)
    return np.linalg.solve(AtA + 1e-12 * np.eye(3), Atb[..., None])[..., 0]


def _initial_members(obj: np.ndarray, img: np.ndarray, f: np.ndarray, pp_term: np.ndarray, steps: int,
                     candidates: int, in_front: np.ndarray) -> np.ndarray:
    """:func:`initial_orientation` of independent problems: ``obj`` (B, n, 3), ``img`` (B, n, 2), ``f`` (B,),
    ``pp_term`` (B, 2), ``in_front`` (B,). Returns (B, candidates, 6), best first, NaN rows where a problem
    has fewer candidates (all NaN: no rotation places its points on the required side)."""
    angles = _orientation_grid(steps)
    R = rotation_matrix(angles[:, 0], angles[:, 1], angles[:, 2])
    B = obj.shape[0]
    out = np.full((B, candidates, 6), np.nan)
    chunk = max(1, 2 ** 16 // (len(angles) * obj.shape[1]))
    for lo in range(0, B, chunk):
        sl = slice(lo, min(B, lo + chunk))
        pos = _linear_position(R, obj[sl], img[sl] - pp_term[sl, None, :], f[sl])
        xy, w = _project(obj[sl, None], pos, angles, f[sl, None, None], pp_term[sl, None, None, :])
        cost = ((xy - img[sl, None]) ** 2).sum(axis=(-1, -2))
        one_side = np.all(w < 0, axis=-1) | ~in_front[sl, None] & np.all(w > 0, axis=-1)
        cost = np.where(one_side, cost, np.inf)
        order = np.argsort(cost, axis=-1)[:, :candidates]
        found = np.isfinite(np.take_along_axis(cost, order, axis=-1))
        best = np.concatenate([np.take_along_axis(pos, order[..., None], axis=1), angles[order]], axis=-1)
        out[sl] = np.where(found[..., None], best, np.nan)
    return out


def _pp_terms(signs: str | Sequence[str], principal_point: np.ndarray, B: int) -> np.ndarray:
    """The signed principal-point terms (B, 2) of one sign or one sign per problem."""
    each = [signs] * B if isinstance(signs, str) else list(signs)
    if len(each) != B:
        raise ValueError(f"principal_point_sign: one value or one per problem ({B}), got {len(each)}")
    return np.array([_check_sign(s) for s in each])[:, None] * np.broadcast_to(principal_point, (B, 2))


def initial_orientation(object_points: ArrayLike, image_points: ArrayLike, focal_length: float,
                        principal_point: ArrayLike = (0.0, 0.0), principal_point_sign: str = "minus", steps: int = 12,
                        candidates: int = 1, in_front: bool = True) -> np.ndarray:
    """Starting values ``(X_S, Y_S, Z_S, phi, omega, kappa)`` for :func:`resection`, with no prior.

    Searches a grid of ``steps x (steps/2 + 1) x steps`` rotations; for each, the projection centre
    follows by linear least squares (:func:`_linear_position`); candidates with every point in front of
    the camera (``w < 0``; with ``in_front=False`` also all behind it) are ranked by their image residual.

    Returns
    -------
    numpy.ndarray
        Shape (6,) for ``candidates == 1``, else (k, 6) with ``k <= candidates``, best first.
    """
    obj = as_points(object_points, 3, "object_points")
    img = as_points(image_points, 3, "image_points", dim=2)
    f = _focal(focal_length)
    pp_term = _check_sign(principal_point_sign) * as_finite(principal_point, "principal_point")
    out = _initial_members(obj[None], img[None], np.array([f]), pp_term.reshape(1, 2), steps, candidates,
                           np.array([bool(in_front)]))[0]
    out = out[np.all(np.isfinite(out), axis=-1)]
    if len(out) == 0:
        raise ValueError("resection: no rotation places all control points in front of the camera")
    return out[0] if candidates == 1 else out


_STEP_FRACTIONS = 0.5 ** np.arange(21)


def _gauss_newton(residual, x0, scale, max_iterations, tol, jacobian=None):
    """Gauss-Newton for a batch of independent problems, vectorised over the batch.

    ``residual`` maps parameters of shape ``(b, J, m)`` and the problem indices ``(b,)`` to residuals
    ``(b, J, N)`` (problem ``i`` of the batch uses its own data). ``jacobian``, if given, maps parameters
    ``(b, m)`` and the problem indices to the exact Jacobian of the residuals ``(b, N, m)`` (the stages
    pass the collinearity Jacobian generated from :mod:`rotref.symbolic.camera`); otherwise it is taken
    by central differences with steps ``1e-6 * scale``; ``scale`` is ``(m,)`` or one row per problem
    ``(B, m)``. Each step is shortened by halving until the cost does not grow. A problem has converged
    when its step is below ``tol * scale``, or below ``1e-10 * scale`` while its cost no longer
    decreases (the floating-point floor of a problem with non-zero residuals). A problem whose start is
    not finite is not iterated (and has not converged). Each problem follows its own iteration exactly
    as it would alone.

    Returns ``x (B, m)``, ``r (B, N)``, ``iterations (B,)``, ``converged (B,)``.
    """
    x = np.array(x0, dtype=float)
    B, m = x.shape
    scale = np.broadcast_to(np.asarray(scale, dtype=float), (B, m))
    h = 1e-6 * scale
    eye = np.eye(m)
    done = ~np.all(np.isfinite(x), axis=-1)
    iters = np.zeros(B, dtype=int)
    with np.errstate(all="ignore"):
        r = residual(x[:, None, :], np.arange(B))[:, 0]
        for it in range(1, max_iterations + 1):
            act = np.flatnonzero(~done)
            if act.size == 0:
                break
            xa, ra, sa = x[act], r[act], scale[act]
            if jacobian is not None:
                J = jacobian(xa, act)  # (b, N, m)
            else:
                ha = h[act]
                step_h = eye[None] * ha[:, None, :]
                pert = np.concatenate([xa[:, None, :] + step_h, xa[:, None, :] - step_h], axis=1)
                rp = residual(pert, act)
                J = np.swapaxes((rp[:, :m] - rp[:, m:]) / (2 * ha[:, :, None]), 1, 2)  # (b, N, m)
            JtJ = np.einsum("bni,bnj->bij", J, J)
            Jtr = np.einsum("bni,bn->bi", J, ra)
            diag = np.maximum(np.einsum("bii->bi", JtJ), 1e-300)
            step = -np.linalg.solve(JtJ + 1e-14 * diag[:, :, None] * eye, Jtr[..., None])[..., 0]
            trial = xa[:, None, :] + _STEP_FRACTIONS[None, :, None] * step[:, None, :]
            rt = residual(trial, act)
            cost0 = (ra**2).sum(-1)
            cost = (rt**2).sum(-1)
            cost = np.where(np.isfinite(cost), cost, np.inf)
            ok = cost <= cost0[:, None] * (1 + 1e-12)
            pick = np.where(ok.any(1), ok.argmax(1), len(_STEP_FRACTIONS) - 1)
            lam = _STEP_FRACTIONS[pick]
            rows = np.arange(act.size)
            x[act] = trial[rows, pick]
            r[act] = rt[rows, pick]
            iters[act] = it
            small = np.max(np.abs(lam[:, None] * step) / sa, axis=-1)
            new_cost = cost[rows, pick]
            conv = (small <= tol) | ((small <= 1e-10) & (cost0 - new_cost <= 1e-14 * np.maximum(cost0, 1e-300)))
            done[act[conv]] = True
    finite = np.all(np.isfinite(x), axis=-1)
    return x, r, iters, done & finite & np.isfinite(x0).all(axis=-1)


@dataclass
class ResectionBatch:
    """Space resection of ``B`` independent photos (:func:`resection_batch`); member ``i`` is what
    :func:`resection` returns for that photo alone (:meth:`member`).

    Attributes
    ----------
    position : (B, 3) mm; angles : (B, 3) rad, canonical; parameters : (B, 6) as iterated
    residuals : (B, n, 2) mm; sigma0 : (B,) mm; redundancy : ``2 n - 6``; iterations : (B,)
    converged : (B,) bool; failure : one text per member, empty where it succeeded (the message of the
    ``ValueError`` :func:`resection` raises). Failed members hold NaN.
    """

    position: np.ndarray
    angles: np.ndarray
    residuals: np.ndarray
    sigma0: np.ndarray
    redundancy: int
    iterations: np.ndarray
    converged: np.ndarray
    failure: list[str]
    parameters: np.ndarray

    def member(self, i: int) -> ResectionResult:
        """Member ``i`` as a :class:`ResectionResult`; raises ``ValueError`` (its failure) if it failed."""
        if self.failure[i]:
            raise ValueError(self.failure[i])
        return ResectionResult(position=self.position[i].copy(), angles=self.angles[i].copy(),
                               residuals=self.residuals[i].copy(), sigma0=float(self.sigma0[i]),
                               redundancy=self.redundancy, iterations=int(self.iterations[i]), converged=True,
                               parameters=self.parameters[i].copy())


def _resect_members(obj: np.ndarray, img: np.ndarray, f: np.ndarray, pp_term: np.ndarray, x0: np.ndarray | None,
                    starts: int, in_front: np.ndarray, max_iterations: int, tol: float,
                    failure: list[str]) -> ResectionBatch:
    """The resection core for ``B`` problems: ``obj`` (B, n, 3), ``img`` (B, n, 2) ideal image points (NaN
    rows for a problem already failed, named in ``failure``), ``f`` (B,), ``pp_term`` (B, 2), ``x0``
    (B, S, 6) starting values or ``None`` (the grid, :func:`_initial_members`), ``in_front`` (B,)."""
    B, n = obj.shape[:2]
    failure = list(failure)
    usable = np.all(np.isfinite(img), axis=(-1, -2))
    if x0 is None:
        x0 = np.full((B, starts, 6), np.nan)
        if usable.any():
            x0[usable] = _initial_members(obj[usable], img[usable], f[usable], pp_term[usable], 12, starts,
                                          in_front[usable])
        for j in np.flatnonzero(usable & ~np.isfinite(x0).all(-1).any(-1)):
            failure[j] = "resection: no rotation places all control points in front of the camera"
    x0 = np.where(usable[:, None, None], x0, np.nan)
    S = x0.shape[1]
    member = np.repeat(np.arange(B), S)
    fb, ppb = f[:, None, None], pp_term[:, None, None, :]

    def residual(p, index):
        # p: (b, J, 6) -> (b, J, 2n); problem i is start i % S of member i // S
        k = member[index]
        xy, _ = _project(obj[k, None], p[..., :3], p[..., 3:], fb[k], ppb[k])
        return (img[k, None] - xy).reshape(p.shape[:-1] + (-1,))

    def jacobian(p, index):
        # d(residual)/d(X_S, Y_S, Z_S, phi, omega, kappa) = -d(x, y)/d(...), rows x1, y1, x2, y2, ...
        k = member[index]
        o = obj[k]
        q = p[:, None, :]
        J = _generated.collinearity_jacobian(o[..., 0], o[..., 1], o[..., 2], q[..., 0], q[..., 1], q[..., 2],
                                             q[..., 3], q[..., 4], q[..., 5], f[k, None])
        return -J[..., :6].reshape(p.shape[0], -1, 6)

    spread = np.max(np.ptp(obj, axis=1), axis=-1)
    scale = np.concatenate([np.repeat(spread[:, None], 3, axis=1), np.ones((B, 3))], axis=1)
    xs, rs, its, oks = _gauss_newton(residual, x0.reshape(B * S, 6), np.repeat(scale, S, axis=0),
                                     max_iterations, tol, jacobian)
    xs, rs, its, oks = xs.reshape(B, S, 6), rs.reshape(B, S, 2 * n), its.reshape(B, S), oks.reshape(B, S)
    with np.errstate(all="ignore"):
        _, w = _project(obj[:, None], xs[..., :3], xs[..., 3:], fb, ppb)
    front = np.all(w < 0, axis=-1) | ~in_front[:, None]
    valid = oks & front
    cost = np.where(valid, (rs**2).sum(-1), np.inf)
    k: np.ndarray = np.argmin(cost, axis=1)
    rows = np.arange(B)
    x, r, it = xs[rows, k], rs[rows, k], its[rows, k]
    tried = np.isfinite(x0).all(-1).sum(-1)
    for i in range(B):
        if not failure[i] and not valid[i].any():
            why = ("converged only to solutions with control points behind the camera" if oks[i].any()
                   else "did not converge")
            failure[i] = (f"resection {why} (from {tried[i]} starting values, "
                          f"{max_iterations} iterations each)")
    bad = np.array([bool(t) for t in failure])
    x = np.where(bad[:, None], np.nan, x)
    r = np.where(bad[:, None], np.nan, r)
    red = 2 * n - 6
    res = r.reshape(B, n, 2)
    sigma0 = np.sqrt((res**2).sum(axis=(-1, -2)) / red) if red > 0 else np.full(B, np.nan)
    angles = np.where(bad[:, None], np.nan, canonical_angles(np.where(bad[:, None], 0.0, x[:, 3:])))
    return ResectionBatch(position=x[:, :3].copy(), angles=angles, residuals=res, sigma0=sigma0, redundancy=red,
                          iterations=np.where(bad, 0, it), converged=~bad, failure=failure, parameters=x)


def _member_values(value: Any, B: int, name: str) -> list:
    each = [value] * B if isinstance(value, str) else list(value)
    if len(each) != B:
        raise ValueError(f"{name}: one value or one per problem ({B}), got {len(each)}")
    return each


def _ideal_by_units(img: np.ndarray, f: np.ndarray, distortion: Mapping[str, Any] | None,
                    units: str | Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """Ideal image points of ``B`` problems (B, ..., 2), each with its distortion units; failed problems
    NaN, with the failure's text."""
    B = img.shape[0]
    each = _member_values(units, B, "distortion_units")
    for u in set(each):
        if u not in DISTORTION_UNITS:
            raise ValueError(f"units must be one of {DISTORTION_UNITS}, got {u!r}")
    failure = [""] * B
    if distortion is None:
        return img, failure
    coeff = {k: np.broadcast_to(v, (B,)) for k, v in _coefficients(distortion).items()}
    out = img.copy()
    for u in sorted(set(each) - {"none"}):
        sel = np.array([x == u for x in each])
        xy, ok = _ideal_members(img[sel], f[sel], {k: v[sel] for k, v in coeff.items()}, u)
        out[sel] = xy
        for i in np.flatnonzero(sel)[~ok]:
            failure[i] = "inverse distortion did not converge (distortion too strong for these coordinates)"
    return out, failure


def resection_batch(object_points: ArrayLike, image_points: ArrayLike, focal_length: ArrayLike,
                    principal_point: ArrayLike = (0.0, 0.0), principal_point_sign: str | Sequence[str] = "minus",
                    distortion: Mapping[str, ArrayLike] | None = None,
                    distortion_units: str | Sequence[str] = "normalised", initial: ArrayLike | None = None,
                    starts: int = 8, in_front: bool | ArrayLike = True, max_iterations: int = 100,
                    tol: float = 1e-12) -> ResectionBatch:
    """Space resection (:func:`resection`) of ``B`` independent photos in one vectorised solve.

    Every problem is solved exactly as :func:`resection` solves it alone (its own starting values,
    Gauss-Newton iteration and stopping rule); a problem that fails does not stop the others: its
    ``failure`` names why (:class:`ResectionBatch`).

    Parameters
    ----------
    object_points : array_like, shape (B, n, 3) or (n, 3)
        Control points (mm), shared when 2-D.
    image_points : array_like, shape (B, n, 2)
        Measured image coordinates (mm) of each problem.
    focal_length : float or array_like, shape (B,)
        ``f`` (mm).
    principal_point : array_like, shape (2,) or (B, 2)
        ``(Δx, Δy)`` (mm).
    principal_point_sign : str or sequence of B str
        See :data:`rotref.camera.PRINCIPAL_POINT_SIGNS`.
    distortion : mapping of float or (B,) arrays, or None
        Distortion coefficients per problem (:func:`ideal_image_points`).
    distortion_units : str or sequence of B str
    initial : array_like, shape (B, 6) or (B, S, 6), optional
        Starting values (each problem iterated from each of its ``S``, the best kept); by default the
        ``starts`` best grid candidates of :func:`initial_orientation`.
    in_front : bool or array_like of B bool
        As in :func:`resection`.
    """
    img = as_finite(image_points, "image_points")
    if img.ndim != 3 or img.shape[-1] != 2:
        raise ValueError(f"image_points must have shape (B, n, 2), got {img.shape}")
    B, n = img.shape[:2]
    obj = as_finite(object_points, "object_points")
    if obj.ndim == 2:
        obj = np.broadcast_to(obj, (B,) + obj.shape)
    if obj.shape != (B, n, 3):
        raise ValueError(f"object_points (B, n, 3) or (n, 3) must match image_points {img.shape}, got {obj.shape}")
    if n < 3:
        raise ValueError(f"resection needs at least 3 control points, got {n}")
    f = np.broadcast_to(as_finite(focal_length, "focal_length"), (B,)).astype(float)
    if np.any(f <= 0):
        raise ValueError("focal_length must be positive")
    pp_term = _pp_terms(principal_point_sign, as_finite(principal_point, "principal_point"), B)
    front = np.broadcast_to(np.asarray(in_front, dtype=bool), (B,))
    ideal, failure = _ideal_by_units(img, f, distortion, distortion_units)
    x0 = None
    if initial is not None:
        x0 = as_finite(initial, "initial")
        x0 = x0[:, None, :] if x0.ndim == 2 else x0
        if x0.ndim != 3 or x0.shape[0] != B or x0.shape[-1] != 6:
            raise ValueError(f"initial must have shape (B, 6) or (B, S, 6) with B = {B}, got {x0.shape}")
    return _resect_members(np.ascontiguousarray(obj, dtype=float), ideal, f, pp_term, x0, starts, front.copy(),
                           max_iterations, tol, failure)


def resection(object_points: ArrayLike, image_points: ArrayLike, focal_length: float,
              principal_point: ArrayLike = (0.0, 0.0), principal_point_sign: str = "minus",
              distortion: Mapping[str, float] | None = None, distortion_units: str = "normalised",
              initial: ArrayLike | None = None, starts: int = 8, in_front: bool = True, max_iterations: int = 100,
              tol: float = 1e-12) -> ResectionResult:
    """Space resection of one photo by least squares on the collinearity equations (eq. 9).

    Functional model: ``x_i = -f u_i / w_i + s Δx``, ``y_i = -f v_i / w_i + s Δy`` with
    ``(u, v, w)_i = R(phi, omega, kappa).T (X_i - X_S)`` and ``s`` from ``principal_point_sign``.
    Minimised: ``sum_i |x_i - x_model_i|^2`` over ``X_S`` and the three angles (mm^2 in the image).
    Many photos at once: :func:`resection_batch` (this is its batch of one).

    Parameters
    ----------
    object_points : array_like, shape (n, 3)
        Control points (mm), ``n >= 3`` (``n = 3`` is an exact, possibly ambiguous solution).
    image_points : array_like, shape (n, 2)
        Their measured image coordinates (mm).
    focal_length : float
        ``f`` (mm).
    principal_point : array_like, shape (2,)
        ``(Δx, Δy)`` (mm).
    principal_point_sign : {'minus', 'plus', 'none'}
        See :data:`rotref.camera.PRINCIPAL_POINT_SIGNS`.
    distortion : dict or None
        Distortion coefficients; the measured points are corrected first (:func:`ideal_image_points`).
    distortion_units : {'none', 'normalised', 'mm'}
    initial : array_like, shape (6,), optional
        Starting value ``(X_S, Y_S, Z_S, phi, omega, kappa)``. By default the ``starts`` best grid
        candidates of :func:`initial_orientation` are each iterated and the converged solution with
        the smallest residual (all points in front of the camera) is returned.
    starts : int
        Number of grid starting values tried when ``initial`` is not given.
    in_front : bool
        Require every control point in front of the camera (``w < 0``). With ``False`` the solution
        with the smallest residual is returned even if the camera faces away from the points: the
        collinearity equations alone cannot tell, and such a solution reproduces the images of a
        camera that faces the points with one image axis mirrored.

    Returns
    -------
    ResectionResult

    Raises
    ------
    ValueError
        Fewer than 3 points, mismatched shapes, non-finite values, points behind the camera, or no
        convergence within ``max_iterations``.
    """
    obj = as_points(object_points, 3, "object_points")
    img = as_points(image_points, 3, "image_points", dim=2)
    if obj.ndim != 2 or img.shape != obj.shape[:-1] + (2,):
        raise ValueError(f"object_points (n, 3) and image_points (n, 2) must match, got {obj.shape} and {img.shape}")
    f = _focal(focal_length)
    pp = as_finite(principal_point, "principal_point")
    _check_sign(principal_point_sign)
    img = ideal_image_points(img, f, distortion, distortion_units)  # raises when it does not converge
    x0 = None if initial is None else as_finite(initial, "initial").reshape(1, 1, 6)
    out = _resect_members(obj[None], img[None], np.array([f]), _pp_terms(principal_point_sign, pp, 1), x0, starts,
                          np.array([bool(in_front)]), max_iterations, tol, [""])
    return out.member(0)


def _camera_arrays(cameras):
    if len(cameras) < 2:
        raise ValueError(f"forward intersection needs at least 2 photos, got {len(cameras)}")
    pos, ang, f, pp = [], [], [], []
    for k, cam in enumerate(cameras):
        try:
            pos.append(as_finite(cam["position"], f"cameras[{k}].position").reshape(3))
            ang.append(as_finite(cam["angles"], f"cameras[{k}].angles").reshape(3))
        except (KeyError, TypeError):
            raise ValueError(f"cameras[{k}] must be a mapping with 'position' and 'angles'") from None
        f.append(cam.get("focal_length"))
        pp.append(cam.get("principal_point"))
    return np.array(pos), np.array(ang), f, pp


def _linear_members(img: np.ndarray, pos: np.ndarray, ang: np.ndarray, f: np.ndarray, ppt: np.ndarray) -> np.ndarray:
    """:func:`linear_intersection` of ``B`` problems of ``P`` points each: ``img`` (B, P, p, 2), cameras
    ``pos``, ``ang`` (B, p, 3), ``f`` (B, p), ``ppt`` (B, p, 2). Returns (B, P, 3)."""
    R = _generated.rotation_matrix(ang[..., 0], ang[..., 1], ang[..., 2])[:, None]  # (B, 1, p, 3, 3)
    xr = img - ppt[:, None]
    fk = f[:, None, :, None]
    ax = xr[..., 0, None] * R[..., :, 2] + fk * R[..., :, 0]
    ay = xr[..., 1, None] * R[..., :, 2] + fk * R[..., :, 1]
    A = np.stack([ax, ay], axis=-2)  # (B, P, p, 2, 3): rows x_1, y_1, x_2, y_2, ...
    b = (A * pos[:, None, :, None, :]).sum(-1)
    A = A.reshape((-1, 2 * A.shape[2], 3))
    b = b.reshape((len(A), -1))
    # least squares by SVD, one small problem at a time (as conditioned as the rays allow)
    return np.array([np.linalg.lstsq(a, y, rcond=None)[0] for a, y in zip(A, b)]).reshape(img.shape[:2] + (3,))


def linear_intersection(image_points: np.ndarray, positions: np.ndarray, angles: np.ndarray,
                        focal_lengths: Sequence[float] | np.ndarray,
                        pp_terms: Sequence[np.ndarray] | np.ndarray) -> np.ndarray:
    """Object point minimising the linearised collinearity residuals (starting value for :func:`intersect`).

    Each photo gives ``a . X = a . X_S`` with ``a = x' R[:, 2] + f R[:, 0]`` and the y analogue, solved
    by linear least squares. ``image_points`` has shape (p, 2); returns (3,).
    """
    img = np.asarray(image_points, dtype=float)
    p = img.shape[0]
    return _linear_members(img[None, None], np.asarray(positions, dtype=float).reshape(1, p, 3),
                           np.asarray(angles, dtype=float).reshape(1, p, 3),
                           np.asarray(focal_lengths, dtype=float).reshape(1, p),
                           np.asarray(pp_terms, dtype=float).reshape(1, p, 2))[0, 0]


@dataclass
class IntersectionBatch:
    """Forward intersection of ``B`` independent problems of ``P`` points each (:func:`intersect_batch`).

    Attributes
    ----------
    points : (B, P, 3) mm; residuals : (B, P, p, 2) mm; sigma0 : (B, P) mm; redundancy : ``2 p - 3``
    iterations : (B, P); converged : (B,) bool (every point of the problem); failure : one text per
    problem, empty where it succeeded (the message of the ``ValueError`` :func:`intersect` raises).
    """

    points: np.ndarray
    residuals: np.ndarray
    sigma0: np.ndarray
    redundancy: int
    iterations: np.ndarray
    converged: np.ndarray
    failure: list[str]


def _intersect_members(img: np.ndarray, pos: np.ndarray, ang: np.ndarray, f: np.ndarray, ppt: np.ndarray,
                       max_iterations: int, tol: float, failure: list[str]) -> IntersectionBatch:
    """The intersection core: ``img`` (B, P, p, 2) ideal image points (NaN for a problem already failed),
    cameras ``pos``, ``ang`` (B, p, 3), ``f`` (B, p), ``ppt`` (B, p, 2) signed principal-point terms."""
    B, P, p = img.shape[:3]
    failure = list(failure)
    usable = np.all(np.isfinite(img), axis=(1, 2, 3))
    flat = img.reshape(B * P, p, 2)
    member = np.repeat(np.arange(B), P)
    pos_, ang_, f_, ppt_ = pos[:, None], ang[:, None], f[:, None], ppt[:, None]

    def residual(X, index):
        # X: (b, J, 3) -> (b, J, 2p); problem i is point i % P of member i // P
        k = member[index]
        x, y = _generated.collinearity_xy(X[..., 0, None], X[..., 1, None], X[..., 2, None], pos_[k, ..., 0],
                                          pos_[k, ..., 1], pos_[k, ..., 2], ang_[k, ..., 0], ang_[k, ..., 1],
                                          ang_[k, ..., 2], f_[k])
        xy = np.stack([x, y], axis=-1) + ppt_[k]
        return (flat[index][:, None] - xy).reshape(X.shape[:-1] + (2 * p,))

    def jacobian(X, index):
        # d(residual)/d(X, Y, Z) = -d(x, y)/d(X, Y, Z) per photo, rows x_1, y_1, x_2, y_2, ...
        k = member[index]
        J = _generated.collinearity_jacobian(X[:, 0, None], X[:, 1, None], X[:, 2, None], pos[k, :, 0], pos[k, :, 1],
                                             pos[k, :, 2], ang[k, :, 0], ang[k, :, 1], ang[k, :, 2], f[k])
        return -J[..., 6:].reshape(X.shape[0], 2 * p, 3)

    with np.errstate(all="ignore"):
        x0 = _linear_members(np.where(usable[:, None, None, None], img, 0.0), pos, ang, f, ppt)
    x0 = np.where(usable[:, None, None], x0, np.nan).reshape(B * P, 3)
    scale = np.maximum(1.0, np.max(np.ptp(pos, axis=1), axis=-1))
    out, r, iters, ok = _gauss_newton(residual, x0, np.repeat(np.repeat(scale, P)[:, None], 3, axis=1),
                                      max_iterations, tol, jacobian)
    ok = ok.reshape(B, P)
    for i in range(B):
        if not failure[i] and not ok[i].all():
            failure[i] = f"forward intersection did not converge for point(s) {np.flatnonzero(~ok[i]).tolist()}"
    bad = np.array([bool(t) for t in failure])
    res = np.where(bad[:, None, None], np.nan, r.reshape(B, P, p * 2)).reshape(B, P, p, 2)
    red = 2 * p - 3
    sigma0 = np.sqrt((res**2).sum(axis=(-1, -2)) / red)
    return IntersectionBatch(points=np.where(bad[:, None, None], np.nan, out.reshape(B, P, 3)), residuals=res,
                             sigma0=sigma0, redundancy=red, iterations=iters.reshape(B, P), converged=~bad,
                             failure=failure)


def _ideal_photos(img: np.ndarray, f: np.ndarray, distortion: Mapping[str, Any] | None,
                  units: str | Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """Distortion correction of (B, P, p, 2) image points, one problem per member and photo (all its
    points together, as :func:`ideal_image_points` of that photo's points); ``f`` (B, p)."""
    B, P, p = img.shape[:3]
    each = _member_values(units, B, "distortion_units")
    per_photo = np.moveaxis(img, 2, 1).reshape(B * p, P, 2)
    dist = None if distortion is None else {k: np.repeat(np.broadcast_to(np.asarray(v, dtype=float), (B,)), p)
                                            for k, v in distortion.items()}
    ideal, why = _ideal_by_units(per_photo, f.reshape(B * p), dist, [u for u in each for _ in range(p)])
    failure = [next((t for t in why[i * p:(i + 1) * p] if t), "") for i in range(B)]
    return np.moveaxis(ideal.reshape(B, p, P, 2), 1, 2), failure


def intersect_batch(image_points: ArrayLike, positions: ArrayLike, angles: ArrayLike, focal_length: ArrayLike,
                    principal_point: ArrayLike = (0.0, 0.0), principal_point_sign: str | Sequence[str] = "minus",
                    distortion: Mapping[str, ArrayLike] | None = None,
                    distortion_units: str | Sequence[str] = "normalised", max_iterations: int = 100,
                    tol: float = 1e-12) -> IntersectionBatch:
    """Forward intersection (:func:`intersect`) of ``B`` independent problems in one vectorised solve.

    Problem ``b`` has its own ``p`` cameras and ``P`` points; each point is solved exactly as
    :func:`intersect` solves it. A problem that fails does not stop the others (its ``failure``).

    Parameters
    ----------
    image_points : array_like, shape (B, P, p, 2)
        Image coordinates (mm) of each point in each photo.
    positions, angles : array_like, shape (B, p, 3)
        Exterior orientation of each photo: projection centre (mm), ``(phi, omega, kappa)`` (rad).
    focal_length : float or array_like, shape (B,) or (B, p)
        ``f`` (mm).
    principal_point : array_like, shape (2,), (B, 2) or (B, p, 2)
        ``(Δx, Δy)`` (mm).
    principal_point_sign, distortion_units : str or one per problem
    distortion : mapping of float or (B,) arrays, or None
    """
    img = as_finite(image_points, "image_points")
    if img.ndim != 4 or img.shape[-1] != 2:
        raise ValueError(f"image_points must have shape (B, P, p, 2), got {img.shape}")
    B, P, p = img.shape[:3]
    if p < 2:
        raise ValueError(f"forward intersection needs at least 2 photos, got {p}")
    pos = np.broadcast_to(as_finite(positions, "positions"), (B, p, 3))
    ang = np.broadcast_to(as_finite(angles, "angles"), (B, p, 3))
    fa = as_finite(focal_length, "focal_length")
    f = np.broadcast_to(fa[:, None] if fa.ndim == 1 else fa, (B, p)).astype(float)
    if np.any(f <= 0):
        raise ValueError("focal_length must be positive")
    pp = as_finite(principal_point, "principal_point")
    pp = np.broadcast_to(pp[:, None] if pp.ndim == 2 else pp, (B, p, 2))
    each = _member_values(principal_point_sign, B, "principal_point_sign")
    ppt = np.array([_check_sign(s) for s in each])[:, None, None] * pp
    ideal, failure = _ideal_photos(img, f, None if distortion is None else _coefficients(distortion),
                                   distortion_units)
    return _intersect_members(ideal, np.ascontiguousarray(pos), np.ascontiguousarray(ang), f, ppt,
                              max_iterations, tol, failure)


def intersect(image_points: ArrayLike, cameras: Sequence[Mapping[str, Any]], focal_length: float | None = None,
              principal_point: ArrayLike = (0.0, 0.0), principal_point_sign: str = "minus",
              distortion: Mapping[str, float] | None = None, distortion_units: str = "normalised",
              max_iterations: int = 100, tol: float = 1e-12) -> IntersectionResult:
    """Forward intersection: object points from their images in ``p >= 2`` oriented photos (eq. 9).

    Minimised, per point: ``sum_t |x_t - x_model_t(X)|^2`` over the object coordinates ``X`` (mm^2 in
    the image), by Gauss-Newton from the linear solution (:func:`linear_intersection`). Many problems
    with their own cameras at once: :func:`intersect_batch` (this is its batch of one).

    Parameters
    ----------
    image_points : array_like, shape (..., p, 2)
        Image coordinates of each point in each photo (mm); leading axes are points/batch.
    cameras : sequence of p mappings
        Each with ``'position'`` (3,) mm and ``'angles'`` (3,) rad; optionally ``'focal_length'`` and
        ``'principal_point'`` overriding the arguments below for that photo.
    focal_length : float, optional
        ``f`` (mm) for photos that do not give their own.
    principal_point, principal_point_sign, distortion, distortion_units
        As in :func:`resection`.

    Returns
    -------
    IntersectionResult
    """
    pos, ang, f_list, pp_list = _camera_arrays(cameras)
    p = len(pos)
    img = as_points(image_points, p, "image_points", dim=2)
    if img.shape[-2] != p:
        raise ValueError(f"image_points must have one row per photo ({p}), got shape {img.shape}")
    sign = _check_sign(principal_point_sign)
    if distortion_units not in DISTORTION_UNITS:
        raise ValueError(f"units must be one of {DISTORTION_UNITS}, got {distortion_units!r}")
    f_each: list[float] = []
    pp_each: list[np.ndarray] = []
    for k in range(p):
        fk = f_list[k] if f_list[k] is not None else focal_length
        if fk is None:
            raise ValueError(f"no focal length for photo {k}")
        f_each.append(_focal(fk))
        ppk = pp_list[k] if pp_list[k] is not None else principal_point
        pp_each.append(sign * as_finite(ppk, "principal_point").reshape(2))
    fs, ppts = np.array(f_each)[None], np.array(pp_each)[None]
    batch = img.shape[:-2]
    flat = img.reshape(1, -1, p, 2)
    ideal, failure = _ideal_photos(flat, fs, None if distortion is None else _coefficients(distortion),
                                   distortion_units)
    if failure[0]:
        raise ValueError(failure[0])
    out = _intersect_members(ideal, pos[None], ang[None], fs, ppts, max_iterations, tol, failure)
    if out.failure[0]:
        raise ValueError(out.failure[0])
    return IntersectionResult(points=out.points[0].reshape(batch + (3,)), residuals=out.residuals[0].reshape(batch + (p, 2)),
                              sigma0=out.sigma0[0].reshape(batch), redundancy=out.redundancy,
                              iterations=out.iterations[0].reshape(batch))

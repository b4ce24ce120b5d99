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
from rotref.camera import PRINCIPAL_POINT_SIGNS, rotation_matrix, undistort

__all__ = [
    "DISTORTION_UNITS", "ResectionResult", "IntersectionResult", "ideal_image_points",
    "initial_orientation", "resection", "linear_intersection", "intersect", "canonical_angles",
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
    given = {k: float(v) for k, v in dict(distortion).items()}
    unknown = set(given) - set(_Distortion.__annotations__)
    if unknown:
        raise ValueError(f"unknown distortion coefficients: {sorted(unknown)}")
    coeff = cast(_Distortion, given)
    f = _focal(focal_length)
    with np.errstate(over="ignore", invalid="ignore"):
        if units == "normalised":
            return f * undistort(xy / f, model="brown", **coeff)
        return undistort(xy, model="printed", **coeff)


def _project(points: np.ndarray, position: np.ndarray, angles: np.ndarray, f: float | np.ndarray,
             pp_term: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Collinearity (eq. 9) without input checks: the generated kernels of :mod:`rotref.symbolic.camera`.

    ``points`` (..., n, 3) object mm; ``position`` and ``angles`` (..., 3), one camera per leading index
    (mm, rad); ``f`` (mm); ``pp_term`` (2,) the signed principal-point term. Returns the image points
    ``xy`` (..., n, 2), image mm, and the depths ``w`` (..., n), negative in front of the camera.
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


def _linear_position(R, obj, img_reduced, f):
    """Projection centres minimising the linearised collinearity residuals for given rotations.

    For a fixed rotation, ``x' w + f u = 0`` and ``y' w + f v = 0`` (``x' = x - pp term``) are linear in
    ``X_S``: ``a . X_S = a . X`` with ``a = x' R[:, 2] + f R[:, 0]`` (and likewise for y).
    """
    # R: (m, 3, 3); obj: (n, 3); img_reduced: (n, 2)
    ax = img_reduced[None, :, 0, None] * R[:, None, :, 2] + f * R[:, None, :, 0]
    ay = img_reduced[None, :, 1, None] * R[:, None, :, 2] + f * R[:, None, :, 1]
    A = np.concatenate([ax, ay], axis=1)  # (m, 2n, 3)
    b = np.concatenate([(ax * obj).sum(-1), (ay * obj).sum(-1)], axis=1)
    AtA = np.einsum("mki,mkj->mij", A, A)
    Atb = np.einsum("mki,mk->mi", A, b)
    return np.linalg.solve(AtA + 1e-12 * np.eye(3), Atb[..., None])[..., 0]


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
    angles = _orientation_grid(steps)
    R = rotation_matrix(angles[:, 0], angles[:, 1], angles[:, 2])
    pos = _linear_position(R, obj, img - pp_term, f)
    xy, w = _project(obj[None], pos, angles, f, pp_term)
    cost = ((xy - img) ** 2).sum(axis=(-1, -2))
    one_side = np.all(w < 0, axis=-1) | (not in_front) & np.all(w > 0, axis=-1)
    cost = np.where(one_side, cost, np.inf)
    if not np.isfinite(cost).any():
        raise ValueError("resection: no rotation places all control points in front of the camera")
    order = np.argsort(cost)[:candidates]
    order = order[np.isfinite(cost[order])]
    out = np.concatenate([pos[order], angles[order]], axis=-1)
    return out[0] if candidates == 1 else out


_STEP_FRACTIONS = 0.5 ** np.arange(21)


def _gauss_newton(residual, x0, scale, max_iterations, tol, jacobian=None):
    """Gauss-Newton for a batch of independent problems, vectorised over the batch.

    ``residual`` maps parameters of shape ``(B, J, m)`` to residuals ``(B, J, N)`` (problem ``b`` of the
    batch uses its own data). ``jacobian``, if given, maps parameters ``(b, m)`` and the problem indices to
    the exact Jacobian of the residuals ``(b, N, m)`` (the stages pass the collinearity Jacobian generated
    from :mod:`rotref.symbolic.camera`); otherwise it is taken by central differences with steps
    ``1e-6 * scale``;
    each step is shortened by halving until the cost does not grow. A problem has converged when its
    step is below ``tol * scale``, or below ``1e-10 * scale`` while its cost no longer decreases (the
    floating-point floor of a problem with non-zero residuals).

    Returns ``x (B, m)``, ``r (B, N)``, ``iterations (B,)``, ``converged (B,)``.
    """
    x = np.array(x0, dtype=float)
    B, m = x.shape
    scale = np.broadcast_to(np.asarray(scale, dtype=float), (m,))
    h = 1e-6 * scale
    eye = np.eye(m) * h
    r = residual(x[:, None, :], np.arange(B))[:, 0]
    done = np.zeros(B, dtype=bool)
    iters = np.zeros(B, dtype=int)
    with np.errstate(all="ignore"):
        for it in range(1, max_iterations + 1):
            act = np.flatnonzero(~done)
            if act.size == 0:
                break
            xa, ra = x[act], r[act]
            if jacobian is not None:
                J = jacobian(xa, act)  # (b, N, m)
            else:
                pert = np.concatenate([xa[:, None, :] + eye, xa[:, None, :] - eye], axis=1)
                rp = residual(pert, act)
                J = np.swapaxes((rp[:, :m] - rp[:, m:]) / (2 * h[:, None]), 1, 2)  # (b, N, m)
            JtJ = np.einsum("bni,bnj->bij", J, J)
            Jtr = np.einsum("bni,bn->bi", J, ra)
            diag = np.maximum(np.einsum("bii->bi", JtJ), 1e-300)
            step = -np.linalg.solve(JtJ + 1e-14 * diag[:, :, None] * np.eye(m), Jtr[..., None])[..., 0]
            trial = xa[:, None, :] + _STEP_FRACTIONS[None, :, None] * step[:, None, :]
            rt = residual(trial, act)
            cost0 = (ra**2).sum(-1)
            cost = (rt**2).sum(-1)
            cost = np.where(np.isfinite(cost), cost, np.inf)
            ok = cost <= cost0[:, None] * (1 + 1e-12)
            pick = np.where(ok.any(1), ok.argmax(1), len(_STEP_FRACTIONS) - 1)
            lam = _STEP_FRACTIONS[pick]
            x[act] = trial[np.arange(act.size), pick]
            r[act] = rt[np.arange(act.size), pick]
            iters[act] = it
            small = np.max(np.abs(lam[:, None] * step) / scale, axis=-1)
            new_cost = cost[np.arange(act.size), pick]
            conv = (small <= tol) | ((small <= 1e-10) & (cost0 - new_cost <= 1e-14 * np.maximum(cost0, 1e-300)))
            done[act[conv]] = True
    return x, r, iters, done & np.all(np.isfinite(x), axis=-1)


def resection(object_points: ArrayLike, image_points: ArrayLike, focal_length: float,
              principal_point: ArrayLike = (0.0, 0.0), principal_point_sign: str = "minus",
              distortion: Mapping[str, float] | None = None, distortion_units: str = "normalised",
              initial: ArrayLike | None = None, starts: int = 8, in_front: bool = True, max_iterations: int = 100,
              tol: float = 1e-12) -> ResectionResult:
    """Space resection of one photo by least squares on the collinearity equations (eq. 9).

    Functional model: ``x_i = -f u_i / w_i + s Δx``, ``y_i = -f v_i / w_i + s Δy`` with
    ``(u, v, w)_i = R(phi, omega, kappa).T (X_i - X_S)`` and ``s`` from ``principal_point_sign``.
    Minimised: ``sum_i |x_i - x_model_i|^2`` over ``X_S`` and the three angles (mm^2 in the image).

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
    pp_term = _check_sign(principal_point_sign) * as_finite(principal_point, "principal_point")
    img = ideal_image_points(img, f, distortion, distortion_units)
    if initial is None:
        x0 = initial_orientation(obj, img, f, principal_point, principal_point_sign, candidates=starts,
                                 in_front=in_front)
    else:
        x0 = as_finite(initial, "initial").reshape(1, 6)

    def residual(p, index=None):
        # p: (B, J, 6) -> (B, J, 2n); every start shares the same data
        xy, _ = _project(obj, p[..., :3], p[..., 3:], f, pp_term)
        return (img - xy).reshape(p.shape[:-1] + (-1,))

    def jacobian(p, index=None):
        # d(residual)/d(X_S, Y_S, Z_S, phi, omega, kappa) = -d(x, y)/d(...), rows x1, y1, x2, y2, ...
        q = p[:, None, :]
        J = _generated.collinearity_jacobian(obj[None, :, 0], obj[None, :, 1], obj[None, :, 2],
                                             q[..., 0], q[..., 1], q[..., 2], q[..., 3], q[..., 4], q[..., 5], f)
        return -J[..., :6].reshape(p.shape[0], -1, 6)

    spread = float(np.max(np.ptp(obj, axis=0)))
    scale = np.array([spread] * 3 + [1.0] * 3)
    xs, rs, its, oks = _gauss_newton(residual, x0, scale, max_iterations, tol, jacobian)
    _, w = _project(obj, xs[:, :3], xs[:, 3:], f, pp_term)
    front = np.all(w < 0, axis=-1) if in_front else np.ones(len(xs), dtype=bool)
    valid = oks & front
    if not valid.any():
        failure = ("converged only to solutions with control points behind the camera" if oks.any()
                   else "did not converge")
        raise ValueError(f"resection {failure} (from {len(x0)} starting values, "
                         f"{max_iterations} iterations each)")
    cost = np.where(valid, (rs**2).sum(-1), np.inf)
    k = int(np.argmin(cost))
    x, r, it = xs[k], rs[k], int(its[k])
    n = obj.shape[0]
    red = 2 * n - 6
    res = r.reshape(n, 2)
    sigma0 = float(np.sqrt((res**2).sum() / red)) if red > 0 else float("nan")
    return ResectionResult(position=x[:3].copy(), angles=canonical_angles(x[3:]), residuals=res,
                           sigma0=sigma0, redundancy=red, iterations=it, converged=True, parameters=x)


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


def linear_intersection(image_points: np.ndarray, positions: np.ndarray, angles: np.ndarray,
                        focal_lengths: Sequence[float] | np.ndarray,
                        pp_terms: Sequence[np.ndarray] | np.ndarray) -> np.ndarray:
    """Object point minimising the linearised collinearity residuals (starting value for :func:`intersect`).

    Each photo gives ``a . X = a . X_S`` with ``a = x' R[:, 2] + f R[:, 0]`` and the y analogue.
    ``image_points`` has shape (p, 2); returns (3,).
    """
    rows, rhs = [], []
    for xy, X_S, ang, f, ppt in zip(image_points, positions, angles, focal_lengths, pp_terms):
        R = rotation_matrix(*ang)
        xr = xy - ppt
        for c, axis in ((xr[0], 0), (xr[1], 1)):
            a = c * R[:, 2] + f * R[:, axis]
            rows.append(a)
            rhs.append(a @ X_S)
    A, b = np.array(rows), np.array(rhs)
    X, *_ = np.linalg.lstsq(A, b, rcond=None)
    return X


def intersect(image_points: ArrayLike, cameras: Sequence[Mapping[str, Any]], focal_length: float | None = None,
              principal_point: ArrayLike = (0.0, 0.0), principal_point_sign: str = "minus",
              distortion: Mapping[str, float] | None = None, distortion_units: str = "normalised",
              max_iterations: int = 100, tol: float = 1e-12) -> IntersectionResult:
    """Forward intersection: object points from their images in ``p >= 2`` oriented photos (eq. 9).

    Minimised, per point: ``sum_t |x_t - x_model_t(X)|^2`` over the object coordinates ``X`` (mm^2 in
    the image), by Gauss-Newton from the linear solution (:func:`linear_intersection`).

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
    f_each: list[float] = []
    pp_each: list[np.ndarray] = []
    for k in range(p):
        fk = f_list[k] if f_list[k] is not None else focal_length
        if fk is None:
            raise ValueError(f"no focal length for photo {k}")
        f_each.append(_focal(fk))
        ppk = pp_list[k] if pp_list[k] is not None else principal_point
        pp_each.append(sign * as_finite(ppk, "principal_point").reshape(2))
    fs, ppts = np.array(f_each), np.array(pp_each)
    batch = img.shape[:-2]
    flat = img.reshape(-1, p, 2)
    flat = np.stack([ideal_image_points(flat[:, k], fs[k], distortion, distortion_units) for k in range(p)], axis=1)
    scale = np.full(3, max(1.0, float(np.max(np.ptp(pos, axis=0)))))

    def residual(X, index):
        # X: (B, J, 3) -> (B, J, 2p); problem b uses the observations of point index[b]
        obs = flat[index]
        r = []
        for k in range(p):
            xy, _ = _project(X[..., None, :], pos[k], ang[k], fs[k], ppts[k])
            r.append(obs[:, None, k, :] - xy[..., 0, :])
        return np.concatenate(r, axis=-1)

    def jacobian(X, index=None):
        # d(residual)/d(X, Y, Z) = -d(x, y)/d(X, Y, Z) per photo, rows x_1, y_1, x_2, y_2, ...
        blocks = [_generated.collinearity_jacobian(X[:, 0], X[:, 1], X[:, 2], pos[k, 0], pos[k, 1], pos[k, 2],
                                                 ang[k, 0], ang[k, 1], ang[k, 2], fs[k])[..., 6:]
                  for k in range(p)]
        return -np.concatenate(blocks, axis=-2)

    x0 = np.array([linear_intersection(obs, pos, ang, fs, ppts) for obs in flat])
    out, r, iters, ok = _gauss_newton(residual, x0, scale, max_iterations, tol, jacobian)
    if not ok.all():
        raise ValueError(f"forward intersection did not converge for point(s) {np.flatnonzero(~ok).tolist()}")
    res = r.reshape(-1, p, 2)
    red = 2 * p - 3
    sigma0 = np.sqrt((res**2).sum(axis=(-1, -2)) / red)
    return IntersectionResult(points=out.reshape(batch + (3,)), residuals=res.reshape(batch + (p, 2)),
                              sigma0=sigma0.reshape(batch), redundancy=red, iterations=iters.reshape(batch))

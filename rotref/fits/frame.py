"""The batch geometry every fit shares: the plane frame, the degeneracy verdicts, and the public boundary.

Everything in the *core* works on a flat batch in component layout: a point set ``(B, n, 3)`` becomes
three contiguous ``(n, B)`` arrays (:func:`components`), so that a sum over the points is a row
addition over the whole batch and every step is O(n) elementwise work per circle, with no LAPACK call
per member and no Python loop over the batch or over point pairs. Nothing in the core validates.

The *boundary* (:func:`flatten`, :func:`prepare`, :func:`finish`, :func:`refuse`) is where every fit's
public faces validate their input, once: :func:`rotref._validate.as_points` (shape, finiteness) and
the verdicts of :func:`core_degeneracy`. Each fit then has two faces over the same code:

* the **strict** face (the reference API, :mod:`rotref.circle`): raises ``ValueError`` naming the
  reason (:func:`refuse`);
* the **flagging** face (the batch API, :mod:`rotref.estimators`): returns the reason per member (one
  of :data:`REASONS`, ``''`` for a good fit) with NaN centre and radius, and never fails the batch
  (:func:`finish`).

Plane frame (:func:`plane_frame`): the orthogonal (total least squares) plane, its in-plane basis and
the coordinates, by a closed-form eigenvector of the 3x3 scatter (Jacobi sweeps for the members whose
two smallest eigenvalues are close), refined on the projected points where the spreads are far apart:
as accurate as an SVD of the centred points on short arcs and near-collinear sets. The flagging faces
work through the batch in chunks of about :data:`CHUNK_POINTS` points (:func:`in_chunks`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotref._validate import as_points
from rotref.fits.models import POINTS_REFUSED, REASONS

__all__ = [
    "RTOL", "CIRCUMCENTRE_RTOL", "REASONS", "POINTS_REFUSED", "components", "plane_frame", "frame_of",
    "core_degeneracy", "circumcentre_rounding_bound", "degeneracy", "check_distinct", "check_not_collinear",
    "circle_points", "flatten", "unflatten", "harmless", "frame_and_reasons", "prepare", "finish", "refuse",
    "unit", "orient", "sym3_cofactors", "sym3_apply", "CHUNK_POINTS", "MIN_CHUNK_MEMBERS", "MAX_CHUNK_MEMBERS",
    "MEMBER_MAJOR_N", "chunk_members", "in_chunks",
]




def unit(v: np.ndarray, name: str = "vector") -> np.ndarray:
    """``v`` (..., 3) scaled to unit length; ValueError naming ``name`` for a zero-length vector."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError(f"{name}: zero-length vector")
    return v / norm


def orient(normal: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Flip ``normal`` so that the points run counter-clockwise about it (sign fixed by the data)."""
    c = points.mean(axis=-2, keepdims=True)
    r = points - c
    area = np.cross(r[..., :-1, :], r[..., 1:, :]).sum(axis=-2)
    s = np.sign(np.einsum("...i,...i->...", area, normal))
    s = np.where(s == 0, 1.0, s)
    return normal * s[..., None]

# ----------------------------------------------------------------------------------------------
# the core (component layout, no validation)

RTOL = 1e-9
"""Relative tolerance of the degeneracy verdicts (:func:`core_degeneracy`)."""

CIRCUMCENTRE_RTOL = 1e-4
"""Largest first-order centre error, relative to the radius, that rounding the inputs may cause in the
circle through three points before the batch flags it (:func:`circumcentre_rounding_bound`); the
accuracy promised for unflagged noise-free fits (issue 12)."""

MEMBER_MAJOR_N = 128
"""From this many points per member on, :func:`frame_and_reasons` lays the components out member-major
(:func:`components`); the Jacobi frame (``closed_form=False``) keeps the point-major layout always."""
_PAIRWISE_MAX_N = 4  # up to this many points the repeated-point test compares every pair directly
_REFINE_BELOW = 1e-4  # plane_frame refines members whose second squared spread is below this of the first


def components(pts: np.ndarray, member_major: bool = False) -> np.ndarray:
    """``(B, n, 3)`` points -> contiguous ``(3, n, B)`` components (the core's layout).

    Copied in blocks of members (a plain transposing copy strides through memory and costs more
    than the whole fit at large ``n``). ``member_major``: the same ``(3, n, B)`` array whose memory
    is ``(3, B, n)`` (each member's points contiguous), for many points per member: the copy is a
    strided gather, and every sum over the points runs along contiguous memory (numpy's pairwise
    summation) instead of ``n`` row additions over the batch (the same sums to rounding)."""
    b, n = pts.shape[0], pts.shape[1]
    if member_major:
        mm = np.empty((pts.shape[2], b, n))
        for i in range(pts.shape[2]):
            mm[i] = pts[:, :, i]
        return mm.transpose(0, 2, 1)
    out = np.empty((pts.shape[2], n, b))
    step = max(64, 32768 // max(n, 1))
    for lo in range(0, b, step):
        out[:, :, lo:lo + step] = pts[lo:lo + step].transpose(2, 1, 0)
    return out


_Sym3: TypeAlias = list[list[NDArray[np.float64]]]
"""A batch of 3x3 matrices as a nested 3x3 list of (B,) arrays (the Jacobi sweeps' layout)."""


def _rotate(a: _Sym3, v: _Sym3, p: int, q: int) -> None:
    """One Jacobi rotation annihilating ``a[p][q]`` of batched symmetric 3x3 matrices ``a`` (nested
    lists of (B,) arrays, updated in place, symmetric storage kept) and accumulating it into ``v``.

    ``t = tan(phi) = 2 a_pq sgn(d) / (|d| + sqrt(d^2 + 4 a_pq^2))`` with ``d = a_qq - a_pp`` (the
    smaller root, no division by a tiny ``a_pq``); ``t = 0`` where ``a_pq = 0``."""
    apq = a[p][q]
    diff = a[q][q] - a[p][p]
    two = apq + apq
    den = np.abs(diff) + np.hypot(diff, two)
    t = np.where(diff < 0, -two, two) / np.where(den > 0, den, 1.0)
    c = 1.0 / np.sqrt(t * t + 1.0)
    s = t * c
    r = 3 - p - q
    arp, arq = a[r][p], a[r][q]
    a[r][p] = a[p][r] = c * arp - s * arq
    a[r][q] = a[q][r] = s * arp + c * arq
    tapq = t * apq
    a[p][p] = a[p][p] - tapq
    a[q][q] = a[q][q] + tapq
    a[p][q] = a[q][p] = np.zeros_like(apq)
    for k in range(3):
        vkp, vkq = v[k][p], v[k][q]
        v[k][p] = c * vkp - s * vkq
        v[k][q] = s * vkp + c * vkq


def _jacobi(a: Sequence[Sequence[NDArray[np.float64]]], sweeps: int
            ) -> tuple[list[NDArray[np.float64]], _Sym3]:
    """Eigen-decomposition of batched symmetric 3x3 matrices by cyclic Jacobi sweeps.

    ``a``: nested 3x3 list of (B,) arrays. Returns the eigenvalues (list of 3, descending) and the
    eigenvectors as the columns of a nested 3x3 list ``v`` (``v[i][k]``: component ``i`` of vector
    ``k``). Jacobi is used because its rotations are computed from the entries themselves: on a
    nearly diagonal matrix (the refinement step of :func:`plane_frame`) it keeps the small
    eigenvalues and their vectors to full relative accuracy, where a closed form loses them.
    """
    work = [list(row) for row in a]
    one, nil = np.ones_like(work[0][0]), np.zeros_like(work[0][0])
    v = [[one if i == k else nil for k in range(3)] for i in range(3)]
    for _ in range(sweeps):
        for p, q in ((0, 1), (0, 2), (1, 2)):
            _rotate(work, v, p, q)
    lam = [work[0][0], work[1][1], work[2][2]]
    for i, j in ((0, 1), (1, 2), (0, 1)):  # sort descending, columns follow
        swap = lam[j] > lam[i]
        lam[i], lam[j] = np.where(swap, lam[j], lam[i]), np.where(swap, lam[i], lam[j])
        for k in range(3):
            v[k][i], v[k][j] = np.where(swap, v[k][j], v[k][i]), np.where(swap, v[k][i], v[k][j])
    return lam, v


def _scatter(q):
    """Nested 3x3 list of the second moments ``sum_k q_i q_j`` of components ``q`` (3, n, B)."""
    s = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            s[i][j] = s[j][i] = np.einsum("kb,kb->b", q[i], q[j])
    return s


_GAP_BELOW = 1e-3  # closed form only where the two smallest eigenvalues are this far apart (of the largest)


def _null_vector(s: _Sym3, lam: NDArray[np.float64]) -> tuple[list[NDArray[np.float64]], NDArray[np.float64]]:
    """Unit null vectors of ``s - lam I`` (batched symmetric 3x3, nested lists of (B,) arrays): the
    largest of the three cross products of two rows, normalised; and its squared length (0: none)."""
    a0, a1, a2 = s[0][0] - lam, s[0][1], s[0][2]
    b1, b2 = s[1][1] - lam, s[1][2]
    c2 = s[2][2] - lam
    # rows r0 = (a0, a1, a2), r1 = (a1, b1, b2), r2 = (a2, b2, c2)
    x = [a1 * b2 - a2 * b1, a2 * a1 - a0 * b2, a0 * b1 - a1 * a1]
    y = [a1 * c2 - a2 * b2, a2 * a2 - a0 * c2, a0 * b2 - a1 * a2]
    z = [b1 * c2 - b2 * b2, b2 * a2 - a1 * c2, a1 * b2 - b1 * a2]
    nx, ny, nz = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] for v in (x, y, z))
    use_x = (nx >= ny) & (nx >= nz)
    use_y = ~use_x & (ny >= nz)
    nn = np.where(use_x, nx, np.where(use_y, ny, nz))
    inv = 1.0 / np.sqrt(np.where(nn > 0, nn, 1.0))
    return [np.where(use_x, x[i], np.where(use_y, y[i], z[i])) * inv for i in range(3)], nn


def _closed_form_frame(s: _Sym3) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The plane frame of batched 3x3 scatters without iterations: frame (3, 3, B) (rows e1, e2, normal)
    and the members where it holds (elsewhere :func:`plane_frame` takes the Jacobi path).

    The smallest eigenvalue by the trigonometric solution of the characteristic cubic; the normal as
    the null vector of ``S - lam I`` (largest cross product of two rows), corrected once by the
    Rayleigh quotient ``lam = n^T S n`` and the null vector again (which brings it to the accuracy of
    a backward-stable eigensolver on ``S``: the acos of the cubic loses digits of ``lam``, the
    correction restores them); then any orthonormal pair ``a, b`` of the plane (Duff et al. 2017) and
    the principal axes of the projected 2x2 scatter, ``theta = atan2(2 S_ab, S_aa - S_bb) / 2``. Not
    used (``ok`` False) where the two smallest eigenvalues are within 1e-3 of the largest (there the
    normal of the cubic's root is not to full accuracy) or the scatter is zero."""
    a, b, c = s[0][0], s[1][1], s[2][2]
    d, e, f = s[0][1], s[0][2], s[1][2]
    tr = (a + b + c) / 3.0
    aa, bb, cc = a - tr, b - tr, c - tr
    p2 = (aa * aa + bb * bb + cc * cc + 2.0 * (d * d + e * e + f * f)) / 6.0
    pos = p2 > 0
    p2s = np.where(pos, p2, 1.0)
    p = np.sqrt(p2s)
    det = (aa * (bb * cc - f * f) - d * (d * cc - f * e) + e * (d * f - bb * e)) / (p2s * p)
    phi = np.arccos(np.clip(0.5 * det, -1.0, 1.0)) / 3.0
    l1 = tr + 2.0 * p * np.cos(phi)
    l3 = tr + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    l2 = 3.0 * tr - l1 - l3
    n3, _ = _null_vector(s, l3)
    sn = [s[i][0] * n3[0] + s[i][1] * n3[1] + s[i][2] * n3[2] for i in range(3)]
    n3, nn = _null_vector(s, n3[0] * sn[0] + n3[1] * sn[1] + n3[2] * sn[2])
    ok = pos & (nn > 0) & ((l2 - l3) > _GAP_BELOW * l1)
    # an orthonormal pair of the plane, branch-free (Duff et al., "Building an orthonormal basis, revisited")
    x, y, z = n3
    sign = np.where(z >= 0, 1.0, -1.0)
    h = -1.0 / (sign + z)
    k = x * y * h
    u = [1.0 + sign * x * x * h, sign * k, -sign * x]
    w = [k, sign + y * y * h, -y]
    su = [s[i][0] * u[0] + s[i][1] * u[1] + s[i][2] * u[2] for i in range(3)]
    saa = u[0] * su[0] + u[1] * su[1] + u[2] * su[2]
    sab = w[0] * su[0] + w[1] * su[1] + w[2] * su[2]
    sw = [s[i][0] * w[0] + s[i][1] * w[1] + s[i][2] * w[2] for i in range(3)]
    sbb = w[0] * sw[0] + w[1] * sw[1] + w[2] * sw[2]
    theta = 0.5 * np.arctan2(2.0 * sab, saa - sbb)
    ct, st = np.cos(theta), np.sin(theta)
    frame = np.empty((3, 3) + a.shape)
    for i in range(3):
        frame[0, i] = ct * u[i] + st * w[i]
        frame[1, i] = ct * w[i] - st * u[i]
        frame[2, i] = n3[i]
    return frame, ok


def _project(d: np.ndarray, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates (3, n, B) of the centred components ``d`` (3, n, B) in ``frame`` (3, 3, B) and their
    squared spreads (3, B), by row operations (no einsum over a strided axis)."""
    coords = np.empty_like(d)
    tmp = np.empty_like(d[0])
    spread2 = np.empty((3,) + d.shape[2:])
    for k in range(3):
        ck = coords[k]
        np.multiply(d[0], frame[k, 0], out=ck)
        ck += np.multiply(d[1], frame[k, 1], out=tmp)
        ck += np.multiply(d[2], frame[k, 2], out=tmp)
        np.add.reduce(np.multiply(ck, ck, out=tmp), axis=0, out=spread2[k])
    return coords, spread2


def plane_frame(comp: np.ndarray, closed_form: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Orthogonal (total least squares) plane of each member, with its frame and spreads.

    Model: the plane through the centroid minimising the sum of squared perpendicular distances
    (eq. 1 in TLS form); its normal is the right singular vector of the centred points with the
    smallest singular value. Computed without a per-member SVD and, for almost every member, without
    iterations: the closed form of :func:`_closed_form_frame` (trigonometric root of the 3x3 scatter's
    cubic, null vector, one Rayleigh correction, principal axes of the in-plane 2x2); members whose two
    smallest eigenvalues are within 1e-3 of the largest take cyclic Jacobi sweeps instead (the closed
    form loses digits there). Then the centred points are projected onto the frame, and where the
    second spread is far below the first (short arcs, near-collinear sets) the scatter of the
    *projected* coordinates (nearly diagonal, and free of the cancellation that forming the scatter of
    the raw coordinates causes when two eigenvalues are far below the largest) is diagonalised again
    by Jacobi, which fixes the small eigenvalues and their vectors to the accuracy of an SVD of the
    centred points.

    Parameters
    ----------
    comp : numpy.ndarray, shape (3, n, B)
        Components (mm), see :func:`components`.
    closed_form : bool
        ``False``: Jacobi sweeps for every member (the frame of rotref before the closed form, kept
        bit for bit: the geometric fit's flagging face uses it, because its iterations on ill-posed
        members, e.g. 30 degree arcs at 5 mm noise, turn rounding-level changes of the coordinates
        into changes of the Monte Carlo record's heavy-tailed statistics beyond their tolerance).

    Returns
    -------
    centroid : numpy.ndarray, shape (3, B)
    frame : numpy.ndarray, shape (3, 3, B)
        ``frame[k]`` is unit vector ``k`` (components along axis 1): ``e1`` (largest spread), ``e2``,
        and the normal ``e3`` (smallest spread); right-handed, sign of ``e3`` arbitrary.
    coords : numpy.ndarray, shape (3, n, B)
        The centred points in that frame (mm): in-plane ``coords[0], coords[1]``, out-of-plane
        ``coords[2]``.
    spread2 : numpy.ndarray, shape (3, B)
        Sums of squared coordinates along each frame vector (the squared singular values, mm^2),
        descending.
    """
    centroid = np.add.reduce(comp, axis=1) / comp.shape[1]   # the mean (as numpy's, without its wrapper)
    d = comp - centroid[:, None, :]
    scatter = _scatter(d)
    if closed_form:
        frame, ok = _closed_form_frame(scatter)
        hard = np.flatnonzero(~ok)
        if hard.size:
            _, v = _jacobi([[x[hard] for x in row] for row in scatter], sweeps=4)
            frame[:, :, hard] = np.array(v).transpose(1, 0, 2)
        coords, spread2 = _project(d, frame)
        unsorted = ~(spread2[1] >= spread2[2])
    else:
        _, v = _jacobi(scatter, sweeps=4)
        frame = np.array(v).transpose(1, 0, 2)
        coords = np.einsum("inb,kib->knb", d, frame)
        spread2 = np.einsum("knb,knb->kb", coords, coords)
        unsorted = np.zeros(spread2.shape[1], dtype=bool)
    # Refinement where the second spread is far below the first (short arcs, near-collinear sets):
    # there the scatter's rounding (1e-16 of the largest eigenvalue) is not small against the
    # others, so the frame is rotated by a second Jacobi on the scatter of the projected points.
    # Elsewhere the first frame is already exact to rounding for the fits (an error angle a between
    # e2 and the normal changes the in-plane coordinates by a factor cos a = 1 - O(1e-20)).
    ill = np.flatnonzero(~(spread2[1] > _REFINE_BELOW * spread2[0]) | unsorted)
    if ill.size:
        q = coords[:, :, ill]
        _, wv = _jacobi(_scatter(q), sweeps=2)
        w = np.array(wv)
        frame[:, :, ill] = np.einsum("kib,kjb->jib", frame[:, :, ill], w)
        coords[:, :, ill] = np.einsum("knb,kjb->jnb", q, w)
        spread2[:, ill] = np.einsum("knb,knb->kb", coords[:, :, ill], coords[:, :, ill])
        order = np.argsort(-spread2[:, ill], axis=0)   # keep the frame sorted by spread
        frame[:, :, ill] = np.take_along_axis(frame[:, :, ill], order[:, None, :], axis=0)
        coords[:, :, ill] = np.take_along_axis(coords[:, :, ill], order[:, None, :], axis=0)
        spread2[:, ill] = np.take_along_axis(spread2[:, ill], order, axis=0)
    # right-handed: e3 = e1 x e2 (flip e3 and its coordinate where needed)
    e1, e2, e3 = frame
    dot = ((e1[1] * e2[2] - e1[2] * e2[1]) * e3[0] + (e1[2] * e2[0] - e1[0] * e2[2]) * e3[1]
           + (e1[0] * e2[1] - e1[1] * e2[0]) * e3[2])
    if np.any(dot < 0):
        flip = np.where(dot < 0, -1.0, 1.0)
        frame[2] *= flip
        coords[2] *= flip
    return centroid, frame, coords, spread2


def core_degeneracy(comp: np.ndarray, spread2: np.ndarray | None = None, rtol: float = RTOL,
                    coords: np.ndarray | None = None) -> np.ndarray:
    """Why each member cannot define a circle (``''`` when it can), in O(n log n) (all pairs up to 4 points).

    ``'repeated points'``: two points closer than ``rtol`` times the spread (the largest distance
    from the centroid); ``'collinear points'``: second singular value of the centred points at most
    ``rtol`` times the first. The singular values and centred coordinates come from
    :func:`plane_frame` (pass its ``coords`` and ``spread2`` to reuse them). Repeated points: up to
    4 points every pair is compared (vectorised over the pairs); beyond, a member whose points run
    monotonically along ``e1`` with every step beyond the tolerance is certified in O(n) (its input
    order is the sorted order), and the others are sorted along ``e1`` and ``e2`` of the frame: when all gaps between neighbours along either axis exceed the
    tolerance, no two points can be that close (a pair's distance is at least its gap along any
    axis), and only the members without that certificate are compared pair by pair.

    Parameters
    ----------
    comp : numpy.ndarray, shape (3, n, B)
    spread2 : numpy.ndarray, shape (3, B), optional
    rtol : float
    coords : numpy.ndarray, shape (3, n, B), optional

    Returns
    -------
    numpy.ndarray of str, shape (B,)
    """
    n, b = comp.shape[1], comp.shape[2]
    if coords is None or spread2 is None:
        _, _, coords, spread2 = plane_frame(comp)
    tiny = np.finfo(float).tiny
    scale = np.sqrt(np.einsum("inb,inb->nb", coords, coords).max(axis=0))
    tol = rtol * np.maximum(scale, tiny)
    collinear = np.sqrt(np.maximum(spread2[1], 0.0)) <= rtol * np.maximum(np.sqrt(spread2[0]), tiny)
    if n <= _PAIRWISE_MAX_N:
        repeated = _pairwise_min(coords) <= tol
    else:
        repeated = np.zeros(b, dtype=bool)
        # O(n) first: where the points run monotonically along e1 with every step beyond the
        # tolerance (an arc of up to 180 degrees, in order), the input order is the sorted order
        # and its steps are the sorted gaps; only the others are sorted
        step = np.diff(coords[0], axis=0)
        suspect = np.flatnonzero(~((step.min(axis=0) > tol) | (step.max(axis=0) < -tol)))
        if suspect.size:
            gap1 = np.diff(np.sort(coords[0][:, suspect], axis=0), axis=0).min(axis=0)
            suspect = suspect[~(gap1 > tol[suspect])]
        if suspect.size:
            gap2 = np.diff(np.sort(coords[1][:, suspect], axis=0), axis=0).min(axis=0)
            suspect = suspect[~(gap2 > tol[suspect])]
        if suspect.size:
            repeated[suspect] = _pairwise_min(coords[:, :, suspect]) <= tol[suspect]
    out = np.full(b, "", dtype=object)
    out[collinear] = "collinear points"
    out[repeated] = "repeated points"
    return out


def _pairwise_min(comp: np.ndarray) -> np.ndarray:
    """Smallest distance between two points of each member (components (3, n, B)): for each offset
    ``k`` the differences of all points ``k`` apart at once (n - 1 vectorised steps, every pair once)."""
    n = comp.shape[1]
    best = np.full(comp.shape[2], np.inf)
    for k in range(1, n):
        diff = comp[:, k:, :] - comp[:, :-k, :]
        np.minimum(best, (diff * diff).sum(axis=0).min(axis=0), out=best)
    return np.sqrt(best)


def circumcentre_rounding_bound(u: tuple[np.ndarray, np.ndarray], v: tuple[np.ndarray, np.ndarray],
                                scale: ArrayLike) -> np.ndarray:
    """First-order bound on the circumcentre's error, relative to the radius, from rounding the inputs.

    Three points ``a, b, c`` in plane coordinates, ``u = b - a`` and ``v = c - a`` (tuples of two
    (B,) arrays, mm), whose coordinates each carry an error of at most ``delta = eps * scale``
    (``scale`` (B,) mm: the largest absolute input coordinate, so that points far from the origin
    count with the resolution they were stored at). The centre ``o`` solves
    ``M o = r`` with the rows of ``M`` the chords ``u, v`` and ``r_k = (|x_k|^2 - |a|^2) / 2``; moving
    each point by ``delta`` changes every residual by at most ``2 R delta``, and
    ``1 / sigma_min(M) <= P / |u x v|`` (``P`` the perimeter), so the centre moves by at most
    ``2 sqrt(2) delta P R / |u x v|``. Returned divided by ``R``: on a short arc of angle ``theta``
    between the outer points this is about ``45 delta / (R theta^2)``. It bounds what the data allow
    however the circle is computed: the exact circle through the rounded points is off by a fraction
    of it (up to about a half on noise-free arcs, tests/test_core.py), and rotref's float code adds
    little to that.

    Returns
    -------
    numpy.ndarray, shape (B,)
        ``inf`` where the three points are exactly collinear in the plane.
    """
    (ux, uy), (vx, vy) = u, v
    cross = np.abs(ux * vy - uy * vx)
    perimeter = np.hypot(ux, uy) + np.hypot(vx, vy) + np.hypot(vx - ux, vy - uy)
    delta = np.finfo(float).eps * np.asarray(scale, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(cross > 0, 2.0 * np.sqrt(2.0) * delta * perimeter / np.where(cross > 0, cross, 1.0),
                        np.inf)

def frame_of(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`plane_frame` of points (..., n, 3): centroid (..., 3), frame (..., 3, 3) (rows e1, e2,
    normal), coordinates (..., n, 3) and squared spreads (..., 3). No validation."""
    lead, n = pts.shape[:-2], pts.shape[-2]
    flat = pts.reshape((-1, n, 3))
    c, frame, coords, spread2 = plane_frame(components(flat))
    return (c.T.reshape(lead + (3,)), np.transpose(frame, (2, 0, 1)).reshape(lead + (3, 3)),
            np.transpose(coords, (2, 1, 0)).reshape(lead + (n, 3)), spread2.T.reshape(lead + (3,)))


def degeneracy(points: ArrayLike, rtol: float = RTOL) -> np.ndarray:
    """Per batch member, why a set of points cannot define a circle ('' when it can).

    Returns an array of strings of the batch shape of ``points`` (..., n, 2 or 3): ``'repeated
    points'`` when two points coincide (closer than ``rtol`` times the spread of the set, its largest
    distance from the centroid), ``'collinear points'`` when all points lie on one line (second
    singular value of the centred set at most ``rtol`` times the first). These are the verdicts of
    :func:`core_degeneracy`, which every fit of rotref uses (the strict faces refuse such sets with a
    ValueError, the flagging faces flag them with the same reason). No validation of the values.
    """
    pts = np.asarray(points, dtype=float)
    if pts.shape[-1] == 2:
        pts = np.concatenate([pts, np.zeros(pts.shape[:-1] + (1,))], axis=-1)
    if pts.ndim < 2 or pts.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., n, 2 or 3), got {pts.shape}")
    lead, n = pts.shape[:-2], pts.shape[-2]
    if pts.size == 0:
        return np.full(lead, "", dtype=object)
    return core_degeneracy(components(pts.reshape((-1, n, 3))), rtol=rtol).reshape(lead)


_REFUSALS = {"repeated points": "repeated points (two points coincide)",
             "collinear points": "collinear points (no unique circle passes through them)"}


def refuse(reasons: np.ndarray, name: str = "points", allow: tuple[str, ...] = ()) -> None:
    """The strict face: ValueError ``'<name>: <reason>'`` for the first reason (in the order of
    :data:`REASONS`) that any member carries, unless it is in ``allow``."""
    present = set(np.unique(np.asarray(reasons, dtype=object).ravel()).tolist()) - {""} - set(allow)
    for reason in REASONS:
        if reason in present:
            raise ValueError(f"{name}: {_REFUSALS.get(reason, reason)}")


def check_distinct(points: ArrayLike, name: str = "points", rtol: float = RTOL) -> None:
    """ValueError if any two points of any batch member coincide."""
    refuse(degeneracy(points, rtol), name, allow=("collinear points",))


def check_not_collinear(points: ArrayLike, name: str = "points", rtol: float = RTOL) -> None:
    """ValueError if the points of any batch member are collinear (or repeated)."""
    refuse(degeneracy(points, rtol), name)


def circle_points(points: ArrayLike, name: str = "points", min_points: int = 3) -> np.ndarray:
    """The strict boundary of a circle fit: validated points (..., n, 3) (:func:`rotref._validate.as_points`)
    whose members all define a circle (:func:`check_not_collinear`)."""
    pts = as_points(points, min_points=min_points, name=name)
    check_not_collinear(pts, name=name)
    return pts


def flatten(points: ArrayLike, min_points: int = 3) -> tuple[np.ndarray, tuple[int, ...]]:
    """The flagging boundary: validated points as a contiguous flat batch (B, n, 3), and the leading
    batch shape (for :func:`unflatten`)."""
    pts = as_points(points, min_points=min_points)
    lead = pts.shape[:-2]
    return np.ascontiguousarray(pts.reshape((-1,) + pts.shape[-2:])), lead


def unflatten(lead: tuple[int, ...], centres: np.ndarray, radii: np.ndarray,
              reasons: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat ``(centres (B, 3), radii (B,), reasons (B,))`` back to the leading batch shape ``lead``."""
    return centres.reshape(lead + (3,)), radii.reshape(lead), reasons.reshape(lead)


def sym3_cofactors(a11: Any, a12: Any, a13: Any, a22: Any, a23: Any, a33: Any) -> tuple[tuple, Any]:
    """Cofactors ``(c11, c12, c13, c22, c23, c33)`` and determinant of the symmetric 3x3 matrix
    ``[[a11, a12, a13], [a12, a22, a23], [a13, a23, a33]]``, elementwise over a batch."""
    c11 = a22 * a33 - a23 * a23
    c12 = a13 * a23 - a12 * a33
    c13 = a12 * a23 - a22 * a13
    c22 = a11 * a33 - a13 * a13
    c23 = a12 * a13 - a11 * a23
    c33 = a11 * a22 - a12 * a12
    return (c11, c12, c13, c22, c23, c33), a11 * c11 + a12 * c12 + a13 * c13


def sym3_apply(cofactors: tuple, b1: Any, b2: Any, b3: Any, det: Any) -> tuple[Any, Any, Any]:
    """``A^-1 b`` from the cofactors and determinant of :func:`sym3_cofactors` (Cramer's rule)."""
    c11, c12, c13, c22, c23, c33 = cofactors
    return ((c11 * b1 + c12 * b2 + c13 * b3) / det,
            (c12 * b1 + c22 * b2 + c23 * b3) / det,
            (c13 * b1 + c23 * b2 + c33 * b3) / det)


def finish(centres: np.ndarray, radii: np.ndarray, reasons: np.ndarray, extra_bad: np.ndarray | None = None,
           extra_reason: str = "") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The flagging face's end: NaN where a reason is set; ``extra_bad`` adds ``extra_reason`` to good
    members; a non-finite result without a reason becomes ``'no real circle'``."""
    reasons = reasons.copy()
    if extra_bad is not None:
        add = extra_bad & (reasons == "")
        reasons[add] = extra_reason
    bad = reasons != ""
    bad |= ~np.isfinite(radii) | ~np.all(np.isfinite(centres), axis=-1)
    reasons[bad & (reasons == "")] = "no real circle"
    centres = np.where(bad[:, None], np.nan, centres)
    radii = np.where(bad, np.nan, radii)
    return centres, radii, reasons


def harmless(n: int) -> np.ndarray:
    """``n`` points on the unit circle in the plane z = 0 (stand-ins for degenerate members)."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.stack([np.cos(t), np.sin(t), np.zeros(n)], axis=-1)


CHUNK_POINTS = 1 << 17
"""Points per chunk of the flagging faces (:func:`in_chunks`, within :data:`MIN_CHUNK_MEMBERS` and
:data:`MAX_CHUNK_MEMBERS` members): each numpy call of a fit then works on enough numbers (arrays of
about 1 MiB) for its fixed cost, and on few enough to stay in the last-level cache."""
MIN_CHUNK_MEMBERS = 128
"""Members per chunk at least (:func:`in_chunks`): the per-member steps (the frame's closed form, the
2x2 and 3x3 solves) are a few hundred numpy calls per chunk whatever its size, so a chunk of many
points per member still holds enough members to keep that fixed cost small."""
MAX_CHUNK_MEMBERS = 3072
"""Members per chunk at most (:func:`in_chunks`): the closed forms hold a few dozen (B,) arrays per
chunk (about 80 numbers per member with the 3-point input's 9), which bounds the working memory of a
batch of few points per member to about 3x a batch of 10,000 members' input, whatever its size."""


def chunk_members(n: int, points_per_chunk: int = CHUNK_POINTS,
                  members: tuple[int, int] = (MIN_CHUNK_MEMBERS, MAX_CHUNK_MEMBERS)) -> int:
    """Members per chunk of :func:`in_chunks` for ``n`` points per member: about ``points_per_chunk``
    points, within ``members`` (at least, at most)."""
    return min(members[1], max(members[0], points_per_chunk // max(1, n)))


def in_chunks(fit: Callable[[np.ndarray], tuple[np.ndarray, ...]], pts: np.ndarray,
              points_per_chunk: int = CHUNK_POINTS,
              members: tuple[int, int] = (MIN_CHUNK_MEMBERS, MAX_CHUNK_MEMBERS)) -> tuple[np.ndarray, ...]:
    """``fit`` of flat points (B, n, 3) applied to consecutive chunks of members (about
    ``points_per_chunk`` points each, and between ``members[0]`` and ``members[1]`` members), its
    outputs (arrays with the members on axis 0) concatenated.

    Every fit of rotref computes each member from its own points only, so the result does not depend
    on the chunking; it bounds the working memory and keeps the arrays of one chunk in the cache."""
    b = pts.shape[0]
    step = chunk_members(pts.shape[1], points_per_chunk, members)
    if b <= step:
        return fit(pts)
    parts = [fit(pts[lo:lo + step]) for lo in range(0, b, step)]
    return tuple(np.concatenate([part[i] for part in parts], axis=0) for i in range(len(parts[0])))


def frame_and_reasons(pts: np.ndarray, closed_form: bool = True
                      ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """Flat points (B, n, 3) -> the core's plane frame ``(centroid, frame, coords)`` (component layout;
    degenerate members' coordinates replaced by a harmless polygon) and the reasons of
    :func:`core_degeneracy`. No validation (the boundary's work is done). ``closed_form``: see
    :func:`plane_frame`."""
    comp = components(pts, member_major=closed_form and pts.shape[1] >= MEMBER_MAJOR_N)
    centroid, frame, coords, spread2 = plane_frame(comp, closed_form)
    reasons = core_degeneracy(comp, spread2, coords=coords)
    bad = reasons != ""
    if np.any(bad):
        coords = coords.copy()
        coords[:, :, bad] = harmless(pts.shape[1]).T[:, :, None]
    return (centroid, frame, coords), reasons


def prepare(points: ArrayLike) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray,
                                        tuple[int, ...]]:
    """The flagging boundary of a plane-based fit: validated flat points (B, n, 3), the frame and
    reasons of :func:`frame_and_reasons`, and the leading batch shape."""
    pts, lead = flatten(points)
    fr, reasons = frame_and_reasons(pts)
    return pts, fr, reasons, lead

"""``python -m rotref bench``: fits per second of every batch estimator against the strongest peers.

What is timed (same run, same seeded inputs: radius 125 mm, 90 degree arc, tilted plane, 1 mm noise)
----------------------------------------------------------------------------------------------------
* **project** (``kind='batch'``): one call of ``rotref.estimators.ESTIMATORS[name]`` on ``(N, n, 3)``
  points, the full 3D pipeline (input checks, degeneracy screening, plane, circle, mapping back).
* **numpy batch Kasa** (the peer to beat, ``kind='batch'``): :func:`numpy_batch_kasa`, a numpy Kasa
  fit of the batch written as a competent user would for speed: the points copied once into
  contiguous components ``(3, n, N)``, every sum a row addition over the batch, batched ``eigh`` of the
  3x3 scatter for the plane, the 2x2 normal equations in it; no ``einsum``, no strided views, no
  screening. The bench's earlier peer (``einsum`` and strided views ``uv[..., 0]``) is kept as the
  labelled row ``numpy_batch_kasa_strided`` (:func:`numpy_batch_kasa_strided`).
* **compiled limit** (``kind='compiled'``, where numba is installed): :mod:`rotref._compiled`, the
  same screening and arithmetic as ``paper_equal_weight`` and ``kasa`` in numba loops over the
  members, on 1 and 2 threads (``numba_<estimator>_<k>t``). Every batch row carries its rate over the
  one-thread compiled figure of the same estimator (``paper_equal_weight``, ``kasa``) or, for the
  others, of the compiled Kasa (``ratio_to_limit``, ``limit``). Its agreement with rotref (largest
  centre and radius differences, mm) is in ``compiled_agreement``.
* **per-fit loops** (peers, ``kind='loop'``): a Python loop over the circles, each fit an SVD plane
  and a 2D fit by scikit-image ``CircleModel.from_estimate`` (0.26; an algebraic, Kasa-type fit),
  circle-fit ``taubinSVD`` / ``hyperLSQ`` (0.2.1), a plain numpy Kasa, or
  :func:`scipy.optimize.least_squares` on the geometric residuals. A loop is timed on
  ``--loop-subset`` circles and its rate extrapolated (a per-fit loop costs the same per fit at any
  batch size); loops run at the first batch size only.

How (spread, warm-up, load)
---------------------------
* every method is called once on a few hundred members before timing (imports, compilation and
  first-call costs are not timed);
* then ``--repeat`` interleaved rounds: each round times every method in the same order, so that a
  burst of load on a shared machine hits every method of that round alike; a batch method's time in
  a round is its best of :data:`CALLS_PER_ROUND` consecutive calls. One call after another method
  would time the allocator's state that method left behind: numpy's large temporaries come from
  fresh pages (page faults) or from memory the allocator kept, and which depends on the previous
  call (measured here: the numpy batch Kasa took 31 or 42 ms on the same 10,000 circles of 64
  points, rotref's fits varied less); consecutive calls give every method its own steady state;
* every rate is reported as the median over the rounds with its min and max (``fits_per_s``,
  ``fits_per_s_min``, ``fits_per_s_max``), and every ratio as the median (min, max) of the ratios
  *within* a round (``ratio_to_numpy_batch_kasa``, ``ratio_to_limit``): ratios of one round share its
  load, so they move much less between runs than the rates do;
* **memory** (``peak_per_input``): :mod:`tracemalloc` peak of one extra call over the bytes of its
  input points (numpy reports its buffers to tracemalloc); timing runs are made without tracing. At
  small ``n`` a batch of 1e4 circles is a few of the flagging faces' chunks (at most
  :data:`rotref.fits.frame.MAX_CHUNK_MEMBERS` members each), so this is mostly one chunk's fixed
  working set; ``peak_per_input_marginal`` is what each further circle costs once a batch spans
  several chunks (the slope of the peak between 2 and 4 chunks, :func:`_marginal_memory`), the figure
  that decides the memory of a batch of 1e6 circles.

The n sweep (``--ns``, default 3 4 16 17 64 256 1024) runs at every batch size of ``--sizes`` (default
1e4 and 1e5 circles); a batch of a later size is capped at ``--max-points`` points (default 1.1e7,
about 260 MB of input) by taking fewer circles, and each row states the circles it ran. ``machine`` records the
Python, numpy and numba versions, the load, the BLAS thread variables and what threadpoolctl
reports (library, kernel architecture, thread count).

``--json`` prints one document: ``machine``, ``config``, ``peers`` (name -> what it is), ``rows``,
``ratios`` (per ``n`` at the first batch size: every method's ratio to the numpy batch Kasa and to the
compiled limit, and the project's rates over the fastest per-fit loop's), ``memory`` (estimator ->
``n`` -> peak bytes per input byte), ``memory_marginal`` (the same, per further input byte), ``compiled_agreement`` and ``robustness``
(:func:`robustness`: accuracy and verdicts on noise-free short arcs and (near-)collinear sets);
otherwise a table. ``--out FILE`` also writes the JSON there (``data/bench.json`` is the committed
measurement the Monte Carlo chapter shows). Timings are never asserted by tests: they depend on the
machine and its load. On a shared machine run it with ``OPENBLAS_NUM_THREADS=1``: per-fit LAPACK
calls with more threads than free cores slow the loops down by an order of magnitude.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import tracemalloc
from typing import Any, Callable, Mapping, NotRequired, Sequence, TypeAlias, TypedDict

import numpy as np

from rotref._cli import ArgumentParser

__all__ = ["main", "bench_points", "time_batch", "time_loop", "loop_fit_geometric", "loop_fit_bisector",
           "numpy_batch_kasa", "numpy_batch_kasa_strided", "LOOP_PEERS", "PEERS", "COMPILED", "compiled_fits",
           "compiled_agreement", "run", "machine_info", "robustness", "arc_sets", "line_sets", "ratio_table",
           "blas_summary", "chain_bench"]

DEFAULT_NS = (3, 4, 16, 17, 64, 256, 1024)
DEFAULT_SIZES = (10_000, 100_000)
DEFAULT_MAX_POINTS = 11_000_000
MAX_SIZE = 1_000_000
BATCH_KASA = "numpy_batch_kasa"
STRIDED_KASA = "numpy_batch_kasa_strided"
COMPILED = ("paper_equal_weight", "kasa")
"""The estimators with a compiled twin (:mod:`rotref._compiled`), the bench's measured limit."""
COMPILED_THREADS = (1, 2)
_WARM = 256  # members of the warm-up call

_Fit: TypeAlias = Callable[[np.ndarray], Any]
"""A timed method: a batch fit of ``(N, n, 3)`` points or a per-fit loop's fit of ``(n, 3)`` points."""
_Figures: TypeAlias = dict[str, dict[str, dict[str, float | str | None]]]
"""The robustness figures: estimator -> case -> figure -> a count, an error (mm), None or an exception's name."""


class _Row(TypedDict):
    """One timing row of the document (``rows``)."""

    method: str
    peer: bool
    kind: str
    n: int
    circles: int
    rounds: int
    fits_per_s: float
    fits_per_s_min: float
    fits_per_s_max: float
    peak_mib: float | None
    peak_per_input: float | None
    peak_per_input_marginal: float | None
    ratio_to_numpy_batch_kasa: NotRequired[float]
    ratio_to_numpy_batch_kasa_min: NotRequired[float]
    ratio_to_numpy_batch_kasa_max: NotRequired[float]
    limit: NotRequired[str | None]
    ratio_to_limit: NotRequired[float | None]
    ratio_to_limit_min: NotRequired[float | None]
    ratio_to_limit_max: NotRequired[float | None]


def bench_points(size: int, n: int = 4, seed: int = 20211004) -> np.ndarray:
    """Seeded ``(size, n, 3)`` points: radius 125 mm, 90 degree arc, tilted plane, 1 mm noise."""
    from rotref.crb import arc_angles, sample_arc_points

    rng = np.random.default_rng(seed)
    return sample_arc_points(125.0, arc_angles(np.pi / 2, n), 1.0, size, rng, centre=(250.0, 250.0, 120.0),
                             normal=(0.1, -0.2, 1.0))


# ----------------------------------------------------------------------------------------------
# peers


def numpy_batch_kasa(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numpy Kasa fit of a batch ``(N, n, 3)`` written for speed: the peer the project must beat.

    The points are copied once into contiguous components ``(3, n, N)`` (so that each sum over the
    points is ``n`` row additions over the whole batch); plane: batched ``eigh`` of the 3x3 scatter of
    the centred points (normal = eigenvector of the smallest eigenvalue); circle: Kasa in the plane,
    ``min sum (|x_k - c|^2 - R^2)^2``, as the 2x2 normal equations of the centred coordinates. No
    ``einsum``, no strided views, no input checks, no degeneracy screening. Returns centres (N, 3)
    and radii (N,) in mm.
    """
    p = np.asarray(points, dtype=float).transpose(2, 1, 0).copy()    # (3, n, N), contiguous
    n = p.shape[1]
    cx, cy, cz = p[0].sum(0) / n, p[1].sum(0) / n, p[2].sum(0) / n
    x, y, z = p[0] - cx, p[1] - cy, p[2] - cz
    s = np.empty((p.shape[2], 3, 3))
    s[:, 0, 0] = (x * x).sum(0)
    s[:, 1, 1] = (y * y).sum(0)
    s[:, 2, 2] = (z * z).sum(0)
    s[:, 0, 1] = s[:, 1, 0] = (x * y).sum(0)
    s[:, 0, 2] = s[:, 2, 0] = (x * z).sum(0)
    s[:, 1, 2] = s[:, 2, 1] = (y * z).sum(0)
    vec = np.linalg.eigh(s)[1]
    e1 = vec[:, :, 2].T.copy()                        # (3, N): largest, then second spread
    e2 = vec[:, :, 1].T.copy()
    u = x * e1[0] + y * e1[1] + z * e1[2]
    v = x * e2[0] + y * e2[1] + z * e2[2]
    w = u * u + v * v
    suu, svv, suv = (u * u).sum(0) / n, (v * v).sum(0) / n, (u * v).sum(0) / n
    suw, svw = (u * w).sum(0) / n, (v * w).sum(0) / n
    det = suu * svv - suv * suv
    cu = 0.5 * (svv * suw - suv * svw) / det
    cv = 0.5 * (suu * svw - suv * suw) / det
    radius = np.sqrt(cu * cu + cv * cv + suu + svv)
    centre = np.stack([cx + cu * e1[0] + cv * e2[0], cy + cu * e1[1] + cv * e2[1], cz + cu * e1[2] + cv * e2[2]],
                      axis=-1)
    return centre, radius


def numpy_batch_kasa_strided(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The bench's earlier numpy batch Kasa (kept as a labelled row): ``einsum`` for the scatter and the
    projection, then strided views ``uv[..., 0]`` of the plane coordinates. Same fit as
    :func:`numpy_batch_kasa`."""
    pts = np.asarray(points, dtype=float)
    centroid = pts.mean(axis=1)
    d = pts - centroid[:, None, :]
    _, vec = np.linalg.eigh(np.einsum("bni,bnj->bij", d, d))
    e = vec[:, :, 1:].transpose(0, 2, 1)               # in-plane axes (the two largest)
    uv = np.einsum("bni,bki->bnk", d, e)
    u, v = uv[..., 0], uv[..., 1]
    z = u * u + v * v
    suu, svv, suv = (u * u).mean(1), (v * v).mean(1), (u * v).mean(1)
    suz, svz = (u * z).mean(1), (v * z).mean(1)
    det = suu * svv - suv * suv
    cu = 0.5 * (svv * suz - suv * svz) / det
    cv = 0.5 * (suu * svz - suv * suz) / det
    radius = np.sqrt(cu * cu + cv * cv + suu + svv)
    return centroid + cu[:, None] * e[:, 0] + cv[:, None] * e[:, 1], radius


def _plane_2d(points):
    c = points.mean(axis=0)
    d = points - c
    basis = np.linalg.svd(d)[2][:2]
    return c, basis, d @ basis.T


def loop_fit_geometric(points: np.ndarray) -> tuple[np.ndarray, float]:
    """One geometric circle fit the way a user would write it: SVD plane + ``least_squares``."""
    from scipy.optimize import least_squares

    c, basis, uv = _plane_2d(points)

    def residual(x):
        return np.hypot(uv[:, 0] - x[0], uv[:, 1] - x[1]) - x[2]

    x0 = np.array([0.0, 0.0, np.sqrt((uv**2).sum(axis=1).mean())])
    sol = least_squares(residual, x0, method="lm")
    return c + sol.x[:2] @ basis, abs(sol.x[2])


def loop_fit_bisector(points: np.ndarray) -> tuple[np.ndarray, float]:
    """One equal-weight bisector fit written per fit: SVD plane, bisectors, ``least_squares``."""
    from scipy.optimize import least_squares

    c = points.mean(axis=0)
    normal = np.linalg.svd(points - c)[2][-1]
    mid = 0.5 * (points[1:] + points[:-1])
    u = np.cross(normal, points[1:] - points[:-1])
    u /= np.linalg.norm(u, axis=1, keepdims=True)

    def residual(o):
        rel = o - mid
        return (rel - (rel * u).sum(axis=1, keepdims=True) * u).ravel()

    o = least_squares(residual, c).x
    r = np.linalg.norm(points - o, axis=1)
    return o, float(np.mean(0.5 * (r[1:] + r[:-1])))


def loop_fit_skimage(points: np.ndarray) -> tuple[np.ndarray, float]:
    """SVD plane + scikit-image ``CircleModel.from_estimate`` (0.26) on the 2D coordinates."""
    from skimage.measure import CircleModel

    c, basis, uv = _plane_2d(points)
    model = CircleModel.from_estimate(uv)
    if not model:
        return np.full(3, np.nan), np.nan
    return c + np.asarray(model.center) @ basis, float(model.radius)


def _circle_fit(name):
    def fit(points):
        import circle_fit

        c, basis, uv = _plane_2d(points)
        xc, yc, r, _ = getattr(circle_fit, name)(uv)
        return c + np.array([xc, yc]) @ basis, float(r)

    fit.__name__ = f"loop_fit_circle_fit_{name}"
    fit.__doc__ = f"SVD plane + circle-fit ``{name}`` (0.2.1) on the 2D coordinates."
    return fit


def loop_fit_numpy_kasa(points: np.ndarray) -> tuple[np.ndarray, float]:
    """SVD plane + a plain numpy Kasa (``lstsq`` of ``2 c.x + e = |x|^2``) per fit."""
    c, basis, uv = _plane_2d(points)
    a = np.column_stack([2.0 * uv, np.ones(len(uv))])
    sol = np.linalg.lstsq(a, (uv**2).sum(axis=1), rcond=None)[0]
    return c + sol[:2] @ basis, float(np.sqrt(sol[2] + sol[:2] @ sol[:2]))


LOOP_PEERS = {
    "skimage_CircleModel": loop_fit_skimage,
    "circle_fit_taubinSVD": _circle_fit("taubinSVD"),
    "circle_fit_hyperLSQ": _circle_fit("hyperLSQ"),
    "numpy_kasa_loop": loop_fit_numpy_kasa,
    "scipy_least_squares": loop_fit_geometric,
}
"""Per-fit peers: name -> ``fit(points (n, 3)) -> (centre (3,), radius)``."""


PEERS = {
    BATCH_KASA: "numpy batch Kasa written for speed: contiguous components (3, n, N), row sums, batched eigh of "
                "the 3x3 scatter, 2x2 normal equations; no einsum, no strided views, no screening",
    STRIDED_KASA: "the bench's earlier numpy batch Kasa: einsum scatter and projection, strided views uv[..., 0]",
    "skimage_CircleModel": "per-fit loop: SVD plane + scikit-image 0.26 CircleModel.from_estimate",
    "circle_fit_taubinSVD": "per-fit loop: SVD plane + circle-fit 0.2.1 taubinSVD",
    "circle_fit_hyperLSQ": "per-fit loop: SVD plane + circle-fit 0.2.1 hyperLSQ",
    "numpy_kasa_loop": "per-fit loop: SVD plane + numpy lstsq Kasa",
    "scipy_least_squares": "per-fit loop: SVD plane + scipy.optimize.least_squares (LM) on geometric residuals",
}
"""Every peer of the bench with what it is (the compiled rows, where numba is installed, are added by
:func:`compiled_fits`)."""




# ----------------------------------------------------------------------------------------------
# robustness: the figures of issue 12 (noise-free short arcs, collinear sets, one singular member)


def _rotations(rng, batch):
    q, r = np.linalg.qr(rng.normal(size=(batch, 3, 3)))
    return q * np.sign(np.diagonal(r, axis1=-2, axis2=-1))[:, None, :]


def arc_sets(span_deg: float, batch: int, n: int = 4, radius: float = 125.0, offset: Any = (250.0, 250.0, 120.0),
             seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free points on arcs of ``span_deg`` degrees (random planes and start angles), their
    true centres ``offset`` (mm): ``(points (batch, n, 3), centres (batch, 3))``."""
    rng = np.random.default_rng(seed)
    q = _rotations(rng, batch)
    t = np.deg2rad(span_deg) * np.linspace(0.0, 1.0, n)[None] + rng.uniform(0, 2 * np.pi, (batch, 1))
    centre = np.broadcast_to(np.asarray(offset, float), (batch, 3))
    pts = centre[:, None] + radius * (np.cos(t)[..., None] * q[:, None, :, 0] + np.sin(t)[..., None] * q[:, None, :, 1])
    return pts, np.array(centre)


def line_sets(offset: float, batch: int, n: int = 4, seed: int = 2) -> np.ndarray:
    """Points on random lines (spread about 1000 mm, anywhere within 1 m of the origin), each moved
    ``+-offset`` mm (random signs) across the line: exactly collinear for ``offset = 0``."""
    rng = np.random.default_rng(seed)
    q = _rotations(rng, batch)
    t = rng.uniform(-500.0, 500.0, (batch, n))
    side = offset * rng.choice([-1.0, 1.0], (batch, n))
    return (rng.uniform(-1e3, 1e3, (batch, 1, 3)) + t[..., None] * q[:, None, :, 0]
            + side[..., None] * q[:, None, :, 1])


def robustness(batch: int = 1000, radius: float = 125.0) -> _Figures:
    """Per estimator: worst unflagged centre error (mm) and number of unflagged members off by more
    than 1e-4 R on noise-free arcs of 1, 0.1 and 0.01 degree; unflagged members among exactly
    collinear sets and near-collinear sets (offsets 1e-12 and 1e-6 mm) and how many of those the
    reference (:func:`rotref.circle.degeneracy`) refuses that the estimator flags with the same
    reason; and the members fitted when one of ``batch`` noisy arcs of 60 degrees (0.01 mm, so that
    the sphere of eq. 2 is determined) is collinear."""
    from rotref.circle import degeneracy
    from rotref.estimators import ESTIMATORS

    out: _Figures = {}
    arcs = {s: arc_sets(s, batch) for s in (1.0, 0.1, 0.01)}
    lines = {o: line_sets(o, batch) for o in (0.0, 1e-12, 1e-6)}
    refused = {o: degeneracy(p) for o, p in lines.items()}
    one_bad, _ = arc_sets(60.0, batch)
    one_bad = one_bad + 0.01 * np.random.default_rng(3).normal(size=one_bad.shape)  # not coplanar
    one_bad[batch // 2] = np.linspace([0.0, 0.0, 0.0], [3.0, 1.0, 2.0], one_bad.shape[1])
    for name, fn in ESTIMATORS.items():
        res: dict[str, dict[str, float | str | None]] = {}
        for span, (pts, centre) in arcs.items():
            c, _, why = fn(pts)
            err = np.linalg.norm(c - centre, axis=-1)[why == ""]
            res[f"arc {span:g} deg"] = {"unflagged": int(err.size),
                                        "max_error_mm": float(err.max()) if err.size else None,
                                        "unflagged_off_1e-4_R": int((err > 1e-4 * radius).sum())}
        for off, pts in lines.items():
            _, _, why = fn(pts)
            ref = refused[off] != ""
            res[f"line offset {off:g} mm"] = {"unflagged": int((why == "").sum()), "refused_by_reference": int(ref.sum()),
                                              "flagged_with_same_reason": int((why[ref] == refused[off][ref]).sum())}
        try:
            _, _, why = fn(one_bad)
            res["one singular member"] = {"fitted": int((why == "").sum()), "of": batch}
        except Exception as exc:  # the figure of the issue: the whole batch failed
            res["one singular member"] = {"fitted": 0, "of": batch, "error": type(exc).__name__}
        out[name] = res
    return out


def compiled_fits() -> dict[str, tuple[str, _Fit]]:
    """The compiled limit where numba is installed: name (``numba_<estimator>_<k>t``) -> (the
    estimator it twins, batch fit on ``k`` threads); empty without numba."""
    try:
        from rotref import _compiled
    except ImportError:
        return {}

    def on(threads: int, fit: Callable[[np.ndarray], Any]) -> _Fit:
        def call(points: np.ndarray) -> Any:
            _compiled.set_threads(threads)
            return fit(points)
        return call

    return {f"numba_{name}_{k}t": (name, on(k, getattr(_compiled, name))) for name in COMPILED
            for k in COMPILED_THREADS}


def compiled_agreement(sets: int = 2000, ns: Sequence[int] = (3, 4, 17, 64)) -> dict[str, Any]:
    """Largest differences (mm) between each compiled twin and its rotref estimator on the bench's
    points (and the count of differing reasons); ``{}`` without numba."""
    from rotref.estimators import ESTIMATORS

    try:
        from rotref import _compiled
    except ImportError:
        return {}
    out: dict[str, Any] = {}
    for name in COMPILED:
        worst_c = worst_r = 0.0
        differ = 0
        for n in ns:
            pts = bench_points(sets, n)
            c0, r0, why0 = ESTIMATORS[name](pts)
            c1, r1, codes = getattr(_compiled, name)(pts)
            ok = why0 == ""
            worst_c = max(worst_c, float(np.abs(c1 - c0)[ok].max(initial=0.0)))
            worst_r = max(worst_r, float(np.abs(r1 - r0)[ok].max(initial=0.0)))
            differ += int((_compiled.reasons_of(codes) != why0).sum())
        out[name] = {"max_centre_diff_mm": worst_c, "max_radius_diff_mm": worst_r, "reasons_differ": differ,
                     "ns": [int(n) for n in ns], "sets": int(sets)}
    return out


# ----------------------------------------------------------------------------------------------
# timing


CALLS_PER_ROUND = 3
"""Consecutive calls of a batch method per timing round, of which the best counts (see the module
docstring)."""


def time_batch(fn: Callable[[np.ndarray], Any], points: np.ndarray, repeat: int = 3) -> float:
    """Best wall time (s) of ``fn(points)`` over ``repeat`` calls."""
    best = np.inf
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        fn(points)
        best = min(best, time.perf_counter() - t0)
    return best


def time_loop(fit_one: Callable[[np.ndarray], Any], points: np.ndarray) -> float:
    """Wall time (s) of ``fit_one`` called on each member of ``points`` in a Python loop."""
    t0 = time.perf_counter()
    for member in points:
        fit_one(member)
    return time.perf_counter() - t0


def _peak_bytes(fn: _Fit, points: np.ndarray) -> int:
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        fn(points)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return int(peak)


def _marginal_memory(fn: _Fit, n: int) -> float:
    """Bytes held per extra input byte once a batch spans several of the flagging faces' chunks:
    ``(peak(4 c) - peak(2 c)) / (input(4 c) - input(2 c))`` with ``c`` the members of one chunk
    (:func:`rotref.fits.frame.in_chunks`). This is what each further circle costs (the outputs, the
    validated copy); the peak of a batch of one chunk or less (``peak_per_input``) is that chunk's
    working set, a fixed cost that does not grow with the batch."""
    from rotref.fits.frame import chunk_members

    c = chunk_members(n)
    small, large = bench_points(2 * c, n), bench_points(4 * c, n)
    return (_peak_bytes(fn, large) - _peak_bytes(fn, small)) / (large.nbytes - small.nbytes)


def _blas() -> list[dict[str, Any]]:
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return []
    keep = ("user_api", "internal_api", "version", "architecture", "threading_layer", "num_threads")
    return [{k: lib.get(k) for k in keep} | {"library": os.path.basename(str(lib.get("filepath", "")))}
            for lib in threadpool_info()]


def machine_info() -> dict:
    """Python, numpy, numba and machine description, the load, the BLAS thread variables and what
    threadpoolctl reports (library, kernel architecture, thread count), for the benchmark's context."""
    try:
        import numba
        numba_version: str | None = numba.__version__
        numba_threads: int | None = int(getattr(numba.config, "NUMBA_NUM_THREADS"))
    except ImportError:
        numba_version, numba_threads = None, None
    return {"python": platform.python_version(), "numpy": np.__version__, "numba": numba_version,
            "numba threads available": numba_threads, "machine": platform.machine(),
            "processor": platform.processor() or "n/a", "system": platform.system(),
            "cpus visible": os.cpu_count(), "load average (1 min)": float(os.getloadavg()[0])
            if hasattr(os, "getloadavg") else None,
            "BLAS threads": {k: os.environ.get(k, "unset") for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                                                      "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")},
            "threadpoolctl": _blas()}


def _rounds(batch_fns: Mapping[str, _Fit], loop_fns: Mapping[str, _Fit], pts: np.ndarray, m: int, repeat: int,
            say: Callable[[str], None], label: str) -> dict[str, list[float]]:
    """Wall times per round of every batch function on ``pts`` and every loop on ``pts[:m]``: one
    warm-up call each on a few members, then ``repeat`` interleaved rounds (each round times every
    method in the same order: a batch method by its best of :data:`CALLS_PER_ROUND` consecutive calls,
    a loop once)."""
    times: dict[str, list[float]] = {k: [] for k in list(batch_fns) + list(loop_fns)}
    for fn in batch_fns.values():
        fn(pts[:_WARM])
    for fit in loop_fns.values():
        time_loop(fit, pts[:2])
    for rnd in range(max(1, repeat)):
        say(f"{label}: round {rnd + 1} of {repeat}")
        for k, fn in batch_fns.items():
            times[k].append(time_batch(fn, pts, CALLS_PER_ROUND))
        for k, fit in loop_fns.items():
            times[k].append(time_loop(fit, pts[:m]))
    return times


def _spread(values: Any) -> tuple[float, float, float]:
    a = np.asarray(values, dtype=float)
    return float(np.median(a)), float(a.min()), float(a.max())


def _rows(batch_fns: Mapping[str, _Fit], loop_fns: Mapping[str, _Fit], limits: Mapping[str, str],
          pts: np.ndarray, m: int, repeat: int, say: Callable[[str], None], label: str,
          memory: bool) -> list[_Row]:
    """Rows of one (n, batch size): rates and within-round ratios with their spreads (see the module
    docstring); ``limits``: method -> the compiled row it is compared with."""
    times = _rounds(batch_fns, loop_fns, pts, m, repeat, say, label)
    n, size = int(pts.shape[1]), int(len(pts))
    rates = {k: np.array([(size if k in batch_fns else m) / t for t in ts]) for k, ts in times.items()}
    rows: list[_Row] = []
    for k, r in rates.items():
        batch = k in batch_fns
        kind = "loop" if not batch else ("compiled" if k.startswith("numba_") else "batch")
        med, lo, hi = _spread(r)
        row: _Row = {"method": k, "peer": kind != "batch" or k in (BATCH_KASA, STRIDED_KASA), "kind": kind, "n": n,
                     "circles": size, "rounds": len(r), "fits_per_s": med, "fits_per_s_min": lo, "fits_per_s_max": hi,
                     "peak_mib": None, "peak_per_input": None, "peak_per_input_marginal": None}
        if batch and memory and kind == "batch":
            peak = _peak_bytes(batch_fns[k], pts)
            row["peak_mib"], row["peak_per_input"] = peak / 2**20, peak / pts.nbytes
            row["peak_per_input_marginal"] = _marginal_memory(batch_fns[k], n)
        med, lo, hi = _spread(r / rates[BATCH_KASA])
        row["ratio_to_numpy_batch_kasa"], row["ratio_to_numpy_batch_kasa_min"] = med, lo
        row["ratio_to_numpy_batch_kasa_max"] = hi
        lim = limits.get(k)
        row["limit"] = lim
        if lim is not None and lim in rates and kind != "loop":
            med, lo, hi = _spread(r / rates[lim])
            row["ratio_to_limit"], row["ratio_to_limit_min"], row["ratio_to_limit_max"] = med, lo, hi
        else:
            row["limit"] = None
            row["ratio_to_limit"] = row["ratio_to_limit_min"] = row["ratio_to_limit_max"] = None
        rows.append(row)
    return rows


def run(ns: Sequence[int] = DEFAULT_NS, sizes: Sequence[int] = DEFAULT_SIZES,
        estimators: Sequence[str] | None = None, loop_subset: int = 100, repeat: int = 5,
        progress: Callable[[str], None] | None = None, robust_sets: int = 1000,
        max_points: int = DEFAULT_MAX_POINTS, compiled: bool = True, chains: bool = True) -> dict:
    """The benchmark document (see the module docstring); ``progress(msg)`` is called before each step.
    ``chains=False`` leaves out the simulated chains (:func:`chain_bench`, the ``chains`` entry)."""
    from rotref.estimators import ESTIMATORS

    names = list(ESTIMATORS) if estimators is None else list(estimators)
    unknown = [x for x in names if x not in ESTIMATORS]
    if unknown:
        raise ValueError(f"unknown estimator(s) {', '.join(unknown)}; choose from {', '.join(ESTIMATORS)}")
    say = progress or (lambda msg: None)
    started = time.perf_counter()
    twins = compiled_fits() if compiled else {}
    one_thread = {est: k for k, (est, _) in twins.items() if k.endswith(f"_{COMPILED_THREADS[0]}t")}
    fallback = one_thread.get("kasa")
    limits: dict[str, str] = {}
    for name in names:
        lim = one_thread.get(name, fallback)
        if lim is not None:
            limits[name] = lim
    for peer in (BATCH_KASA, STRIDED_KASA):
        if fallback is not None:
            limits[peer] = fallback
    for k, (est, _) in twins.items():
        limits[k] = one_thread[est]
    batch_fns: dict[str, _Fit] = ({name: ESTIMATORS[name] for name in names}
                                  | {BATCH_KASA: numpy_batch_kasa, STRIDED_KASA: numpy_batch_kasa_strided}
                                  | {k: fn for k, (_, fn) in twins.items()})
    rows: list[_Row] = []
    first = int(sizes[0])
    for size in sizes:
        for n in ns:
            circles = int(size) if int(size) == first else max(1, min(int(size), int(max_points) // int(n)))
            pts = bench_points(circles, int(n))
            loops = LOOP_PEERS if int(size) == first else {}
            rows += _rows(batch_fns, loops, limits, pts, min(int(loop_subset), circles), repeat, say,
                          f"n={n}, {circles} circles", memory=int(size) == first)
    ratios = {}
    for n in ns:
        at = [r for r in rows if r["n"] == n and r["circles"] == first]
        entry: dict[str, Any] = {
            "to_numpy_batch_kasa": {r["method"]: r["ratio_to_numpy_batch_kasa"] for r in at},
            "to_limit": {r["method"]: r["ratio_to_limit"] for r in at if r["ratio_to_limit"] is not None},
        }
        loops_at = [r for r in at if r["kind"] == "loop"]
        if loops_at:
            best_loop = max(loops_at, key=lambda r: r["fits_per_s"])
            entry["fastest_loop"] = best_loop["method"]
            entry["to_fastest_loop"] = {r["method"]: float(r["fits_per_s"] / best_loop["fits_per_s"])
                                        for r in at if not r["peer"]}
        ratios[str(n)] = entry
    memory = {name: {str(r["n"]): r["peak_per_input"] for r in rows if r["method"] == name
                     and r["peak_per_input"] is not None} for name in list(names) + [BATCH_KASA, STRIDED_KASA]}
    marginal = {name: {str(r["n"]): r["peak_per_input_marginal"] for r in rows if r["method"] == name
                       and r["peak_per_input_marginal"] is not None} for name in list(names) + [BATCH_KASA, STRIDED_KASA]}
    peers = dict(PEERS) | {k: f"compiled limit: numba twin of rotref's {est} (same screening and arithmetic), "
                              f"{k.rsplit('_', 1)[1][:-1]} thread(s)" for k, (est, _) in twins.items()}
    doc: dict[str, Any] = {"machine": machine_info(),
           "config": {"ns": [int(n) for n in ns], "sizes": [int(s) for s in sizes], "circles": first,
                      "max_points": int(max_points), "loop_subset": int(loop_subset), "repeat": int(repeat),
                      "warm_up_members": _WARM,
                      "points": "radius 125 mm, 90 degree arc, tilted plane, 1 mm noise, seed 20211004"},
           "peers": peers, "rows": rows, "ratios": ratios, "memory": memory, "memory_marginal": marginal,
           "compiled_agreement": compiled_agreement() if twins else {},
           "robustness": robustness(int(robust_sets))}
    if chains:
        doc["chains"] = chain_bench(trials=max(first, 100), loop_trials=min(int(loop_subset), 30), repeat=repeat)
    doc["machine"]["load average (1 min) at the end"] = float(os.getloadavg()[0]) if hasattr(os, "getloadavg") else None
    doc["machine"]["bench wall time (s)"] = float(time.perf_counter() - started)
    return doc


def ratio_table(doc: Mapping[str, Any], key: str = "ratio_to_numpy_batch_kasa", circles: int | None = None) -> Any:
    """A bench document's ratios ``key`` (``'ratio_to_numpy_batch_kasa'`` or ``'ratio_to_limit'``) as
    a pandas DataFrame, methods (rows) by ``n`` (columns), each cell ``'median (min-max)'`` over the
    rounds, at batch size ``circles`` (default the first; a later size's capped rows: their own count)."""
    import pandas as pd

    first = int(doc["config"]["circles"])
    cap = int(doc["config"].get("max_points", 1 << 62))
    want = first if circles is None else int(circles)
    cells: dict[str, dict[int, str]] = {}
    for r in doc["rows"]:
        if r["circles"] != (want if want == first else min(want, cap // r["n"])) or r.get(key) is None:
            continue
        cells.setdefault(r["method"], {})[r["n"]] = f"{r[key]:.2f} ({r[key + '_min']:.2f}-{r[key + '_max']:.2f})"
    return pd.DataFrame(cells).T.rename_axis("method").rename_axis("n", axis=1)


def blas_summary(machine: Mapping[str, Any]) -> str:
    """One line of what threadpoolctl reported in a bench document's ``machine``."""
    libs = machine.get("threadpoolctl") or []
    return "; ".join(f"{lib.get('internal_api')} {lib.get('version')} ({lib.get('architecture')} kernel, "
                     f"{lib.get('num_threads')} threads, {lib.get('library')})" for lib in libs) or "not reported"


def _table(doc: Mapping[str, Any]) -> str:
    head = (f"{'method':<28} {'kind':<8} {'n':>4} {'circles':>7} {'fits/s (min-max)':>27} "
            f"{'/numpy Kasa (min-max)':>22} {'/limit (min-max)':>20} {'mem/in':>6}")
    lines = [head, "-" * len(head)]
    for r in doc["rows"]:
        mem = "" if r["peak_per_input"] is None else f"{r['peak_per_input']:.1f}"
        lim = "" if r["ratio_to_limit"] is None else (f"{r['ratio_to_limit']:.2f} ({r['ratio_to_limit_min']:.2f}-"
                                                     f"{r['ratio_to_limit_max']:.2f})")
        lines.append(f"{r['method']:<28} {r['kind']:<8} {r['n']:>4d} {r['circles']:>7d} "
                     f"{r['fits_per_s']:>9.3g} ({r['fits_per_s_min']:.3g}-{r['fits_per_s_max']:.3g}) "
                     f"{r['ratio_to_numpy_batch_kasa']:>8.2f} ({r['ratio_to_numpy_batch_kasa_min']:.2f}-"
                     f"{r['ratio_to_numpy_batch_kasa_max']:.2f}) {lim:>20} {mem:>6}")
    lines.append(f"limit: the one-thread compiled twin of the estimator (numba_kasa_1t for those without one); "
                 f"wall time {doc['machine']['bench wall time (s)']:.0f} s, load {doc['machine']['load average (1 min)']:.1f}"
                 f" -> {doc['machine']['load average (1 min) at the end']:.1f}")
    if "chains" in doc:  # the simulated measurement (chain_bench)
        c = doc["chains"]
        lines.append(f"complete simulated chains (rotref.simulate, n={c['n']}): {c['batched_chains_per_s']:.4g}/s "
                     f"batched, {c['pool_chains_per_s']:.4g}/s in {c['pool_processes']} processes, "
                     f"{c['loop_chains_per_s']:.3g}/s one trial at a time")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# command line


def _positive_int(text: str) -> int:
    try:
        number = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if not (np.isfinite(number) and number >= 1 and number == int(number)):
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    if number > MAX_SIZE:
        raise argparse.ArgumentTypeError(f"at most {MAX_SIZE:.0e} circles per batch, got {text!r}")
    return int(number)


def _points_per_circle(text: str) -> int:
    n = _positive_int(text)
    if n < 3:
        raise argparse.ArgumentTypeError(f"points per circle must be at least 3, got {text!r}")
    return n


def main(argv: list[str] | None = None) -> int:
    """Command line entry point of ``python -m rotref bench``."""
    from rotref._cli import Progress, add_quiet

    parser = ArgumentParser(prog="python -m rotref bench",
                            description="Fits per second of each batch estimator against a numpy batch Kasa "
                                        "and per-fit loops of scikit-image, circle-fit,\nnumpy and scipy, in the "
                                        "same run on the same inputs, with the compiled limit (numba) where\n"
                                        "installed; median (min-max) over interleaved rounds; cost against n at two "
                                        "batch sizes, peak memory.",
                            examples=("python -m rotref bench                              # table",
                                      "python -m rotref bench --json --out data/bench.json  # the committed run",
                                      "python -m rotref bench --ns 4 16 --sizes 1000 --estimators kasa --repeat 3"),
                            exit_codes={0: "benchmarked", 2: "bad option, e.g. an unknown estimator "
                                                             "(one line on stderr)"})
    parser.add_argument("--json", action="store_true", help="print the document as JSON")
    parser.add_argument("--out", default=None, help="also write the JSON document to this file")
    parser.add_argument("--ns", nargs="+", type=_points_per_circle, default=list(DEFAULT_NS),
                        help="points per circle, default " + " ".join(map(str, DEFAULT_NS)))
    parser.add_argument("--sizes", nargs="+", type=_positive_int, default=list(DEFAULT_SIZES),
                        help="batch sizes of the n sweep (the loops and memory at the first), default 10000 100000")
    parser.add_argument("--max-points", type=int, default=DEFAULT_MAX_POINTS,
                        help=f"points per batch of the later sizes at most (fewer circles at large n), "
                             f"default {DEFAULT_MAX_POINTS:.2g}")
    parser.add_argument("--no-compiled", action="store_true", help="leave out the compiled (numba) limit")
    parser.add_argument("--no-chains", action="store_true", help="leave out the simulated chains (rotref.simulate)")
    parser.add_argument("--estimators", nargs="+", default=None, help="subset of the estimators")
    parser.add_argument("--loop-subset", type=_positive_int, default=100,
                        help="circles each per-fit loop is timed on (rate extrapolated), default 100")
    parser.add_argument("--repeat", type=_positive_int, default=5,
                        help="interleaved timing rounds (median, min and max reported), default 5")
    parser.add_argument("--robust-sets", type=_positive_int, default=1000,
                        help="point sets per case of the robustness figures, default 1000")
    add_quiet(parser)
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    progress = Progress("rotref bench", quiet=args.quiet)
    if args.estimators is not None:
        from rotref.estimators import ESTIMATORS
        unknown = [x for x in args.estimators if x not in ESTIMATORS]
        if unknown:
            parser.error(f"unknown estimator(s) {', '.join(unknown)}; choose from {', '.join(ESTIMATORS)}")
    doc = run(args.ns, args.sizes, args.estimators, args.loop_subset, args.repeat, progress.say,
              args.robust_sets, max(1, args.max_points), not args.no_compiled, not args.no_chains)
    text = json.dumps(doc, indent=1)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    print(text if args.json else _table(doc) + "\n(loop rates measured on a subset and extrapolated)")
    return 0


# ----------------------------------------------------------------------------------------------
# the whole simulated measurement (rotref.simulate, issue 21)


def _chain_task(task: Any) -> int:
    """The chain of a :class:`rotref.simulate.Task` without the estimators (in chunks like
    :func:`rotref.simulate.run_task`, from the task's own generator): the number of trials run."""
    from rotref import simulate

    setup = simulate.configuration(task.experiment)
    rng = np.random.default_rng(np.random.SeedSequence(task.seed))
    left = task.trials
    while left > 0:
        simulate.simulate(setup, task.knobs, min(left, simulate.CHUNK), rng)
        left -= min(left, simulate.CHUNK)
    return int(task.trials)


def _task_cpu(task: Any, complete: bool) -> float:
    """Run one task, complete (:func:`rotref.simulate.run_task`, as the sweep's pool does) or its chain
    alone (:func:`_chain_task`): the CPU seconds of this process it took (:func:`time.process_time`)."""
    from rotref import simulate

    t0 = time.process_time()
    if complete:
        simulate.run_task(task)
    else:
        _chain_task(task)
    return time.process_time() - t0


def _rates(run: Callable[[], float], trials: int, repeat: int) -> tuple[float, float]:
    """Best-of-``repeat`` trials per wall-clock second of ``run()`` (which returns the CPU seconds it
    used), and the trials per CPU second of that best run."""
    best, cpu = float("inf"), float("inf")
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        used = run()
        wall = time.perf_counter() - t0
        if wall < best:
            best, cpu = wall, used
    return trials / best, trials / cpu


def chain_bench(trials: int = 10000, loop_trials: int = 30, n: int = 4, repeat: int = 3, processes: int = 2,
                experiment: str = "verification") -> dict[str, Any]:
    """Simulated measurements per second (:mod:`rotref.simulate`) at 0.5 px and ``n`` points, the chain
    alone (project, noise, resect both photos, intersect, propagate the covariance) and complete (the
    chain and every estimator of :data:`rotref.simulate.ESTIMATOR_NAMES`, the two optimal fits
    included, summarised as a sweep cell is).

    The work is the sweep's: independent seeded tasks (:class:`rotref.simulate.Task`, at most
    :data:`rotref.simulate.CHUNK` trials each, about ``trials`` in all, a multiple of ``processes``
    tasks), each run by :func:`rotref.simulate.run_task`. ``batched``: every task in this process, one
    after another; ``pool``: the same tasks in a local pool of ``processes`` spawned processes (as the
    sweep runs them; warmed first, start-up not counted); ``loop``: the same code one trial at a time
    (:func:`rotref.simulate.trial_loop`) on ``loop_trials`` trials. Best of ``repeat`` each, in trials
    per wall-clock second (what the machine gave: other work slows them; the 1-minute load average is
    recorded before and after) and, ``*_cpu``, per CPU second of the processes that ran them times the
    number of processes (the rate on cores of their own).
    """
    import math
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from rotref import simulate

    knobs = simulate.Knobs(sigma_px=0.5, n=n)
    workers = max(1, processes)
    per_task = max(1, min(simulate.CHUNK, math.ceil(trials / workers)))
    count = workers * max(1, math.ceil(trials / (workers * per_task)))
    tasks = [simulate.Task(experiment, knobs, per_task, 2100000 + i) for i in range(count)]
    total = per_task * count
    load = [float(os.getloadavg()[0])] if hasattr(os, "getloadavg") else []
    out: dict[str, Any] = {"experiment": experiment, "n": int(n), "sigma_px": 0.5, "trials": int(total),
                           "tasks": int(count), "trials_per_task": int(per_task), "repeat": int(repeat),
                           "pool_processes": int(processes), "loop_trials": int(loop_trials)}
    _task_cpu(simulate.Task(experiment, knobs, 50, 0), True)  # the configuration and first calls not counted
    for key, complete in (("chain_alone", False), ("complete", True)):
        batched, batched_cpu = _rates(lambda: sum(_task_cpu(t, complete) for t in tasks), total, repeat)
        out[key] = {"batched_per_s": float(batched), "batched_per_s_cpu": float(batched_cpu),
                    "pool_per_s": 0.0, "pool_per_s_cpu": 0.0}
    if processes > 0:  # 0: no pool (its rates then read 0)
        with ProcessPoolExecutor(max_workers=processes, mp_context=multiprocessing.get_context("spawn")) as pool:
            warm = [simulate.Task(experiment, knobs, 50, i) for i in range(2 * processes)]
            list(pool.map(_task_cpu, warm, [True] * len(warm)))
            for key, complete in (("chain_alone", False), ("complete", True)):
                rate, cpu = _rates(lambda: sum(pool.map(_task_cpu, tasks, [complete] * count)), total, repeat)
                out[key].update(pool_per_s=float(rate), pool_per_s_cpu=float(cpu * processes))
    setup = simulate.configuration(experiment)
    for key, complete in (("chain_alone", False), ("complete", True)):
        def loop() -> float:
            t0 = time.process_time()
            simulate.trial_loop(setup, knobs, loop_trials, np.random.default_rng(0), estimators=complete)
            return time.process_time() - t0
        out[key]["loop_per_s"], out[key]["loop_per_s_cpu"] = (float(x) for x in _rates(loop, loop_trials, 1))
    if hasattr(os, "getloadavg"):
        load.append(float(os.getloadavg()[0]))
    c = out["complete"]
    out.update(batched_chains_per_s=c["batched_per_s"], pool_chains_per_s=c["pool_per_s"],
               loop_chains_per_s=c["loop_per_s"], batched_over_loop=c["batched_per_s"] / c["loop_per_s"],
               load_average_1min=load)
    return out

"""``python -m rotref bench``: fits per second of every batch estimator against the strongest peers.

What is timed (same run, same seeded inputs: radius 125 mm, 90 degree arc, tilted plane, 1 mm noise)
----------------------------------------------------------------------------------------------------
* **project** (``kind='batch'``): one call of ``rotref.estimators.ESTIMATORS[name]`` on ``(N, n, 3)``
  points, the full 3D pipeline (input checks, degeneracy screening, plane, circle, mapping back).
* **numpy batch Kasa** (peer, ``kind='batch'``): :func:`numpy_batch_kasa`, a hand-vectorised numpy
  Kasa fit of the same batch (batched ``eigh`` of the 3x3 scatter for the plane, then the 2x2 normal
  equations in it), no screening: what a numpy user would write for speed.
* **per-fit loops** (peers, ``kind='loop'``): a Python loop over the circles, each fit an SVD plane
  and a 2D fit by scikit-image ``CircleModel.from_estimate`` (0.26; an algebraic, Kasa-type fit),
  circle-fit ``taubinSVD`` / ``hyperLSQ`` (0.2.1), a plain numpy Kasa, or
  :func:`scipy.optimize.least_squares` on the geometric residuals. A loop is timed on
  ``--loop-subset`` circles and its rate extrapolated (a per-fit loop costs the same per fit at any
  batch size).
* every method is timed in ``--repeat`` interleaved rounds (each round times each method once) and
  its best time kept, so that a burst of load on a shared machine does not favour one of them.
* **peak memory**: :mod:`tracemalloc` peak (MiB) of one extra batch call (numpy reports its buffers
  to tracemalloc); timing runs are made without tracing.

The cost is measured against ``n`` (``--ns``, points per circle, at ``--circles`` circles) and against
the batch size (``--sizes``, at 4 points, for the project's paper methods and Kasa and the numpy
batch Kasa). Every row carries ``ratio_to_numpy_batch_kasa`` (its rate over the numpy batch Kasa's
at the same ``n`` and batch size; loops: at the ``n`` sweep's batch size).

``--json`` prints one document: ``machine``, ``config``, ``peers`` (name -> what it is), ``rows``,
``ratios`` (per ``n``: every method's rate over the numpy batch Kasa's, and the project's rates
over the fastest per-fit loop's) and ``robustness`` (:func:`robustness`: accuracy and verdicts on
noise-free short arcs and (near-)collinear sets); otherwise a table. ``--out FILE`` also writes the JSON there
(``data/bench.json`` is the committed measurement the Monte Carlo chapter shows).
Timings are never asserted by tests: they depend on the machine and its load. On a shared machine
run it with ``OPENBLAS_NUM_THREADS=1`` (recorded under ``machine``): per-fit LAPACK calls with
more threads than free cores slow the loops down by an order of magnitude.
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
           "numpy_batch_kasa", "LOOP_PEERS", "PEERS", "run", "machine_info", "robustness", "arc_sets",
           "line_sets", "chain_bench"]

DEFAULT_NS = (4, 16, 64, 256)
DEFAULT_CIRCLES = 2000
DEFAULT_SIZES = (1000, 10000)
SWEEP_ESTIMATORS = ("paper_classical", "paper_equal_weight", "paper_equal_weight_eq6", "kasa", "geometric")
MAX_SIZE = 1_000_000  # Pratt and Hyper need about 1.7 GiB of working arrays at this size
BATCH_KASA = "numpy_batch_kasa"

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
    fits_per_s: float
    peak_mib: float | None
    ratio_to_numpy_batch_kasa: NotRequired[float]


def bench_points(size: int, n: int = 4, seed: int = 20211004) -> np.ndarray:
    """Seeded ``(size, n, 3)`` points: radius 125 mm, 90 degree arc, tilted plane, 1 mm noise."""
    from rotref.crb import arc_angles, sample_arc_points

    rng = np.random.default_rng(seed)
    return sample_arc_points(125.0, arc_angles(np.pi / 2, n), 1.0, size, rng, centre=(250.0, 250.0, 120.0),
                             normal=(0.1, -0.2, 1.0))


# ----------------------------------------------------------------------------------------------
# peers


def numpy_batch_kasa(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hand-vectorised numpy Kasa fit of a batch ``(N, n, 3)``: the peer the project must beat.

    Plane: batched ``eigh`` of the 3x3 scatter of the centred points (normal = eigenvector of the
    smallest eigenvalue). Circle: Kasa in the plane, ``min sum (|x_k - c|^2 - R^2)^2``, as the 2x2
    normal equations of the centred coordinates. No input checks, no degeneracy screening.
    Returns centres (N, 3) and radii (N,) in mm.
    """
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
    BATCH_KASA: "hand-vectorised numpy batch Kasa (batched eigh of the 3x3 scatter, 2x2 normal equations)",
    "skimage_CircleModel": "per-fit loop: SVD plane + scikit-image 0.26 CircleModel.from_estimate",
    "circle_fit_taubinSVD": "per-fit loop: SVD plane + circle-fit 0.2.1 taubinSVD",
    "circle_fit_hyperLSQ": "per-fit loop: SVD plane + circle-fit 0.2.1 hyperLSQ",
    "numpy_kasa_loop": "per-fit loop: SVD plane + numpy lstsq Kasa",
    "scipy_least_squares": "per-fit loop: SVD plane + scipy.optimize.least_squares (LM) on geometric residuals",
}
"""Every peer of the bench with what it is."""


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


# ----------------------------------------------------------------------------------------------
# timing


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


def _peak_mib(fn: _Fit, points: np.ndarray) -> float:
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        fn(points)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak / 2**20


def machine_info() -> dict:
    """Python, numpy and machine description, for the benchmark's context."""
    return {"python": platform.python_version(), "numpy": np.__version__, "machine": platform.machine(),
            "processor": platform.processor() or "n/a", "system": platform.system(),
            "cpus visible": os.cpu_count(), "load average (1 min)": float(os.getloadavg()[0])
            if hasattr(os, "getloadavg") else None,
            "BLAS threads": {k: os.environ.get(k, "unset") for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}}


def _interleaved(batch_fns: Mapping[str, _Fit], loop_fns: Mapping[str, _Fit], pts: np.ndarray, m: int, repeat: int,
                 say: Callable[[str], None], label: str) -> dict[str, float]:
    """Best wall times of every batch function on ``pts`` and every loop on ``pts[:m]``, timed in
    ``repeat`` interleaved rounds (each round times every method once), so that a burst of load on a
    shared machine cannot favour one method over another."""
    best = {k: np.inf for k in list(batch_fns) + list(loop_fns)}
    for fit in loop_fns.values():
        time_loop(fit, pts[:2])  # warm-up: imports and first-call costs are not timed
    for rnd in range(max(1, repeat)):
        say(f"{label}: round {rnd + 1} of {repeat}")
        for k, fn in batch_fns.items():
            best[k] = min(best[k], time_batch(fn, pts, 1))
        for k, fit in loop_fns.items():
            best[k] = min(best[k], time_loop(fit, pts[:m]))
    return best


def _rows(batch_fns: Mapping[str, _Fit], loop_fns: Mapping[str, _Fit], pts: np.ndarray, m: int, repeat: int,
          say: Callable[[str], None], label: str) -> list[_Row]:
    best = _interleaved(batch_fns, loop_fns, pts, m, repeat, say, label)
    n, size = int(pts.shape[1]), int(len(pts))
    rows: list[_Row] = []
    for k, fn in batch_fns.items():
        rows.append({"method": k, "peer": k == BATCH_KASA, "kind": "batch", "n": n, "circles": size,
                     "fits_per_s": float(size / best[k]), "peak_mib": float(_peak_mib(fn, pts))})
    for k in loop_fns:
        rows.append({"method": k, "peer": True, "kind": "loop", "n": n, "circles": size,
                     "fits_per_s": float(m / best[k]), "peak_mib": None})
    return rows


def run(ns: Sequence[int] = DEFAULT_NS, circles: int = DEFAULT_CIRCLES, sizes: Sequence[int] = DEFAULT_SIZES,
        estimators: Sequence[str] | None = None, loop_subset: int = 100, repeat: int = 3,
        progress: Callable[[str], None] | None = None, robust_sets: int = 1000) -> dict:
    """The benchmark document (see the module docstring); ``progress(msg)`` is called before each step."""
    from rotref.estimators import ESTIMATORS

    names = list(ESTIMATORS) if estimators is None else list(estimators)
    unknown = [x for x in names if x not in ESTIMATORS]
    if unknown:
        raise ValueError(f"unknown estimator(s) {', '.join(unknown)}; choose from {', '.join(ESTIMATORS)}")
    say = progress or (lambda msg: None)
    rows: list[_Row] = []
    for n in ns:
        pts = bench_points(int(circles), int(n))
        batch_fns = {name: ESTIMATORS[name] for name in names} | {BATCH_KASA: numpy_batch_kasa}
        rows += _rows(batch_fns, LOOP_PEERS, pts, min(int(loop_subset), len(pts)), repeat, say,
                      f"n={n}, {circles} circles")
    sweep = [x for x in names if x in SWEEP_ESTIMATORS]
    for size in sizes:
        if int(size) == int(circles) and 4 in ns:
            continue  # already measured by the n sweep
        pts = bench_points(int(size), 4)
        batch_fns = {name: ESTIMATORS[name] for name in sweep} | {BATCH_KASA: numpy_batch_kasa}
        rows += _rows(batch_fns, {}, pts, 0, repeat, say, f"n=4, {size} circles")
    ref = {(r["n"], r["circles"]): r["fits_per_s"] for r in rows if r["method"] == BATCH_KASA}
    for r in rows:
        r["ratio_to_numpy_batch_kasa"] = float(r["fits_per_s"] / ref[(r["n"], r["circles"])])
    ratios = {}
    for n in ns:
        at = [r for r in rows if r["n"] == n and r["circles"] == circles]
        best_loop = max((r for r in at if r["kind"] == "loop"), key=lambda r: r["fits_per_s"])
        ratios[str(n)] = {
            "to_numpy_batch_kasa": {r["method"]: r["ratio_to_numpy_batch_kasa"] for r in at},
            "fastest_loop": best_loop["method"],
            "to_fastest_loop": {r["method"]: float(r["fits_per_s"] / best_loop["fits_per_s"])
                                for r in at if not r["peer"]},
        }
    return {"machine": machine_info(),
            "config": {"ns": [int(n) for n in ns], "circles": int(circles), "sizes": [int(s) for s in sizes],
                       "loop_subset": int(loop_subset), "repeat": int(repeat),
                       "points": "radius 125 mm, 90 degree arc, tilted plane, 1 mm noise, seed 20211004"},
            "peers": dict(PEERS), "rows": rows, "ratios": ratios, "robustness": robustness(int(robust_sets)),
            "chains": chain_bench(trials=max(int(circles), 100), loop_trials=min(int(loop_subset), 30), repeat=repeat)}


def _table(doc: Mapping[str, Any]) -> str:
    head = (f"{'method':<24} {'kind':<5} {'n':>4} {'circles':>8} {'fits/s':>11} {'/batch Kasa':>11} "
            f"{'peak MiB':>9}")
    lines = [head, "-" * len(head)]
    for r in doc["rows"]:
        peak = "" if r["peak_mib"] is None else f"{r['peak_mib']:.1f}"
        lines.append(f"{r['method']:<24} {r['kind']:<5} {r['n']:>4d} {r['circles']:>8d} {r['fits_per_s']:>11.4g} "
                     f"{r['ratio_to_numpy_batch_kasa']:>11.3g} {peak:>9}")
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
    if n < 4:
        raise argparse.ArgumentTypeError(f"points per circle must be at least 4, got {text!r}")
    return n


def main(argv: list[str] | None = None) -> int:
    """Command line entry point of ``python -m rotref bench``."""
    from rotref._cli import Progress, add_quiet

    parser = ArgumentParser(prog="python -m rotref bench",
                            description="Fits per second of each batch estimator against a numpy batch Kasa "
                                        "and per-fit loops of scikit-image, circle-fit,\nnumpy and scipy, in the "
                                        "same run on the same inputs; cost against n and batch size, peak memory.",
                            examples=("python -m rotref bench                              # table",
                                      "python -m rotref bench --json --out data/bench.json  # the committed run",
                                      "python -m rotref bench --ns 4 16 --sizes 1000 --estimators kasa"),
                            exit_codes={0: "benchmarked", 2: "bad option, e.g. an unknown estimator "
                                                             "(one line on stderr)"})
    parser.add_argument("--json", action="store_true", help="print the document as JSON")
    parser.add_argument("--out", default=None, help="also write the JSON document to this file")
    parser.add_argument("--ns", nargs="+", type=_points_per_circle, default=list(DEFAULT_NS),
                        help="points per circle, default 4 16 64 256")
    parser.add_argument("--circles", type=_positive_int, default=DEFAULT_CIRCLES,
                        help=f"batch size of the n sweep, default {DEFAULT_CIRCLES}")
    parser.add_argument("--sizes", nargs="+", type=_positive_int, default=list(DEFAULT_SIZES),
                        help="batch sizes of the size sweep (4 points), default 1000 10000")
    parser.add_argument("--estimators", nargs="+", default=None, help="subset of the estimators")
    parser.add_argument("--loop-subset", type=_positive_int, default=100,
                        help="circles each per-fit loop is timed on (rate extrapolated), default 100")
    parser.add_argument("--repeat", type=_positive_int, default=3, help="batch timings, best kept")
    parser.add_argument("--robust-sets", type=_positive_int, default=1000,
                        help="point sets per case of the robustness figures, default 1000")
    add_quiet(parser)
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    progress = Progress("rotref bench", quiet=args.quiet)
    doc = run(args.ns, args.circles, args.sizes, args.estimators, args.loop_subset, args.repeat, progress.say,
              args.robust_sets)
    text = json.dumps(doc, indent=1)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    print(text if args.json else _table(doc) + "\n(loop rates measured on a subset and extrapolated)")
    return 0


# ----------------------------------------------------------------------------------------------
# the whole simulated measurement (rotref.simulate, issue 21)


def _timed_chains(experiment: str, trials: int, n: int, repeat: int) -> float:
    """Best-of-``repeat`` complete chains per second of one batched call (simulate + every estimator)."""
    from rotref import simulate

    setup = simulate.configuration(experiment)
    knobs = simulate.Knobs(sigma_px=0.5, n=n)
    best = float("inf")
    for k in range(repeat):
        rng = np.random.default_rng(k)
        t0 = time.perf_counter()
        simulate.estimate(simulate.simulate(setup, knobs, trials, rng))
        best = min(best, time.perf_counter() - t0)
    return trials / best


def chain_bench(trials: int = 10000, loop_trials: int = 30, n: int = 4, repeat: int = 3, processes: int = 2,
                experiment: str = "verification") -> dict[str, Any]:
    """Complete simulated measurements per second (:mod:`rotref.simulate`): project, noise, resect both
    photos, intersect, propagate the covariance, then every estimator of
    :data:`rotref.simulate.ESTIMATOR_NAMES` (the two optimal fits included), at 0.5 px and ``n`` points.

    ``batched``: one call on ``trials`` trials in this process (best of ``repeat``); ``pool``: the same
    in ``processes`` worker processes at once, their rates added (start-up not counted); ``loop``: the
    same code one trial at a time (:func:`rotref.simulate.trial_loop`) on ``loop_trials`` trials.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from rotref import simulate

    batched = _timed_chains(experiment, trials, n, repeat)
    with ProcessPoolExecutor(max_workers=processes, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_timed_chains, [experiment] * processes, [100] * processes, [n] * processes, [1] * processes))
        rates = list(pool.map(_timed_chains, [experiment] * processes, [trials] * processes, [n] * processes,
                              [repeat] * processes))
    setup = simulate.configuration(experiment)
    t0 = time.perf_counter()
    simulate.trial_loop(setup, simulate.Knobs(sigma_px=0.5, n=n), loop_trials, np.random.default_rng(0))
    loop = loop_trials / (time.perf_counter() - t0)
    return {"experiment": experiment, "n": int(n), "sigma_px": 0.5, "trials": int(trials),
            "batched_chains_per_s": float(batched), "pool_processes": int(processes),
            "pool_chains_per_s": float(sum(rates)), "loop_trials": int(loop_trials),
            "loop_chains_per_s": float(loop), "batched_over_loop": float(batched / loop)}

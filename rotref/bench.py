"""``python -m rotref bench``: fits per second of every batch estimator against a per-fit Python loop.

What is timed
-------------
* **batch**: one call of ``rotref.estimators.ESTIMATORS[name]`` on ``(N, 4, 3)`` points (the full 3D
  pipeline: input checks, per-member degeneracy screening, plane fit, circle fit, mapping back);
  best of ``--repeat`` calls.
* **loop**: what a typical user writes without a batch API, one fit per circle in a Python loop with
  :func:`scipy.optimize.least_squares`:

  - for the bisector estimators (``paper_equal_weight*``): SVD plane, the ``n - 1`` bisectors, and
    ``least_squares`` on the point's distances to them, then the eq.-7 radius;
  - for every other estimator: SVD plane, 2D coordinates, and ``least_squares`` (``method='lm'``) on
    the geometric residuals ``|q_k - c| - R`` from the centroid start.

  The loop is timed on the first ``--loop-subset`` circles (default 300) and its rate extrapolated
  to ``N``: a per-fit loop costs the same per fit at any ``N``.
* **peak memory**: :mod:`tracemalloc` peak (MiB) of one extra batch call (numpy reports its buffers
  to tracemalloc); timing runs are made without tracing.

``--json`` prints a list of ``{"estimator", "n", "batch_fits_per_s", "loop_fits_per_s", "ratio",
"peak_mib"}``; otherwise a table. Progress goes to stderr when it is a terminal. The circles are
seeded (radius 125 mm, 90 degree arc, 1 mm noise), so two runs time the same work.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tracemalloc

import numpy as np

from rotref._cli import ArgumentParser

__all__ = ["main", "bench_points", "time_batch", "time_loop", "loop_fit_geometric", "loop_fit_bisector",
           "run"]

DEFAULT_SIZES = (1000, 100000)
MAX_SIZE = 1_000_000  # Pratt and Hyper need about 1.7 GiB of working arrays at this size


def bench_points(size: int, n: int = 4, seed: int = 20211004) -> np.ndarray:
    """Seeded ``(size, n, 3)`` points: radius 125 mm, 90 degree arc, tilted plane, 1 mm noise."""
    from rotref.crb import arc_angles, sample_arc_points

    rng = np.random.default_rng(seed)
    return sample_arc_points(125.0, arc_angles(np.pi / 2, n), 1.0, size, rng, center=(250.0, 250.0, 120.0),
                             normal=(0.1, -0.2, 1.0))


def loop_fit_geometric(points):
    """One geometric circle fit the way a user would write it: SVD plane + ``least_squares``."""
    from scipy.optimize import least_squares

    c = points.mean(axis=0)
    d = points - c
    basis = np.linalg.svd(d)[2][:2]
    uv = d @ basis.T

    def residual(x):
        return np.hypot(uv[:, 0] - x[0], uv[:, 1] - x[1]) - x[2]

    x0 = np.array([0.0, 0.0, np.sqrt((uv**2).sum(axis=1).mean())])
    sol = least_squares(residual, x0, method="lm")
    return c + sol.x[:2] @ basis, abs(sol.x[2])


def loop_fit_bisector(points):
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


def _loop_kind(name: str):
    return loop_fit_bisector if name.startswith("paper_equal_weight") else loop_fit_geometric


def time_batch(fn, points, repeat: int = 3) -> float:
    """Best wall time (s) of ``fn(points)`` over ``repeat`` calls."""
    best = np.inf
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        fn(points)
        best = min(best, time.perf_counter() - t0)
    return best


def time_loop(fit_one, points) -> float:
    """Wall time (s) of ``fit_one`` called on each member of ``points`` in a Python loop."""
    t0 = time.perf_counter()
    for member in points:
        fit_one(member)
    return time.perf_counter() - t0


def _peak_mib(fn, points) -> float:
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        fn(points)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak / 2**20


def run(sizes=DEFAULT_SIZES, estimators=None, loop_subset: int = 300, repeat: int = 3, progress=None) -> list:
    """Benchmark rows (see the module docstring); ``progress(msg)`` is called before each step."""
    from rotref.estimators import ESTIMATORS

    names = list(ESTIMATORS) if estimators is None else list(estimators)
    unknown = [x for x in names if x not in ESTIMATORS]
    if unknown:
        raise ValueError(f"unknown estimator(s) {', '.join(unknown)}; choose from {', '.join(ESTIMATORS)}")
    say = progress or (lambda msg: None)
    rows = []
    loop_rate = {}
    for size in sizes:
        pts = bench_points(int(size))
        for name in names:
            kind = _loop_kind(name)
            if kind not in loop_rate:
                m = min(int(loop_subset), len(pts))
                say(f"loop baseline {kind.__name__} on {m} circles")
                time_loop(kind, pts[:3])  # warm-up: imports and first-call costs are not timed
                loop_rate[kind] = m / time_loop(kind, pts[:m])
            say(f"{name}: batch of {size}")
            fn = ESTIMATORS[name]
            t = time_batch(fn, pts, repeat)
            peak = _peak_mib(fn, pts)
            batch_rate = size / t
            rows.append({"estimator": name, "n": int(size), "batch_fits_per_s": float(batch_rate),
                         "loop_fits_per_s": float(loop_rate[kind]),
                         "ratio": float(batch_rate / loop_rate[kind]), "peak_mib": float(peak)})
    return rows


def _table(rows) -> str:
    head = f"{'estimator':<24} {'n':>8} {'batch fits/s':>14} {'loop fits/s':>12} {'ratio':>9} {'peak MiB':>9}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['estimator']:<24} {r['n']:>8d} {r['batch_fits_per_s']:>14.4g} "
                     f"{r['loop_fits_per_s']:>12.4g} {r['ratio']:>9.1f} {r['peak_mib']:>9.1f}")
    return "\n".join(lines)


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


def main(argv: list[str] | None = None) -> int:
    """Command line entry point of ``python -m rotref bench``."""
    from rotref._cli import Progress, add_quiet

    parser = ArgumentParser(prog="python -m rotref bench",
                            description="Fits per second of each batch estimator against a per-fit "
                                        "scipy.optimize.least_squares loop\n(loop timed on a subset and "
                                        "extrapolated), circles of 4 points. Writes nothing.",
                            examples=("python -m rotref bench                      # table, sizes 1000 and 100000",
                                      "python -m rotref bench --sizes 1000 --json  # quick, as JSON",
                                      "python -m rotref bench --estimators kasa paper_equal_weight"),
                            exit_codes={0: "benchmarked", 2: "bad option, e.g. an unknown estimator "
                                                             "(one line on stderr)"})
    parser.add_argument("--json", action="store_true", help="print the rows as a JSON list")
    parser.add_argument("--sizes", nargs="+", type=_positive_int, default=list(DEFAULT_SIZES),
                        help="batch sizes (number of circles), default 1000 100000")
    parser.add_argument("--estimators", nargs="+", default=None, help="subset of the estimators")
    parser.add_argument("--loop-subset", type=_positive_int, default=300,
                        help="circles the per-fit loop is timed on (rate extrapolated), default 300")
    parser.add_argument("--repeat", type=_positive_int, default=3, help="batch timings, best kept")
    add_quiet(parser)
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    progress = Progress("rotref bench", quiet=args.quiet)
    rows = run(args.sizes, args.estimators, args.loop_subset, args.repeat, progress.say)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print(_table(rows))
        print(f"(loop rate measured on min({args.loop_subset}, n) circles and extrapolated)")
    return 0

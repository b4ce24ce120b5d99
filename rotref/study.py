"""Monte Carlo study of the paper's radius estimators against standard circle fits and the Cramér-Rao bound.

The loops, grids and summaries behind ``notebooks/monte_carlo.md``. Every function is pure: it takes
its seed (or seeds) as an argument, draws with :func:`numpy.random.default_rng`, and returns plain
dicts or :class:`pandas.DataFrame` objects. Lengths are in mm, angles of the geometries in rad (their
summaries in degrees, as named).

Noise model throughout: independent isotropic Gaussian errors of standard deviation ``sigma`` (mm) on
each coordinate of each 3D point (per point in :func:`premise_study`). Efficiency is
``RMSE(R) / sqrt(CRB(R))`` with the bound of :func:`rotref.crb.circle_crb`.

The estimators are those of :data:`rotref.estimators.ESTIMATORS` (batch, ``(..., n, 3)`` in) and the
weighted iteration of Sections II-C/II-D (:func:`rotref.estimators.paper_weighted`, with the paper's
cameras and lens distortion, Tables 4, 5, 8 and 11).
"""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from rotref import crb, paper
from rotref import estimators as E

__all__ = ["paper_geometries", "geometry_table", "implied_noise", "paired_difference", "paper_geometry_study",
           "premise_study", "grid_study", "chance_as_printed", "printed_errors", "machine_info",
           "short_arc_study", "load_bench", "pipeline_study", "table20_study",
           "load_pipeline", "pipeline_winners", "weighting_effect", "CELL",
           "main"]

MEDIAN_TO_SIGMA = 0.6745
"""Median of |N(0, 1)|: median absolute error / 0.6745 estimates a Gaussian standard deviation."""


def paper_geometries() -> dict[str, dict]:
    """The two experiments' geometries, true radii, cameras and lens distortion.

    For each experiment the printed test points (Table 9 or 12), the true radius
    (:func:`rotref.paper.fact`), the simulated arc of :func:`rotref.crb.paper_geometry` (plane and
    centre of the geometric fit to the printed points, point angles from the printed chords) and the
    paper's cameras and distortion (:func:`rotref.weighting.printed_inputs`).

    Returns
    -------
    dict
        ``{"verification": g, "engineering": g}``; each ``g`` has keys ``table``, ``radius`` (mm),
        ``points`` (4, 3) mm, ``cameras``, ``distortion`` and those of
        :func:`rotref.crb.paper_geometry` (``angles`` rad, ``centre``, ``normal``, ``e1``,
        ``span_deg``, ``spacing_mm``).
    """
    from rotref.weighting import printed_inputs

    out = {}
    for name in paper.EXPERIMENTS:
        e = paper.experiment(name)  # the test points of Table 9 or 12 and the true radius
        radius, pts = e.true_radius, np.array(e.test_points.values)
        g: dict[str, Any] = dict(table=e.tables.points, radius=radius)
        g.update(crb.paper_geometry(pts, radius))
        g["points"] = pts
        values, _, unpack = printed_inputs(name)
        _, _, g["cameras"], g["distortion"] = unpack(values)
        out[name] = g
    return out


def geometry_table(geometries: dict) -> pd.DataFrame:
    """One row per geometry: table, true radius (mm), arc span (deg), point steps (deg), chords (mm)."""
    return pd.DataFrame({name: {"table": g["table"], "true radius (mm)": g["radius"],
                                "arc span (deg)": g["span_deg"],
                                "point steps (deg)": np.round(np.degrees(np.diff(g["angles"])), 2).tolist(),
                                "chords (mm)": np.round(g["spacing_mm"], 1).tolist()}
                         for name, g in geometries.items()}).T


def implied_noise(geometries: dict) -> pd.DataFrame:
    """Noise level of the printed points, two ways, from the free geometric circle fit.

    The residuals of :func:`rotref.estimators.geometric` (out-of-plane distances and in-plane radial
    distances: ``2n`` components, 6 fitted parameters) give ``sqrt(sum r^2 / (2n - 6))``; the radius
    error against the true radius divided by the CRB standard deviation at ``sigma = 1`` mm gives the
    ``sigma`` that would explain that error.

    Returns
    -------
    pandas.DataFrame
        Index: geometry names; columns ``geometric R (mm)``, ``R error (mm)``, ``residual sigma (mm)``,
        ``CRB std of R at sigma = 1 mm``, ``sigma the R error implies (mm)``.
    """
    rows = {}
    for name, g in geometries.items():
        c, r, _ = E.geometric(g["points"][None])
        _, normal, _ = E.fit_plane(g["points"][None])
        rel = g["points"] - c[0]
        h = rel @ normal[0]
        radial = np.linalg.norm(rel - np.outer(h, normal[0]), axis=1) - r[0]
        sigma_hat = float(np.sqrt((np.sum(h ** 2) + np.sum(radial ** 2)) / (2 * len(rel) - 6)))
        bound1 = float(crb.circle_crb(g["radius"], g["angles"], 1.0).radius_std)
        err = float(r[0] - g["radius"])
        rows[name] = {"geometric R (mm)": float(r[0]), "R error (mm)": err, "residual sigma (mm)": sigma_hat,
                      "CRB std of R at sigma = 1 mm": bound1, "sigma the R error implies (mm)": abs(err) / bound1}
    return pd.DataFrame(rows).T


def paired_difference(radii_a: ArrayLike, radii_b: ArrayLike, truth: float) -> dict:
    """Mean of ``(a - truth)^2 - (b - truth)^2`` over paired draws, its standard error and z score.

    Negative ``mean_diff`` means estimator ``a`` has the smaller mean squared radius error on the
    same draws. ``radii_b`` is cut to the length of ``radii_a``.
    """
    a = np.asarray(radii_a, float)
    b = np.asarray(radii_b, float)[: a.size]
    d = (a - truth) ** 2 - (b - truth) ** 2
    mean, se = float(np.mean(d)), float(np.std(d, ddof=1) / np.sqrt(d.size))
    return {"mean_diff": mean, "se": se, "z": mean / se}


def _weighted_radii(pts, g):
    img = E.measured_images(pts, g["cameras"], g["distortion"])
    return E.paper_weighted(pts, img, g["cameras"], g["distortion"])[1]


def paper_geometry_study(geometries: dict, sigmas: Sequence[float], trials: int, trials_weighted: int, seed: int = 1000,
                         kept_sigma: float = 1.0) -> tuple[pd.DataFrame, pd.DataFrame, Any]:
    """Every estimator at the paper's geometries over a range of isotropic noise levels.

    Cell ``(geometry i, sigma j)`` draws ``trials`` point sets with the generator seeded
    ``seed + 10 i + j`` (:func:`rotref.crb.sample_arc_points`); every batch estimator runs on all of
    them, :func:`rotref.estimators.paper_weighted` (one Python-level loop per set) on the first
    ``trials_weighted``. Each radius error is summarised by :func:`rotref.crb.error_summary` against
    the CRB of :func:`rotref.crb.circle_crb`.

    Returns
    -------
    summary : pandas.DataFrame
        One row per geometry, sigma and estimator: ``geometry``, ``sigma``, ``estimator``, ``trials``,
        ``crb_std`` and the columns of :func:`rotref.crb.error_summary` (``rmse``, ``efficiency``, ...).
    paired : pandas.DataFrame
        :func:`paired_difference` of the weighted iteration against ``paper_equal_weight`` and
        ``geometric`` on the same draws, per geometry and sigma (column ``versus``).
    kept : dict
        ``{geometry: {estimator: radii}}`` at ``kept_sigma``, the first ``trials_weighted`` draws.
    """
    rows, paired, kept = [], [], {}
    for gi, (name, g) in enumerate(geometries.items()):
        for si, sigma in enumerate(sigmas):
            rng = np.random.default_rng(seed + 10 * gi + si)
            pts = crb.sample_arc_points(g["radius"], g["angles"], sigma, trials, rng, g["centre"], g["normal"],
                                        g["e1"])
            bound = float(crb.circle_crb(g["radius"], g["angles"], sigma).radius_std)
            radii = {k: est(pts)[1] for k, est in E.ESTIMATORS.items()}
            radii["paper_weighted"] = _weighted_radii(pts[:trials_weighted], g)
            if sigma == kept_sigma:
                kept[name] = {k: r[:trials_weighted] for k, r in radii.items()}
            for k, r in radii.items():
                rows.append({"geometry": name, "sigma": sigma, "estimator": k, "trials": len(r), "crb_std": bound,
                             **crb.error_summary(r, g["radius"], bound)})
            for other in ("paper_equal_weight", "geometric"):
                paired.append({"geometry": name, "sigma": sigma, "versus": other,
                               **paired_difference(radii["paper_weighted"], radii[other], g["radius"])})
    return pd.DataFrame(rows), pd.DataFrame(paired), kept


PREMISE_ESTIMATORS = ("paper_classical", "paper_equal_weight", "kasa", "geometric")


def premise_study(geometries: dict, sigma0s: Sequence[float] = (1.0, 2.0), trials: int = 400,
                  seed: int = 2000) -> tuple[pd.DataFrame, pd.DataFrame, Any]:
    """The weighting on its own premise: each point's noise proportional to its distortion offset.

    Point ``k`` gets isotropic noise ``sigma_k = sigma0 * m_k / mean(m)``, with ``m_k`` the summed
    magnitude of the distortion offsets of its images in both photos (eqs. 10-11, Table 4;
    :func:`rotref.estimators.distortion_magnitudes` on the noise-free arc). Cell ``(geometry i,
    sigma0 j)`` is seeded ``seed + 10 i + j``; the bound is the per-point CRB.

    Returns
    -------
    summary : pandas.DataFrame
        ``geometry``, ``sigma0``, ``estimator`` and the :func:`rotref.crb.error_summary` columns.
    paired : pandas.DataFrame
        :func:`paired_difference` of ``paper_weighted`` against ``paper_equal_weight`` per cell.
    ratios : dict
        ``{geometry: m / mean(m)}``, the relative noise level of each point (array of 4).
    """
    rows, paired, ratios = [], [], {}
    for gi, (name, g) in enumerate(geometries.items()):
        clean = crb.sample_arc_points(g["radius"], g["angles"], 1e-300, 1, np.random.default_rng(0),
                                      g["centre"], g["normal"], g["e1"])
        mag = E.distortion_magnitudes(clean, g["cameras"], g["distortion"])[0]
        ratios[name] = mag / mag.mean()
        for si, sigma0 in enumerate(sigma0s):
            sig = sigma0 * ratios[name]
            rng = np.random.default_rng(seed + 10 * gi + si)
            pts = crb.sample_arc_points(g["radius"], g["angles"], sig, trials, rng, g["centre"], g["normal"],
                                        g["e1"])
            bound = float(crb.circle_crb(g["radius"], g["angles"], sig).radius_std)
            radii = {k: E.ESTIMATORS[k](pts)[1] for k in PREMISE_ESTIMATORS}
            radii["paper_weighted"] = _weighted_radii(pts, g)
            for k, r in radii.items():
                rows.append({"geometry": name, "sigma0": sigma0, "estimator": k,
                             **crb.error_summary(r, g["radius"], bound)})
            paired.append({"geometry": name, "sigma0": sigma0,
                           **paired_difference(radii["paper_weighted"], radii["paper_equal_weight"], g["radius"])})
    return pd.DataFrame(rows), pd.DataFrame(paired), ratios


def grid_study(sigmas: Sequence[float], spans_deg: Sequence[float], ns: Sequence[int], trials: int,
               radius: float = 125.0, seed: int = 0) -> pd.DataFrame:
    """Factorial grid of noise, arc span and number of points, every batch estimator on the same draws.

    Cells run in the order sigma, span, n; cell ``c`` (counting from 1) uses
    :func:`rotref.crb.monte_carlo` with seed ``seed + c``, equally spaced points on an arc of
    ``span`` degrees (:func:`rotref.crb.arc_angles`).

    Returns
    -------
    pandas.DataFrame
        The rows of :func:`rotref.crb.monte_carlo`, plus ``robust_eff`` (median absolute error /
        0.6745 over the CRB std; 1 for efficient Gaussian errors) and ``rmse_over_median`` (RMSE over
        that median-based scale; about 1 without heavy tails).
    """
    rows, cell = [], seed
    for sigma in sigmas:
        for span in spans_deg:
            for n in ns:
                cell += 1
                rows += crb.monte_carlo(radius, crb.arc_angles(np.radians(span), n), sigma, trials, cell)
    grid = pd.DataFrame(rows)
    scale = grid.median_abs / MEDIAN_TO_SIGMA
    grid["robust_eff"] = scale / grid.crb_std
    grid["rmse_over_median"] = grid.rmse / scale
    return grid


def printed_errors(name: str) -> dict:
    """Printed absolute radius errors (mm) and measured radii of Table 20 or 21 for one experiment."""
    t = paper.table(paper.experiment(name).tables.summary)
    err = t.loc["Measurement error (mm) (Absolute value)"]
    return {"classical": float(err["Classical algorithm"]), "weighted": float(err["weighted algorithm"]),
            "weighted_radius": float(t.loc["Measured value (mm)", "weighted algorithm"])}


def chance_as_printed(radii_classical: ArrayLike, radii_weighted: ArrayLike, truth: float, error_classical: float,
                      error_weighted: float) -> float:
    """Fraction of simulated experiments at least as favourable to the weighting as the printed one.

    Counts draws whose three-point (classical) radius error is at least ``error_classical`` while the
    weighted radius error is at most ``error_weighted`` (errors absolute, mm).
    """
    a = np.abs(np.asarray(radii_classical, float) - truth) >= error_classical
    b = np.abs(np.asarray(radii_weighted, float) - truth) <= error_weighted
    return float(np.mean(a & b))


def machine_info() -> dict:
    """Python, numpy and machine description, for the benchmark's context."""
    return {"python": platform.python_version(), "numpy": np.__version__, "machine": platform.machine(),
            "processor": platform.processor() or "n/a", "system": platform.system(),
            "cpus visible": os.cpu_count()}


# ----------------------------------------------------------------------------------------------
# short arcs against the bound, and the benchmark figure


def short_arc_study(spans_deg: Sequence[float] = (0.1, 1.0, 10.0, 30.0), n: int = 8, trials: int = 1000,
                    radius: float = 125.0,
                    noise_to_sagitta: float = 1e-2, seed: int = 3000) -> pd.DataFrame:
    """Accuracy of every batch estimator on short arcs, against the Cramér-Rao bound.

    For each span, ``n`` equally spaced points on an arc of that many degrees of a circle of
    ``radius`` mm, with noise ``sigma = noise_to_sagitta * s`` (mm), ``s = R (1 - cos(span / 2))``
    the arc's sagitta: small against the arc's curvature, so that first-order theory applies and an
    efficient estimator reaches RMSE/sqrt(CRB) = 1 even at a tenth of a degree, where the geometry
    itself (the plane, the bisectors) must be computed to nearly full precision. Cell ``c`` (from 1)
    uses seed ``seed + c`` (:func:`rotref.crb.monte_carlo`).

    Returns
    -------
    pandas.DataFrame
        The rows of :func:`rotref.crb.monte_carlo` plus ``robust_eff`` (median absolute error / 0.6745
        over the CRB std).
    """
    rows = []
    for c, span in enumerate(spans_deg, start=1):
        half = np.radians(span) / 2.0
        sigma = noise_to_sagitta * radius * 2.0 * np.sin(half / 2.0) ** 2  # R (1 - cos(half)), no cancellation
        rows += crb.monte_carlo(radius, crb.arc_angles(np.radians(span), n), sigma, trials, seed + c)
    out = pd.DataFrame(rows)
    out["robust_eff"] = out.median_abs / MEDIAN_TO_SIGMA / out.crb_std
    return out


def load_bench(path: str | Path | None = None) -> dict:
    """The committed benchmark document (``data/bench.json``, written by
    ``python -m rotref bench --json --out data/bench.json``)."""
    import json
    from pathlib import Path

    p = Path(__file__).resolve().parent.parent / "data" / "bench.json" if path is None else Path(path)
    return json.loads(p.read_text(encoding="utf-8"))


# ----------------------------------------------------------------------------------------------
# the whole measurement simulated (rotref.simulate): ``python -m rotref study pipeline``


TABLE20_TRIALS = 4000
"""Draws per cell of :func:`table20_study`."""
TABLE20_SEED = 2020


def table20_study(trials: int = TABLE20_TRIALS, seed: int = TABLE20_SEED) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The printed improvement of Tables 20-21 against the simulated measurement at the implied noise.

    For each experiment, with the residual lens distortion off and on: ``trials`` simulated measurements
    (:mod:`rotref.simulate`, 4 points at the paper's angles) at the image noise the reproduced
    resections' residuals imply (:attr:`rotref.simulate.Setup.implied_sigma_px`), every estimator
    summarised (:func:`rotref.simulate.summarise`); cell ``i`` (experiment, then distortion) is seeded
    ``seed + i``.

    Returns
    -------
    rows : pandas.DataFrame
        ``experiment``, ``distortion``, ``sigma_px``, ``crb_radius`` and the summary columns, the
        median absolute radius error ``radius_median_abs`` (mm; the typical error of one experiment,
        robust where a few fits diverge at such noise), with the printed absolute error (``printed_error``, mm; NaN for estimators the paper does not have).
    chance : pandas.DataFrame
        Per experiment and distortion, ``chance`` (%): the share of draws at least as favourable to the
        paper's methods as the print, i.e. a classical error at least the printed one while the
        equal-weight and weighted errors are at most theirs (:func:`chance_as_printed` twice).
    """
    from rotref import simulate

    rows, chance = [], []
    cell = 0
    for name in paper.EXPERIMENTS:
        setup = simulate.configuration(name)
        t = paper.table(paper.experiment(name).tables.summary).loc["Measurement error (mm) (Absolute value)"]
        printed = {"paper_classical": float(t["Classical algorithm"]),
                   "paper_equal_weight": float(t["equal weight algorithm"]),
                   "paper_weighted": float(t["weighted algorithm"])}
        for distortion in (False, True):
            knobs = simulate.Knobs(sigma_px=round(setup.implied_sigma_px, 3), distortion=distortion)
            rng = np.random.default_rng(seed + cell)
            cell += 1
            parts: dict[str, list] = {}
            for size in [2000] * (trials // 2000) + ([trials % 2000] if trials % 2000 else []):
                for k, res in simulate.estimate(simulate.simulate(setup, knobs, size, rng)).items():
                    parts.setdefault(k, []).append(res)
            results = {k: (np.concatenate([p[0] for p in v]), np.concatenate([p[1] for p in v]))
                       for k, v in parts.items()}
            b = simulate.bound(setup, knobs)
            head = {"experiment": name, "distortion": "on" if distortion else "off", "sigma_px": knobs.sigma_px,
                    "crb_radius": b["radius_std"]}
            for row in simulate.summarise(results, setup, b):
                err = np.abs(results[row["estimator"]][1] - setup.radius)
                rows.append({**head, **row, "radius_median_abs": float(np.nanmedian(err)),
                             "printed_error": printed.get(row["estimator"], float("nan"))})
            r = {k: results[k][1] for k in printed}
            both = chance_as_printed(r["paper_classical"], r["paper_weighted"], setup.radius,
                                     printed["paper_classical"], printed["paper_weighted"])
            eq = np.abs(r["paper_equal_weight"] - setup.radius) <= printed["paper_equal_weight"]
            cl = np.abs(r["paper_classical"] - setup.radius) >= printed["paper_classical"]
            wt = np.abs(r["paper_weighted"] - setup.radius) <= printed["paper_weighted"]
            chance.append({**head, "trials": trials, "chance": 100 * float(np.mean(cl & eq & wt)),
                           "chance_classical_weighted": 100 * both})
    return pd.DataFrame(rows), pd.DataFrame(chance)


def pipeline_study(quick: bool = False, scheduler: str | None = None, workers: int = 2) -> dict[str, str]:
    """The sweeps of the simulated measurement as CSV texts, ``{file name: text}``.

    ``quick``: the small grid :func:`rotref.simulate.quick_tasks` (``quick.csv``); otherwise every sweep
    of :data:`rotref.simulate.SWEEPS`. Tasks run in a local pool of ``workers`` processes, or on the
    ``dask.distributed`` scheduler at ``scheduler``; the texts are the same either way.
    """
    from rotref import simulate

    sweeps = {"quick.csv": simulate.quick_tasks()} if quick else simulate.SWEEPS()
    out = {name: simulate.rows_csv(simulate.run_sweep(tasks, scheduler=scheduler, workers=workers))
           for name, tasks in sweeps.items()}
    if not quick:
        rows, chance = table20_study()
        out["table20.csv"] = _units_csv(rows)
        out["table20_chance.csv"] = _units_csv(chance)
    return out


def _units_csv(frame: pd.DataFrame) -> str:
    """A frame as CSV text with the units of :data:`rotref.simulate.UNITS` in the column names."""
    import csv
    import io

    from rotref import simulate

    units = {**simulate.UNITS, "printed_error": "mm", "radius_median_abs": "mm", "chance": "%", "chance_classical_weighted": "%"}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"{c} ({units[c]})" if c in units else c for c in frame.columns])
    for row in frame.itertuples(index=False):
        w.writerow(["nan" if isinstance(v, float) and np.isnan(v) else f"{v:.10g}" if isinstance(v, float) else v
                    for v in row])
    return buf.getvalue()


def main(argv: list[str] | None = None) -> int:
    """Command line entry point of ``python -m rotref study``."""
    import sys

    from rotref._cli import ArgumentParser, Progress, add_quiet

    parser = ArgumentParser(prog="python -m rotref study",
                            description="Run a study and write its results as tidy CSV files.",
                            examples=("python -m rotref study pipeline --quick --out /tmp/pipeline",
                                      "python -m rotref study pipeline                 # the committed sweeps",
                                      "python -m rotref study pipeline --scheduler tcp://127.0.0.1:8786"),
                            exit_codes={0: "written", 2: "bad option, or the scheduler cannot be reached "
                                                         "(one line on stderr)"})
    sub = parser.add_subparsers(dest="study", required=True, metavar="STUDY")
    p = sub.add_parser("pipeline", help="the whole measurement simulated (rotref.simulate): image noise, "
                                        "points and arc span against every estimator and the bound")
    p.add_argument("--quick", action="store_true", help="a small grid (both experiments, 8 cells, 400 trials)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the tasks on this dask.distributed scheduler instead of a local process pool")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2; 1: in this process)")
    p.add_argument("--out", default=None, metavar="DIR", help="directory to write to (default data/pipeline)")
    add_quiet(p)
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.workers < 1:
        raise ValueError("--workers must be at least 1")
    out = Path(args.out) if args.out else paper.DATA_DIR / "pipeline"
    progress = Progress("rotref study", quiet=args.quiet)
    with progress.task("simulating the measurement" + (" (quick grid)" if args.quick else "")):
        texts = pipeline_study(args.quick, args.scheduler, args.workers)
    out.mkdir(parents=True, exist_ok=True)
    for name, text in texts.items():
        (out / name).write_text(text, encoding="utf-8")
        if not args.quiet:
            progress.echo(f"wrote {out / name} ({text.count(chr(10)) - 1} rows)")
    return 0


CELL = ("experiment", "sigma_px", "control_sigma", "distortion", "n", "span_deg")
"""The columns that name one task (cell) of a committed sweep."""


def load_pipeline(name: str) -> pd.DataFrame:
    """A committed table of ``data/pipeline/`` (``sweep``, ``distortion``, ``control``, ``quick``,
    ``table20``, ``table20_chance``) with the unit suffixes removed from its column names."""
    from rotref import simulate

    return simulate.read_csv(paper.DATA_DIR / "pipeline" / f"{name}.csv")


def pipeline_winners(frame: pd.DataFrame, candidates: Sequence[str] | None = None) -> pd.DataFrame:
    """Per cell (:data:`CELL`), the estimator among ``candidates`` (default: all but the two optimal
    ones) with the smallest radius RMSE: ``winner``, its ``ratio`` to the bound and its margin over
    the runner-up (``margin_se``: the RMSE difference in combined Monte Carlo standard errors; the
    draws are shared, so the true standard error of the difference is smaller)."""
    from rotref import simulate

    names = [k for k in simulate.ESTIMATOR_NAMES if k not in ("mahalanobis", "image_ml")] \
        if candidates is None else list(candidates)
    rows = []
    for key, cell in frame[frame.estimator.isin(names)].groupby(list(CELL), sort=False):
        ranked = cell.sort_values(["radius_rmse", "estimator"])
        a, b = ranked.iloc[0], ranked.iloc[1]
        rows.append({**dict(zip(CELL, key)), "winner": a.estimator, "ratio": float(a.radius_ratio),
                     "runner_up": b.estimator,
                     "margin_se": float((b.radius_rmse - a.radius_rmse) / np.hypot(a.radius_rmse_se, b.radius_rmse_se))})
    return pd.DataFrame(rows)


def weighting_effect(frame: pd.DataFrame, against: str = "paper_equal_weight", z: float = 3.0) -> pd.DataFrame:
    """Per cell (:data:`CELL`), the paper's weighted iteration against ``against`` (default its own
    starting point, the equal-weight method) and against the image-space optimum.

    Columns ``ratio`` (weighted RMSE over ``against``'s), ``z`` (their difference over the combined Monte
    Carlo standard errors, conservative: the draws are shared), ``verdict`` (``helps`` below ``-z``,
    ``hurts`` above ``z``, else ``no difference``) and ``ratio_to_optimum`` (weighted RMSE over
    ``image_ml``'s).
    """
    rows = []
    for key, cell in frame.groupby(list(CELL), sort=False):
        by = cell.set_index("estimator")
        w, a, o = by.loc["paper_weighted"], by.loc[against], by.loc["image_ml"]
        zz = float((w.radius_rmse - a.radius_rmse) / np.hypot(w.radius_rmse_se, a.radius_rmse_se))
        rows.append({**dict(zip(CELL, key)), "ratio": float(w.radius_rmse / a.radius_rmse), "z": zz,
                     "verdict": "helps" if zz < -z else "hurts" if zz > z else "no difference",
                     "ratio_to_optimum": float(w.radius_rmse / o.radius_rmse)})
    return pd.DataFrame(rows)

"""Monte Carlo cross-check of the record's linearised tolerances where the chain is least linear.

The record's tolerances come from a linear propagation of the input rounding
(:mod:`rotref.reproduce.record`). Two stages are far from linear: the space resection (the
collinearity equations, solved iteratively) and the weighted loop of Fig. 9 (distortion-based weights,
re-weighted meeting points). For each experiment and focal-length reading this module draws the
rounding errors of every raw printed input (Tables 1/2, 4, 6/7 and, under the stated reading, Table
5's f), independently and uniformly within half a unit of each last printed digit, and runs the whole
nonlinear chain per draw: resection, intersection, then the equal-weight start and the three printed
loops of Fig. 9. For every record row these draws reach (Tables 8/11 on both paths; 9/12 and 16-19 end
to end) it reports

``spread_linear``
    the record's spread (``tolerance`` minus half a printed unit);
``spread_mc``, ``spread_mc_se``
    the 95th percentile of ``|change|`` over the draws and its standard error (from the binomial
    confidence interval of the order statistic);
``ratio``
    ``spread_linear / spread_mc``;
``status_mc``
    the row's status with the Monte Carlo spread, at both ends of ``spread_mc +/- 2 spread_mc_se``
    (one word when both agree, ``a|b`` when the Monte Carlo error itself decides);
``agrees``
    ``yes`` when that status is the record's, else ``no``.

``python -m rotref reproduce --cross-check`` writes ``data/linearity.csv`` (:data:`DRAWS` draws per
experiment and reading, :data:`SEED`, two worker processes); it takes about half an hour on two
cores, so ``reproduce --check`` does not run it; ``reproduce --check --cross-check`` does.
``tests/test_portability.py`` asserts that every row agrees or is labelled borderline, and re-runs a
small cross-check against the committed file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from rotref import paper
from rotref.readings import FOCAL
from rotref.reproduce.record import half_unit, status_for

if TYPE_CHECKING:
    from rotref.reproduce.photogrammetry import Chain

DRAWS = 10_000
"""Monte Carlo draws per experiment and reading."""
SEED = 20211001
"""Seed of the draws (draw ``k`` of a task is the same whatever the number of workers)."""
COLUMNS = ["table", "row", "column", "path", "reading", "printed", "recomputed", "spread_linear", "spread_mc",
           "spread_mc_se", "ratio", "status", "status_mc", "agrees", "draws", "failed_draws"]
TASKS = tuple((e, r.name) for e in paper.EXPERIMENTS for r in FOCAL.readings())


def _draws(x0: np.ndarray, hu: np.ndarray, n: int, seed: int, task: int) -> np.ndarray:
    rng = np.random.default_rng([seed, task])
    return x0 + rng.uniform(-1.0, 1.0, size=(n,) + x0.shape) * hu


@lru_cache(maxsize=None)
def _evaluators(experiment: str, reading: str) -> tuple[Chain, Callable[..., Any]]:
    from rotref.reproduce.photogrammetry import chain_function
    from rotref.reproduce.weighted import loop_function
    chain = chain_function(experiment, reading)
    return chain, loop_function(chain[3])[0]


def chain_outputs(experiment: str, reading: str, x: np.ndarray) -> np.ndarray:
    """One nonlinear evaluation of the chain and the loop at raw inputs ``x``: our Table 8 (11)
    (12), test points (12), Table 16 (18) loop weights (9) and Table 17 (19) loop results (12)."""
    from rotref.reproduce.photogrammetry import eo_table, split_chain
    (func, *_), run = _evaluators(experiment, reading)
    pos, ang, pts = split_chain(func(x))
    _, (w, r) = run(pts, pos, ang, x)
    return np.concatenate([eo_table(pos, ang).ravel(), pts.ravel(), w.ravel(), r.ravel()])


def _run_task(args: tuple[str, str, int, int, int]) -> tuple[np.ndarray, np.ndarray, int]:
    experiment, reading, n, seed, task = args
    _, x0, hu = _evaluators(experiment, reading)[0][:3]
    y0 = chain_outputs(experiment, reading, x0)
    out, failed = [], 0
    for x in _draws(x0, hu, n, seed, task):
        try:
            y = chain_outputs(experiment, reading, x)
        except ValueError:
            failed += 1
            continue
        if np.all(np.isfinite(y)):
            out.append(y - y0)
        else:
            failed += 1
    return y0, np.array(out), failed


def quantile_with_se(values: np.ndarray, q: float = 0.95) -> tuple[float, float]:
    """The ``q`` quantile of ``values`` and its standard error, from the order statistics that bound
    its 95 % binomial confidence interval (half its width over 1.96)."""
    x = np.sort(np.asarray(values, dtype=float))
    n = len(x)
    if n == 0:
        return math.nan, math.nan
    half = 1.96 * math.sqrt(n * q * (1 - q))
    lo, hi = int(max(0, math.floor(n * q - half))), int(min(n - 1, math.ceil(n * q + half)))
    return float(np.quantile(x, q)), float((x[hi] - x[lo]) / (2 * 1.96))


def _cells(experiment: str) -> tuple[list[tuple[int, tuple[str, str, str], str]], list[int]]:
    """``(cells, index)``: each record row the draws reach as ``(table, (row, column, printed), path)``,
    and its column in :func:`chain_outputs` (whose blocks are, in order, the tables below)."""
    from rotref.reproduce.photogrammetry import printed_cells as cells_of
    t = paper.experiment(experiment).tables
    blocks = [(t.orientation, ("stage", "end_to_end")), (t.points, ("end_to_end",)),
              (t.weights, ("end_to_end",)), (t.results, ("end_to_end",))]
    cells: list[tuple[int, tuple[str, str, str], str]] = []
    index: list[int] = []
    start = 0
    for table, paths in blocks:
        block = cells_of(table)
        for path in paths:
            cells += [(table, c, path) for c in block]
            index += range(start, start + len(block))
        start += len(block)
    return cells, index


def cross_check(draws: int = DRAWS, seed: int = SEED, workers: int = 2, tasks: Sequence[tuple[str,
                str]] = TASKS) -> list[dict]:
    """Run the cross-check (:func:`chain_outputs` on ``draws`` draws per task) and compare with the
    record (:func:`rotref.reproduce.record_rows`); returns the rows of ``data/linearity.csv``."""
    from rotref.reproduce import record_rows
    jobs = [(e, r, draws, seed, k) for k, (e, r) in enumerate(TASKS) if (e, r) in tasks]
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(_run_task, jobs))
    else:
        results = [_run_task(j) for j in jobs]
    record = {(r.table, r.row, r.column, r.path, r.reading): r for r in record_rows()}
    out = []
    for (experiment, reading, n, _, _), (y0, deltas, failed) in zip(jobs, results):
        cells, index = _cells(experiment)
        for (table, (row, column, printed), path), j in zip(cells, index):
            rec = record[(table, row, column, path, reading)]
            spread_lin = rec.tolerance - half_unit(printed)
            mc, se = quantile_with_se(np.abs(deltas[:, j]))
            ends = {status_for(printed, rec.recomputed, max(mc + k * se, 0.0), rec.status == "contradicted")
                    for k in (-2.0, 2.0)}
            status_mc = "|".join(sorted(ends))
            out.append(dict(table=table, row=row, column=column, path=path, reading=reading, printed=printed,
                            recomputed=f"{rec.recomputed:.6f}", spread_linear=f"{spread_lin:.4g}",
                            spread_mc=f"{mc:.4g}", spread_mc_se=f"{se:.2g}",
                            ratio=f"{spread_lin / mc:.3f}" if mc > 0 else "",
                            status=rec.status, status_mc=status_mc, agrees="yes" if ends == {rec.status} else "no",
                            draws=len(deltas), failed_draws=failed))
    return out


def linearity_rows_disagreeing(rows: list[dict]) -> list[str]:
    """Rows whose status the Monte Carlo spread would change (``agrees == 'no'``)."""
    return [f"{r['table']}|{r['row']}|{r['column']}|{r['path']}|{r['reading']}: {r['status']} -> {r['status_mc']}"
            for r in rows if r["agrees"] != "yes"]


def load_linearity() -> list[dict]:
    """The committed cross-check (``data/linearity.csv``)."""
    import csv
    with open(paper.DATA_DIR / "linearity.csv", encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


__all__ = ["DRAWS", "SEED", "COLUMNS", "TASKS", "chain_outputs", "quantile_with_se", "cross_check",
           "linearity_rows_disagreeing", "load_linearity"]

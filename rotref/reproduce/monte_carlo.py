"""The Monte Carlo study of the estimators, committed as data: ``data/monte_carlo/*.csv``.

The book's Monte Carlo chapter shows what :mod:`rotref.study` computes with the parameters below
(every draw seeded); ``python -m rotref reproduce`` runs it and writes its result tables here, and
``reproduce --check`` compares a fresh run with them (:mod:`rotref.reproduce.compare`), so building
the book runs no simulation. Nothing here computes an estimate: every number comes from
:mod:`rotref.study`.

=========================  ==========================================================================
file                       what (one row per ...)
=========================  ==========================================================================
paper_geometries.csv       :func:`rotref.study.paper_geometry_study`: geometry, noise and estimator
paired.csv                 its paired differences of squared radius errors, weighted minus another
chance.csv                 per geometry, the share of simulated experiments at 1 mm as good as printed
premise.csv                :func:`rotref.study.premise_study`: geometry, noise and estimator
premise_paired.csv         its paired differences, weighted minus equal weight
premise_ratios.csv         the noise ratio of each point under the premise
grid.csv                   :func:`rotref.study.grid_study`: noise, span, points and estimator
short_arcs.csv             :func:`rotref.study.short_arc_study`: span and estimator
=========================  ==========================================================================

Units are in the column names (``sigma (mm)``, ``rmse (mm)``, ``mean_diff (mm2)``, ``span_deg (deg)``);
ratios (``efficiency`` and the like) and counts carry none. :func:`rotref.reproduce.committed.load_monte_carlo`
reads a file back with the unit suffixes removed, i.e. with :mod:`rotref.study`'s own column names.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import TYPE_CHECKING, TypedDict

from rotref.paper import DATA_DIR

if TYPE_CHECKING:
    import pandas as pd

MC_DIR = DATA_DIR / "monte_carlo"

TRIALS = 2000
"""Draws per cell for the batch estimators."""
TRIALS_WEIGHTED = 300
"""Draws per cell for the weighted loop, which runs one point set per call."""
SIGMAS_PAPER = (0.25, 0.5, 1.0, 2.0, 4.0)
"""Noise levels (mm) at the paper's geometries."""
SEED_PAPER = 1000
TRIALS_PREMISE = 400
SIGMA0S_PREMISE = (1.0, 2.0)
SEED_PREMISE = 2000
class GridParameters(TypedDict):
    """The axes of :func:`rotref.study.grid_study`: noise (mm), arc span (degrees), number of points."""

    sigmas: tuple[float, ...]
    spans_deg: tuple[int, ...]
    ns: tuple[int, ...]


GRID: GridParameters = {"sigmas": (0.1, 0.5, 1.0, 2.0, 5.0), "spans_deg": (30, 60, 90, 180), "ns": (3, 4, 6, 10)}
"""The factorial grid at R = 125 mm (seed 0, :data:`TRIALS` draws per cell)."""
SHORT_SPANS = (0.1, 1.0, 10.0, 30.0)
"""Arc spans (degrees) of the short-arc study (8 points, 1000 draws)."""
SHORT_POINTS, SHORT_TRIALS = 8, 1000
CHANCE_SIGMA = 1.0
"""Noise (mm) at which :func:`rotref.study.chance_as_printed` is evaluated."""

UNITS = {"sigma": "mm", "sigma0": "mm", "radius": "mm", "crb_std": "mm", "bias": "mm", "rmse": "mm",
         "median_abs": "mm", "trimmed_rmse": "mm", "mean_diff": "mm2", "se": "mm2", "span_deg": "deg",
         "chance": "%"}
"""The unit of each column that has one (the CSV header says ``name (unit)``)."""


def _text(x: object) -> str:
    """A cell as text: floats (numpy's included) with 10 significant digits, ``nan`` for a failed cell."""
    if isinstance(x, float):
        return "nan" if math.isnan(x) else f"{x:.10g}"
    return str(x)


def frame_csv(frame: pd.DataFrame) -> str:
    """A result frame as CSV text: the index (if named) as columns, units added to the column names."""
    if any(n is not None for n in frame.index.names):
        frame = frame.reset_index()
    columns = [f"{c} ({UNITS[c]})" if c in UNITS else str(c) for c in frame.columns]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in frame.itertuples(index=False):
        writer.writerow([_text(v) for v in row])
    return buf.getvalue()


def _paper() -> dict[str, str]:
    import pandas as pd

    from rotref import study
    geometries = study.paper_geometries()
    mc, paired, kept = study.paper_geometry_study(geometries, list(SIGMAS_PAPER), TRIALS, TRIALS_WEIGHTED,
                                                  seed=SEED_PAPER)
    chance = []
    for name, g in geometries.items():
        printed = study.printed_errors(name)
        k = kept[name]
        chance.append(dict(geometry=name, sigma=CHANCE_SIGMA, chance=100 * study.chance_as_printed(
            k["paper_classical"], k["paper_weighted"], g["radius"], printed["classical"], printed["weighted"])))
    return {"paper_geometries.csv": frame_csv(mc), "paired.csv": frame_csv(paired),
            "chance.csv": frame_csv(pd.DataFrame(chance))}


def _premise() -> dict[str, str]:
    import pandas as pd

    from rotref import study
    premise, paired, ratios = study.premise_study(study.paper_geometries(), SIGMA0S_PREMISE, TRIALS_PREMISE,
                                                  seed=SEED_PREMISE)
    rows = [dict(geometry=g, point=p, ratio=float(r)) for g, rs in ratios.items() for p, r in zip("ABCD", rs)]
    return {"premise.csv": frame_csv(premise), "premise_paired.csv": frame_csv(paired),
            "premise_ratios.csv": frame_csv(pd.DataFrame(rows))}


def _grid() -> dict[str, str]:
    from rotref import study
    grid = study.grid_study(list(GRID["sigmas"]), list(GRID["spans_deg"]), list(GRID["ns"]), TRIALS,
                            radius=125.0, seed=0)
    return {"grid.csv": frame_csv(grid)}


def _short() -> dict[str, str]:
    from rotref import study
    return {"short_arcs.csv": frame_csv(study.short_arc_study(SHORT_SPANS, n=SHORT_POINTS, trials=SHORT_TRIALS))}


PARTS = (_grid, _paper, _premise, _short)
"""The studies, longest first; each returns ``{file name: CSV text}``."""
FILES = ("paper_geometries.csv", "paired.csv", "chance.csv", "grid.csv", "premise.csv", "premise_paired.csv",
         "premise_ratios.csv", "short_arcs.csv")


def run_part(index: int) -> dict[str, str]:
    """Run study ``PARTS[index]`` (a top-level function, so that a worker process can run it)."""
    return PARTS[index]()


def submit(pool: Executor) -> list[Future[dict[str, str]]]:
    """Start every study in ``pool`` (a :class:`concurrent.futures.Executor`); :func:`collect` gathers
    the texts."""
    return [pool.submit(run_part, i) for i in range(len(PARTS))]


def collect(started: Sequence[Future[dict[str, str]]]) -> dict[Path, str]:
    """The texts of :func:`submit`'s studies, keyed by path."""
    out: dict[str, str] = {}
    for job in started:
        out.update(job.result())
    return {MC_DIR / name: out[name] for name in FILES}


__all__ = ["MC_DIR", "TRIALS", "TRIALS_WEIGHTED", "SIGMAS_PAPER", "TRIALS_PREMISE", "SIGMA0S_PREMISE", "GRID",
           "SHORT_SPANS", "UNITS", "FILES", "frame_csv", "run_part", "submit", "collect"]

"""The simulated measurement (:mod:`rotref.simulate`) as committed data: ``data/pipeline/*.csv``.

=================  ===================================================================================
file               what (one row per task and estimator)
=================  ===================================================================================
sweep.csv          image noise x number of points x arc span, both experiments, no distortion
distortion.csv     image noise x number of points at the paper's span, with Table 4's residual distortion
control.csv        image noise with control-point noise of 0.5 and 2 mm, 4 points at the paper's span
quick.csv          the quick grid (:func:`rotref.simulate.quick_tasks`)
=================  ===================================================================================

The first three are written by ``python -m rotref study pipeline`` (a few minutes on 2 cores) and
committed. ``python -m rotref reproduce`` writes ``quick.csv`` and ``reproduce --check`` re-runs it
(seeded; a few seconds) and compares it with the committed file within a Monte Carlo tolerance
(:mod:`rotref.reproduce.compare`); ``tests/test_simulate.py`` re-runs a seeded task of each committed
sweep and compares it with its rows. Units are in the column names (:data:`rotref.simulate.UNITS`).
Nothing here computes an estimate: every number comes from :mod:`rotref.simulate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import Executor, Future
from pathlib import Path

from rotref.paper import DATA_DIR

__all__ = ["PIPELINE_DIR", "FILES", "SWEEP_FILES", "quick", "run_part", "submit", "collect"]

PIPELINE_DIR = DATA_DIR / "pipeline"
FILES = ("quick.csv",)
"""The files ``reproduce`` writes and ``reproduce --check`` compares."""
SWEEP_FILES = ("sweep.csv", "distortion.csv", "control.csv")
"""The files of the full sweep (``python -m rotref study pipeline``), committed beside them."""


def quick() -> dict[str, str]:
    """The quick grid's table, run in this process: ``{"quick.csv": text}``."""
    from rotref import simulate
    return {"quick.csv": simulate.rows_csv(simulate.run_sweep(simulate.quick_tasks(), workers=1))}


PARTS = (quick,)


def run_part(index: int) -> dict[str, str]:
    """Run ``PARTS[index]`` (a top-level function, so that a worker process can run it)."""
    return PARTS[index]()


def submit(pool: Executor) -> list[Future[dict[str, str]]]:
    """Start every part in ``pool``; :func:`collect` gathers the texts."""
    return [pool.submit(run_part, i) for i in range(len(PARTS))]


def collect(started: Sequence[Future[dict[str, str]]]) -> dict[Path, str]:
    """The texts of :func:`submit`'s parts, keyed by path."""
    out: dict[str, str] = {}
    for job in started:
        out.update(job.result())
    return {PIPELINE_DIR / name: out[name] for name in FILES}

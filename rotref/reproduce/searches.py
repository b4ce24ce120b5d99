"""The searches over readings, committed as data: ``data/searches/*.csv``.

Each stage chose its reading by a search that scores every named reading on the printed tables of
both experiments (:mod:`rotref.reproduce.photogrammetry`, :mod:`rotref.reproduce.circle`,
:mod:`rotref.reproduce.weighted`). ``python -m rotref reproduce`` runs the searches and writes their
results here, one tidy CSV per search, best reading first; ``reproduce --check`` compares a fresh run
with them (:mod:`rotref.reproduce.compare`), and the book reads them (the notebooks run no search).
Nothing here computes: every number comes from the stage's own search function.

=====================  ====================================================  ==============================
file                   search                                                scored on
=====================  ====================================================  ==============================
resection.csv          :func:`rotref.reproduce.photogrammetry.resection_search`     Tables 8 and 11
intersection.csv       :func:`rotref.reproduce.photogrammetry.intersection_search`  Tables 9 and 12
classical.csv          :func:`rotref.reproduce.circle.search_classical`             Tables 10 and 13
equal_weight.csv       :func:`rotref.reproduce.circle.search_equal_weight`          Table 14, Table 21's radius
weighting.csv          :func:`rotref.reproduce.weighted.search_weighting`           Tables 16 and 18
meeting.csv            :func:`rotref.reproduce.weighted.search_meeting`             centres of Tables 17 and 19
radius.csv             :func:`rotref.reproduce.weighted.search_radius`              radii of Tables 17 and 19
focal_scan.csv         :func:`rotref.reproduce.photogrammetry.focal_scan`           Table 9 (a diagnostic, P01)
implied_focal.csv      :func:`rotref.reproduce.photogrammetry.implied_focal_length` Table 8 (a diagnostic)
weighted_errors.csv    :func:`rotref.reproduce.erratum.weighted_errors`            Tables 20-21 over every weighting reading
focal_band.csv         :func:`rotref.reproduce.photogrammetry.points_verdict_against_focal`  Table 9 near the fitted f_1
images_alone.csv       :func:`rotref.reproduce.photogrammetry.images_alone`         Tables 6-7 alone (P06, P11)
=====================  ====================================================  ==============================

Units are in the column names; a score is dimensionless (its definition is in the name).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any, TypeAlias

from rotref.paper import DATA_DIR

SEARCH_DIR = DATA_DIR / "searches"

LOG_SCORE = "score (sum of log10(1 + |diff| / half unit))"
TOL_SCORE = "score (sum of |diff| / tolerance)"

SearchRow: TypeAlias = dict[str, str | int]
"""One row of a search file: column -> a number as text (:func:`_g`) or a count, or the reading."""


def _g(x: float) -> str:
    """A float as text with 10 significant digits (``inf`` for a reading that failed)."""
    return f"{float(x):.10g}"


def resection() -> list[SearchRow]:
    """Every resection reading and its score over Tables 8 and 11, best first."""
    from rotref.reproduce.photogrammetry import resection_search
    return [{"reading": r, LOG_SCORE: _g(s)} for r, s in resection_search()]


def intersection() -> list[SearchRow]:
    """Every intersection reading and its score over Tables 9 and 12, best first."""
    from rotref.reproduce.photogrammetry import intersection_search
    return [{"reading": r, LOG_SCORE: _g(s)} for r, s in intersection_search()]


def _circle_rows(found: Sequence[Mapping[str, Any]]) -> list[SearchRow]:
    return [{"reading": d["variant"], "matched (cells)": d["matched"], "cells": d["cells"],
             TOL_SCORE: _g(d["score"])} for d in found]


def classical() -> list[SearchRow]:
    """Every classical-fit reading scored on Tables 10 and 13, best first."""
    from rotref.reproduce.circle import search_classical
    return _circle_rows(search_classical())


def equal_weight() -> list[SearchRow]:
    """Every equal-weight reading scored on Table 14 and the equal-weight radius of Table 21, best first."""
    from rotref.reproduce.circle import search_equal_weight
    return _circle_rows(search_equal_weight())


def weighting() -> list[SearchRow]:
    """Every weighting reading with the worst absolute weight difference of each experiment, best first."""
    from rotref.reproduce.weighted import search_weighting
    return [{"reading": v.name, "score (worst |weight diff|)": _g(s), "worst_verification (weight)": _g(a),
             "worst_engineering (weight)": _g(b)} for s, v, a, b in search_weighting()]


def meeting() -> list[SearchRow]:
    """Every meeting-point reading: centre coordinates explained (of 18) and the worst differences."""
    from rotref.reproduce.weighted import search_meeting
    return [{"reading": "|".join(r), "explained (of 18)": n, "worst_verification (mm)": _g(a),
             "worst_engineering (mm)": _g(b)} for n, r, a, b in search_meeting()]


def radius() -> list[SearchRow]:
    """Every radius reading: radii explained (of 6) and the worst differences."""
    from rotref.reproduce.weighted import search_radius
    return [{"reading": "|".join(r), "explained (of 6)": n, "worst_verification (mm)": _g(a),
             "worst_engineering (mm)": _g(b)} for n, r, a, b in search_radius()]


def weighted_errors() -> list[SearchRow]:
    """For every weighting reading (in the order of ``weighting.csv``, best first), the corrected errors
    (mm) of the three methods in each experiment, the weighted one run with that reading, and how far
    (mm) that loop's centres stray from the plane of the test points at most."""
    from rotref.reproduce.erratum import loop_off_plane, weighted_errors as errors
    from rotref.reproduce.weighted import search_weighting
    rows: list[SearchRow] = []
    for _, v, _, _ in search_weighting():
        row: SearchRow = {"reading": v.name}
        for experiment, values in errors(v.name).items():
            for method, e in zip(("classical", "equal", "weighted"), values):
                row[f"{experiment}_{method} (mm)"] = _g(e)
            row[f"{experiment}_centre_off_plane (mm)"] = _g(loop_off_plane(experiment, v.name))
        rows.append(row)
    return rows


FOCAL_SCAN = tuple(float(f) for f in range(50, 61))
"""Trial focal lengths (mm) of the scan, besides the fitted one (to 0.01 mm)."""


def focal_scan() -> list[SearchRow]:
    """The verification test points' largest miss (mm) for each trial focal length: every value of
    :data:`FOCAL_SCAN` and the fitted focal length rounded to 0.01 mm, in increasing order."""
    from rotref.reproduce.photogrammetry import fitted_focal_length, focal_scan as scan
    trial = sorted(set(FOCAL_SCAN) | {round(float(fitted_focal_length("verification")["value"]), 2)})
    return [{"focal_length (mm)": _g(f), "largest_miss (mm)": _g(m)} for f, m in zip(trial, scan("verification", trial))]


def implied_focal() -> list[SearchRow]:
    """Per photo of the verification test, the focal length (mm) whose resection (under the reading the
    resection search chose) lands nearest the printed camera centre (Table 8)."""
    from rotref.reproduce.photogrammetry import implied_focal_length
    from rotref.reproduce.photogrammetry import chosen_resection_variant
    found = implied_focal_length("verification", chosen_resection_variant())
    return [{"experiment": "verification", "photo": photo, "focal_length (mm)": _g(f)}
            for photo, f in zip(("left", "right"), found)]


def focal_band() -> list[SearchRow]:
    """The joint verdict of Table 9 on the stage path (from the printed Table 8) for focal lengths a
    few standard errors either side of the fitted ``f_1`` (a diagnostic of how narrow the consistent
    band is)."""
    from rotref.reproduce.photogrammetry import points_verdict_against_focal
    return [{"offset (standard errors)": _g(d["steps"]), "focal_length (mm)": _g(d["focal_length"]),
             "statistic": _g(d["statistic"]), "p_value": _g(d["p_value"]), "verdict": str(d["verdict"])}
            for d in points_verdict_against_focal("verification")]


def images_alone() -> list[SearchRow]:
    """Per experiment, the focal length the control points' image coordinates alone prefer (mm, with
    its standard error), the image RMS residuals (mm) there, at Table 5's f and under the printed
    orientation, and the largest image residual (mm) of the pointer points a, b under our resections
    at the fitted f (beside the control points' own residual standard deviation there) and at the
    images' own f."""
    from rotref.reproduce.photogrammetry import images_alone as alone
    rows: list[SearchRow] = []
    for e in ("verification", "engineering"):
        d = alone(e)
        rows.append({"experiment": e, "focal_length (mm)": _g(d["focal_length"]),
                     "standard_error (mm)": _g(d["standard_error"]), "dof": d["dof"],
                     "image_rms_fit (mm)": _g(d["rms_fit"]), "s0_fit (mm)": _g(d["s0_fit"]),
                     "image_rms_stated (mm)": _g(d["rms_stated"]), "image_rms_printed (mm)": _g(d["rms_printed"]),
                     "pointer_largest_residual (mm)": _g(d["pointer_largest"]),
                     "control_s0_fitted (mm)": _g(d["control_s0_fitted"]),
                     "pointer_largest_image_f (mm)": _g(d["pointer_largest_image_f"])})
    return rows


SEARCHES: dict[str, Callable[[], list[SearchRow]]] = {
    "weighted_errors.csv": weighted_errors, "equal_weight.csv": equal_weight, "radius.csv": radius,
    "meeting.csv": meeting, "resection.csv": resection, "focal_scan.csv": focal_scan, "weighting.csv": weighting,
    "implied_focal.csv": implied_focal, "intersection.csv": intersection, "classical.csv": classical,
    "focal_band.csv": focal_band, "images_alone.csv": images_alone,
}
"""Each committed search file and the function that writes its rows (longest first, so that two
workers end together)."""


def to_csv(rows: Sequence[Mapping[str, str | int]]) -> str:
    """The rows as CSV text (header from the first row's keys)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def text_of(name: str) -> str:
    """The CSV text of one search file (``name`` a key of :data:`SEARCHES`)."""
    if name not in SEARCHES:
        raise ValueError(f"unknown search file {name!r}; known: {sorted(SEARCHES)}")
    return to_csv(SEARCHES[name]())


IN_RECORD = ("resection.csv", "intersection.csv", "weighting.csv", "focal_scan.csv", "implied_focal.csv",
             "focal_band.csv")
"""The searches whose winners the record itself uses (its chosen readings), and the diagnostics that
stand on them and on its fitted focal lengths: the record's process has computed those already, so
:func:`collect` writes these there instead of running the searches again in a worker."""


def submit(pool: Executor) -> dict[Path, Future[str]]:
    """Start every search but :data:`IN_RECORD` in ``pool`` (longest first); :func:`collect` gathers the
    texts."""
    return {SEARCH_DIR / name: pool.submit(text_of, name) for name in SEARCHES if name not in IN_RECORD}


def collect(started: Mapping[Path, Future[str]]) -> dict[Path, str]:
    """The texts of every search, keyed by path, in the order of :data:`SEARCHES`: :func:`submit`'s from
    their workers, :data:`IN_RECORD`'s computed here (after the record, from its cached searches)."""
    return {SEARCH_DIR / name: (started[SEARCH_DIR / name].result() if SEARCH_DIR / name in started
                                else text_of(name)) for name in SEARCHES}


__all__ = ["SEARCH_DIR", "SEARCHES", "LOG_SCORE", "TOL_SCORE", "resection", "intersection", "classical",
           "equal_weight", "weighting", "weighted_errors", "focal_band", "images_alone", "meeting", "radius", "focal_scan", "implied_focal", "FOCAL_SCAN", "IN_RECORD", "to_csv", "text_of", "submit", "collect"]

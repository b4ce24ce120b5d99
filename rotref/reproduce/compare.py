"""Compare a fresh recomputation of the record with the committed files, within stated tolerances.

``python -m rotref reproduce --check`` never compares float text byte for byte: another CPU, BLAS
kernel or Python changes the last digits of a resection or a least-squares solve. Each file has rules
(:data:`RULES`): which columns identify a row (``key``), which are numbers and how far each may move
(``numeric``: a function of the committed row giving the allowed absolute difference), and which are
text compared exactly (everything else: statuses, verdicts, readings, findings, notes). A file
without rules (the register) is compared exactly.

The numerical tolerances:

``reproduction.csv``
    ``recomputed``, ``abs_diff``, ``tolerance``: the row's own ``check_tolerance``
    (:func:`rotref.reproduce.record.check_tolerance`: a thousandth of its rounding tolerance, or the
    conditioning bound); ``tolerance_half_units`` the same in half units plus the 0.05 of its
    one-decimal text; ``check_tolerance`` 10 % (two significant digits).
``table_verdicts.csv``
    ``statistic`` 0.1 % (four significant digits); ``p_value`` and ``p_misses`` five Monte Carlo
    standard errors (:data:`P_SE`: with the committed seed the draws are the same on every machine;
    under ``--seed N`` they are independent); ``p_se`` half of itself plus 1e-6 (it is the standard error of a count near its floor);
    ``p_chi2`` 1 %; ``chance_misses`` 0.01 plus 5 % (the misses of correlated numbers come together); ``verdict``
    exactly unless either is ``borderline``; ``deciding``: the same components in the same order, each
    within 0.02.
``fitted_parameters.csv``
    ``fitted_value`` a thousandth of its standard error; ``standard_error``, ``statistic`` 0.1 %;
    ``p_value`` 1 %.
``linearity.csv`` (only with ``--cross-check``)
    the same seeded draws on every machine: spreads 0.2 %, their standard errors 5 %, ratios 0.003.
``erratum/tableNN.csv``
    ``reading_value``, ``corrected_value``, ``corrected_minus_printed``: a hundredth of half a unit
    of the printed number.
``searches/*.csv`` (:mod:`rotref.reproduce.searches`)
    keyed by ``reading`` (the focal-length scan by its trial value), in the committed order (best first: a change of rank is a difference);
    every score and worst difference within 1e-6 of itself plus 1e-9 (the rank of a reading is
    decided far above that); counts of cells explained exactly.
    ``images_alone.csv`` by experiment: the focal length within a thousandth of its standard error,
    the other numbers within 1e-4 of themselves (a least-squares optimum, not a ranking).
``pipeline/quick.csv`` (:mod:`rotref.reproduce.pipeline`)
    the same seeded draws on every machine: each bias, RMSE and ratio to the bound within a tenth of
    its own Monte Carlo standard error (the column beside it), the standard errors within 1 %, the
    bounds and the span within 1e-6 of themselves; keys, seeds and trial counts exactly.
``monte_carlo/*.csv`` (:mod:`rotref.reproduce.monte_carlo`)
    the same seeded draws on every machine: every number within 1e-6 of itself plus 1e-9 (a
    heavy-tailed cell, a 30-degree arc, moves most); the keys (geometry, noise, estimator, ...) exactly.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeAlias

from rotref.reproduce.record import half_unit

Row: TypeAlias = dict[str, str]
"""One CSV row (:class:`csv.DictReader`): column -> text."""
Allowed: TypeAlias = Callable[[Row], float]
"""The allowed absolute difference of one number, from the committed row."""


def _rel(fraction: float, column: str) -> Allowed:
    return lambda row: fraction * abs(_num(row[column]))


def _p_allowed(column: str) -> Allowed:
    def allowed(row: Row) -> float:
        p = _num(row[column].lstrip("<"))
        # the draws are the first number of p_method; a text without one counts as not stated (mypy:
        # re.search gave None there and .group raised AttributeError)
        stated = re.search(r"(\d+)", row.get("p_method", "100000") or "100000")
        draws = int(stated.group(1)) if stated else 100000
        return P_SE * math.sqrt(max(p * (1 - p), 1.0 / draws) / draws) + 1e-12
    return allowed


P_SE = 5.0
"""Counted p-values may differ by this many Monte Carlo standard errors (enough for two independent
seeds, ``3 sqrt(2)``; with the same seed they are equal but for draws at the observed statistic)."""


def _same_verdict(old: str, new: str) -> bool:
    """Verdicts agree, or one of them is ``borderline`` (decided by the seed, and labelled so)."""
    return old == new or "borderline" in (old, new)


def _same_method(old: str, new: str) -> bool:
    """How a p-value was counted: the same but for the seed."""
    return re.sub(r"seed \d+", "seed N", old) == re.sub(r"seed \d+", "seed N", new)


def _record_allowed(row: Row) -> float:
    return _num(row["check_tolerance"]) * 1.05  # the text has two significant digits


def _half_units_allowed(row: Row) -> float:
    return _record_allowed(row) / half_unit(row["printed"]) + 0.05 + 1e-9


def _erratum_allowed(row: Row) -> float:
    return 1e-2 * half_unit(row["printed"]) + 1e-10 * abs(_num(row["printed"]))


@dataclass(frozen=True)
class Rule:
    """How one file is compared: its key columns and, per numeric column, the allowed difference."""

    key: tuple[str, ...]
    numeric: dict[str, Allowed] = field(default_factory=dict)
    special: dict[str, Callable[[str, str], bool]] = field(default_factory=dict)


def _same_deciding(old: str, new: str) -> bool:
    def parse(text: str) -> list[tuple[float, str]]:
        out = []
        for part in filter(None, (p.strip() for p in text.split(","))):
            value, _, name = part.partition(" ")
            out.append((float(value), name))
        return out
    a, b = parse(old), parse(new)
    return [n for _, n in a] == [n for _, n in b] and all(abs(x - y) <= 0.02 for (x, _), (y, _) in zip(a, b))


RULES: dict[str, Rule] = {
    "reproduction.csv": Rule(
        key=("table", "row", "column", "path", "reading"),
        numeric={"recomputed": _record_allowed, "abs_diff": _record_allowed, "tolerance": _record_allowed,
                 "tolerance_half_units": _half_units_allowed, "check_tolerance": _rel(0.1, "check_tolerance")}),
    "table_verdicts.csv": Rule(
        key=("table", "path", "reading"),
        numeric={"statistic": _rel(1e-3, "statistic"), "p_value": _p_allowed("p_value"),
                 "p_se": lambda row: 0.5 * _num(row["p_se"]) + 1e-6, "p_chi2": _rel(1e-2, "p_chi2"),
                 "chance_misses": lambda row: 0.01 + 0.05 * _num(row["chance_misses"]), "p_misses": _p_allowed("p_misses")},
        special={"deciding": _same_deciding, "verdict": _same_verdict, "p_method": _same_method}),
    "fitted_parameters.csv": Rule(
        key=("parameter",),
        numeric={"fitted_value (mm)": lambda row: 1e-3 * _num(row["standard_error (mm)"]),
                 "standard_error (mm)": _rel(1e-3, "standard_error (mm)"),
                 "statistic": _rel(1e-3, "statistic"), "p_value": _rel(1e-2, "p_value")}),
    "linearity.csv": Rule(
        key=("table", "row", "column", "path", "reading"),
        numeric={"recomputed": lambda row: 1e-3 * _num(row["spread_linear"]) + 1e-6,
                 "spread_linear": _rel(2e-3, "spread_linear"), "spread_mc": _rel(2e-3, "spread_mc"),
                 "spread_mc_se": _rel(0.05, "spread_mc_se"), "ratio": lambda row: 3e-3}),
}
def _close(row_column: str) -> Allowed:
    return lambda row: 1e-6 * abs(_num(row[row_column])) + 1e-9


def _search_rule(*numbers: str) -> Rule:
    return Rule(key=("reading",), numeric={c: _close(c) for c in numbers})


_SCORES = ("score (sum of log10(1 + |diff| / half unit))", "score (sum of |diff| / tolerance)")
_WORST = ("worst_verification (mm)", "worst_engineering (mm)")
SEARCH_RULES: dict[str, Rule] = {
    "resection.csv": _search_rule(_SCORES[0]), "intersection.csv": _search_rule(_SCORES[0]),
    "classical.csv": _search_rule(_SCORES[1]), "equal_weight.csv": _search_rule(_SCORES[1]),
    "weighting.csv": _search_rule("score (worst |weight diff|)", "worst_verification (weight)",
                                  "worst_engineering (weight)"),
    "weighted_errors.csv": _search_rule(*(f"{e}_{m} (mm)" for e in ("verification", "engineering")
                                          for m in ("classical", "equal", "weighted", "centre_off_plane"))),
    "meeting.csv": _search_rule(*_WORST), "radius.csv": _search_rule(*_WORST),
    "focal_scan.csv": Rule(key=("focal_length (mm)",), numeric={"largest_miss (mm)": _close("largest_miss (mm)")}),
    "focal_band.csv": Rule(key=("offset (standard errors)", "verdict"),
                           numeric={c: _close(c) for c in ("focal_length (mm)", "statistic")}
                           | {"p_value": lambda row: 0.002}),
    "implied_focal.csv": Rule(key=("experiment", "photo"), numeric={"focal_length (mm)": _close("focal_length (mm)")}),
    "images_alone.csv": Rule(key=("experiment", "dof"),
                             numeric={"focal_length (mm)": lambda row: 1e-3 * _num(row["standard_error (mm)"])}
                             | {c: _rel(1e-4, c) for c in ("standard_error (mm)", "image_rms_fit (mm)", "s0_fit (mm)",
                                                           "image_rms_stated (mm)", "image_rms_printed (mm)",
                                                           "pointer_largest_residual (mm)", "control_s0_fitted (mm)",
                                                           "pointer_largest_image_f (mm)")}),
}
"""The rules of the committed searches (``data/searches/``), by file name."""
RULES.update(SEARCH_RULES)


def _mc_rule(key: tuple[str, ...], numbers: tuple[str, ...]) -> Rule:
    return Rule(key=key, numeric={c: _close(c) for c in numbers})


_MC_STATS = ("crb_std (mm)", "failures", "bias (mm)", "rmse (mm)", "median_abs (mm)", "trimmed_rmse (mm)",
             "efficiency", "trimmed_efficiency")
MONTE_CARLO_RULES: dict[str, Rule] = {
    "paper_geometries.csv": _mc_rule(("geometry", "sigma (mm)", "estimator"), _MC_STATS),
    "paired.csv": _mc_rule(("geometry", "sigma (mm)", "versus"), ("mean_diff (mm2)", "se (mm2)", "z")),
    "chance.csv": _mc_rule(("geometry",), ("chance (%)",)),
    "premise.csv": _mc_rule(("geometry", "sigma0 (mm)", "estimator"), _MC_STATS[1:]),  # no single CRB
    "premise_paired.csv": _mc_rule(("geometry", "sigma0 (mm)"), ("mean_diff (mm2)", "se (mm2)", "z")),
    "premise_ratios.csv": _mc_rule(("geometry", "point"), ("ratio",)),
    "grid.csv": _mc_rule(("estimator", "sigma (mm)", "n", "span_deg (deg)"),
                         _MC_STATS + ("robust_eff", "rmse_over_median")),
    "short_arcs.csv": _mc_rule(("estimator", "span_deg (deg)"), _MC_STATS + ("sigma (mm)", "robust_eff")),
}
"""The rules of the committed Monte Carlo study (``data/monte_carlo/``), by file name."""
RULES.update(MONTE_CARLO_RULES)

def _mc_se(se_column: str, fraction: float = 0.1) -> Allowed:
    return lambda row: fraction * abs(_num(row[se_column])) + 1e-9 * abs(_num(row[se_column.replace("_se", "")]))


_PIPE_SE = {"radius_bias (mm)": "radius_bias_se (mm)", "radius_rmse (mm)": "radius_rmse_se (mm)",
            "centre_rmse (mm)": "centre_rmse_se (mm)", "radius_ratio": "radius_ratio_se",
            "centre_ratio": "centre_ratio_se"}
PIPELINE_RULES: dict[str, Rule] = {
    "quick.csv": Rule(
        key=("experiment", "sigma_px (px)", "control_sigma (mm)", "distortion", "n", "span", "estimator"),
        numeric={**{c: _mc_se(se) for c, se in _PIPE_SE.items()},
                 **{se: _rel(0.01, se) for se in _PIPE_SE.values()},
                 "span_deg (deg)": _close("span_deg (deg)"), "crb_radius (mm)": _close("crb_radius (mm)"),
                 "crb_centre (mm)": _close("crb_centre (mm)"), "failures": lambda row: 1e-9}),
}
"""The rule of the simulated measurement's quick grid (``data/pipeline/quick.csv``)."""
RULES.update(PIPELINE_RULES)

_ERRATUM = Rule(key=("table", "row", "column"),
                numeric={"reading_value": _erratum_allowed, "corrected_value": _erratum_allowed,
                         "corrected_minus_printed": _erratum_allowed})


def rule_for(name: str) -> Rule | None:
    """The comparison rule of an output file (by its name), or ``None`` for an exact comparison."""
    if re.fullmatch(r"table\d\d\.csv", name):
        return _ERRATUM
    return RULES.get(name)


def _num(text: str) -> float:
    text = str(text).strip().lstrip("<")
    return float(text) if text else math.nan


@dataclass
class Comparison:
    """The outcome for one file: ``differences`` beyond tolerance (text lines) and the largest move of
    a number that stayed within it (``moved``: count; ``largest``: (fraction of its allowance, text))."""

    name: str
    rows: int = 0
    differences: list[str] = field(default_factory=list)
    moved: int = 0
    largest: tuple[float, str] = (0.0, "")

    @property
    def ok(self) -> bool:
        return not self.differences


def compare_text(name: str, old: str | None, new: str) -> Comparison:
    """Compare the committed text ``old`` of output file ``name`` with a fresh ``new`` under its rule."""
    out = Comparison(name, rows=max(new.count("\n") - 1, 0))
    if old is None:
        out.differences.append("the committed file is missing")
        return out
    rule = rule_for(name)
    if rule is None:
        if old != new:
            lines_old, lines_new = old.splitlines(), new.splitlines()
            first = next((i for i, (x, y) in enumerate(zip(lines_old, lines_new)) if x != y),
                         min(len(lines_old), len(lines_new)))
            out.differences.append(f"line {first + 1} differs (compared exactly)")
        return out
    ra, rb = list(csv.DictReader(io.StringIO(old))), list(csv.DictReader(io.StringIO(new)))
    cols_a = next(csv.reader(io.StringIO(old)), [])
    cols_b = next(csv.reader(io.StringIO(new)), [])
    if cols_a != cols_b:
        out.differences.append(f"columns differ: committed {cols_a}, fresh {cols_b}")
        return out
    for label, rows in (("committed", ra), ("fresh", rb)):
        bad = [i + 2 for i, r in enumerate(rows) if None in r or None in r.values()]
        if bad:
            out.differences.append(f"{label} file: line {bad[0]} has {'more' if None in rows[bad[0] - 2] else 'fewer'} "
                                   f"fields than its header")
            return out
    key = lambda r: tuple(r[k] for k in rule.key)  # noqa: E731
    ka, kb = [key(r) for r in ra], [key(r) for r in rb]
    if ka != kb:
        missing, extra = sorted(set(ka) - set(kb)), sorted(set(kb) - set(ka))
        what = []
        if missing:
            what.append(f"{len(missing)} committed rows missing, e.g. {'/'.join(missing[0])}")
        if extra:
            what.append(f"{len(extra)} new rows, e.g. {'/'.join(extra[0])}")
        out.differences.append("; ".join(what) or "rows in another order")
        return out
    for a, b in zip(ra, rb):
        where = "/".join(key(a))
        for col in cols_a:
            x, y = a[col], b[col]
            if x == y:
                continue
            if col in rule.numeric:
                allowed = rule.numeric[col](a)
                diff = abs(_num(x) - _num(y))
                if x.startswith("<") and y.startswith("<"):
                    ok = True  # both below the floor of their draws
                else:
                    ok = diff <= allowed
                if ok:
                    out.moved += 1
                    frac = diff / allowed if allowed > 0 else 0.0
                    if frac >= out.largest[0]:
                        out.largest = (frac, f"{where} {col}: {x} -> {y} (moved {diff:.2g}, "
                                             f"{100 * frac:.2g} % of the {allowed:.2g} allowed)")
                else:
                    out.differences.append(f"{where} {col}: committed {x}, fresh {y} "
                                           f"(moved {diff:.3g}, allowed {allowed:.3g})")
            elif col in rule.special:
                if rule.special[col](x, y):
                    out.moved += 1
                else:
                    out.differences.append(f"{where} {col}: committed {x!r}, fresh {y!r}")
            else:
                out.differences.append(f"{where} {col}: committed {x!r}, fresh {y!r} (compared exactly)")
    return out


__all__ = ["RULES", "Rule", "Comparison", "compare_text", "rule_for"]

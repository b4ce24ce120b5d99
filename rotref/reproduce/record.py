"""The reproduction record: its columns, the tolerance of a printed number, and its status.

A printed number is compared with our recomputation in two steps, both fixed before computing:

``reproduced``
    our value rounds to the print: ``|recomputed - printed| <= half_unit(printed)``, half a unit of the
    last printed digit.
``within_rounding``
    not reproduced, but ``|recomputed - printed| <= half_unit(printed) + spread``, where ``spread`` is
    the 95th percentile of the change in our output when every printed input of the stage carries an
    independent rounding error, uniform within half a unit of its own last digit (:func:`propagate`).
    The authors computed from unrounded inputs; this is how far that alone can move the result.
``not_reproduced``
    outside both.
``contradicted``
    the printed number cannot be right given other printed numbers (the note says which), whatever
    the method.

The ``tolerance`` column of a row holds ``half_unit + spread``, and ``tolerance_half_units`` the same
in half units of the printed digit (1 means "rounding of the output alone"; 40 means a check forty
times blunter than the print).

One tolerance method for every row (column ``tolerance_method``, :data:`TOLERANCE_METHOD`): each group
of rows (one table, one path, one reading) is computed by a function of the printed numbers that feed
it, and :func:`propagate` evaluates that function on a deterministic design: every rounded input moved
alone to either end of its rounding interval. The central differences are the chain's Jacobian times
the half units (:func:`sensitivities`); the spread of a row is the exact 95 % quantile of the
linearised change (:func:`abs_quantile`: a sum of independent uniform errors, computed from its
characteristic function, not sampled), and the group's covariance ``S^T S / 3`` feeds the table's
joint verdict (:func:`joint_verdict`). Nothing in a row depends on a seed or on the order of draws.
Where the linearisation is in doubt (resection, the weighted loop) a Monte Carlo of the nonlinear
chain cross-checks it (:mod:`rotref.reproduce.crosscheck`).

Further columns:

``kind``
    ``recomputed`` (computed from the printed inputs of the stage) or ``consistency`` (a printed number
    compared with other printed numbers: a copy, or arithmetic such as ``|R - 125|`` on a printed R).
``reading``
    ``stated`` (uses a parameter as the paper states it, where a fitted alternative exists),
    ``fitted`` (uses the fitted value, named in ``fitted``), or ``common`` (depends on no such parameter).
``repeats``
    empty, or the row this one repeats exactly (same printed text, same recomputed value, same reading):
    a repeat is shown but never counted twice.
``finding``
    the register entries (``;``-separated ids) that explain a row that is not reproduced or is
    contradicted (``data/inconsistencies/explains.csv``; P12 for a miss that rounding alone produces by
    chance in a table that is consistent as a whole).
``check_tolerance``
    how far a recomputation of this row on another machine may move before ``reproduce --check``
    calls it different: :func:`check_tolerance`.
``borderline``
    empty, or why the row's status is not decided with margin: its difference lies within
    ``check_tolerance`` of a threshold (half a unit, or the tolerance), or the Monte Carlo cross-check
    of the nonlinear chain gives another status (``data/linearity.csv``).

Digits kept: ``recomputed``, ``abs_diff`` and ``tolerance`` are written with three decimals more than
the printed number, far below what the rounding of the inputs decides (the tolerance) and far above the
numerical noise between machines (``check_tolerance``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rotref.readings import RECORD

__all__ = ["COLUMNS", "STATUSES", "PATHS", "ROW_KINDS", "READINGS", "QUANTILE", "TOLERANCE_METHOD", "SEED",
           "NULL_DRAWS", "VERDICT_P", "MARGIN_SE", "CHECK_FRACTION", "CONDITIONING_EPS", "printed_decimals",
           "half_unit", "status_for", "rounding_spread", "check_tolerance", "borderline_reason", "Row", "make_row",
           "rounding_design", "propagate", "sensitivities", "covariance_of", "abs_quantile", "spread_of",
           "group_rows", "joint_verdict", "joint_verdicts", "format_estimate", "RANK_DIGITS", "rank_key"]

COLUMNS = ["table", "row", "column", "printed", "recomputed", "abs_diff", "tolerance", "tolerance_half_units",
           "status", "kind", "reading", "fitted", "variant", "path", "repeats", "finding", "tolerance_method",
           "check_tolerance", "borderline", "note"]
STATUSES = ("reproduced", "within_rounding", "not_reproduced", "contradicted")
PATHS = ("stage", "end_to_end")
ROW_KINDS = ("recomputed", "consistency")
"""The ``kind`` of a row (column ``kind``): recomputed from printed inputs, or a consistency check."""
READINGS = tuple(r.name for r in RECORD.readings())
"""The record's readings (column ``reading``), in the record's order (:data:`rotref.readings.RECORD`)."""
QUANTILE = 0.95
"""The spread of a row is this quantile of ``|change|`` under the input rounding."""
TOLERANCE_METHOD = "linear (central differences at +/-h, exact 95% quantile)"
"""How every row's tolerance is made (the ``tolerance_method`` column)."""
SEED = 20211001
"""Default seed of the only random draws of the record: the null draws that count a table's p-value
(:func:`joint_verdict`). ``python -m rotref reproduce --seed N`` changes it; no status depends on it."""
NULL_DRAWS = 100_000
"""Draws of the rounding errors (under the linearised chain) that count a table's p-value."""
VERDICT_P = 0.01
"""A table's residual vector is ``inconsistent`` with rounding when its p-value is below this."""
MARGIN_SE = 3.0
"""A verdict is ``borderline`` when its counted p-value lies within this many Monte Carlo standard
errors of :data:`VERDICT_P`."""
CHECK_FRACTION = 1e-3
"""``reproduce --check`` allows a recomputed number to move by this fraction of its rounding tolerance."""
CONDITIONING_EPS = 1e-10
"""Relative accuracy assumed of one evaluation of a chain (its iterative solves converge to 1e-12
relative; BLAS kernels differ in the last bits): the conditioning bound of :func:`check_tolerance`."""


RANK_DIGITS = 9
"""Significant digits of a search score that decide a ranking; closer scores are a tie."""


def rank_key(score: float) -> float:
    """A search score as it decides a ranking: rounded to :data:`RANK_DIGITS` significant digits, so that
    readings whose scores are equal in exact arithmetic (and differ only in the last bits of a float,
    which move between CPUs and BLAS kernels) tie, and the tie is broken by the reading's name.

    >>> rank_key(0.1 + 0.2) == rank_key(0.3)
    True
    """
    return float(f"{score:.{RANK_DIGITS}g}")


def printed_decimals(printed: str) -> int:
    """Number of decimals of a printed number (``'57.30'`` -> 2, ``'400'`` -> 0)."""
    text = str(printed).strip()
    float(text)  # raises ValueError on a non-number
    return len(text.split(".")[1]) if "." in text else 0


def half_unit(printed: str) -> float:
    """Half a unit of the last printed digit (``'123.642'`` -> 0.0005)."""
    return 0.5 * 10.0 ** (-printed_decimals(printed))


def status_for(printed: str, recomputed: float, spread: float = 0.0, contradicted: bool = False) -> str:
    """Status of one printed number (see the module docstring)."""
    if contradicted:
        return "contradicted"
    if not np.isfinite(recomputed):
        return "not_reproduced"
    diff = abs(float(recomputed) - float(printed))
    h = half_unit(printed)
    # a tiny allowance for binary floating point at the exact half-unit boundary
    eps = 1e-9 * max(1.0, abs(float(printed)))
    if diff <= h + eps:
        return "reproduced"
    if diff <= h + spread + eps:
        return "within_rounding"
    return "not_reproduced"


def rounding_spread(func: Callable[..., Any], inputs: ArrayLike, half_units: ArrayLike, quantile: float = QUANTILE,
                    batched: bool = False) -> np.ndarray:
    """95th percentile of ``|func(inputs + e) - func(inputs)|`` for uniform rounding errors ``e``, linearised.

    Parameters
    ----------
    func : callable
        Maps an array shaped like ``inputs`` to an array of outputs (any shape).
    inputs : array_like
        The printed inputs of the stage, as floats.
    half_units : array_like
        Half a unit of the last printed digit of each input (broadcast against ``inputs``); 0 for an
        input that is exact.
    quantile : float
        The quantile of ``|change|`` (0.95).
    batched : bool
        ``func`` accepts a leading batch axis: the whole design goes through one call.

    Returns
    -------
    numpy.ndarray
        The spread of each output, shaped like ``func(inputs)`` (:func:`propagate`, :func:`spread_of`).
    """
    return spread_of(propagate(func, inputs, half_units, batched)[1], quantile)


def check_tolerance(tolerance: float, recomputed: float) -> float:
    """How far a recomputed number may move between machines before ``reproduce --check`` objects.

    ``max(CHECK_FRACTION * tolerance, CONDITIONING_EPS * max(1, |recomputed|))``: a thousandth of the
    rounding tolerance that decides the row, or the numerical accuracy of one evaluation of the chain,
    whichever is larger. Differences between OpenBLAS kernels and Pythons are measured to be far below
    it (README, Portability).
    """
    r = abs(float(recomputed)) if np.isfinite(recomputed) else 0.0
    return max(CHECK_FRACTION * float(tolerance), CONDITIONING_EPS * max(1.0, r))


def borderline_reason(printed: str, recomputed: float, tolerance: float, margin: float) -> str:
    """Why a status is not decided with ``margin`` (empty when it is): the difference lies within
    ``margin`` of half a printed unit or of the tolerance, so noise of that size could change it."""
    if not np.isfinite(recomputed):
        return ""
    diff = abs(float(recomputed) - float(printed))
    for name, edge in (("half a printed unit", half_unit(printed)), ("the tolerance", tolerance)):
        if abs(diff - edge) <= margin:
            return f"|diff| {diff:.3g} lies within {margin:.2g} of {name} ({edge:.6g})"
    return ""


@dataclass
class Row:
    """One printed number compared with its recomputation (one line of data/reproduction.csv)."""

    table: int
    row: str
    column: str
    printed: str
    recomputed: float
    tolerance: float
    status: str
    variant: str
    path: str
    note: str = ""
    kind: str = "recomputed"
    reading: str = "common"
    fitted: str = ""
    repeats: str = ""
    finding: str = ""
    tolerance_method: str = TOLERANCE_METHOD
    linearity: str = ""
    """Empty, or why the Monte Carlo cross-check of the nonlinear chain could change the status
    (:mod:`rotref.reproduce.crosscheck`); shown in ``borderline``."""
    deltas: np.ndarray | None = field(default=None, repr=False, compare=False)
    """Changes of the recomputed value on the group's rounding design (:func:`propagate`); not written."""
    group: str = field(default="", repr=False, compare=False)
    """Identifier of the propagation the deltas came from (rows of one group share the design)."""

    @property
    def abs_diff(self) -> float:
        return abs(float(self.recomputed) - float(self.printed))

    @property
    def tolerance_half_units(self) -> float:
        return self.tolerance / half_unit(self.printed)

    @property
    def check_tolerance(self) -> float:
        return check_tolerance(self.tolerance, self.recomputed)

    @property
    def borderline(self) -> str:
        if self.status == "contradicted":
            return ""
        reasons = [borderline_reason(self.printed, self.recomputed, self.tolerance, self.check_tolerance),
                   self.linearity]
        return "; ".join(r for r in reasons if r)

    def as_dict(self) -> dict:
        derived = ("abs_diff", "tolerance_half_units", "check_tolerance", "borderline")
        d = {k: getattr(self, k) for k in COLUMNS if k not in derived}
        digits = printed_decimals(self.printed) + 3
        def fmt(x):
            return "" if not np.isfinite(x) else f"{float(x):.{digits}f}"
        d["recomputed"] = fmt(self.recomputed)
        d["abs_diff"] = fmt(self.abs_diff) if np.isfinite(self.recomputed) else ""
        d["tolerance"] = fmt(self.tolerance)
        d["tolerance_half_units"] = f"{self.tolerance_half_units:.1f}"
        d["check_tolerance"] = f"{self.check_tolerance:.2g}"
        d["borderline"] = self.borderline
        return {k: d[k] for k in COLUMNS}


def make_row(table: int, row: str, column: str, printed: str, recomputed: float, spread: float,
             variant: str, path: str, note: str = "", contradicted: bool = False, kind: str = "recomputed",
             reading: str = "common", fitted: str = "", deltas: ArrayLike | None = None, group: str = "") -> Row:
    """Build a :class:`Row`, computing tolerance and status from the rules above."""
    if path not in PATHS:
        raise ValueError(f"path must be one of {PATHS}, got {path!r}")
    if kind not in ROW_KINDS:
        raise ValueError(f"kind must be one of {ROW_KINDS}, got {kind!r}")
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}, got {reading!r}")
    spread = float(spread) if np.isfinite(spread) else 0.0
    return Row(table=int(table), row=str(row), column=str(column), printed=str(printed),
               recomputed=float(recomputed), tolerance=half_unit(printed) + spread,
               status=status_for(printed, recomputed, spread, contradicted),
               variant=variant, path=path, note=note, kind=kind, reading=reading, fitted=fitted,
               deltas=None if deltas is None else np.asarray(deltas, dtype=float), group=group)


# ---------------------------------------------------------------------------------------------------
# one propagation method for every row: linear, deterministic


def rounding_design(inputs: ArrayLike, half_units: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``(x0, e)``: the printed inputs as floats and the deterministic design of :func:`propagate`.

    ``e`` has shape ``(2 m,) + x0.shape`` for the ``m`` inputs with a non-zero half unit ``h_i``:
    rows ``2 i`` and ``2 i + 1`` move input ``i`` alone by ``+h_i`` and ``-h_i`` (the ends of its
    rounding interval). No random numbers: the design depends only on the inputs' half units.
    """
    x0 = np.asarray(inputs, dtype=float)
    h = np.broadcast_to(np.asarray(half_units, dtype=float), x0.shape).ravel()
    if np.any(~np.isfinite(h)) or np.any(h < 0):
        raise ValueError("half units must be finite and non-negative")
    moved = np.flatnonzero(h > 0)
    e = np.zeros((2 * len(moved), x0.size))
    e[2 * np.arange(len(moved)), moved] = h[moved]
    e[2 * np.arange(len(moved)) + 1, moved] = -h[moved]
    return x0, e.reshape((2 * len(moved),) + x0.shape)


def propagate(func: Callable[..., Any], inputs: ArrayLike, half_units: ArrayLike,
              batched: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Value of ``func`` at the printed ``inputs`` and its changes on the rounding design.

    Returns ``(y0, deltas)``: ``y0 = func(inputs)`` and ``deltas[k] = func(inputs + e_k) - y0`` for the
    design ``e`` of :func:`rounding_design` (each rounded input moved alone to either end of its
    rounding interval, ``±h_i``). Stages downstream of a chain evaluate their own outputs at the same
    design points, so their deltas line up with these. From the deltas, :func:`sensitivities` gives
    the central-difference change per half unit of each input, and :func:`spread_of` and
    :func:`covariance_of` the linear propagation of uniform rounding errors.

    Every design point must succeed: a ``ValueError`` or a non-finite value at one of them means that
    rounding alone can break the computation, and is raised (naming the input).
    """
    x0, e = rounding_design(inputs, half_units)
    if batched:  # the printed inputs and every design point in one call
        both = np.asarray(func(np.concatenate([x0[None], x0 + e])), dtype=float)
        y0, y = both[0], both[1:]
        if not np.all(np.isfinite(y0)):
            raise ValueError("the computation fails at the printed inputs")
    else:
        y0 = np.asarray(func(x0), dtype=float)
        out = []
        for k in range(len(e)):
            try:
                out.append(np.asarray(func(x0 + e[k]), dtype=float))
            except ValueError as exc:
                raise ValueError(f"input {_moved_index(e, k)} moved by its rounding breaks the computation: "
                                 f"{exc}") from exc
        y = np.stack(out) if out else np.zeros((0,) + y0.shape)
    d = y - y0
    bad = ~np.all(np.isfinite(d.reshape(len(d), -1)), axis=1)
    if bad.any():
        raise ValueError(f"input {_moved_index(e, int(np.flatnonzero(bad)[0]))} moved by its rounding gives a "
                         "non-finite result")
    return y0, d


def _moved_index(e: np.ndarray, k: int) -> int:
    return int(np.flatnonzero(e[k].ravel())[0])


def sensitivities(deltas: ArrayLike) -> np.ndarray:
    """Change of each output per half unit of each rounded input, ``(m, ...)``: the central difference
    ``(f(x + h_i) - f(x - h_i)) / 2`` from the design deltas of :func:`propagate`."""
    d = np.asarray(deltas, dtype=float)
    if len(d) % 2:
        raise ValueError(f"design deltas come in +/- pairs, got {len(d)} rows")
    return 0.5 * (d[0::2] - d[1::2])


def covariance_of(deltas: ArrayLike) -> np.ndarray:
    """Covariance of the outputs (flattened) under independent uniform rounding of every input,
    linearised: ``S^T S / 3`` with ``S`` the :func:`sensitivities` (a uniform error on ``±h`` has
    variance ``h^2 / 3``)."""
    s = sensitivities(deltas)
    s = s.reshape(len(s), -1)
    return s.T @ s / 3.0


def abs_quantile(coefficients: ArrayLike, quantile: float = QUANTILE) -> float:
    """Quantile of ``|sum_i a_i U_i|`` for independent ``U_i`` uniform on ``[-1, 1]``, computed, not sampled.

    The sum ``X`` lies in ``[-A, A]`` with ``A = sum |a_i|``; its characteristic function is
    ``phi(t) = prod_i sin(a_i t) / (a_i t)``. Expanding the density in a Fourier series of period
    ``2 A`` (which holds it without overlap) gives, for ``0 <= x <= A``,
    ``P(|X| <= x) = x / A + sum_{k >= 1} phi(pi k / A) 2 sin(pi k x / A) / (pi k)``. The series is
    summed until the bound on its remainder from the three largest ``|a_i|`` is below 1e-9 (at most
    2^18 terms), and the quantile found by bisection to 1e-12 relative. With one input the series
    vanishes (the uniform's own quantile ``quantile * A``); with many it tends to the normal one.
    """
    a = np.abs(np.asarray(coefficients, dtype=float).ravel())
    a = np.sort(a[a > 0])[::-1]
    total = float(a.sum())
    if len(a) <= 1:
        return quantile * total
    a = a / total  # work in units of A: X / A has support [-1, 1], period 2, frequencies pi k
    # remainder bound: sum_{k>K} 2 / (pi k) prod_{j<=p} 1 / (a_j pi k) <= c K^-p / p, the p <= 3 largest
    top = a[:3]
    p = len(top)
    c = 2.0 / np.pi * np.prod(1.0 / (top * np.pi))
    terms = int(min(2 ** 18, max(64, np.ceil((c / (p * 1e-9)) ** (1.0 / p)))))
    k = np.arange(1, terms + 1, dtype=float)
    w = np.pi * k
    phi = np.ones(terms)
    for aj in a:
        phi *= np.sinc(aj * k)  # numpy's sinc(z) = sin(pi z) / (pi z)
    coef = phi * 2.0 / w

    def cdf(x: float) -> float:
        return x + float(coef @ np.sin(w * x))

    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if cdf(mid) < quantile:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return 0.5 * (lo + hi) * total


def spread_of(deltas: ArrayLike, quantile: float = QUANTILE) -> np.ndarray:
    """The spread of each output: the ``quantile`` (95 %) of ``|change|`` when every rounded input
    moves by an independent uniform error within half a unit of its last printed digit, linearised
    (:func:`sensitivities`, :func:`abs_quantile`). Shaped like one output."""
    s = sensitivities(deltas)
    flat = s.reshape(len(s), -1)
    out = np.array([abs_quantile(flat[:, j], quantile) for j in range(flat.shape[1])])
    return out.reshape(s.shape[1:])


def group_rows(table: int, cells: Sequence[tuple[str, str, str]], values: ArrayLike, deltas: ArrayLike,
               variant: str | Sequence[str], path: str, note: str | Sequence[str],
               contradicted: bool | Sequence[bool] | None = None, kind: str | Sequence[str] = "recomputed",
               reading: str = "common", fitted: str = "", group: str = "") -> list[Row]:
    """Rows of one group: ``cells`` is a list of ``(row, column, printed)``; ``values`` (d,) and
    ``deltas`` (design points, d) in the same order (:func:`propagate`); ``variant``, ``note``,
    ``contradicted`` and ``kind`` may be one value or one per cell."""
    values = np.asarray(values, dtype=float).ravel()
    deltas = np.asarray(deltas, dtype=float)
    deltas = deltas.reshape(len(deltas), -1)
    if len(cells) != values.size or deltas.shape[1] != values.size:
        raise ValueError(f"table {table}: {len(cells)} cells, {values.size} values, {deltas.shape[1]} deltas")
    if not np.all(np.isfinite(deltas)):
        raise ValueError(f"table {table}: a rounding design point failed downstream (non-finite deltas)")
    spread = spread_of(deltas)
    each = lambda x, i: x[i] if isinstance(x, (list, tuple)) else x  # noqa: E731
    contradicted = False if contradicted is None else contradicted
    group = group or f"{table}/{path}/{reading}"
    return [make_row(table, r, c, p, values[i], spread[i], each(variant, i), path, each(note, i),
                     bool(each(contradicted, i)), each(kind, i), reading, fitted, deltas[:, i], group)
            for i, (r, c, p) in enumerate(cells)]


def _deciding(load: np.ndarray, names: list[str]) -> str:
    """Up to three components of the deciding direction of at least 0.25, largest first; ties of the
    rounded value broken by the name, so the order never depends on the last bits."""
    keep = [i for i in range(len(load)) if round(abs(float(load[i])), 2) >= 0.25]
    keep.sort(key=lambda i: (-round(abs(float(load[i])), 2), names[i]))
    return ", ".join(f"{load[i]:+.2f} {names[i]}" for i in keep[:3])


def joint_verdict(rows: list[Row], fitted_direction: ArrayLike | None = None, seed: int = SEED,
                  n_draws: int = NULL_DRAWS) -> dict:
    """Test the residual vector of a set of rows (one table, path and reading) against rounding.

    Under the hypothesis that the authors ran our computation on unrounded inputs and rounded its
    outputs, the residual ``r = ours - printed`` is the change that rounding the printed inputs causes
    plus the rounding of the printed outputs: ``r = S^T u + h v`` with ``S`` the rows' sensitivities
    (:func:`sensitivities`), ``u`` and ``v`` independent and uniform on ``[-1, 1]`` and ``h`` half a
    printed unit of each output. Its covariance is ``C = S^T S / 3 + diag(h^2 / 3)``. The statistic is
    the squared Mahalanobis distance ``r^T C^-1 r``: a common shift that shared inputs produce costs
    little, a pattern they cannot produce costs much, even when each number alone is inside its
    tolerance.

    The p-value is counted from ``n_draws`` seeded draws of ``(u, v)``, because under uniform rounding
    the statistic is not chi-square distributed (its tail is lighter): ``p = (1 + #{T* >= T}) /
    (n_draws + 1)``, with Monte Carlo standard error ``p_se``; ``p_chi2`` gives the chi-square value
    for comparison. ``fitted_direction`` (d,), when a parameter was fitted to these same numbers, is
    the change of ``r`` per unit of that parameter: the residual and every draw are then projected off
    it (generalised least squares), and ``dof`` is one less.

    The verdict is ``consistent`` when ``p - MARGIN_SE p_se > VERDICT_P``, ``inconsistent`` when
    ``p + MARGIN_SE p_se < VERDICT_P``, else ``borderline`` (the seed could decide it). The same draws
    count the per-number misses that rounding alone produces (``|r_i| > tolerance_i``): ``misses``
    observed, ``chance_misses`` expected, ``p_misses`` = P(at least as many). ``deciding`` is the
    direction of misses that decides, ``C^-1 r`` normalised, as its largest components (up to three of
    at least 0.25, e.g. ``-0.71 X (mm) D, +0.50 X (mm) B``).
    """
    return joint_verdicts([(rows, fitted_direction)], seed, n_draws)[0]


def joint_verdicts(groups: Sequence[tuple[list[Row], ArrayLike | None]], seed: int = SEED,
                   n_draws: int = NULL_DRAWS) -> list[dict]:
    """:func:`joint_verdict` of many sets of rows, each ``(rows, fitted_direction)``, in one pass.

    Every set is tested exactly as :func:`joint_verdict` tests it alone: its null draws are the seeded
    stream for its shape (numbers of rounded inputs and of rows), so sets of the same shape share one
    generation of the draws.
    """
    setups = [_verdict_setup(rows, direction) for rows, direction in groups]
    counts: list[tuple[int, np.ndarray]] = [(0, np.zeros(0, dtype=np.int64))] * len(setups)
    by_shape: dict[tuple[int, int], list[int]] = {}
    for i, st in enumerate(setups):
        by_shape.setdefault(st["s"].shape, []).append(i)
    chunk = 20_000
    for (m, d), members in by_shape.items():
        rng = np.random.default_rng(seed)
        exceed = dict.fromkeys(members, 0)
        misses = {i: np.zeros(d + 1, dtype=np.int64) for i in members}
        for start in range(0, n_draws, chunk):
            k = min(chunk, n_draws - start)
            u = _uniform(rng, (k, m))
            v = _uniform(rng, (k, d))
            for i in members:
                st = setups[i]
                vh = v * st["h"]
                rs = st["project"](np.add(u @ st["s"], vh, out=vh))
                t = np.sum((rs @ st["w"]) * rs, axis=1)
                exceed[i] += int(np.count_nonzero(t >= st["stat"]))
                misses[i] += np.bincount(np.count_nonzero(np.abs(rs) > st["tol"], axis=1), minlength=d + 1)
        for i in members:
            counts[i] = (exceed[i], misses[i])
    return [_verdict_result(st, exceed, miss_counts, n_draws, seed)
            for st, (exceed, miss_counts) in zip(setups, counts)]


def _verdict_setup(rows: list[Row], fitted_direction: ArrayLike | None) -> dict[str, Any]:
    """What :func:`joint_verdict` needs of one set of rows before its draws: sensitivities ``s`` (m, d),
    half units ``h``, tolerances ``tol``, the metric ``w`` (``C^-1``), ``project`` (off the fitted
    direction), the statistic, the misses, ``dof`` and the deciding direction's ingredients."""
    groups = {x.group for x in rows}
    deltas = [x.deltas for x in rows if x.deltas is not None]
    if len(groups) != 1 or len(deltas) != len(rows):
        raise ValueError(f"rows of one verdict must share one propagation, got groups {sorted(groups)}")
    r = np.array([x.recomputed - float(x.printed) for x in rows])
    h = np.array([half_unit(x.printed) for x in rows])
    tol = np.array([x.tolerance for x in rows])
    s = sensitivities(np.stack(deltas, axis=1))  # (m, d)
    c = s.T @ s / 3.0 + np.diag(h ** 2 / 3.0)
    w_mat = np.linalg.inv(c)
    w_mat = 0.5 * (w_mat + w_mat.T)
    dof = len(rows)
    g = None
    if fitted_direction is not None:
        g = np.asarray(fitted_direction, dtype=float).ravel()
        if g.shape != r.shape:
            raise ValueError(f"fitted_direction has {g.size} entries for {r.size} numbers")
        dof -= 1

    def project(x):  # off the fitted direction, in the metric of C^-1 (rows of x, or one vector)
        if g is None:
            return x
        wg = w_mat @ g
        return x - np.asarray(x @ wg)[..., None] * g / float(g @ wg)

    rp = project(r)
    stat = float(rp @ w_mat @ rp)
    misses = sum(status_for(x.printed, x.recomputed, x.tolerance - half_unit(x.printed)) == "not_reproduced"
                 for x in rows)
    return dict(s=s, h=h, tol=tol, w=w_mat, project=project, rp=rp, stat=stat, misses=misses, dof=dof,
                names=[f"{x.column} {x.row}" for x in rows])


def _verdict_result(st: dict[str, Any], exceed: int, miss_counts: np.ndarray, n_draws: int, seed: int) -> dict:
    """:func:`joint_verdict`'s answer from the counts of its draws."""
    from scipy.special import chdtrc  # the chi-square survival function (scipy.stats.chi2.sf), lighter to import

    stat, dof, misses, d = st["stat"], st["dof"], st["misses"], len(st["h"])
    p = (1 + exceed) / (n_draws + 1)
    se = float(np.sqrt(p * (1 - p) / n_draws))
    if p - MARGIN_SE * se > VERDICT_P:
        verdict = "consistent"
    elif p + MARGIN_SE * se < VERDICT_P:
        verdict = "inconsistent"
    else:
        verdict = "borderline"
    chance = float(np.arange(d + 1) @ miss_counts / n_draws)
    p_misses = (1 + int(miss_counts[misses:].sum())) / (n_draws + 1)
    # The deciding direction: C^-1 r, the normal of the statistic's level surface at r (the pattern of
    # misses along which the statistic grows fastest). Unique, unlike the eigenvectors of C.
    wr = st["w"] @ st["rp"]
    load = wr / np.linalg.norm(wr) if stat > 0 else wr
    return dict(numbers=d, statistic=stat, dof=dof, p_value=p, p_se=se, p_chi2=float(chdtrc(dof, stat)),
                verdict=verdict, misses=misses, chance_misses=chance, p_misses=p_misses,
                deciding=_deciding(load, st["names"]), draws=n_draws, seed=seed)


def _uniform(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """``rng.uniform(-1, 1, shape)``, the same numbers (``-1 + 2 U`` from the same stream), made faster."""
    u = rng.random(shape)
    u *= 2.0
    u -= 1.0
    return u


def format_estimate(value: float, se: float) -> str:
    """The value to the digit of its standard error's first two significant figures, the error in
    parentheses: ``format_estimate(52.594564, 0.024664)`` -> ``'52.595(25)'``."""
    if not (np.isfinite(se) and se > 0):
        return f"{value:g}"
    digits = max(0, 1 - int(np.floor(np.log10(se))))
    unit = 10.0 ** (-digits)
    return f"{value:.{digits}f}({int(round(se / unit))})"

"""The reproduction record: its columns, the tolerance of a printed number, and its status.

A printed number is compared with our recomputation in two steps, both fixed before computing:

``reproduced``
    our value rounds to the print: ``|recomputed - printed| <= half_unit(printed)``, half a unit of the
    last printed digit.
``within_rounding``
    not reproduced, but ``|recomputed - printed| <= half_unit(printed) + spread``, where ``spread`` is
    the 95th percentile of the change in our output when every printed input of the stage is moved by
    a uniform rounding error within half a unit of its own last digit (:func:`propagate`). The
    authors computed from unrounded inputs; this is how far that alone can move the result.
``not_reproduced``
    outside both.
``contradicted``
    the printed number cannot be right given other printed numbers (the note says which), whatever
    the method.

The ``tolerance`` column of a row holds ``half_unit + spread``, and ``tolerance_half_units`` the same
in half units of the printed digit (1 means "rounding of the output alone"; 40 means a check forty
times blunter than the print).

One tolerance method for every row: each group of rows (one table, one path, one reading) is computed
by a function of the printed numbers that feed it, and :func:`propagate` runs that function on
:data:`N_SAMPLES` seeded draws of uniform rounding errors of every one of those inputs. The spread of a
row is the 95th percentile of its ``|change|``; the joint samples of a group also give its covariance
for the table's joint verdict (:func:`joint_verdict`).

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
    contradicted (``data/inconsistencies/explains.csv``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

COLUMNS = ["table", "row", "column", "printed", "recomputed", "abs_diff", "tolerance", "tolerance_half_units",
           "status", "kind", "reading", "fitted", "variant", "path", "repeats", "finding", "note"]
STATUSES = ("reproduced", "within_rounding", "not_reproduced", "contradicted")
PATHS = ("stage", "end_to_end")
KINDS = ("recomputed", "consistency")
READINGS = ("stated", "fitted", "common")
N_SAMPLES = 200
"""Monte Carlo samples of the input rounding, the same for every row of the record."""
SEED = 20211001
"""Seed of those samples: the same draws for every group with the same inputs."""
VERDICT_P = 0.01
"""A table's residual vector is ``inconsistent`` with rounding when its p-value is below this."""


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


def rounding_spread(func, inputs, half_units, n_samples: int = 2000, seed: int = 20211001,
                    quantile: float = 0.95, batched: bool = False) -> np.ndarray:
    """95th percentile of ``|func(inputs + e) - func(inputs)|`` for uniform rounding errors ``e``.

    Parameters
    ----------
    func : callable
        Maps an array shaped like ``inputs`` to an array of outputs (any shape). It is called once per
        sample; a sample for which it raises ``ValueError`` or gives a non-finite value is skipped
        (:func:`propagate`).
    inputs : array_like
        The printed inputs of the stage, as floats.
    half_units : array_like
        Half a unit of the last printed digit of each input (broadcast against ``inputs``); 0 for an
        input that is exact.
    n_samples : int
        Number of Monte Carlo samples (seeded, so the result is reproducible).
    batched : bool
        ``func`` accepts a leading batch axis: all samples go through one call (the draws are the
        same as sample by sample; a ``ValueError`` then fails the whole call).

    Returns
    -------
    numpy.ndarray
        The spread of each output, shaped like ``func(inputs)``.
    """
    return spread_of(propagate(func, inputs, half_units, n_samples, seed, batched)[1], quantile)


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
    samples: np.ndarray | None = field(default=None, repr=False, compare=False)
    """Changes of the recomputed value under the rounding draws (aligned within a group); not written."""
    group: str = field(default="", repr=False, compare=False)
    """Identifier of the propagation the samples came from (rows of one group share the draws)."""

    @property
    def abs_diff(self) -> float:
        return abs(float(self.recomputed) - float(self.printed))

    @property
    def tolerance_half_units(self) -> float:
        return self.tolerance / half_unit(self.printed)

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in COLUMNS if k not in ("abs_diff", "tolerance_half_units")}
        digits = printed_decimals(self.printed) + 3
        def fmt(x):
            return "" if not np.isfinite(x) else f"{float(x):.{digits}f}"
        d["recomputed"] = fmt(self.recomputed)
        d["abs_diff"] = fmt(self.abs_diff) if np.isfinite(self.recomputed) else ""
        d["tolerance"] = fmt(self.tolerance)
        d["tolerance_half_units"] = f"{self.tolerance_half_units:.1f}"
        return {k: d[k] for k in COLUMNS}


def make_row(table: int, row: str, column: str, printed: str, recomputed: float, spread: float,
             variant: str, path: str, note: str = "", contradicted: bool = False, kind: str = "recomputed",
             reading: str = "common", fitted: str = "", samples=None, group: str = "") -> Row:
    """Build a :class:`Row`, computing tolerance and status from the rules above."""
    if path not in PATHS:
        raise ValueError(f"path must be one of {PATHS}, got {path!r}")
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}, got {reading!r}")
    spread = float(spread) if np.isfinite(spread) else 0.0
    return Row(table=int(table), row=str(row), column=str(column), printed=str(printed),
               recomputed=float(recomputed), tolerance=half_unit(printed) + spread,
               status=status_for(printed, recomputed, spread, contradicted),
               variant=variant, path=path, note=note, kind=kind, reading=reading, fitted=fitted,
               samples=None if samples is None else np.asarray(samples, dtype=float), group=group)


# ---------------------------------------------------------------------------------------------------
# one propagation method for every row


def rounding_draws(inputs, half_units, n_samples: int = N_SAMPLES, seed: int = SEED):
    """``(x0, e)``: the printed inputs as floats and ``n_samples`` seeded uniform rounding errors ``e``
    (shape ``(n_samples,) + x0.shape``) within ``±half_units``; the draws of :func:`propagate`."""
    x0 = np.asarray(inputs, dtype=float)
    h = np.broadcast_to(np.asarray(half_units, dtype=float), x0.shape)
    rng = np.random.default_rng(seed)
    return x0, rng.uniform(-1.0, 1.0, size=(n_samples,) + x0.shape) * h


def propagate(func, inputs, half_units, n_samples: int = N_SAMPLES, seed: int = SEED,
              batched: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Values and rounding changes of ``func`` at the printed ``inputs``.

    Draws ``n_samples`` seeded uniform errors ``e`` within ``±half_units`` of every input (the draws
    depend only on the seed and the inputs' shape, so two groups fed by the same inputs see the same
    draws) and returns ``(y0, deltas)``: ``y0 = func(inputs)`` and ``deltas[k] = func(inputs + e_k) - y0``
    for every draw that ``func`` accepts (a draw for which it raises ``ValueError`` or returns a
    non-finite value is dropped). With ``batched`` the draws go through one call (leading batch axis).
    """
    x0, e = rounding_draws(inputs, half_units, n_samples, seed)
    y0 = np.asarray(func(x0), dtype=float)
    if batched:
        y = np.asarray(func(x0 + e), dtype=float)
    else:
        out = []
        for k in range(n_samples):
            try:
                out.append(np.asarray(func(x0 + e[k]), dtype=float))
            except ValueError:
                out.append(np.full(y0.shape, np.nan))
        y = np.stack(out)
    d = y - y0
    ok = np.all(np.isfinite(d.reshape(len(d), -1)), axis=1)
    return y0, d[ok]


def spread_of(deltas, quantile: float = 0.95) -> np.ndarray:
    """95th percentile of ``|deltas|`` over the samples (axis 0): the spread of each output."""
    d = np.asarray(deltas, dtype=float)
    if len(d) == 0:
        return np.full(d.shape[1:], np.nan)
    return np.quantile(np.abs(d), quantile, axis=0)


def group_rows(table: int, cells, values, deltas, variant, path: str, note, contradicted=None,
               kind="recomputed", reading: str = "common", fitted: str = "", group: str = "") -> list[Row]:
    """Rows of one group: ``cells`` is a list of ``(row, column, printed)``; ``values`` (d,) and
    ``deltas`` (samples, d) in the same order; ``variant``, ``note``, ``contradicted`` and ``kind``
    may be one value or one per cell."""
    values = np.asarray(values, dtype=float).ravel()
    deltas = np.asarray(deltas, dtype=float).reshape(len(deltas), -1)
    deltas = deltas[np.all(np.isfinite(deltas), axis=1)]  # draws that failed downstream
    if len(cells) != values.size or deltas.shape[1] != values.size:
        raise ValueError(f"table {table}: {len(cells)} cells, {values.size} values, {deltas.shape[1]} samples")
    spread = spread_of(deltas)
    each = lambda x, i: x[i] if isinstance(x, (list, tuple)) else x  # noqa: E731
    contradicted = False if contradicted is None else contradicted
    group = group or f"{table}/{path}/{reading}"
    return [make_row(table, r, c, p, values[i], spread[i], each(variant, i), path, each(note, i),
                     bool(each(contradicted, i)), each(kind, i), reading, fitted, deltas[:, i], group)
            for i, (r, c, p) in enumerate(cells)]


def joint_verdict(rows: list[Row]) -> dict:
    """Test the residual vector of a set of rows (one table, path and reading) against rounding.

    Under the hypothesis that the authors ran our computation on unrounded inputs and rounded its
    outputs, the residual ``r = ours - printed`` is the change that rounding the printed inputs causes
    plus the rounding of the printed outputs. Its covariance ``C`` is the sample covariance of the
    rows' joint rounding draws (:func:`propagate`) plus ``diag(h^2 / 3)`` for the output rounding
    (``h`` half a printed unit). The statistic is the squared Mahalanobis distance ``r^T C^-1 r``,
    referred to chi-square with one degree of freedom per number: a common shift that shared inputs
    produce costs little, a pattern they cannot produce costs much, even when each number alone is
    inside its tolerance. Returns ``numbers``, ``statistic``, ``dof``, ``p_value``, ``verdict``
    (``consistent`` / ``inconsistent`` at :data:`VERDICT_P`) and ``deciding``: the direction of misses
    that decides, ``C^-1 r`` normalised, as its largest components (up to three of at least 0.25, e.g.
    ``-0.71 X (mm) D, +0.50 X (mm) B``: D's X missing in the opposite sense to B's weighs most).
    """
    from scipy.stats import chi2

    r = np.array([x.recomputed - float(x.printed) for x in rows])
    h = np.array([half_unit(x.printed) for x in rows])
    groups = {x.group for x in rows}
    if len(groups) != 1 or any(x.samples is None for x in rows):
        raise ValueError(f"rows of one verdict must share one propagation, got groups {sorted(groups)}")
    d = np.stack([x.samples for x in rows], axis=1)
    c = np.atleast_2d(np.cov(d, rowvar=False)) + np.diag(h ** 2 / 3.0)
    w = np.linalg.solve(c, r)
    stat = float(r @ w)
    # The deciding direction: w = C^-1 r, the normal of the statistic's level surface at r (the pattern
    # of misses along which the statistic grows fastest). Unique, unlike the eigenvectors of C, whose
    # basis is arbitrary where eigenvalues coincide (as they do where only output rounding acts).
    load = w / np.linalg.norm(w) if stat > 0 else w
    top = [i for i in np.argsort(-np.abs(load))[:3] if abs(load[i]) >= 0.25]
    deciding = ", ".join(f"{load[i]:+.2f} {rows[i].column} {rows[i].row}" for i in top)
    p = float(chi2.sf(stat, len(rows)))
    return dict(numbers=len(rows), statistic=stat, dof=len(rows), p_value=p,
                verdict="consistent" if p >= VERDICT_P else "inconsistent", deciding=deciding)


def format_estimate(value: float, se: float) -> str:
    """``52.5961(8)``: the value to the digit of its standard error's first two significant figures."""
    if not (np.isfinite(se) and se > 0):
        return f"{value:g}"
    digits = max(0, 1 - int(np.floor(np.log10(se))))
    unit = 10.0 ** (-digits)
    return f"{value:.{digits}f}({int(round(se / unit))})"

"""The reproduction record: its columns, the tolerance of a printed number, and its status.

A printed number is compared with our recomputation in two steps, both fixed before computing:

``reproduced``
    our value rounds to the print: ``|recomputed - printed| <= half_unit(printed)``, half a unit of the
    last printed digit.
``within_rounding``
    not reproduced, but ``|recomputed - printed| <= half_unit(printed) + spread``, where ``spread`` is
    the 95th percentile of the change in our output when every printed input of the stage is moved by
    a uniform rounding error within half a unit of its own last digit (:func:`rounding_spread`). The
    authors computed from unrounded inputs; this is how far that alone can move the result.
``not_reproduced``
    outside both.
``contradicted``
    the printed number cannot be right given other printed numbers (the note says which), whatever
    the method.

The ``tolerance`` column of a row holds ``half_unit + spread``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

COLUMNS = ["table", "row", "column", "printed", "recomputed", "abs_diff", "tolerance",
           "status", "variant", "path", "note"]
STATUSES = ("reproduced", "within_rounding", "not_reproduced", "contradicted")
PATHS = ("stage", "end_to_end")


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
        sample; a sample for which it raises ``ValueError`` is skipped.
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
    x0 = np.asarray(inputs, dtype=float)
    h = np.broadcast_to(np.asarray(half_units, dtype=float), x0.shape)
    y0 = np.asarray(func(x0), dtype=float)
    rng = np.random.default_rng(seed)
    if batched:
        e = rng.uniform(-1.0, 1.0, size=(n_samples,) + x0.shape) * h
        return np.quantile(np.abs(np.asarray(func(x0 + e), dtype=float) - y0), quantile, axis=0)
    deltas = []
    for _ in range(n_samples):
        e = rng.uniform(-1.0, 1.0, size=x0.shape) * h
        try:
            y = np.asarray(func(x0 + e), dtype=float)
        except ValueError:
            continue
        deltas.append(np.abs(y - y0))
    if not deltas:
        return np.full(y0.shape, np.nan)
    return np.quantile(np.stack(deltas), quantile, axis=0)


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

    @property
    def abs_diff(self) -> float:
        return abs(float(self.recomputed) - float(self.printed))

    def as_dict(self) -> dict:
        d = asdict(self)
        digits = printed_decimals(self.printed) + 3
        def fmt(x):
            return "" if not np.isfinite(x) else f"{float(x):.{digits}f}"
        d["recomputed"] = fmt(self.recomputed)
        d["abs_diff"] = fmt(self.abs_diff) if np.isfinite(self.recomputed) else ""
        d["tolerance"] = fmt(self.tolerance)
        return {k: d[k] for k in COLUMNS}


def make_row(table: int, row: str, column: str, printed: str, recomputed: float, spread: float,
             variant: str, path: str, note: str = "", contradicted: bool = False) -> Row:
    """Build a :class:`Row`, computing tolerance and status from the rules above."""
    if path not in PATHS:
        raise ValueError(f"path must be one of {PATHS}, got {path!r}")
    spread = float(spread) if np.isfinite(spread) else 0.0
    return Row(table=int(table), row=str(row), column=str(column), printed=str(printed),
               recomputed=float(recomputed), tolerance=half_unit(printed) + spread,
               status=status_for(printed, recomputed, spread, contradicted),
               variant=variant, path=path, note=note)

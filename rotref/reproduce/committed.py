"""The committed record, read back: what ``python -m rotref reproduce`` wrote under ``data/``.

Every reader of the record (the stages that read their own rows back, the erratum, the book's layout
in :mod:`rotref.reproduce.report`, the notebooks, the tests) takes the files from here, so each file is
parsed one way.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO

import pandas as pd

from rotref.paper import DATA_DIR

__all__ = ["load_record", "load_register", "load_verdicts", "load_search", "load_monte_carlo", "load_erratum",
           "ERRATUM_NUMBERS"]

ERRATUM_NUMBERS = ("reading_value", "corrected_value", "corrected_minus_printed")
"""The numeric columns of an erratum table (NaN where a number has no value)."""


def load_record(source: str | Path | IO[str] | None = None) -> pd.DataFrame:
    """The reproduction record, with ``printed`` kept as text (``source``: a path or file object,
    default ``data/reproduction.csv``)."""
    return pd.read_csv(DATA_DIR / "reproduction.csv" if source is None else source, dtype={"printed": str, "row": str, "column": str,
                                                           "variant": str, "note": str},
                       keep_default_na=False)


def load_register() -> pd.DataFrame:
    """The inconsistency register."""
    return pd.read_csv(DATA_DIR / "inconsistencies.csv", dtype=str, keep_default_na=False).assign(
        severity=lambda d: d["severity"].astype(int))


def load_verdicts() -> pd.DataFrame:
    """The joint verdict of every table, path and reading (``data/table_verdicts.csv``)."""
    return pd.read_csv(DATA_DIR / "table_verdicts.csv", keep_default_na=False,
                       dtype={"p_value": str, "p_misses": str, "deciding": str})


def load_search(name: str) -> pd.DataFrame:
    """One committed search over readings, ``data/searches/<name>.csv`` (best reading first; written by
    :mod:`rotref.reproduce.searches`); ``reading`` kept as text, a failed reading's score ``inf``."""
    path = DATA_DIR / "searches" / f"{name}.csv"
    if not path.is_file():
        known = sorted(p.stem for p in path.parent.glob("*.csv"))
        raise ValueError(f"no committed search {name!r} ({path}); known: {known}")
    return pd.read_csv(path, dtype={"reading": str}, keep_default_na=False)


def load_monte_carlo(name: str) -> pd.DataFrame:
    """One table of the committed Monte Carlo study, ``data/monte_carlo/<name>.csv`` (written by
    :mod:`rotref.reproduce.monte_carlo`), with the units taken off the column names (``rmse (mm)`` ->
    ``rmse``), i.e. with :mod:`rotref.study`'s own column names."""
    path = DATA_DIR / "monte_carlo" / f"{name}.csv"
    if not path.is_file():
        known = sorted(p.stem for p in path.parent.glob("*.csv"))
        raise ValueError(f"no committed Monte Carlo table {name!r} ({path}); known: {known}")
    frame = pd.read_csv(path, keep_default_na=False, na_values=["nan"])
    return frame.rename(columns=lambda c: c.split(" (")[0])


def load_erratum(n: int) -> pd.DataFrame:
    """The committed erratum of Table ``n`` (``data/erratum/tableNN.csv``, written by
    :mod:`rotref.reproduce.erratum`): one row per printed number, ``printed`` and the labels as text,
    :data:`ERRATUM_NUMBERS` as floats (NaN where empty)."""
    path = DATA_DIR / "erratum" / f"table{int(n):02d}.csv"
    if not path.is_file():
        known = sorted(int(p.stem[5:]) for p in path.parent.glob("table*.csv"))
        raise ValueError(f"no committed erratum for Table {n} ({path}); known: {known}")
    frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    frame["table"] = frame["table"].astype(int)
    for column in ERRATUM_NUMBERS:
        frame[column] = frame[column].replace("", "NaN").astype(float)
    return frame

"""The committed record, read back: what ``python -m rotref reproduce`` wrote under ``data/``.

Every reader of the record (the stages that read their own rows back, the erratum, the book's layout
in :mod:`rotref.reproduce.report`, the notebooks, the tests) takes the files from here, so each file is
parsed one way.
"""

from __future__ import annotations

import pandas as pd

from rotref.paper import DATA_DIR

__all__ = ["load_record", "load_register", "load_verdicts"]


def load_record(source=None) -> pd.DataFrame:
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

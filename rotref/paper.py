"""The paper's printed numbers: Tables 1-21 and the facts stated outside the tables.

Every table lives in ``data/paper/tableNN.csv`` with its cells kept as the printed text, so that the
printed precision of each number is known. Units are in the column names (or, where a table's rows
carry different units, in the row labels). ``data/paper/tables.csv`` indexes the tables, and
``data/paper/facts.csv`` holds the facts the reproduction needs that are stated (or inferred) in the
paper's prose.

Examples
--------
>>> from rotref.paper import table, printed, decimals
>>> table(9).loc["A", "X (mm)"]
375.597
>>> printed(5).loc["f_1 (mm)", "Numerical value"]
'57.30'
>>> int(decimals(5).loc["f_1 (mm)", "Numerical value"])
2
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import pandas as pd

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
PAPER_DIR = DATA_DIR / "paper"
TABLE_NUMBERS = tuple(range(1, 22))


def _check_number(n) -> int:
    try:
        ok = int(n) == n and int(n) in TABLE_NUMBERS
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(
            f"unknown table {n!r}: the paper has Tables {TABLE_NUMBERS[0]}-{TABLE_NUMBERS[-1]}"
        )
    return int(n)


def table_path(n: int) -> Path:
    """Path of the CSV file holding Table ``n``."""
    return PAPER_DIR / f"table{_check_number(n):02d}.csv"


@lru_cache(maxsize=None)
def _printed_cached(n: int) -> pd.DataFrame:
    path = table_path(n)
    frame = pd.read_csv(path, dtype=str, keep_default_na=False, encoding="utf-8")
    if frame.shape[1] < 2:
        raise ValueError(f"{path.name}: expected a label column and at least one value column")
    frame = frame.set_index(frame.columns[0])
    if frame.index.has_duplicates:
        raise ValueError(f"{path.name}: duplicate row labels {list(frame.index[frame.index.duplicated()])}")
    for column in frame.columns:
        for label, cell in frame[column].items():
            try:
                float(cell)
            except ValueError:
                raise ValueError(
                    f"{path.name}: cell ({label!r}, {column!r}) = {cell!r} is not a number"
                ) from None
    return frame


def printed(n: int) -> pd.DataFrame:
    """Table ``n`` with every cell as its printed string (trailing zeros kept, no units).

    Parameters
    ----------
    n : int
        Table number, 1-21.

    Returns
    -------
    pandas.DataFrame
        Index: the printed row labels in printed order (named after the printed header of the label
        column, or ``label`` where the paper prints none); columns in printed order, units in the
        names.

    Raises
    ------
    ValueError
        If ``n`` is not a table of the paper.
    """
    return _printed_cached(_check_number(n)).copy()


def table(n: int) -> pd.DataFrame:
    """Table ``n`` as floats, same labels as :func:`printed`."""
    return printed(n).astype(float)


def decimals(n: int) -> pd.DataFrame:
    """Number of printed decimal digits of every cell of Table ``n`` (0 for integers)."""
    return printed(n).map(lambda s: len(s.split(".")[1]) if "." in s else 0).astype(int)


def half_unit(n: int) -> pd.DataFrame:
    """Half a unit of the last printed digit of every cell of Table ``n`` (the rounding half-width)."""
    return decimals(n).map(lambda d: 0.5 * 10.0 ** (-d))


def tables() -> pd.DataFrame:
    """The table index: caption (in our words), experiment, units and transcription remarks."""
    return pd.read_csv(PAPER_DIR / "tables.csv", dtype={"table": int}, keep_default_na=False).set_index("table")


def facts() -> pd.DataFrame:
    """Facts stated or inferred outside the tables, with their source and, if inferred, how."""
    return pd.read_csv(PAPER_DIR / "facts.csv", dtype=str, keep_default_na=False).set_index("name")


def fact(name: str):
    """Value of one fact of ``data/paper/facts.csv``: a float where numeric, else the text.

    Raises
    ------
    ValueError
        If ``name`` is not a known fact (the message lists the known ones).
    """
    known = facts()
    if name not in known.index:
        raise ValueError(f"unknown fact {name!r}; known facts: {', '.join(known.index)}")
    value = known.loc[name, "value"]
    try:
        return float(value)
    except ValueError:
        return value

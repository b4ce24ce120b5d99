"""The committed searches and Monte Carlo tables: read back one way, compared under stated rules."""

import csv
import io

import pytest

from rotref.paper import DATA_DIR
from rotref.reproduce import committed, monte_carlo, searches
from rotref.reproduce.compare import compare_text, rule_for

FILES = sorted((DATA_DIR / "searches").glob("*.csv")) + sorted((DATA_DIR / "monte_carlo").glob("*.csv"))


def test_every_committed_file_is_written_by_reproduce():
    assert {p.name for p in (DATA_DIR / "searches").glob("*.csv")} == set(searches.SEARCHES)
    assert {p.name for p in (DATA_DIR / "monte_carlo").glob("*.csv")} == set(monte_carlo.FILES)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@pytest.mark.parametrize("path", FILES, ids=[f"{p.parent.name}/{p.name}" for p in FILES])
def test_every_number_is_compared_within_a_tolerance(path):
    # a float column that its rule does not name would be compared as exact text: machine noise would fail it
    rule = rule_for(path.name)
    assert rule is not None, path.name
    rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8"))))
    header = list(rows[0])
    assert set(rule.key) <= set(header) and set(rule.numeric) <= set(header)
    for column in header:
        if column in rule.key or column in rule.numeric:
            continue
        fractional = [r[column] for r in rows if _is_number(r[column]) and "." in r[column]]
        assert not fractional, f"{path.name}: column {column!r} holds fractions but has no tolerance"
    keys = [tuple(r[k] for k in rule.key) for r in rows]
    assert len(set(keys)) == len(keys), f"{path.name}: key {rule.key} is not unique"


@pytest.mark.parametrize("units", ["(mm)", "(mm2)", "(deg)", "(%)"])
def test_units_are_in_the_column_names(units):
    headers = {c for p in FILES for c in next(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))}
    assert any(c.endswith(units) for c in headers)


def test_a_moved_score_or_a_new_rank_is_a_difference():
    text = (DATA_DIR / "searches" / "classical.csv").read_text(encoding="utf-8")
    lines = text.splitlines()
    first = lines[1].split(",")
    nudged = "\n".join([lines[0], ",".join(first[:-1] + [f"{float(first[-1]) * (1 + 1e-9):.10g}"])] + lines[2:]) + "\n"
    assert compare_text("classical.csv", text, nudged).ok
    moved = "\n".join([lines[0], ",".join(first[:-1] + [f"{float(first[-1]) * 1.001:.10g}"])] + lines[2:]) + "\n"
    assert not compare_text("classical.csv", text, moved).ok
    swapped = "\n".join([lines[0], lines[2], lines[1]] + lines[3:]) + "\n"
    assert not compare_text("classical.csv", text, swapped).ok


def test_loaders_name_what_is_missing():
    with pytest.raises(ValueError, match="no committed search 'nope'"):
        committed.load_search("nope")
    with pytest.raises(ValueError, match="no committed Monte Carlo table 'nope'"):
        committed.load_monte_carlo("nope")
    with pytest.raises(ValueError, match="unknown search file"):
        searches.text_of("nope.csv")
    grid = committed.load_monte_carlo("grid")
    assert {"sigma", "span_deg", "rmse", "efficiency"} <= set(grid.columns)  # rotref.study's own names

"""The transcribed tables load with their printed shape, labels and units."""

import csv

import numpy as np
import pandas as pd
import pytest

from rotref import paper

SHAPES = {1: (6, 3), 2: (6, 3), 3: (3, 1), 4: (8, 1), 5: (2, 1), 6: (10, 4), 7: (10, 4), 8: (6, 2),
          9: (4, 3), 10: (1, 4), 11: (6, 2), 12: (4, 3), 13: (1, 4), 14: (1, 4), 15: (1, 4),
          16: (3, 3), 17: (3, 4), 18: (3, 3), 19: (3, 4), 20: (3, 3), 21: (3, 3)}


@pytest.mark.parametrize("n", range(1, 22))
def test_table_shape_and_agreement(n):
    t, p = paper.table(n), paper.printed(n)
    assert t.shape == SHAPES[n]
    assert list(t.index) == list(p.index) and list(t.columns) == list(p.columns)
    assert np.array_equal(t.to_numpy(), p.astype(float).to_numpy())
    assert t.dtypes.map(lambda d: d == float).all()


@pytest.mark.parametrize("n", range(1, 22))
def test_printed_round_trips_csv_text(n):
    with open(paper.table_path(n), encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    p = paper.printed(n)
    assert rows[0][1:] == list(p.columns)
    assert [r[0] for r in rows[1:]] == list(p.index)
    assert [r[1:] for r in rows[1:]] == p.to_numpy().tolist()


@pytest.mark.parametrize("n", range(1, 22))
def test_units_are_in_labels_not_cells(n):
    for cell in paper.printed(n).to_numpy().ravel():
        float(cell)  # a unit inside a cell would fail here


def test_known_cells_and_precision():
    assert paper.table(9).loc["A", "X (mm)"] == 375.597
    assert paper.printed(5).loc["f_1 (mm)", "Numerical value"] == "57.30"
    assert paper.decimals(5).loc["f_1 (mm)", "Numerical value"] == 2
    assert paper.decimals(18).to_numpy().min() == 7
    assert paper.printed(9).loc["B", "Z (mm)"] == "121.220"
    assert "(mm)" in paper.table(8).index[0] and "(rad)" in paper.table(8).index[3]
    assert "%" in paper.table(20).index[2]


@pytest.mark.parametrize("bad", [0, 22, -1, 2.5, "9", None])
def test_unknown_table_raises(bad):
    with pytest.raises(ValueError, match="Tables 1-21"):
        paper.table(bad)


def test_index_covers_every_table():
    idx = paper.tables()
    assert list(idx.index) == list(range(1, 22))
    assert set(idx["experiment"]) <= {"verification", "engineering", "camera"}
    assert idx["caption"].str.len().min() > 10


def test_facts():
    assert paper.fact("termination_threshold") == 4.0
    assert paper.fact("max_iterations") == 10.0
    assert paper.fact("seat_ring_diameter") == 2 * paper.fact("engineering_true_radius")
    with pytest.raises(ValueError, match="known facts"):
        paper.fact("nope")


def test_inferred_true_radii_follow_from_tables_20_21():
    for n, name in [(20, "verification_true_radius"), (21, "engineering_true_radius")]:
        t = paper.table(n)
        measured, error = t.iloc[0], t.iloc[1]
        assert np.allclose(np.abs(measured - paper.fact(name)), error, atol=5e-4)
        assert np.allclose(100 * error / paper.fact(name), t.iloc[2], atol=5e-4)


def test_tables_1_and_2_are_different_experiments():
    assert paper.tables().loc[1, "experiment"] == "verification"
    assert paper.tables().loc[2, "experiment"] == "engineering"
    assert paper.table(1).abs().to_numpy().max() <= 500
    assert paper.table(2).abs().to_numpy().min() > 100


def test_result_tables_belong_to_their_experiment_by_scale():
    # verification-scale centres (hundreds of mm) in Tables 10, 14; engineering (about -1e4) in 13, 15
    for n in (10, 14):
        assert paper.table(n).iloc[0, 0] < 1000
    for n in (13, 15):
        assert paper.table(n).iloc[0, 0] < -10000


def test_distortion_coefficients_cannot_be_per_mm():
    k1 = paper.table(4).loc["k_1", "Numerical value"]
    x, y = 10.0, 0.0  # a point 10 mm from the image centre
    assert abs(k1 * x * (x * x + y * y)) > 100  # eq. 10 with mm coordinates: > 100 mm of distortion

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


# ---------------------------------------------------------------------------------------------------
# the experiment object

@pytest.mark.parametrize("name", paper.EXPERIMENTS)
def test_experiment_holds_the_printed_facts(name):
    e = paper.experiment(name)
    t = e.tables
    assert (t.orientation, t.points) == ((8, 9) if name == "verification" else (11, 12))
    eo = paper.table(t.orientation).to_numpy()
    for k, cam in enumerate(e.cameras):
        assert np.array_equal(cam.position, eo[:3, k]) and np.array_equal(cam.angles, eo[3:, k])
        assert cam.focal_length == float(e.focal_length.values) == paper.table(5).iloc[0 if name == "verification" else 1, 0]
        assert np.array_equal(cam.principal_point, paper.table(4).iloc[:2, 0].to_numpy())
        assert dict(cam)["distortion"] == e.distortion_coefficients() and cam["focal_length"] == cam.focal_length
    assert e.focal_parameter == ("f_1" if name == "verification" else "f_2")
    assert str(e.focal_length.text) == paper.printed(5).loc[f"{e.focal_parameter} (mm)", "Numerical value"]
    assert np.array_equal(e.test_points.values, paper.table(t.points).to_numpy())
    assert np.array_equal(e.test_points.half_units, paper.half_units(t.points).to_numpy())
    assert e.test_points.text.tolist() == paper.printed(t.points).to_numpy().tolist()
    assert e.control.labels == ("1", "2", "3", "4", "a", "b") and len(e.test_labels) == 4
    assert np.array_equal(e.control_image_points(["1", "b"]).reshape(2, 4),
                          paper.table(t.images).loc[["1", "b"]].to_numpy())
    assert e.true_radius == paper.fact(f"{name}_true_radius")


@pytest.mark.parametrize("name", paper.EXPERIMENTS)
def test_fitted_focal_length_is_read_from_the_committed_data(name):
    fit = paper.experiment(name).fitted_focal_length
    committed = pd.read_csv(paper.DATA_DIR / "fitted_parameters.csv").set_index("experiment").loc[name]
    assert fit.parameter == committed["parameter"] and fit.value == committed["fitted_value (mm)"]
    assert fit.standard_error == committed["standard_error (mm)"] and fit.label == committed["label"]
    assert fit.fitted_to == paper.experiment(name).tables.orientation


def test_experiment_is_frozen_and_refuses_unknown_names():
    e = paper.experiment("verification")
    with pytest.raises(AttributeError):
        e.name = "other"  # type: ignore[misc]
    with pytest.raises(ValueError):
        e.cameras[0].position[0] = 0.0  # read-only array
    with pytest.raises(ValueError, match="experiment must be one of"):
        paper.experiment("validation")
    with pytest.raises(ValueError, match="unknown control points"):
        e.control_points(["1", "Z"])


def test_named_vector():
    v = paper.Vector.of(("points", np.arange(6.0).reshape(2, 3), 0.5), ("focal_length", 57.3, 0.005))
    assert v.layout.names == ("points", "focal_length") and v.layout.size == 7
    assert v.get("focal_length") == 57.3 and v.get("points").shape == (2, 3)
    assert np.array_equal(v.half_units, [0.5] * 6 + [0.005])
    w = v.replace("focal_length", 52.6)
    assert w.get("focal_length") == 52.6 and w.half_units[-1] == 0.0 and v.get("focal_length") == 57.3
    batch = np.stack([v.values, w.values])
    assert np.array_equal(v.layout.get(batch, "focal_length"), [57.3, 52.6])
    with pytest.raises(ValueError, match="no part"):
        v.get("angles")
    with pytest.raises(ValueError, match="expected a vector of 7"):
        v.layout.get(np.zeros(6), "points")

"""Reproduction of Tables 10, 13-15, 20, 21 and the circle findings of the inconsistency register."""

import csv
from functools import lru_cache

import numpy as np
import pytest

from rotref import circle as C, paper
from rotref.paper import DATA_DIR
from rotref.reproduce import circle as R
from rotref.reproduce import committed
from rotref.reproduce import FINDING_KINDS, REGISTER_COLUMNS
from rotref.reproduce.record import rounding_spread


@lru_cache(maxsize=None)
def stage_rows():
    out = []
    for exp in R.EXPERIMENTS:
        out += R._stage_rows(exp) + R._stage_summary(exp)
    return {(r.table, r.row, r.column): r for r in out}


def status(table, row, column):
    return stage_rows()[(table, row, column)].status


CELLS = ["O X (mm)", "O Y (mm)", "O Z (mm)", "R (mm)"]

EXPECTED = {
    10: ["within_rounding", "reproduced", "within_rounding", "within_rounding"],
    13: ["reproduced", "reproduced", "reproduced", "within_rounding"],
    14: ["within_rounding", "within_rounding", "not_reproduced", "reproduced"],
    15: ["contradicted"] * 4,
}


@pytest.mark.parametrize("table", sorted(EXPECTED))
def test_fit_table_statuses(table):
    assert [status(table, "fit", c) for c in CELLS] == EXPECTED[table]


def test_summary_statuses():
    for table in (20, 21):
        for method in paper.printed(table).columns:
            for row in paper.printed(table).index:
                # Table 20's equal-weight radius contradicts Table 14 (C05); its weighted radius is Table 17's
                # loop-3 radius, impossible from that loop's own centre (W01)
                expected = "contradicted" if (table, row) == (20, "Measured value (mm)") and method in (
                    "equal weight algorithm", "weighted algorithm") else "reproduced"
                assert status(table, row, method) == expected, (table, row, method)


def test_every_printed_cell_has_a_stage_row():
    keys = stage_rows()
    for n in (10, 13, 14, 15, 20, 21):
        pr = paper.printed(n)
        for label in pr.index:
            for col in pr.columns:
                assert (n, label, col) in keys, (n, label, col)


def test_rows_are_valid_and_record_readings_searched():
    rows = R.rows()
    assert all(r.path in ("stage", "end_to_end") for r in rows)
    notes = " ".join(r.note for r in rows if r.table in (10, 14))
    assert f"among {R.N_CLASSICAL_READINGS} classical readings" in notes
    assert f"among {R.N_EQUAL_WEIGHT_READINGS} readings" in notes


def test_batched_spread_equals_record_rounding_spread():
    pts = R.points("verification")
    f = lambda p: R.classical_values(p)  # noqa: E731
    a = R.batched_spread(f, pts, 0.0005)
    b = rounding_spread(f, pts, 0.0005)
    assert np.allclose(a, b, rtol=1e-9, atol=1e-12)


# --- the searches -----------------------------------------------------------------------------


def test_classical_search_winner_is_the_circumcircle_of_a_b_c():
    res = R.search_classical()
    assert len(res) == R.N_CLASSICAL_READINGS
    assert res[0]["variant"] == R.CLASSICAL and res[0]["matched"] == 8
    assert all(d["matched"] == 0 for d in res[1:])


def test_equal_weight_search_winner():
    # the committed search (data/searches/equal_weight.csv; held to a fresh run by
    # tests/test_reproduce.py::test_committed_files_agree_with_a_fresh_run)
    res = committed.load_search("equal_weight")
    matched = res["matched (cells)"]
    assert len(res) == R.N_EQUAL_WEIGHT_READINGS == res["reading"].nunique()
    assert res["reading"].iloc[0] == R._ew_key(R.EQUAL_WEIGHT)
    assert matched.iloc[0] == 4  # all but Table 14's Z
    assert (matched >= 4).sum() == 2  # the winner and its eq.-1-plane twin


# --- register findings (data/inconsistencies/circle.csv) ----------------------------------------


def test_equal_weight_radius_is_to_chord_midpoints():
    """C01: eq. 7 measured to the chord midpoints reproduces 123.642 and 562.348; to the points not."""
    r9 = R.equal_weight_values(R.points("verification"))[3]
    r12 = R.equal_weight_values(R.points("engineering"))[3]
    assert abs(r9 - 123.642) <= 0.0005 and abs(r12 - 562.348) <= 0.0005
    to_points = C.with_options(R.EQUAL_WEIGHT, radius_from="points")
    assert abs(C.equal_weight_fit(R.points("verification"), to_points).radius - 127.664) < 0.001
    assert abs(C.equal_weight_fit(R.points("engineering"), to_points).radius - 592.915) < 0.001


def _point_distance_range(table, experiment):
    t = paper.table(table)
    pts = R.points(experiment)
    d = np.linalg.norm(pts[None] - t.iloc[:, :3].to_numpy()[:, None], axis=-1)
    return d.min(axis=1), d.max(axis=1), t.iloc[:, 3].to_numpy()


def test_printed_radii_below_point_distances():
    """C02: the printed radii of Tables 14, 17, 19 are shorter than every centre-point distance."""
    for table, exp in ((14, "verification"), (17, "verification"), (19, "engineering")):
        dmin, _, radius = _point_distance_range(table, exp)
        assert np.all(radius < dmin), table
    dmin, dmax, _ = _point_distance_range(14, "verification")
    assert np.allclose([dmin[0], dmax[0]], [127.206, 128.116], atol=0.001)


def test_classical_fit_is_circle_through_first_three_points():
    """C03: Tables 10 and 13 are the circle through A, B, C; the four-point fits of eqs. 1-2 are not."""
    for exp, table in (("verification", 10), ("engineering", 13)):
        pts = R.points(exp)
        printed = paper.table(table).iloc[0].to_numpy()
        assert np.abs(R.classical_values(pts) - printed).max() < 0.004
        for v in ("sphere_plane_eq1", "sphere_plane_svd", "kasa_plane", "geometric_plane"):
            assert abs(C.classical_fit(pts, v).radius - printed[3]) > 5.0
        c, r, n = C.circumcircle(pts[:3])
        off = pts[3] - c
        h = off @ n
        miss = np.hypot(np.linalg.norm(off - h * n) - r, h)
        assert miss > 2.5  # D is 2.63 mm (verification) / 18.70 mm (engineering) off that circle


def test_consistent_radii_change_the_conclusion():
    """C04: with radii consistent with the centres the methods' errors are close together."""
    v = R.consistent_errors("verification")
    e = R.consistent_errors("engineering")
    assert np.allclose(v["errors"], [2.721, 2.664, 1.029], atol=0.001)
    assert np.allclose(e["errors"], [43.143, 42.915, 38.446], atol=0.001)
    # printed: classical error 3.5x (verification) / 5.4x (engineering) the equal-weight error;
    # consistent: about equal
    assert v["printed_errors"][0] / v["printed_errors"][1] > 3.5
    assert e["printed_errors"][0] / e["printed_errors"][1] > 5.3
    assert v["errors"][0] / v["errors"][1] < 1.03 and e["errors"][0] / e["errors"][1] < 1.01
    # the engineering improvement of the weighted method shrinks from 8.8x to 1.12x
    assert e["printed_errors"][0] / e["printed_errors"][2] > 8.8
    assert e["errors"][0] / e["errors"][2] < 1.13
    # verification: the weighted gain shrinks from 7.4x to 2.6x
    assert v["printed_errors"][0] / v["printed_errors"][2] > 7.4 and v["errors"][0] / v["errors"][2] < 2.7


def test_table_20_equal_weight_radius_contradicts_table_14():
    """C05: 122.642 (Table 20) vs 123.642 (Table 14, reproduced); the B, C, D circumradius is 122.6417."""
    assert paper.table(14).iloc[0, 3] - paper.table(20).loc["Measured value (mm)", "equal weight algorithm"] == pytest.approx(1.0)
    assert status(20, "Measured value (mm)", "equal weight algorithm") == "contradicted"
    assert status(14, "fit", "R (mm)") == "reproduced"
    r_bcd = C.classical_fit(R.points("verification"), "circumcircle_last3").radius
    assert abs(r_bcd - 122.642) < 0.0005


def test_table_15_duplicates_table_13():
    """C06: every cell of Table 15 equals Table 13; the equal-weight result of Table 12 is elsewhere."""
    assert paper.printed(15).equals(paper.printed(13))
    ours = R.equal_weight_values(R.points("engineering"))
    assert np.allclose(ours[:3], [-10556.675, -1328.115, 2534.999], atol=0.001)
    assert abs(ours[3] - paper.table(21).loc["Measured value (mm)", "equal weight algorithm"]) <= 0.0005


def test_eq6_weights_grow_with_distance_as_printed():
    """C07: the print's radii follow eq. 6 (weight ~ d_g), not the inverse the text argues for."""
    for exp, printed in (("verification", 123.642), ("engineering", 562.348)):
        pts = R.points(exp)
        assert abs(C.equal_weight_fit(pts, R.EQUAL_WEIGHT).radius - printed) <= 0.0005
        inv = C.with_options(R.EQUAL_WEIGHT, radius_weights="inverse_distance")
        assert abs(C.equal_weight_fit(pts, inv).radius - printed) > 0.015


def test_lines_through_fitting_point_do_not_reproduce():
    """C08: bisectors through X_g (eqs. 4-5 literally) miss Table 14's centre by > 25 mm."""
    printed = paper.table(14).iloc[0, :3].to_numpy()
    for objective in C.OBJECTIVES:
        v = C.with_options(R.EQUAL_WEIGHT, through="first_point", objective=objective)
        assert np.linalg.norm(C.equal_weight_fit(R.points("verification"), v).centre - printed) > 25


def test_sum_of_distances_does_not_reproduce_table_14():
    """C09: eq. 4's plain sum of distances moves the centre ~1.2 mm from Table 14."""
    printed = paper.table(14).iloc[0, :3].to_numpy()
    v = C.with_options(R.EQUAL_WEIGHT, objective="sum")
    c = C.equal_weight_fit(R.points("verification"), v).centre
    assert np.allclose(c, [249.485, 256.833, 118.391], atol=0.001)
    assert np.linalg.norm(c - printed) > 1.0
    assert np.linalg.norm(R.equal_weight_values(R.points("verification"))[:3] - printed) < 0.004


def test_table_14_z_not_reproduced():
    """C10: Z of Table 14 is 0.0034 mm below ours (tolerance 0.0025); Table 10's Z 0.0035 below too."""
    r = stage_rows()[(14, "fit", "O Z (mm)")]
    assert r.status == "not_reproduced" and 0.003 < r.abs_diff < 0.004
    r10 = stage_rows()[(10, "fit", "O Z (mm)")]
    assert float(r10.printed) - r10.recomputed == pytest.approx(-0.0035, abs=0.0002)
    # a common shift of Table 9's Z by -0.0035 mm would produce both prints (not adopted: fitted to them)
    shifted = R.points("verification") - [0.0, 0.0, 0.0035]
    assert abs(R.classical_values(shifted)[2] - 118.758) <= 0.0005
    assert abs(R.equal_weight_values(shifted)[2] - 118.378) <= 0.0005


def test_paper_rounds_not_truncates():
    """C11: 7.556 / 550 = 1.37382 % is printed 1.374 (truncation would give 1.373)."""
    rel = 100 * 7.556 / paper.fact("engineering_true_radius")
    assert round(rel, 3) == 1.374 and np.floor(rel * 1000) / 1000 == 1.373
    # the classical radii that look truncated lie within their input-rounding spread
    assert status(10, "fit", "R (mm)") == "within_rounding"
    assert status(13, "fit", "R (mm)") == "within_rounding"


def test_register_rows_have_tests():
    with open(DATA_DIR / "inconsistencies" / "circle.csv", encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == [f"C{i:02d}" for i in range(1, len(rows) + 1)]
    assert list(rows[0]) == REGISTER_COLUMNS
    assert all(r["kind"] in FINDING_KINDS and r["severity"] in ("1", "2", "3") for r in rows)
    names = set(globals())
    for r in rows:
        test = r["test"]
        if test.startswith("tests/test_reproduce_circle.py::"):
            assert test.split("::")[1] in names, test
        else:
            assert test.startswith("notebooks/") and (DATA_DIR.parent / test).exists(), test


def test_weighted_radii_are_midpoint_radii():
    """W02: Table 19's radii follow eq. 7 to the chord midpoints with eq. 6 weights; Table 17 does not."""
    e = R.weighted_radius_readings("engineering")
    assert np.abs(e["midpoints_eq6"] - e["printed"]).max() <= 0.001
    assert np.all(e["points_printed_weights"] - e["printed"] > 30)
    v = R.weighted_radius_readings("verification")
    assert abs(v["printed"][0] - v["midpoints_eq6"][0] - 1.0) <= 0.0005
    assert np.all(np.abs(v["printed"][1:] - v["midpoints_eq6"][1:]) > 1.1)
    assert np.all(v["points_printed_weights"] - v["printed"] > 2.1)

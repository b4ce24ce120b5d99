"""Statuses of Tables 16-19 in the reproduction record and the findings of data/inconsistencies/weighted.csv."""

import csv
from functools import lru_cache

import numpy as np

from rotref import paper
from rotref.camera import distortion_offset, rotation_matrix
from rotref.reproduce import weighted as W
from rotref.reproduce import committed
from rotref.reproduce.record import COLUMNS, STATUSES


@lru_cache(maxsize=None)
def stage_rows():
    return tuple(r for r in W.rows() if r.path == "stage")


def status(table, row, column):
    (r,) = [r for r in stage_rows() if (r.table, r.row, r.column) == (table, row, column)]
    return r.status


def test_every_printed_number_has_a_stage_row():
    rows = stage_rows()
    for t in (16, 17, 18, 19):
        pr = paper.printed(t)
        keys = {(r.row, r.column) for r in rows if r.table == t}
        assert keys == {(i, c) for i in pr.index for c in pr.columns}
    assert all(r.status in STATUSES for r in rows)
    assert set(rows[0].as_dict()) == set(COLUMNS)


def test_weights_not_reproduced_by_any_reading():
    """W12: Tables 16 and 18 are not reproduced; the search holds 144 readings and none comes close."""
    for t in (16, 18):
        assert all(r.status == "not_reproduced" for r in stage_rows() if r.table == t)
    search = W.search_weighting()
    assert len(search) == 144
    assert search[0][0] > 0.2  # best reading still misses some weight by more than 0.2
    assert W.WEIGHTING.name == "distortion_shift|printed-mm|pp-minus|inverse"


def test_meeting_reading_is_the_search_winner():
    """W10: the weighted *squared* distance explains Table 19's centres and Table 17 loops 1-2 (X, Y)."""
    # the committed search (data/searches/meeting.csv; a fresh run is compared with it by
    # tests/test_reproduce.py::test_committed_files_agree_with_a_fresh_run)
    search = committed.load_search("meeting")
    explained, worst_eng = search["explained (of 18)"], search["worst_engineering (mm)"]
    assert search["reading"].iloc[0] == "|".join(W.MEETING) == "squared|svd"
    assert explained.iloc[0] >= 12 and len(search) == 4  # 12-13 of 18 centre coordinates explained
    assert (explained.iloc[1:] <= 10).all()
    sums = search["reading"].str.startswith("sum|")
    assert worst_eng[sums].min() > 18.0  # eq. 8 as printed misses Table 19 by > 18 mm
    for k in ("loop1", "loop2", "loop3"):
        for c in ("O X (mm)", "O Y (mm)", "O Z (mm)"):
            assert status(19, k, c) in ("reproduced", "within_rounding")
    for k in ("loop1", "loop2"):
        for c in ("O X (mm)", "O Y (mm)"):
            assert status(17, k, c) in ("reproduced", "within_rounding")


def test_table17_z_and_loop3_not_reproduced():
    """W05: printed Z moves by 0.7 mm and loop 3 by 0.13 mm in X while the weights barely move."""
    for k, c in (("loop1", "O Z (mm)"), ("loop2", "O Z (mm)"), ("loop3", "O Z (mm)"),
                 ("loop3", "O X (mm)"), ("loop3", "O Y (mm)")):
        assert status(17, k, c) == "not_reproduced"
    ours = W.stage_results("verification")
    assert np.ptp(ours[:, 2]) < 1e-3
    z = paper.table(17)["O Z (mm)"].to_numpy()
    assert np.isclose(z[2] - z[0], 0.701, atol=1e-9)
    assert np.abs(np.diff(paper.table(16).to_numpy(), axis=0)).max() < 1.1e-3


def test_table17_radii_contradicted():
    """W01: every Table 17 radius lies above every centre-to-midpoint and below every centre-to-point distance."""
    b = W.radius_bounds("verification")
    R = paper.table(17)["R (mm)"].to_numpy()
    assert np.all(R < b[:, 0, 0]) and np.all(R > b[:, 1, 1])
    assert np.isclose(b[2, 0, 0], 125.594, atol=5e-4) and np.isclose(b[2, 0, 1], 127.288, atol=5e-4)
    assert np.isclose(b[0, 1, 1], 122.627, atol=5e-4)
    assert all(status(17, k, "R (mm)") == "contradicted" for k in ("loop1", "loop2", "loop3"))
    ours = W.stage_results("verification")[:, 3]
    assert np.isclose(R[0] - ours[0], 1.000, atol=5e-4)  # loop 1: a one-unit slip in the units digit
    assert np.all(R[1:] - ours[1:] > 1.1)


def test_table19_radii_are_to_chord_midpoints():
    """W02: Table 19 radii are impossible by eq. 7 as printed but follow from it measured to the chord
    midpoints with eq. 6's distance weights (not Table 18's weights)."""
    b = W.radius_bounds("engineering")
    R = paper.table(19)["R (mm)"].to_numpy()
    assert np.all(R < b[:, 0, 0] - 28)
    assert all(status(19, k, "R (mm)") in ("reproduced", "within_rounding") for k in ("loop1", "loop2", "loop3"))
    ours = W.stage_results("engineering")[:, 3]
    assert np.allclose(ours, R, atol=2e-3)
    search = W.search_radius()
    assert len(search) == 8 and search[0][1] == W.RADIUS == ("midpoints", "distance") and search[0][0] == 3
    as_printed = W.stage_results("engineering", radius=("points", "iteration"))[2, 3]
    assert np.isclose(as_printed, 588.447, atol=1e-3)
    with_ql = W.stage_results("engineering", radius=("midpoints", "iteration"))[2, 3]
    assert with_ql - R[2] > 0.2


def test_threshold_stops_verification_after_loop1():
    """W03: eq. 16 with 4 mm holds already at loop 1 (QDYD 1.004 mm), and QDYD grows over the loops."""
    q = W.printed_objective("verification")
    assert q[0] < paper.fact("termination_threshold")
    assert np.all(np.diff(q) > 0)
    assert np.allclose(q, [1.004, 1.138, 1.241], atol=1e-3)
    fit = W.our_loop("verification")
    assert fit.first_below_threshold == 1 and fit.stopped == "threshold" and fit.chosen == 0


def test_threshold_never_met_engineering():
    """W04: QDYD about 7.14 mm > 4 mm in every printed loop: Fig. 9 would run to the cap of 10."""
    q = W.printed_objective("engineering")
    assert np.all(q > paper.fact("termination_threshold"))
    assert np.allclose(q, [7.153, 7.135, 7.135], atol=1e-3)
    assert int(np.argmin(q)) == 1  # at the cap Fig. 9 outputs the smallest QDYD: loop 2, not loop 3
    fit = W.our_loop("engineering")
    assert fit.stopped == "cap" and len(fit.records) == 10


def test_table18_row_sums_truncated():
    """W14: Table 18 loop 2 sums to 0.9999998: more than three roundings to 7 decimals can cause."""
    dev = W.weight_sum_deviation("engineering")
    assert np.allclose(dev, [-1e-7, -2e-7, -1e-7], atol=1e-15)
    assert abs(dev[1]) > 3 * 0.5e-7
    assert np.allclose(W.weight_sum_deviation("verification"), 0.0)


def test_eq14_printed_argument_is_one():
    """W08: the printed arccos argument of eq. 14 is a ratio of equal products, so theta = 0 and DOO = 0."""
    rng = np.random.default_rng(0)
    H1h1, h1o2 = rng.uniform(0.1, 2.0, 2)
    assert (H1h1 * h1o2) / (H1h1 * h1o2) == 1.0
    assert 2 * h1o2 * np.sin(0.5 * np.arccos(1.0)) == 0.0


def test_distortion_units_absurd_in_mm():
    """W13: Table 4 coefficients applied to mm coordinates move engineering image points by 30-38 mm."""
    t7 = paper.table(7).loc[["DA", "DB", "DC", "DD"], ["x-right (mm)", "y-right (mm)"]].to_numpy()
    t4 = paper.table(4)["Numerical value"]
    shift = np.linalg.norm(distortion_offset(t7, k1=t4["k_1"], k2=t4["k_2"]), axis=1)
    assert np.all(shift > 30) and np.all(shift > 4 * np.linalg.norm(t7, axis=1))
    f = paper.table(5).loc["f_2 (mm)", "Numerical value"]
    norm = f * np.linalg.norm(distortion_offset(t7 / f, k1=t4["k_1"], k2=t4["k_2"], model="brown"), axis=1)
    assert np.all(norm < 0.02)  # normalised by f: at most 10 micrometres


def test_table11_angle_wrapping_immaterial():
    """W16: Table 11 angles beyond 2 pi give the same rotation as their wrapped values."""
    a = paper.table(11).loc[["ψ (rad)", "ω (rad)", "κ (rad)"], "Left photo"].to_numpy()
    assert a.max() > 4 * np.pi
    wrapped = np.mod(a + np.pi, 2 * np.pi) - np.pi
    assert np.abs(rotation_matrix(*a) - rotation_matrix(*wrapped)).max() < 1e-13


def test_engineering_start_not_printed():
    """W10: Table 15 repeats Table 13, so the engineering equal-weight centre is not printed."""
    assert paper.printed(15).equals(paper.printed(13))
    assert paper.experiment("engineering").tables.start is None


def test_register_fragment():
    path = paper.DATA_DIR / "inconsistencies" / "weighted.csv"
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == ["id", "where", "kind", "severity", "finding", "evidence", "test"]
        rows = list(reader)
    names = set(globals())
    assert len(rows) >= 10
    for r in rows:
        assert r["id"].startswith("W")
        for node in r["test"].split(";"):
            node = node.strip()
            if node.startswith("tests/test_reproduce_weighted.py::"):
                assert node.split("::")[1] in names, node


def test_captions_18_19_name_the_other_experiment():
    """W06, W07: Tables 18/19 carry the verification captions and Section III-D-2 cites Table 17, yet the
    numbers are the engineering test's (centre near Table 13's, radius near 550 mm)."""
    idx = paper.tables()
    for t in (18, 19):
        assert idx.loc[t, "experiment"] == "engineering"
        assert "validation test B" in idx.loc[t, "remarks"]
    assert "Table 17" in idx.loc[19, "remarks"]
    c19 = paper.table(19).iloc[2, :3].to_numpy()
    c13 = paper.table(13).iloc[0, :3].to_numpy()
    c17 = paper.table(17).iloc[2, :3].to_numpy()
    assert np.linalg.norm(c19 - c13) < 40 < np.linalg.norm(c19 - c17)

"""Reproduction of Tables 8, 9, 11, 12 (rotref.reproduce.photogrammetry) and the findings P01-P11.

Each ``test_pNN_*`` holds the evidence of register row PNN in data/inconsistencies/photogrammetry.csv.
"""

from collections import Counter

import numpy as np
import pytest

from rotref import paper
from rotref.camera import camera_coordinates, distortion_offset
from rotref.photogrammetry import canonical_angles, ideal_image_points, intersect, resection
from rotref.reproduce import photogrammetry as P

PP = (-0.0787, -0.1242)


@pytest.fixture(scope="module")
def rows():
    return P.rows()


def _by(rows, table, path, reading="stated"):
    return [r for r in rows if r.table == table and r.path == path and r.reading == reading]


def _counts(rows, table, path, reading="stated"):
    return dict(Counter(r.status for r in _by(rows, table, path, reading)))


def test_every_printed_number_has_a_row_on_both_paths(rows):
    for table in (8, 9, 11, 12):
        n = paper.printed(table).size
        assert len(_by(rows, table, "stage")) == n and len(_by(rows, table, "end_to_end")) == n


def test_statuses(rows):
    assert _counts(rows, 8, "stage") == {"not_reproduced": 11, "reproduced": 1}
    assert _counts(rows, 9, "stage") == {"not_reproduced": 10, "within_rounding": 2}
    assert _counts(rows, 11, "stage") == {"not_reproduced": 3, "reproduced": 5, "within_rounding": 4}
    assert _counts(rows, 12, "stage") == {"within_rounding": 12}
    assert _counts(rows, 8, "end_to_end") == _counts(rows, 8, "stage")
    assert _counts(rows, 9, "end_to_end") == {"not_reproduced": 10, "within_rounding": 2}
    assert _counts(rows, 11, "end_to_end") == _counts(rows, 11, "stage")
    assert _counts(rows, 12, "end_to_end") == {"not_reproduced": 6, "within_rounding": 6}


def test_fitted_focal_lengths_explain_the_photogrammetry_tables(rows):
    """One parameter per experiment, fitted to the 12 numbers of Table 8 (11), explains Tables 8-9 on
    both paths; under the stated f the same tables are not reproduced (register P01, P11)."""
    f1, f2 = P.fitted_focal_length("verification"), P.fitted_focal_length("engineering")
    assert abs(f1["value"] - 52.595) < 0.01 and 0.01 < f1["se"] < 0.05 and f1["dof"] == 11
    assert f1["direction"].shape == (12,) and f2["direction"].shape == (12,)
    assert abs(f2["value"] - 65.365) < 0.002 and 0.001 < f2["se"] < 0.01
    assert f1["p_value"] > 0.5 and f2["p_value"] > 0.01
    ok = {"reproduced", "within_rounding"}
    for table in (8, 9):
        for path in ("stage", "end_to_end"):
            assert set(_counts(rows, table, path, "fitted")) <= ok, (table, path)
            assert _counts(rows, table, path, "stated").get("not_reproduced", 0) >= 10
    assert set(_counts(rows, 11, "stage", "fitted")) <= ok
    # Table 12 end to end: every miss under the fitted f_2 is a chance miss of the 95 % rule (P12)
    from rotref.reproduce import record_rows
    assert all(r.finding == "P12" for r in _by(record_rows(), 12, "end_to_end", "fitted")
               if r.status == "not_reproduced")
    assert all(r.fitted == f1["label"] for r in _by(rows, 9, "stage", "fitted"))


def test_p12_a_chance_miss_is_recorded_as_such():
    """A miss in a table that is consistent as a whole, and that rounding alone produces often enough,
    is recorded as P12 (a false alarm of the per-number 95 % rule), never left unexplained; a miss in an
    inconsistent table never is."""
    from rotref.reproduce import _verdicts, record_rows
    from rotref.reproduce.record import VERDICT_P
    rows = record_rows()
    verdicts = dict(_verdicts())
    chance = [r for r in rows if "P12" in r.finding.split(";")]
    assert chance, "the register's P12 explains no row: update or remove the entry"
    for r in chance:
        v = verdicts[(r.table, r.path, r.reading)]
        assert r.status == "not_reproduced" and r.finding == "P12"
        assert v["verdict"] != "inconsistent" and v["p_misses"] >= VERDICT_P
    # the case the register describes: Table 12 end to end under the fitted f_2
    v12 = verdicts[(12, "end_to_end", "fitted")]
    assert v12["verdict"] == "consistent" and v12["misses"] >= 1 and v12["p_misses"] > 0.1
    assert 0.3 < v12["chance_misses"] < 1.0
    for key, v in verdicts.items():
        if v["verdict"] == "inconsistent":
            assert not any("P12" in r.finding for r in rows if (r.table, r.path, r.reading) == key)


def test_search_is_recorded_and_chooses_one_reading_per_stage():
    assert P.readings_searched() == {"resection": 144, "intersection": 18}
    chosen = P.chosen_resection_reading()
    assert chosen.name == "control=1-4;pp=none;dist=none;axes=as_printed;f=table5;branch=any"
    assert chosen.chosen and "144 readings" in chosen.why and chosen.as_dict() == P.chosen_resection_variant()
    assert P.chosen_intersection_reading().name == "pp=none;dist=normalised;axes=as_printed;f=table5"
    scores = dict(P.resection_search())
    # the discriminating choices: Table 5's focal length, axes as printed, and the mirrored branch
    assert scores["control=1-4;pp=none;dist=none;axes=as_printed;f=table5;branch=any"] + 5 < \
        min(scores["control=1-4;pp=none;dist=none;axes=rotated;f=table5;branch=any"],
            scores["control=1-4;pp=none;dist=none;axes=as_printed;f=swapped;branch=any"])
    assert scores["control=1-4;pp=none;dist=none;axes=as_printed;f=table5;branch=front"] > 90


def test_api_for_other_stages():
    for e in P.EXPERIMENTS:
        for d in (P.end_to_end(e), P.printed_cameras(e)):
            assert set(d) == {"points", "cameras", "variant"} and d["points"].shape == (4, 3)
            assert len(d["cameras"]) == 2
            for cam in d["cameras"]:
                assert isinstance(cam, paper.Camera)
                assert set(cam) == {"position", "angles", "focal_length", "principal_point", "distortion"}
    assert np.allclose(P.printed_cameras("engineering")["points"], paper.table(12).to_numpy())
    with pytest.raises(ValueError, match="experiment"):
        P.end_to_end("validation")


def _end_to_end_points(experiment, f):
    obj = paper.table(paper.experiment(experiment).tables.control).loc[list("1234")].to_numpy(float)
    img = P.image_points(experiment, list("1234"))
    cams = []
    for k in range(2):
        r = resection(obj, img[:, k], f, PP, "none", in_front=False)
        cams.append(dict(position=r.position, angles=r.angles))
    return intersect(P.image_points(experiment, P.test_labels(experiment)), cams, f, PP, "none").points


def test_p01_table8_implies_a_focal_length_other_than_f1(rows):
    x_left = [r for r in _by(rows, 8, "stage") if r.row == "X (mm)" and r.column == "left photo"][0]
    assert abs(x_left.recomputed - 3885.0) < 0.1 and x_left.status == "not_reproduced"
    f_implied = P.implied_focal_length("verification")
    assert np.allclose(f_implied, [52.592, 52.589], atol=2e-3)
    table9 = paper.table(9).to_numpy()
    assert np.abs(_end_to_end_points("verification", 52.59) - table9).max() < 0.05
    ours = _end_to_end_points("verification", 57.30)
    assert np.abs(ours - table9).max() > 2.0
    # downstream: the classical circle (the reading that reproduces Table 10) through our points
    from rotref.circle import classical_fit
    assert np.isclose(classical_fit(table9, "circumcircle_first3").radius, 133.268, atol=5e-3)
    assert np.isclose(classical_fit(ours, "circumcircle_first3").radius, 130.649, atol=5e-3)


def test_p02_table9_does_not_follow_from_table8(rows):
    stage = _by(rows, 9, "stage")
    worst = max(stage, key=lambda r: r.abs_diff)
    assert (worst.row, worst.column) == ("D", "Y (mm)") and abs(worst.abs_diff - 8.905) < 0.01
    assert sum(r.status == "not_reproduced" for r in stage) == 10
    assert all(1.7 < r.tolerance < 3.45 for r in stage)


def test_p03_engineering_cameras_face_away_from_the_scene():
    for experiment, n, sign in (("verification", 1, -1), ("engineering", 2, 1)):
        obj = paper.table(n).to_numpy(float)
        pos, ang = P.printed_orientation(experiment)
        for k in range(2):
            assert np.all(sign * camera_coordinates(obj, pos[k], ang[k])[:, 2] > 3000)
    v = P.chosen_resection_variant()
    mirrored = [r.sigma0 for r in P.resect_experiment("engineering", v)]
    facing = [r.sigma0 for r in P.resect_experiment("engineering", dict(v, branch="front"))]
    assert np.allclose(mirrored, [0.206, 0.162], atol=1e-3) and np.allclose(facing, [2.217, 1.465], atol=1e-3)


def test_p04_table11_angles_are_unreduced_radians(rows):
    _, ang = P.printed_orientation("engineering")
    canon = canonical_angles(ang)
    assert np.allclose(canon[0, [0, 2]], [1.450, 0.042], atol=1e-3) and np.isclose(canon[1, 2], -0.002, atol=1e-3)
    angles = [r for r in _by(rows, 11, "stage") if "rad" in r.row]
    assert Counter(r.status for r in angles) == {"reproduced": 5, "within_rounding": 1}
    assert max(r.abs_diff for r in angles) < 0.00051
    assert P.degree_reading_residuals("engineering") > 1e4


def test_p05_table4_coefficients_are_not_per_mm():
    k = dict(k1=paper.table(4).loc["k_1"].iloc[0], k2=paper.table(4).loc["k_2"].iloc[0])
    xy = paper.table(7).loc[["1"], ["x-right (mm)", "y-right (mm)"]].to_numpy()  # (-10.270, 2.575)
    f2 = paper.table(5).loc["f_2 (mm)"].iloc[0]
    assert np.isclose(distortion_offset(xy, model="printed", **k)[0, 0], 126.30, atol=0.01)
    with pytest.raises(ValueError, match="did not converge"):
        ideal_image_points(xy, f2, k, "mm")
    shift = np.abs(ideal_image_points(xy, f2, k, "normalised") - xy).max()
    assert 0.025 < shift < 0.035
    failed = [name for name, s in P.resection_search() if np.isinf(s)]
    assert len(failed) == 48 and all("dist=mm" in n for n in failed)


def test_p06_printed_orientation_does_not_reproject_control_points():
    ver, eng = P.printed_reprojection("verification"), P.printed_reprojection("engineering")
    assert np.isclose(ver["rms_mm"], 0.294, atol=1e-3) and np.isclose(np.abs(ver["residuals_pixels"]).max(), 158.8, atol=0.1)
    assert np.isclose(eng["rms_mm"], 0.118, atol=1e-3) and np.isclose(np.abs(eng["residuals_pixels"]).max(), 81.1, atol=0.1)
    v = P.chosen_resection_variant()
    ours = [np.sqrt((r.residuals**2).mean()) for e in P.EXPERIMENTS for r in P.resect_experiment(e, v)]
    assert np.allclose(ours, [0.019, 0.015, 0.103, 0.081], atol=1e-3)


def test_p07_table7_exceeds_the_landscape_sensor():
    t7, t6 = paper.table(7).to_numpy(), paper.table(6).to_numpy()
    half_short = paper.fact("sensor_height") / 2
    assert np.abs(t7[:, [1, 3]]).max() == 14.229 > half_short > np.abs(t7[:, [0, 2]]).max() == 10.270
    assert np.abs(t6).max() < half_short


def test_p08_first_angle_label():
    for n in (8, 11):
        assert list(paper.table(n).index[3:]) == ["ψ (rad)", "ω (rad)", "κ (rad)"]


def test_p09_engineering_test_point_labels():
    assert list(paper.table(7).index[6:]) == ["DA", "DB", "DC", "DD"]
    assert list(paper.table(12).index) == ["A", "B", "C", "D"] == list(paper.table(9).index)


def test_p10_printed_precision_exceeds_rounding_spread(rows):
    def spread(table, unit="mm"):
        return [r.tolerance - 0.0005 for r in _by(rows, table, "stage") if unit in r.row or unit in r.column]
    assert 4.3 < min(spread(8)) and max(spread(8)) < 7.8
    assert 1.9 < min(spread(11)) and max(spread(11)) < 2.8
    assert 33.5 < max(spread(12)) < 34.5


def test_p11_engineering_positions_imply_a_slightly_larger_f2(rows):
    f_implied = P.implied_focal_length("engineering", dict(branch="any"))
    assert np.allclose(f_implied, [65.369, 65.359], atol=2e-3)
    xs = [r for r in _by(rows, 11, "stage") if r.row == "X (mm)"]
    assert all(9 < r.abs_diff < 11 and r.status == "not_reproduced" for r in xs)


def test_p13_table12_as_a_whole_does_not_follow_from_table11(rows):
    """Every number is inside its tolerance, the residual vector is not (joint verdict), and the verdict
    holds under other seeds of the null draws (not an artefact of the counted p-value)."""
    from rotref.reproduce.record import joint_verdict
    for reading in ("stated", "fitted"):
        stage = _by(rows, 12, "stage", reading)
        assert {r.status for r in stage} == {"within_rounding"}
        v = joint_verdict(stage)
        assert v["verdict"] == "inconsistent" and v["statistic"] > 100
    v = joint_verdict(_by(rows, 12, "stage", "fitted"))
    assert v["deciding"].startswith("-0.7") and "Y (mm) D" in v["deciding"].split(",")[0]
    assert "Y (mm) A" in v["deciding"].split(",")[1] and v["deciding"].split(",")[1].strip().startswith("+")
    miss = {(r.row, r.column): r.recomputed - float(r.printed) for r in _by(rows, 12, "stage", "fitted")}
    assert all(-18 < miss[(p, "X (mm)")] < -14 for p in "ABCD")  # the common part rounding can produce
    assert 1.4 < miss[("A", "Y (mm)")] - miss[("D", "Y (mm)")] < 1.8
    for seed in (1, 2):
        assert joint_verdict(_by(rows, 12, "stage", "fitted"), seed=seed, n_draws=20_000)["verdict"] == "inconsistent"
    assert joint_verdict(_by(rows, 12, "end_to_end", "fitted"))["verdict"] == "consistent"

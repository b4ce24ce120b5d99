"""What the book's chapters state, held against the committed data and the code.

The notebooks only read and show (the record, ``data/searches/``, ``data/monte_carlo/``); the claims
their prose makes are tested here, one test per claim or group of claims, named after the chapter.
Each test checks a property (a status, an order, a sign, a winner, an equality with the print), not
the incidental value of one run; numbers the prose quotes are glued from the data in the notebooks.
"""

import numpy as np
import pandas as pd
import pytest

from rotref import paper
from rotref.reproduce import report
from rotref.reproduce.committed import load_monte_carlo, load_record, load_register, load_search, load_verdicts

OK = {"reproduced", "within_rounding"}


@pytest.fixture(scope="module")
def record() -> pd.DataFrame:
    return load_record()


def _rows(record, table, path="stage", reading=None):
    sub = record[(record.table == table) & (record.path == path)]
    return sub if reading is None else sub[sub.reading == reading]


def _status(record, table, row, column, path="stage"):
    sub = _rows(record, table, path)
    return sub[(sub.row == row) & (sub.column == column)]["status"].item()


# ------------------------------------------------------------------------------------------ intro

def test_intro_headline_is_five_sentences_and_its_figure_before_anything_else():
    import re

    text = (paper.DATA_DIR.parent / "notebooks" / "intro.md").read_text(encoding="utf-8")
    body = text.split("\n# ", 1)[1].split("\n", 1)[1]  # after the title
    head = body.split("```{glue:figure}", 1)[0]
    # between the headline and its figure only the figure's stacked twin, which a phone shows instead
    twin = "````{container} rotref-narrow-only\n```{glue} fig_headline_narrow\n```\n````"
    assert twin in head, "the headline figure has no stacked twin for a phone"
    head = head.replace(twin, "")
    # the headline sits in a container named `headline` (the browser test finds it by that id)
    wrapped = re.fullmatch(r"\s*```\{container\}\n:name: headline\n\n(.*)\n```\s*", head, re.S)
    assert wrapped, "the headline is not the container `headline` right after the title"
    head = wrapped.group(1)
    assert "```" not in head and "##" not in head  # nothing before the headline and its figure
    prose = re.sub(r"\{[\w:-]+\}`[^`]*`", "N", head)  # a glued number counts as one word
    sentences = [t for t in re.split(r"(?<=[.!?])\s+(?=[A-Z])", prose.strip()) if t]
    assert 1 <= len(sentences) <= 5, sentences
    assert body.split("```{glue:figure}", 1)[1].lstrip().startswith("fig_headline")
    assert text.index("## What the paper claims") < text.index("## The verdict in short")


def test_intro_headline_figure_numbers(record):
    # the errors the headline figure shows: the erratum's (classical, equal weight) do not improve, the
    # weighted range straddles the classical error in both tests
    from rotref.reproduce import erratum

    s = erratum.summary(erratum.committed_tables())
    by = load_search("weighted_errors")
    for n, e in ((20, "verification"), (21, "engineering")):
        c, q = s[s["table"] == n]["corrected_error"].iloc[:2]
        assert abs(q - c) < 0.05 * c  # equal weight no better than the four-point classical fit
        w = by[f"{e}_weighted (mm)"]
        assert w.min() < c < w.max()


def test_intro_fitted_focal_length_leaves_no_miss_in_tables_8_to_13(record):
    by = report.counted(record, "stage", "fitted").groupby(["table", "status"]).size().unstack(fill_value=0)
    misses = by.reindex(columns=["not_reproduced"], fill_value=0)["not_reproduced"]
    assert misses.reindex([8, 9, 10, 11, 13], fill_value=0).sum() == 0
    assert misses.get(19, 0) == 0
    assert (misses.loc[[16, 18]] == by.loc[[16, 18]].sum(axis=1)).all()  # no weight of Tables 16, 18


def test_intro_stated_focal_length_misses_tables_8_and_9(record):
    stated = report.counted(record, "stage", "stated")
    for table in (8, 9):
        assert (stated[stated.table == table]["status"] == "not_reproduced").any(), table


def test_intro_end_to_end_reproduces_tables_9_10_14(record):
    e2e = report.counted(record, "end_to_end", "fitted")
    assert not (e2e[e2e.table.isin([9, 10, 14])]["status"] == "not_reproduced").any()


def test_intro_contradictions_and_the_table_12_verdict(record):
    stage = record[record.path == "stage"]
    assert (stage[(stage.table == 17) & (stage.column == "R (mm)")]["status"] == "contradicted").all()
    assert (stage[stage.table == 15]["status"] == "contradicted").all()
    verdicts = load_verdicts()
    assert report.verdict_for(verdicts, 12, "stage", "fitted")["verdict"] == "inconsistent"
    c = report.headline(record[record.table == 12])[("stage", "fitted")]
    assert c["within_rounding"] + c["reproduced"] == c["total"]  # every number within rounding, jointly not


def test_intro_printed_weights_move_the_radius_away_from_the_truth(record):
    stage = record[record.path == "stage"]

    def pick(t, row):
        return float(stage[(stage.table == t) & (stage.row == row) & (stage.column == "R (mm)")]["recomputed"].iloc[0])
    assert pick(17, "loop3") < pick(14, "fit") < paper.fact("verification_true_radius")


def test_intro_and_error_comparison_consistent_errors():
    from rotref.reproduce import circle as rc

    v, e = rc.consistent_errors("verification"), rc.consistent_errors("engineering")
    # printed: each method better than the one before, the weighted one by far
    assert np.all(np.diff(v["printed_errors"]) < 0) and np.all(np.diff(e["printed_errors"]) < 0)
    assert v["printed_errors"][0] / v["printed_errors"][2] > 5 and e["printed_errors"][0] / e["printed_errors"][2] > 5
    # with radii consistent with the printed centres, the classical and equal-weight errors are alike
    assert abs(v["errors"][0] / v["errors"][1] - 1) < 0.05 and abs(e["errors"][0] / e["errors"][1] - 1) < 0.05
    # and the weighted method's printed gain shrinks to a fraction of itself
    for d in (v, e):
        assert d["errors"][0] / d["errors"][2] < 0.5 * d["printed_errors"][0] / d["printed_errors"][2]
    assert e["errors"].min() > 0.05 * paper.fact("engineering_true_radius")  # far above any noise


# ----------------------------------------------------------------------------------- record, register

def test_record_every_miss_names_a_finding_and_every_table_has_a_verdict(record):
    assert set(record["path"]) <= {"stage", "end_to_end"}
    bad = record[record.status.isin(["not_reproduced", "contradicted"])]
    assert (bad["finding"] != "").all()
    assert set(load_verdicts()["table"]) == set(range(8, 22))


def test_register_ids_unique_kinds_known_and_entries_explain_rows():
    from rotref.reproduce import FINDING_KINDS as KINDS

    register = load_register()
    assert register["id"].is_unique
    assert set(register["kind"]) <= set(KINDS)
    explained = set(register.loc[register["record_rows"].astype(int) > 0, "id"])
    findings = {i for f in load_record()["finding"] for i in f.split(";") if i}
    assert explained <= findings


# ------------------------------------------------------------------------------------------ inputs

def test_inputs_table_7_fits_only_a_portrait_frame():
    t6, t7 = paper.table(6).to_numpy(), paper.table(7).to_numpy()
    half_short = paper.fact("sensor_height") / 2
    assert np.abs(t7[:, [1, 3]]).max() > half_short > np.abs(t7[:, [0, 2]]).max()
    assert np.abs(t6).max() < half_short


def test_inputs_printed_distortion_in_mm_is_absurd_normalised_is_small():
    from rotref.camera import distortion_offset
    from rotref.photogrammetry import ideal_image_points

    k = {"k1": float(paper.table(4).loc["k_1"].iloc[0]), "k2": float(paper.table(4).loc["k_2"].iloc[0])}
    xy = paper.table(7).loc[["1"], ["x-right (mm)", "y-right (mm)"]].to_numpy()
    width = paper.fact("sensor_width")
    assert abs(float(distortion_offset(xy, model="printed", **k)[0, 0])) > width  # off the sensor
    assert float(np.abs(ideal_image_points(xy, 65.32, k, "normalised") - xy).max()) < 0.01 * width


def test_inputs_labels_as_the_chapter_reads_them():
    assert list(paper.table(7).index[6:]) == ["DA", "DB", "DC", "DD"]
    assert list(paper.table(12).index) == ["A", "B", "C", "D"]
    assert paper.table(8).index[3] == "ψ (rad)" and paper.table(11).index[3] == "ψ (rad)"


# ---------------------------------------------------------------------------------- photogrammetry

def test_photogrammetry_resection_search_winner_and_failures():
    from rotref.reproduce import photogrammetry as P

    search = load_search("resection")
    score = search.columns[1]
    assert len(search) == P.readings_searched()["resection"]
    assert search["reading"].iloc[0] == "control=1-4;pp=none;dist=none;axes=as_printed;f=table5;branch=any"
    failed = set(search[np.isinf(search[score].astype(float))]["reading"])
    assert failed == {r for r in search["reading"] if "dist=mm" in r}  # the inverse of mm distortion diverges
    assert len(load_search("intersection")) == P.readings_searched()["intersection"]


def test_photogrammetry_stated_and_fitted_focal_length(record):
    for table in (8, 9):
        assert (_rows(record, table, "stage", "stated")["status"] == "not_reproduced").any()
        for path in ("stage", "end_to_end"):
            assert set(_rows(record, table, path, "fitted")["status"]) <= OK, (table, path)
    angles = _rows(record, 11, "stage", "stated")
    assert (angles[angles.row.str.contains("rad")]["status"] != "not_reproduced").all()
    f_left, f_right = load_search("implied_focal")["focal_length (mm)"]
    f1 = pd.read_csv(paper.DATA_DIR / "fitted_parameters.csv").set_index("parameter").loc["f_1"]
    assert abs(f_left - f_right) < 0.01  # both photos imply one focal length ...
    assert abs(f_left - f1["fitted_value (mm)"]) < abs(f_left - f1["stated_value (mm)"])  # ... not the stated one
    scan = load_search("focal_scan")
    best = scan.loc[scan["largest_miss (mm)"].idxmin(), "focal_length (mm)"]
    assert best == round(f1["fitted_value (mm)"], 2)  # the test points fit best at the fitted f (P01)


def test_photogrammetry_table_12_within_rounding_each_but_not_jointly(record):
    verdicts = load_verdicts()
    t12 = report.verdict_for(verdicts, 12, "stage", "fitted")
    assert t12["verdict"] == "inconsistent" and "Y (mm) D" in t12["deciding"].split(",")[0]
    assert set(_rows(record, 12, "stage", "fitted")["status"]) == {"within_rounding"}
    assert report.verdict_for(verdicts, 12, "end_to_end", "fitted")["verdict"] == "consistent"


def test_photogrammetry_engineering_cameras_are_mirrored():
    from rotref.camera import camera_coordinates
    from rotref.reproduce import photogrammetry as P

    for e, n in (("verification", 1), ("engineering", 2)):
        pos, ang = P.printed_orientation(e)
        w = np.array([camera_coordinates(paper.table(n).to_numpy(float), pos[k], ang[k])[:, 2] for k in range(2)])
        assert (w < 0).all() if e == "verification" else (w > 0).all()
    v = P.chosen_resection_variant()
    sig_any = [r.sigma0 for r in P.resect_experiment("engineering", v)]
    sig_front = [r.sigma0 for r in P.resect_experiment("engineering", dict(v, branch="front"))]
    assert min(sig_front) > max(sig_any)  # forcing the cameras to face the points fits worse


# ---------------------------------------------------------------------------------- classical fit

def test_classical_search_one_reading_explains_tables_10_and_13():
    from rotref import circle
    from rotref.reproduce import circle as rc

    search = load_search("classical")
    assert len(search) == len(circle.CLASSICAL_VARIANTS) == rc.N_CLASSICAL_READINGS
    assert search["reading"].iloc[0] == rc.CLASSICAL == "circumcircle_first3"
    best = search.iloc[0]
    assert best["matched (cells)"] == best["cells"] and (search["matched (cells)"].iloc[1:] == 0).all()


def test_classical_statuses_of_tables_10_and_13(record):
    assert set(_rows(record, 10)["status"]) <= OK and set(_rows(record, 13)["status"]) <= OK


def test_classical_fourth_point_is_off_the_three_point_circle():
    from rotref import circle
    from rotref.reproduce import circle as rc

    for exp in ("verification", "engineering"):
        pts = rc.points(exp)
        c, r, n = circle.circumcircle(pts[:3])
        d = pts[3] - c
        h = d @ n
        off = float(np.hypot(np.linalg.norm(d - h * n) - r, h))
        assert off > 100 * 0.0005  # far beyond the rounding of the printed points (0.001 mm)


# ---------------------------------------------------------------------------------- equal weight

def test_equal_weight_search_winner_and_its_twin():
    from rotref.reproduce import circle as rc

    search = load_search("equal_weight")
    assert len(search) == rc.N_EQUAL_WEIGHT_READINGS
    best = search.iloc[0]
    assert best["reading"] == rc._ew_key(rc.EQUAL_WEIGHT)
    top = search["matched (cells)"].max()
    assert best["matched (cells)"] == top == best["cells"] - 1  # one cell out of reach (C10)
    assert (search["matched (cells)"] == top).sum() == 2  # the winner and its eq.-1-plane twin


def test_equal_weight_statuses_of_tables_14_15_21(record):
    st = [_status(record, 14, "fit", c) for c in ["O X (mm)", "O Y (mm)", "O Z (mm)", "R (mm)"]]
    assert st == ["within_rounding", "within_rounding", "not_reproduced", "reproduced"]
    assert (_rows(record, 15)["status"] == "contradicted").all()
    assert _status(record, 21, "Measured value (mm)", "equal weight algorithm") == "reproduced"
    assert paper.printed(15).equals(paper.printed(13))


def test_equal_weight_radius_is_measured_to_the_chord_midpoints():
    from rotref import circle
    from rotref.reproduce import circle as rc

    to_points = circle.with_options(rc.EQUAL_WEIGHT, name="to_points", radius_from="points")
    printed = {"verification": float(paper.table(14)["R (mm)"].iloc[0]),
               "engineering": float(paper.printed(21).loc["Measured value (mm)", "equal weight algorithm"])}
    for exp, value in printed.items():
        p = rc.points(exp)
        half = 0.0005
        assert abs(float(circle.equal_weight_fit(p, rc.EQUAL_WEIGHT).radius) - value) <= half
        assert float(circle.equal_weight_fit(p, to_points).radius) - value > 100 * half
    t14 = paper.table(14).iloc[0]
    dist = np.linalg.norm(rc.points("verification") - t14.iloc[:3].to_numpy(float), axis=1)
    assert dist.min() > t14.iloc[3]  # every point lies outside the printed circle


def test_equal_weight_weighted_radii_readings():
    from rotref.reproduce import circle as rc

    wr = {exp: rc.weighted_radius_readings(exp) for exp in rc.EXPERIMENTS}
    assert np.abs(wr["engineering"]["midpoints_eq6"] - wr["engineering"]["printed"]).max() <= 0.001
    # verification loop 1: the printed radius is eq. 7's to the midpoints plus exactly 1 mm (W01)
    assert abs(wr["verification"]["printed"][0] - wr["verification"]["midpoints_eq6"][0] - 1.0) <= 0.0005
    g9 = rc.in_plane_geometry("verification")
    gap = g9["centres"]["equal weight (ours)"] - g9["centres"]["equal weight (printed, Table 14)"]
    assert np.linalg.norm(gap) < 0.005


# ------------------------------------------------------------------------------ weighted iteration

def test_weighted_searches(record):
    from rotref.weighting import variants

    weighting = load_search("weighting")
    assert len(weighting) == len(variants())
    worst = weighting["score (worst |weight diff|)"].astype(float)
    tolerance = _rows(record, 16)["tolerance"].astype(float).max()
    assert worst.min() > tolerance  # no weighting reading comes near Tables 16 and 18
    meeting, radius = load_search("meeting"), load_search("radius")
    assert meeting["reading"].iloc[0] == "squared|svd"
    assert meeting["explained (of 18)"].iloc[0] > meeting["explained (of 18)"].iloc[1:].max()
    assert radius["reading"].iloc[0] == "midpoints|distance" and radius["explained (of 6)"].iloc[0] == 3


def test_weighted_statuses_of_tables_16_to_19(record):
    stage = record[(record.path == "stage") & record.table.isin([16, 17, 18, 19])]
    assert (stage[stage.table.isin([16, 18])]["status"] == "not_reproduced").all()
    assert all(_status(record, 17, k, "R (mm)") == "contradicted" for k in ("loop1", "loop2", "loop3"))
    assert set(stage[stage.table == 19]["status"]) <= OK
    assert _status(record, 17, "loop1", "O X (mm)") == _status(record, 17, "loop1", "O Y (mm)") == "reproduced"
    assert _status(record, 17, "loop2", "O Z (mm)") == _status(record, 17, "loop3", "O X (mm)") == "not_reproduced"


def test_weighted_stopping_rule_against_the_print():
    from rotref.reproduce import weighted as W

    threshold = paper.fact("termination_threshold")
    q, qe = W.printed_objective("verification"), W.printed_objective("engineering")
    assert q[0] < threshold and np.all(np.diff(q) > 0)  # below the threshold at once, then growing
    assert np.all(qe > threshold)  # the engineering loop never stops by the threshold
    assert W.our_loop("verification", run_all=True).first_below_threshold == 1
    slip = float(paper.table(17)["R (mm)"].iloc[0] - W.stage_results("verification")[0, 3])
    assert abs(slip - 1.0) < 5e-4  # Table 17's loop-1 radius is 1 mm off its own centre (W01)
    assert np.isclose(W.weight_sum_deviation("engineering")[1], -2e-7)
    assert np.ptp(W.stage_results("verification")[:, 2]) < 1e-3 < 0.7 < np.ptp(paper.table(17).iloc[:, 2].to_numpy(float))
    assert {f"W{i:02d}" for i in range(1, 12)} <= set(load_register()["id"])


# ------------------------------------------------------------------------------ error comparison

def test_error_comparison_only_table_20_contradicts(record):
    stage = record[(record.path == "stage") & record.table.isin([20, 21])]
    bad = stage[stage.status != "reproduced"]
    assert sorted(bad["column"]) == ["equal weight algorithm", "weighted algorithm"] and set(bad["table"]) == {20}
    assert set(bad["status"]) == {"contradicted"}


def test_error_comparison_erratum_shrinks_the_weighted_gain():
    def cell(t, row, col, field):
        return float(t[(t["row"] == row) & (t["column"] == col)][field].iloc[0])
    err = {n: pd.read_csv(paper.DATA_DIR / "erratum" / f"table{n}.csv", keep_default_na=False) for n in (14, 15, 20, 21)}
    # the corrected equal-weight radii are longer than the printed reading (to the points, not midpoints)
    assert cell(err[14], "fit", "R (mm)", "corrected_value") > cell(err[14], "fit", "R (mm)", "reading_value")
    assert cell(err[15], "fit", "R (mm)", "corrected_value") > cell(err[15], "fit", "R (mm)", "reading_value")
    for n in (20, 21):
        errs = [cell(err[n], "Measurement error (mm) (Absolute value)", m, "corrected_value") for m in paper.printed(n).columns]
        printed = paper.printed(n).loc["Measurement error (mm) (Absolute value)"].astype(float).to_numpy()
        assert errs[0] / errs[2] < 0.5 * printed[0] / printed[2]


# ------------------------------------------------------------------------------------ Monte Carlo

@pytest.fixture(scope="module")
def mc():
    return {name: load_monte_carlo(name) for name in ("paper_geometries", "paired", "chance", "premise",
                                                       "premise_paired", "premise_ratios", "grid", "short_arcs")}


def test_monte_carlo_committed_study_is_the_configured_one(mc):
    from rotref.reproduce import monte_carlo as M

    assert sorted(mc["paper_geometries"]["sigma"].unique()) == sorted(M.SIGMAS_PAPER)
    trials = mc["paper_geometries"].set_index("estimator")["trials"]
    assert (trials.drop("paper_weighted") == M.TRIALS).all() and (trials.loc["paper_weighted"] == M.TRIALS_WEIGHTED).all()
    grid = mc["grid"]
    assert sorted(grid["sigma"].unique()) == sorted(M.GRID["sigmas"]) and sorted(grid["n"].unique()) == sorted(M.GRID["ns"])
    assert sorted(mc["short_arcs"]["span_deg"].unique()) == sorted(M.SHORT_SPANS)


def _eff(frame, index):
    return frame.pivot_table(index=index, columns="estimator", values="efficiency")


def test_monte_carlo_least_squares_fits_reach_the_bound(mc):
    # Monte Carlo margin: the standard error of an RMSE ratio is 1/sqrt(2 trials), 1.6 % for 2000 draws;
    # four of them
    tol = 4 / np.sqrt(2 * 2000)
    grid = mc["grid"]
    mod = grid[(grid.sigma <= 1.0) & (grid.span_deg >= 59)]
    four = mod[(mod.n == 4) & (mod.estimator != "paper_classical")]
    assert (abs(four.efficiency - 1) < 2 * tol).all()  # every estimator using all four points
    assert (mod.efficiency.dropna() > 1 - tol).all()  # nothing beats the bound (paper_sphere_plane: NaN at n = 3)
    assert (abs(mod[mod.estimator == "geometric"].efficiency - 1) < 2 * tol).all()


def test_monte_carlo_three_points_of_four_lose_and_bisectors_lose_with_many_points(mc):
    grid = mc["grid"]
    mod = grid[(grid.sigma <= 1.0) & (grid.span_deg >= 59)]
    e = _eff(mod, ["sigma", "span_deg", "n"])
    four, ten = e.xs(4, level="n"), e.xs(10, level="n")
    assert (four["paper_classical"] > 2).all() and (ten["paper_classical"] > four["paper_classical"].max()).all()
    assert (ten["paper_equal_weight"] > four["paper_equal_weight"].max()).all()


def test_monte_carlo_paper_geometries_weighting_brings_no_gain(mc):
    at1 = mc["paper_geometries"][mc["paper_geometries"].sigma == 1.0]
    e = at1.pivot_table(index="geometry", columns="estimator", values="efficiency")
    assert (e["paper_classical"] > 2).all()
    assert (abs(e["paper_equal_weight"] - e["geometric"]) < 0.03).all()
    paired = mc["paired"]
    assert (paired[paired.versus == "paper_equal_weight"].z > -2).all()  # never significantly better
    chance = mc["chance"].set_index("geometry")["chance"]
    assert 0 < chance["verification"] < 50  # the printed outcome is not unusual for one experiment


def test_monte_carlo_premise_changes_little_either_way(mc):
    e = _eff(mc["premise"], ["geometry", "sigma0"])
    assert (abs(e["paper_weighted"] / e["paper_equal_weight"] - 1) < 0.1).all()
    z = mc["premise_paired"].set_index("geometry").z
    assert (z.loc["verification"] < -2).all() and (z.loc["engineering"] > 2).all()
    ratios = mc["premise_ratios"].groupby("geometry")["ratio"].mean()
    assert np.allclose(ratios, 1.0)  # the noise is scaled to a mean of sigma0


def test_monte_carlo_heavy_tails_on_short_arcs(mc):
    grid = mc["grid"]
    t30 = grid[(grid.span_deg.round() == 30) & (grid.n == 4)].set_index(["sigma", "estimator"])
    assert t30.loc[(1.0, "geometric"), "rmse_over_median"] > 5 > 2 > t30.loc[(1.0, "kasa"), "rmse_over_median"]
    assert t30.loc[(1.0, "geometric"), "robust_eff"] < t30.loc[(1.0, "geometric"), "efficiency"]


def test_monte_carlo_geometry_kept_at_full_precision_on_short_arcs(mc):
    e = mc["short_arcs"].pivot_table(index="estimator", columns="span_deg", values="robust_eff", sort=False)
    for k, row in e.iterrows():
        assert row.max() < 1.25 * row.min(), k  # flat: no estimator bends up at short spans
    for k in ("kasa", "pratt", "taubin", "hyper", "geometric", "paper_sphere_plane"):
        assert (e.loc[k] - 1).abs().max() < 0.12, k
    assert (e.loc["paper_equal_weight"] < e.loc["paper_classical"]).all()


# ---------------------------------------------------------------------------------------- erratum

@pytest.fixture(scope="module")
def erratum_frames():
    from rotref.reproduce import erratum

    return erratum.tables()


def _cell(frames, n, row, column, key="corrected_value"):
    f = frames[n]
    return float(f[(f["row"] == row) & (f["column"] == column)][key].iloc[0])


def test_erratum_stated_focal_length_moves_cameras_and_points(erratum_frames):
    frames = erratum_frames
    moved = {n: frames[n][frames[n]["unit"] == "mm"]["corrected_minus_printed"].abs().max() for n in (8, 9)}
    assert moved[8] > moved[9] > 100 * 0.0005  # the cameras far, the points several mm (half units of 0.001)
    for n in (8, 9, 11, 12):
        assert frames[n]["corrected_value"].notna().all()
        assert frames[n]["corrected_method"].str.contains("as Table 5 states").all()


def test_erratum_four_point_classical_radius_is_shorter_and_closer_to_the_truth(erratum_frames):
    frames = erratum_frames
    for n, true in ((10, paper.fact("verification_true_radius")), (13, paper.fact("engineering_true_radius"))):
        assert _cell(frames, n, "fit", "R (mm)", "corrected_minus_printed") < 0
        printed = float(_cell(frames, n, "fit", "R (mm)", "printed"))
        assert abs(_cell(frames, n, "fit", "R (mm)") - true) < abs(printed - true)
        assert frames[n]["reading_status"].isin(OK).all()


def test_erratum_equal_weight_keeps_the_centre_lengthens_the_radius(erratum_frames):
    frames = erratum_frames
    assert np.abs(frames[14]["corrected_minus_printed"].iloc[:3]).max() < 0.005
    assert _cell(frames, 14, "fit", "R (mm)", "corrected_minus_printed") > 0  # to the points, not the midpoints
    assert (frames[15]["reading_status"] == "contradicted").all()
    assert np.linalg.norm(frames[15]["corrected_minus_printed"].iloc[:3]) > 100 * 0.0005


def test_erratum_stated_stopping_rule(erratum_frames):
    from rotref.reproduce import erratum

    frames = erratum_frames
    ver, eng = erratum.stated_loop("verification"), erratum.stated_loop("engineering")
    threshold = paper.fact("termination_threshold")
    assert ver["stopped"] == "threshold" and ver["ran"] == 1 and ver["objective"][0] < threshold
    assert eng["stopped"] == "cap" and (eng["objective"] > threshold).all()
    for n in (16, 17):
        assert frames[n][frames[n]["row"] != "loop1"]["corrected_value"].isna().all()
    assert frames[18]["corrected_value"].notna().all() and frames[19]["corrected_value"].notna().all()


def test_erratum_under_the_records_reading_the_order_survives_the_gap_shrinks(erratum_frames):
    from rotref.reproduce import erratum

    frames = erratum_frames
    s = erratum.summary(frames)
    t = {n: s[s["table"] == n].reset_index(drop=True) for n in (20, 21)}
    for n in (20, 21):
        assert list(np.argsort(t[n]["printed_error"])) == [2, 1, 0]
        assert list(np.argsort(t[n]["corrected_error"])) == [2, 1, 0]
        gap = t[n]["corrected_error"][0] - t[n]["corrected_error"][2]
        assert gap < 0.2 * (t[n]["printed_error"][0] - t[n]["printed_error"][2])
    assert (frames[20]["corrected_minus_printed"].abs() > 0.0005).all()  # every corrected error differs from its print
    assert (t[21]["corrected_R"] > paper.fact("engineering_true_radius")).all()


def test_erratum_weighted_column_depends_on_the_reading():
    # the erratum and the front page: over the weighting readings searched the weighted error spans a
    # range wider than the gap between the methods, and beats the classical error in some readings only
    by = load_search("weighted_errors")
    assert len(by) == len(load_search("weighting"))  # every reading of eqs. 12-15 searched
    for e in ("verification", "engineering"):
        c, q, w = (by[f"{e}_{m} (mm)"] for m in ("classical", "equal", "weighted"))
        assert c.nunique() == 1 and q.nunique() == 1  # no weighting reading moves the other two methods
        assert w.min() < q.iloc[0] < c.iloc[0] < w.max()  # the order of the paper holds in some readings only
        assert 0.2 * len(w) < (w < c).sum() < 0.8 * len(w)
        assert (w.max() - w.min()) > 5 * (c.iloc[0] - q.iloc[0])  # the reading matters more than the method
    # the record's reading is one of them, and gives the erratum's weighted error
    err = pd.read_csv(paper.DATA_DIR / "erratum" / "table20.csv", keep_default_na=False)
    ours = err[(err.row == "Measurement error (mm) (Absolute value)") & (err.column == "weighted algorithm")]
    assert float(ours["corrected_value"].iloc[0]) in set(np.round(by["verification_weighted (mm)"], 6))


def test_register_p01_table9_consistent_only_in_a_narrow_band_of_f1():
    band = load_search("focal_band").set_index("offset (standard errors)")
    assert band.loc[0.0, "verdict"] == "consistent" and band.loc[-0.25, "verdict"] == "inconsistent"
    assert (band.loc[[0.25, 0.5, 1.0], "verdict"] == "consistent").all()
    assert band.loc[-1.0, "statistic"] > 2 * band.loc[0.0, "statistic"]  # the statistic climbs fast below
    text = load_register().set_index("id").loc["P01", "finding"]
    assert f"{band.loc[0.0, 'statistic']:.1f} on 12" in text and f"{band.loc[-0.25, 'statistic']:.1f}" in text
    assert f"({band.loc[-0.25, 'focal_length (mm)']:.3f} mm)" in text
    assert band.loc[[0.25, 0.5, 1.0], "statistic"].max() < 18


def test_register_c04_states_the_weighted_range_over_readings():
    by = load_search("weighted_errors")
    text = load_register().set_index("id").loc["C04", "finding"]
    v, e = by["verification_weighted (mm)"], by["engineering_weighted (mm)"]
    assert f"{len(by)} weighting readings" in text
    assert f"{v.min():.2f}-{v.max():.2f} mm (verification)" in text
    assert f"{e.min():.1f}-{e.max():.1f} mm (engineering)" in text
    beats = [int((by[f"{x}_weighted (mm)"] < by[f"{x}_classical (mm)"]).sum()) for x in ("verification", "engineering")]
    assert f"in {beats[0]} and {beats[1]} of them" in text


def test_register_w05_printed_centres_leave_the_plane_no_weighted_solution_does():
    from rotref import circle
    from rotref.reproduce import circle as rc

    pts = rc.points("verification")
    origin, normal = circle.fit_plane(pts, "svd")
    off = np.abs((paper.table(17).to_numpy(float)[:, :3] - origin) @ normal)
    by = load_search("weighted_errors")["verification_centre_off_plane (mm)"]
    assert off[0] < 0.01 and (off[1:] > 0.4).all()  # loops 2-3 off the plane, as W05 states (0.502, 0.694)
    assert by.max() < 0.01  # any weighting reading keeps the centre in it
    text = load_register().set_index("id").loc["W05", "finding"]
    assert f"{off[1]:.3f}" in text and f"{off[2]:.3f}" in text
    assert f"within {by.max():.3f} mm" in text


def test_register_p11_the_engineering_images_alone_prefer_another_focal_length():
    alone = load_search("images_alone").set_index("experiment")
    eng, ver = alone.loc["engineering"], alone.loc["verification"]
    stated = paper.experiment("engineering").focal_length.values.ravel()[0]
    fitted = paper.experiment("engineering").fitted_focal_length.value
    # the images alone fix f to a fraction of a mm, tens of standard errors from both Table 5's and Table 11's f_2
    assert abs(eng["focal_length (mm)"] - stated) > 20 * eng["standard_error (mm)"]
    assert abs(eng["focal_length (mm)"] - fitted) > 20 * eng["standard_error (mm)"]
    # there the images fit an order of magnitude better than at f_2 or under the printed orientation
    assert 10 * eng["image_rms_fit (mm)"] < min(eng["image_rms_stated (mm)"], eng["image_rms_printed (mm)"])
    assert ver["standard_error (mm)"] > 10 * eng["standard_error (mm)"]  # the verification images do not fix f
    text = " ".join(load_register().set_index("id").loc["P11", ["finding", "evidence"]])
    assert f"f = {eng['focal_length (mm)']:.2f} ± {eng['standard_error (mm)']:.2f} mm" in text
    assert f"fitted to {eng['image_rms_fit (mm)']:.4f} mm RMS, against {eng['image_rms_stated (mm)']:.3f} mm" in text
    assert f"{eng['image_rms_printed (mm)']:.3f} mm under the printed" in text
    assert f"({ver['focal_length (mm)']:.1f} ± {ver['standard_error (mm)']:.1f} mm)" in text
    assert f"f = {eng['focal_length (mm)']:.4f} mm, standard error {eng['standard_error (mm)']:.4f} mm" in text
    assert f"s0 {eng['s0_fit (mm)']:.4f} mm" in text and f"{int(eng['dof'])} degrees of freedom" in text


def test_register_p06_pointer_points_do_not_fit_as_control_points():
    alone = load_search("images_alone").set_index("experiment")
    ver, eng = alone.loc["verification"], alone.loc["engineering"]
    # at the f the engineering images prefer, a and b miss by several times the control points' scatter
    assert eng["pointer_largest_image_f (mm)"] > 3 * eng["s0_fit (mm)"]
    assert ver["pointer_largest_residual (mm)"] > ver["control_s0_fitted (mm)"]
    # as control points they lose the resection search: the best reading with a, b is not the chosen one
    searched = load_search("resection")
    with_ab = searched["reading"].str.startswith("control=1-4+ab")
    rank = int(with_ab.to_numpy().argmax()) + 1
    assert rank > 1 and not with_ab.iloc[0]
    text = load_register().set_index("id").loc["P06"]
    f = text["finding"]
    assert f"up to {ver['pointer_largest_residual (mm)']:.3f} mm in the verification test" in f
    assert f"({ver['pointer_largest_residual (mm)'] / ver['control_s0_fitted (mm)']:.1f} times" in f
    assert f"s0 of {ver['control_s0_fitted (mm)']:.3f} mm" in f
    assert f"{eng['pointer_largest_residual (mm)']:.3f} mm in the engineering test" in f
    assert f"({eng['pointer_largest_residual (mm)'] / eng['control_s0_fitted (mm)']:.2f} times s0 " \
           f"{eng['control_s0_fitted (mm)']:.3f} mm there)" in f
    assert f"by {eng['pointer_largest_image_f (mm)']:.3f} mm, " \
           f"{eng['pointer_largest_image_f (mm)'] / eng['s0_fit (mm)']:.1f} times" in f
    assert f"s0 of {eng['s0_fit (mm)']:.4f} mm" in f
    assert f"ranks {rank}th of {len(searched)}" in f
    e = text["evidence"]
    assert f"{ver['pointer_largest_residual (mm)']:.4f} mm at f_1 = {paper.experiment('verification').fitted_focal_length.value:.3f}" in e
    assert f"{eng['pointer_largest_residual (mm)']:.4f} mm at f_2 = {paper.experiment('engineering').fitted_focal_length.value:.3f}" in e
    assert f"{eng['pointer_largest_image_f (mm)']:.4f} mm at the images' own f = {eng['focal_length (mm)']:.2f} mm" in e


def test_register_e08_sphere_through_the_papers_points():
    from rotref import circle
    from rotref.reproduce import circle as rc

    text = load_register().set_index("id").loc["E08"]
    for e in ("verification", "engineering"):
        _, R = circle.sphere_fit(rc.points(e))
        r = circle.classical_fit(rc.points(e), "sphere_plane_svd").radius
        assert R > 5 * r  # the sphere is not the circle
        assert f"{float(R):.2f}" in text["finding"] + text["evidence"]


# -------------------------------------------------------------------------- equations, specification

def test_equations_verdicts_as_the_chapter_states():
    # the chapter's verdict table; the derivations behind it are tests/test_symbolic.py
    expected = {1: "differs", 2: "differs", 3: "unreadable", 4: "differs", 5: "differs", 6: "differs",
                7: "identical", 8: "differs", 9: "identical", 10: "differs", 11: "differs", 12: "differs",
                13: "differs", 14: "unreadable", 15: "identical", 16: "differs"}
    verdicts = pd.read_csv(paper.DATA_DIR / "equations.csv", keep_default_na=False).set_index("eq")["verdict"]
    assert verdicts.to_dict() == expected


def test_specification_covers_every_group_of_the_vectors():
    import json

    from rotref import spec

    doc = json.loads((paper.DATA_DIR / "vectors.json").read_text(encoding="utf-8"))
    groups = {(g["stage"], g["variant"]) for g in doc["testGroups"] if g["tcIds"]}
    assert {s for s, _ in groups} <= set(spec.stages())
    stated = {(s, v) for s in spec.stages() for v in spec.variants(s)}
    assert groups <= stated  # every group's text is in the chapter

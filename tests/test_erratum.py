"""The erratum (data/erratum/tableNN.csv): fresh, well formed, read from the record, and its findings."""

import numpy as np
import pandas as pd
import pytest

from rotref import paper
from rotref.reproduce.committed import load_record
from rotref.reproduce import erratum
from rotref.reproduce.circle import consistent_errors


@pytest.fixture(scope="module")
def frames():
    return erratum.tables()


def test_committed_files_equal_a_fresh_run():
    out = erratum.outputs()
    assert sorted(p.name for p in out) == [f"table{n:02d}.csv" for n in range(8, 22)]
    for path, text in out.items():
        assert path.is_file(), f"{path.name} missing: run python -m rotref.reproduce.erratum"
        assert path.read_text(encoding="utf-8") == text, f"{path.name} is stale: run python -m rotref.reproduce.erratum"


def test_output_is_deterministic():
    assert erratum.outputs() == erratum.outputs()


def test_one_row_per_printed_number_with_the_columns(frames):
    assert sorted(frames) == list(range(8, 22))
    for n, f in frames.items():
        pr = paper.printed(n)
        assert list(f.columns) == erratum.COLUMNS
        assert len(f) == pr.size
        assert list(f["printed"]) == [pr.loc[r, c] for r in pr.index for c in pr.columns]
        assert (f["table"] == n).all()
        diff = f["corrected_value"] - f["printed"].astype(float)
        assert np.allclose(f["corrected_minus_printed"], diff, equal_nan=True)
        assert set(f["reading_status"]) <= {"reproduced", "within_rounding", "not_reproduced", "contradicted"}


def test_units_from_the_labels(frames):
    assert set(frames[8]["unit"]) == {"mm", "rad"}
    assert set(frames[16]["unit"]) == {""}
    assert list(frames[20]["unit"]) == ["mm"] * 6 + ["%"] * 3
    assert erratum.unit_of("R (mm)", "fit") == "mm"
    with pytest.raises(ValueError, match="more than one unit"):
        erratum.unit_of("X (mm)", "ψ (rad)")


def test_csv_keeps_printed_precision_plus_three_digits():
    text = erratum.outputs()[erratum.path_of(20)]
    line = text.splitlines()[1].split(",")
    assert line[4] == "133.268" and line[5] == "133.268000" and line[8] == "127.721461"
    f = pd.read_csv(erratum.path_of(16), dtype=str, keep_default_na=False)
    assert f.loc[0, "printed"] == "0.099094" and len(f.loc[0, "corrected_value"].split(".")[1]) == 9


# ---------------------------------------------------------------------------------------------------
# (a) from the record


def test_reading_prefers_the_fitted_reading():
    """Column (a) is the record's fitted reading where there is one (Tables 8, 9, 11, 12, 16, 18), the
    common rows elsewhere; with the fitted rows removed it falls back to the stated ones."""
    today = load_record()
    got = erratum.readings(today)
    t8 = got[got["table"] == 8]
    assert len(t8) == 12
    assert set(t8["reading_status"]) <= {"reproduced", "within_rounding"}
    assert t8["reading"].str.contains("from Table 8").all()
    fit = today[(today["table"] == 8) & (today["path"] == "stage") & (today["reading"] == "fitted")]
    assert np.allclose(sorted(t8["reading_value"].astype(float)), sorted(fit["recomputed"].astype(float)))
    stated_only = erratum.readings(today[today["reading"] != "fitted"])
    s8 = stated_only[stated_only["table"] == 8]
    assert (s8["reading_status"] == "not_reproduced").sum() >= 10
    t10 = got[got["table"] == 10]
    assert (t10["reading"] == "circumcircle_first3").all()
    frames = erratum.tables(today)
    assert set(frames[8]["reading_status"]) <= {"reproduced", "within_rounding"}


def test_reading_rejects_a_bad_record():
    today = load_record()
    new = today
    with pytest.raises(ValueError, match="unknown values in the record's reading column"):
        erratum.readings(new.assign(reading=new["reading"].replace("common", "both")))
    with pytest.raises(ValueError, match="two stage rows of Table 8"):
        erratum.readings(pd.concat([new, new[(new["table"] == 8) & (new["reading"] == "fitted")
                                             & (new["path"] == "stage")].head(1)]))
    with pytest.raises(ValueError, match="no column 'status'"):
        erratum.readings(today.drop(columns=["status"]))
    with pytest.raises(ValueError, match="no stage row for Table 9"):
        erratum.tables(today[~((today["table"] == 9) & (today["row"] == "A"))])


# ---------------------------------------------------------------------------------------------------
# (b) the method done right


def test_photogrammetry_corrected_is_the_records_stated_focal_length(frames):
    record = load_record()
    stage = record[record["path"] == "stage"]
    if "reading" in stage.columns:
        stage = stage[stage["reading"] != "fitted"]
    stage = stage.set_index(["table", "row", "column"])
    for n in (8, 9, 11, 12):
        for r in frames[n].itertuples(index=False):
            s = stage.loc[(n, r.row, r.column)]
            s = s.iloc[0] if isinstance(s, pd.DataFrame) else s
            assert r.corrected_value == pytest.approx(float(s["recomputed"]), abs=1e-5)
        assert frames[n]["corrected_method"].str.contains("as Table 5 states").all()


def test_stated_stopping_rule(frames):
    ver, eng = erratum.stated_loop("verification"), erratum.stated_loop("engineering")
    threshold = paper.fact("termination_threshold")
    # verification: eq. 16 holds at loop 1, so loops 2-3 of Tables 16-17 are never run
    assert ver["stopped"] == "threshold" and ver["ran"] == 1 and ver["objective"][0] <= threshold
    for n in (16, 17):
        later = frames[n][frames[n]["row"] != "loop1"]
        assert later["corrected_value"].isna().all()
        assert (later["corrected_method"] == "not run: the stated stopping rule ends at loop 1").all()
        assert frames[n][frames[n]["row"] == "loop1"]["corrected_value"].notna().all()
    # engineering: eq. 16 never holds, the loop runs to the cap and outputs its smallest eq. 16 value
    assert eng["stopped"] == "cap" and eng["ran"] == int(paper.fact("max_iterations"))
    assert (eng["objective"] > threshold).all() and eng["chosen"] == int(np.argmin(eng["objective"]))
    for n in (18, 19):
        assert frames[n]["corrected_value"].notna().all()


def test_weighted_radius_is_measured_to_the_points():
    from rotref import circle
    from rotref.reproduce import circle as cs
    for e in ("verification", "engineering"):
        loop = erratum.stated_loop(e)
        pts = cs.points(e)
        for w, res in zip(loop["weights"], loop["results"]):
            assert res[3] == pytest.approx(float(circle.weighted_radius(pts, res[:3], w)), abs=1e-9)


def test_summary_agrees_with_consistent_errors(frames):
    for n, e in ((20, "verification"), (21, "engineering")):
        c = consistent_errors(e)
        s = erratum.corrected_summary(e)
        # classical (all four points) and equal weight (radius to the points) are the same computation
        assert np.allclose(s["radii"][:2], c["radii"][:2], atol=1e-9)
        assert np.allclose(s["errors"], np.abs(s["radii"] - c["true"]))
        assert np.allclose(s["relative"], 100 * s["errors"] / c["true"])
        m = frames[n][frames[n]["row"] == "Measured value (mm)"]["corrected_value"].to_numpy()
        assert np.allclose(m, s["radii"])


# ---------------------------------------------------------------------------------------------------
# findings


def test_table20_classical_radius_and_errors_change(frames):
    f = frames[20]
    classical = f[(f["row"] == "Measured value (mm)") & (f["column"] == "Classical algorithm")].iloc[0]
    # the four-point fit moves the classical radius by more than 5 mm (printed 133.268)
    assert abs(classical["corrected_minus_printed"]) > 5.0
    errors = f[f["row"] == "Measurement error (mm) (Absolute value)"]
    # every corrected error differs from its print by far more than the printed half unit
    assert (errors["corrected_minus_printed"].abs() > 0.3).all()


def test_corrected_ordering_of_errors():
    """Finding: done right, the order of Tables 20/21 (weighted < equal weight < classical) survives, but
    the classical fit is no longer far behind: in Table 20 its error exceeds the weighted one by less
    than 0.5 mm instead of 7.154 mm, and in Table 21 every method misses by more than 6 %."""
    s = erratum.summary()
    for n in (20, 21):
        t = s[s["table"] == n].set_index("method")
        printed, corrected = t["printed_error"].to_numpy(), t["corrected_error"].to_numpy()
        assert list(np.argsort(printed)) == [2, 1, 0] and list(np.argsort(corrected)) == [2, 1, 0]
        # the gap between the worst and the best method shrinks to under a fifth of the printed gap
        assert corrected[0] - corrected[2] < 0.2 * (printed[0] - printed[2])
    t20 = s[s["table"] == 20].set_index("method")
    assert t20["corrected_error"].iloc[0] - t20["corrected_error"].iloc[2] < 0.5
    assert (s[s["table"] == 21]["corrected_relative"] > 6.0).all()
    assert (s[s["table"] == 21]["printed_relative"] < 12.2).all()


# ---------------------------------------------------------------------------------------------------
# command line


def test_main_writes_and_checks(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(erratum, "OUT_DIR", tmp_path / "erratum")
    assert erratum.main(["--check"]) == 1
    assert "out of date" in capsys.readouterr().err
    assert erratum.main([]) == 0
    assert len(list((tmp_path / "erratum").glob("table*.csv"))) == 14
    assert erratum.main(["--check"]) == 0
    assert erratum.write(tmp_path / "erratum") == []
    with pytest.raises(ValueError, match="unrecognized arguments"):
        erratum.main(["--bogus"])
    with pytest.raises(ValueError, match="Tables 8-21"):
        erratum.corrected(7)
    with pytest.raises(ValueError, match="experiment must be one of"):
        erratum.corrected_summary("moon")


def test_committed_erratum_reads_back_in_the_computed_form():
    from rotref.reproduce.committed import ERRATUM_NUMBERS, load_erratum

    frame = load_erratum(14)
    assert list(frame.columns) == erratum.COLUMNS and (frame["table"] == 14).all()
    assert all(frame[c].dtype == float for c in ERRATUM_NUMBERS) and pd.api.types.is_string_dtype(frame["printed"])
    assert erratum.value(frame, "fit", "R (mm)", "printed") == float(paper.printed(14).loc["fit", "R (mm)"])
    with pytest.raises(ValueError, match="0 cells"):
        erratum.value(frame, "fit", "no such column")
    with pytest.raises(ValueError, match="no committed erratum for Table 7"):
        load_erratum(7)

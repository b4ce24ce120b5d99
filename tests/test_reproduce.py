"""The committed reproduction record and register equal a fresh run, and are well formed."""

import pandas as pd
import pytest

from rotref.paper import DATA_DIR
from rotref.reproduce import report
from rotref.reproduce.committed import load_record, load_register, load_verdicts
from rotref.reproduce import outputs, register_rows
from rotref.reproduce.record import COLUMNS, STATUSES, half_unit, make_row, status_for

# the record is computed once per worker: keep the tests that need it together
pytestmark = pytest.mark.xdist_group("record")


def test_committed_files_agree_with_a_fresh_run():
    """Within the stated numerical tolerances (rotref.reproduce.compare); statuses and texts exactly."""
    from rotref.reproduce import check_outputs
    bad = [(c.name, c.differences[:5]) for c in check_outputs(outputs()) if not c.ok]
    assert bad == [], bad


def test_record_columns_and_statuses():
    record = load_record()
    assert list(record.columns) == COLUMNS
    assert set(record["status"]) <= set(STATUSES)
    assert set(record["path"]) <= {"stage", "end_to_end"}


def test_every_printed_number_of_tables_8_to_21_has_a_stage_row():
    assert report.coverage(load_record()) == []


def test_every_register_row_is_backed_by_a_test():
    register = pd.DataFrame(register_rows())
    assert report.unbacked_register_rows(register) == []


def test_status_rules():
    assert half_unit("123.642") == 0.0005 and half_unit("57.30") == 0.005 and half_unit("400") == 0.5
    assert status_for("123.642", 123.6424) == "reproduced"
    assert status_for("123.642", 123.6426, spread=0.001) == "within_rounding"
    assert status_for("123.642", 123.6426) == "not_reproduced"
    assert status_for("123.642", 123.642, contradicted=True) == "contradicted"
    row = make_row(10, "fit", "R (mm)", "133.268", 133.26897, 0.002, "v", "stage")
    assert row.status == "within_rounding" and abs(row.tolerance - 0.0025) < 1e-12


# ---------------------------------------------------------------------------------------------------
# issue 14: one tolerance method, kinds, repeats, findings, verdicts, fitted parameters

from rotref.reproduce import (explains, fitted_parameters, record_rows, register_with_counts,  # noqa: E402
                              unexplained_rows)
from rotref.reproduce.record import READINGS, ROW_KINDS, joint_verdict  # noqa: E402


def test_every_row_that_fails_names_a_register_entry_that_exists():
    assert unexplained_rows() == []
    ids = {r["id"] for r in register_rows()}
    record = load_record()
    failing = record[record["status"].isin(["not_reproduced", "contradicted"])]
    assert len(failing) > 100
    for finding in failing["finding"]:
        assert finding and set(finding.split(";")) <= ids, finding
    assert {link["id"] for link in explains()} <= ids


def test_a_failing_row_without_a_finding_is_caught():
    rows = [r for r in record_rows() if r.status == "not_reproduced"][:1]
    import copy
    row = copy.copy(rows[0])
    row.finding = ""
    assert unexplained_rows([row]) != []


def test_register_counts_the_rows_each_entry_explains():
    counts = {r["id"]: r["record_rows"] for r in register_with_counts()}
    assert counts["P01"] > 40 and counts["W09"] > 50 and counts["C06"] == 12
    committed = load_register()
    assert "record_rows" in committed.columns


def test_no_row_has_a_zero_input_spread():
    for r in record_rows():
        assert r.tolerance > half_unit(r.printed) * (1 + 1e-9), (r.table, r.row, r.column, r.path)
        assert r.deltas is not None and len(r.deltas) >= 2 and len(r.deltas) % 2 == 0


def test_kinds_readings_and_repeats():
    record = load_record()
    assert set(record["kind"]) == set(ROW_KINDS) and set(record["reading"]) <= set(READINGS)
    consistency = record[record["kind"] == "consistency"]
    assert set(consistency["table"]) == {20, 21} and set(consistency["path"]) == {"stage"}
    # Tables 8 and 11 end to end are the stage computation again: marked, not counted twice
    e2e8 = record[(record["table"].isin([8, 11])) & (record["path"] == "end_to_end")]
    assert (e2e8["repeats"] != "").all()
    assert (record.loc[record["fitted"] != "", "reading"] == "fitted").all()
    assert set(record.loc[record["reading"] == "fitted", "table"]) == {8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19,
                                                                       20, 21}
    hu = record["tolerance"].astype(float) / record["printed"].map(half_unit)
    assert ((hu - record["tolerance_half_units"].astype(float)).abs() < 0.06).all()


def test_table_verdicts_cover_every_table_and_path():
    v = load_verdicts()
    for t in range(8, 22):
        for path in ("stage", "end_to_end"):
            assert ((v["table"] == t) & (v["path"] == path)).any(), (t, path)
    assert set(v["verdict"]) <= {"consistent", "inconsistent", "borderline"}
    ok = v.set_index(["table", "path", "reading"])["verdict"]
    assert ok[(8, "stage", "fitted")] == "consistent" and ok[(8, "stage", "stated")] == "inconsistent"
    assert ok[(9, "end_to_end", "fitted")] == "consistent" and ok[(12, "stage", "fitted")] == "inconsistent"


def test_joint_verdict_tells_a_common_shift_from_a_pattern():
    """A shift along the inputs' common direction is consistent; the same size against it is not."""
    import numpy as np
    from rotref.reproduce.record import propagate
    # one shared input moves all three outputs alike; three small private inputs move them apart
    x0, h = np.zeros(4), np.array([1.0, 0.01, 0.01, 0.01])
    _, deltas = propagate(lambda x: x[0] + x[1:], x0, h)
    def rows_with(residual):
        return [make_row(10, "fit", c, "100.000", 100 + x, 0.0, "v", "stage", deltas=deltas[:, i], group="g")
                for i, (c, x) in enumerate(zip("abc", residual))]
    assert joint_verdict(rows_with([0.8, 0.8, 0.8]))["verdict"] == "consistent"
    assert joint_verdict(rows_with([0.8, -0.8, 0.8]))["verdict"] == "inconsistent"


def test_fitted_parameters_are_declared():
    fp = fitted_parameters()
    assert [f["parameter"] for f in fp] == ["f_1", "f_2"]
    assert all(f["numbers"] == 12 and f["dof"] == 11 for f in fp)
    committed = pd.read_csv(DATA_DIR / "fitted_parameters.csv")
    assert list(committed["fitted_to"]) == ["Table 8", "Table 11"]

"""The committed reproduction record and register equal a fresh run, and are well formed."""

import pandas as pd

from rotref import report
from rotref.reproduce import outputs, register_rows
from rotref.reproduce.record import COLUMNS, STATUSES, half_unit, make_row, status_for


def test_committed_files_equal_a_fresh_run():
    for path, text in outputs().items():
        assert path.read_text(encoding="utf-8") == text, f"{path.name} is stale: run python -m rotref reproduce"


def test_record_columns_and_statuses():
    record = report.load_record()
    assert list(record.columns) == COLUMNS
    assert set(record["status"]) <= set(STATUSES)
    assert set(record["path"]) <= {"stage", "end_to_end"}


def test_every_printed_number_of_tables_8_to_21_has_a_stage_row():
    assert report.coverage(report.load_record()) == []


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

"""rotref.bench: smoke test on a tiny size (no timing is asserted)."""

import json

import pytest

from rotref import bench
from rotref.__main__ import main as cli
from rotref.estimators import ESTIMATORS

KEYS = {"estimator", "n", "batch_fits_per_s", "loop_fits_per_s", "ratio", "peak_mib"}


def test_json_rows(capsys):
    assert bench.main(["--json", "--sizes", "12", "--loop-subset", "3", "--repeat", "1"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["estimator"] for r in rows] == list(ESTIMATORS)
    for r in rows:
        assert set(r) == KEYS and r["n"] == 12
        assert r["batch_fits_per_s"] > 0 and r["loop_fits_per_s"] > 0 and r["peak_mib"] >= 0
        assert r["ratio"] == pytest.approx(r["batch_fits_per_s"] / r["loop_fits_per_s"])


def test_table_and_subset(capsys):
    assert bench.main(["--sizes", "5", "7", "--estimators", "kasa", "geometric", "--loop-subset", "2",
                       "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert "geometric" in out and "kasa" in out and "extrapolated" in out


@pytest.mark.parametrize("argv", [["--sizes", "0"], ["--sizes", "x"], ["--sizes", "inf"], ["--sizes", "nan"],
                                  ["--sizes", "2.5"], ["--sizes", "1e12"], ["--estimators", "nope"], ["--bogus"]])
def test_bad_options_exit_2(argv, capsys):
    assert cli(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_loop_fits_agree_with_batch():
    pts = bench.bench_points(4)
    c, r, _ = ESTIMATORS["paper_equal_weight"](pts)
    for k in range(4):
        o, rr = bench.loop_fit_bisector(pts[k])
        assert rr == pytest.approx(r[k], rel=1e-6)

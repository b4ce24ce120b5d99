"""rotref.bench: smoke test on tiny sizes (no timing is asserted), the peers agree with the project."""

import json

import numpy as np
import pytest

from rotref import bench
from rotref.__main__ import main as cli
from rotref.estimators import ESTIMATORS

ROW_KEYS = {"method", "peer", "kind", "n", "circles", "fits_per_s", "peak_mib", "ratio_to_numpy_batch_kasa"}
TINY = ["--ns", "4", "5", "--circles", "12", "--sizes", "7", "--loop-subset", "2", "--repeat", "1",
        "--robust-sets", "5"]


def test_json_document(capsys, tmp_path):
    out = tmp_path / "bench.json"
    assert bench.main(["--json", "--out", str(out), *TINY]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc == json.loads(out.read_text(encoding="utf-8"))
    assert set(doc) == {"machine", "config", "peers", "rows", "ratios", "robustness", "chains"}
    assert doc["chains"]["batched_chains_per_s"] > 0 and doc["chains"]["loop_chains_per_s"] > 0
    assert set(doc["peers"]) == {bench.BATCH_KASA, *bench.LOOP_PEERS}
    for r in doc["rows"]:
        assert set(r) == ROW_KEYS and r["fits_per_s"] > 0
        assert (r["peak_mib"] is None) == (r["kind"] == "loop")
    for n in (4, 5):
        at = [r for r in doc["rows"] if r["n"] == n and r["circles"] == 12]
        assert {r["method"] for r in at} == set(ESTIMATORS) | set(doc["peers"])
        kasa = next(r for r in at if r["method"] == bench.BATCH_KASA)
        assert kasa["ratio_to_numpy_batch_kasa"] == 1.0
        for r in at:
            assert r["ratio_to_numpy_batch_kasa"] == pytest.approx(r["fits_per_s"] / kasa["fits_per_s"])
        ratios = doc["ratios"][str(n)]
        assert set(ratios["to_numpy_batch_kasa"]) == {r["method"] for r in at}
        assert set(ratios["to_fastest_loop"]) == set(ESTIMATORS)
    sweep = {r["method"] for r in doc["rows"] if r["circles"] == 7}
    assert sweep == set(bench.SWEEP_ESTIMATORS) | {bench.BATCH_KASA}
    assert set(doc["robustness"]) == set(ESTIMATORS)


def test_table_and_subset(capsys):
    assert bench.main(["--estimators", "kasa", "geometric", *TINY]) == 0
    out = capsys.readouterr().out
    assert "geometric" in out and "kasa" in out and "numpy_batch_kasa" in out and "extrapolated" in out


@pytest.mark.parametrize("argv", [["--sizes", "0"], ["--sizes", "x"], ["--sizes", "inf"], ["--sizes", "nan"],
                                  ["--sizes", "2.5"], ["--sizes", "1e12"], ["--estimators", "nope"], ["--bogus"],
                                  ["--ns", "3"]])
def test_bad_options_exit_2(argv, capsys):
    assert cli(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_peers_fit_the_same_circles():
    """Every peer answers the same question: on the bench's points they agree with the project's
    fits of the same kind (algebraic peers with kasa/taubin/hyper, geometric with geometric)."""
    pts = bench.bench_points(6, n=8)
    kasa_c, kasa_r, _ = ESTIMATORS["kasa"](pts)
    c, r = bench.numpy_batch_kasa(pts)
    np.testing.assert_allclose(r, kasa_r, rtol=1e-9)
    np.testing.assert_allclose(c, kasa_c, atol=1e-8)
    same = {"skimage_CircleModel": "kasa", "numpy_kasa_loop": "kasa", "circle_fit_taubinSVD": "taubin",
            "circle_fit_hyperLSQ": "hyper", "scipy_least_squares": "geometric"}
    exact, _ = bench.arc_sets(40.0, 6, n=8)
    for peer, fit in bench.LOOP_PEERS.items():
        # circle-fit's hyperLSQ is an iterative variant: it meets our Hyper on exact circles only
        data = exact if peer == "circle_fit_hyperLSQ" else pts
        want_c, want_r, _ = ESTIMATORS[same[peer]](data)
        for k in range(len(pts)):
            ck, rk = fit(data[k])
            assert rk == pytest.approx(want_r[k], rel=1e-6), peer
            np.testing.assert_allclose(ck, want_c[k], atol=1e-4, err_msg=peer)
    o, rr = bench.loop_fit_bisector(pts[0])
    c, r, _ = ESTIMATORS["paper_equal_weight"](pts[:1])
    assert rr == pytest.approx(r[0], rel=1e-6)

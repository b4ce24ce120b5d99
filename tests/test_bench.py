"""rotref.bench: smoke test on tiny sizes (no timing is asserted), the peers agree with the project."""

import json

import numpy as np
import pytest

from rotref import bench
from rotref.__main__ import main as cli
from rotref.estimators import ESTIMATORS

ROW_KEYS = {"method", "peer", "kind", "n", "circles", "rounds", "fits_per_s", "fits_per_s_min", "fits_per_s_max",
            "peak_mib", "peak_per_input", "peak_per_input_marginal", "ratio_to_numpy_batch_kasa",
            "ratio_to_numpy_batch_kasa_min", "ratio_to_numpy_batch_kasa_max", "limit", "ratio_to_limit",
            "ratio_to_limit_min", "ratio_to_limit_max"}
TINY = ["--ns", "3", "5", "--sizes", "12", "7", "--loop-subset", "2", "--repeat", "2", "--robust-sets", "5"]
PEERS = {bench.BATCH_KASA, bench.STRIDED_KASA, *bench.LOOP_PEERS}


def _fake_twins():
    """Stand-ins for the compiled twins (rotref's own estimators returning reason codes): the document's
    rules for the limit rows are checked without compiling numba (tested in
    test_compiled_twins_agree_with_rotref)."""
    def twin(name):
        def fit(points):
            c, r, why = ESTIMATORS[name](points)
            return c, r, (why != "").astype(np.int8)
        return fit
    return {f"numba_{name}_{k}t": (name, twin(name)) for name in bench.COMPILED for k in bench.COMPILED_THREADS}


def test_json_document(capsys, tmp_path, monkeypatch):
    """The document's shape and honesty rules on a tiny run (a few seconds; no timing is asserted):
    the peer in every (n, size), every rate and ratio with its spread, the limit named, the kernel
    recorded, memory figures for the project's batch rows."""
    monkeypatch.setattr(bench, "compiled_fits", _fake_twins)
    monkeypatch.setattr(bench, "compiled_agreement", lambda: {"stand-in": True})
    out = tmp_path / "bench.json"
    assert bench.main(["--json", "--out", str(out), "--no-chains", *TINY]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc == json.loads(out.read_text(encoding="utf-8"))
    assert set(doc) == {"machine", "config", "peers", "rows", "ratios", "memory", "memory_marginal",
                        "compiled_agreement", "robustness"}
    compiled = set(_fake_twins())
    assert set(doc["peers"]) == PEERS | compiled
    assert {"threadpoolctl", "BLAS threads", "numba"} <= set(doc["machine"])
    for lib in doc["machine"]["threadpoolctl"]:
        assert {"internal_api", "architecture", "num_threads", "library"} <= set(lib)
    for r in doc["rows"]:
        assert set(r) == ROW_KEYS and r["rounds"] == 2
        assert 0 < r["fits_per_s_min"] <= r["fits_per_s"] <= r["fits_per_s_max"]
        assert r["ratio_to_numpy_batch_kasa_min"] <= r["ratio_to_numpy_batch_kasa"] <= r["ratio_to_numpy_batch_kasa_max"]
        measured = r["kind"] == "batch" and r["circles"] == 12
        assert (r["peak_per_input"] is not None) == measured == (r["peak_per_input_marginal"] is not None)
        if r["limit"] is not None:
            assert r["limit"] in compiled and r["ratio_to_limit_min"] <= r["ratio_to_limit"] <= r["ratio_to_limit_max"]
    for size, loops in ((12, set(bench.LOOP_PEERS)), (7, set())):
        for n in (3, 5):
            at = [r for r in doc["rows"] if r["n"] == n and r["circles"] == size]
            assert {r["method"] for r in at} == set(ESTIMATORS) | {bench.BATCH_KASA, bench.STRIDED_KASA} | compiled | loops
            kasa = next(r for r in at if r["method"] == bench.BATCH_KASA)
            assert kasa["ratio_to_numpy_batch_kasa"] == 1.0
            for name in bench.COMPILED:  # an estimator with a twin is compared with its own one-thread twin
                assert next(r for r in at if r["method"] == name)["limit"] == f"numba_{name}_1t"
    for n in (3, 5):
        ratios = doc["ratios"][str(n)]
        assert set(ratios["to_numpy_batch_kasa"]) == set(ESTIMATORS) | PEERS | compiled
        assert set(ratios["to_fastest_loop"]) == set(ESTIMATORS)
        assert set(ESTIMATORS) <= set(ratios["to_limit"])
    for key in ("memory", "memory_marginal"):
        assert set(doc[key]) == set(ESTIMATORS) | {bench.BATCH_KASA, bench.STRIDED_KASA}
        assert all(set(v) == {"3", "5"} for v in doc[key].values())
    assert all(min(v.values()) > 0 for v in doc["memory"].values())
    assert set(doc["robustness"]) == set(ESTIMATORS)


def test_chains_entry():
    """The simulated chains' entry (the pool in worker processes left out: 0 processes)."""
    doc = bench.chain_bench(trials=20, loop_trials=2, repeat=1, processes=0)
    assert doc["batched_chains_per_s"] > 0 and doc["loop_chains_per_s"] > 0 and doc["pool_processes"] == 0


def test_table_and_subset(capsys):
    assert bench.main(["--estimators", "kasa", "geometric", "--no-compiled", *TINY]) == 0
    out = capsys.readouterr().out
    assert "geometric" in out and "kasa" in out and "numpy_batch_kasa" in out and "extrapolated" in out


@pytest.mark.parametrize("argv", [["--sizes", "0"], ["--sizes", "x"], ["--sizes", "inf"], ["--sizes", "nan"],
                                  ["--sizes", "2.5"], ["--sizes", "1e12"], ["--estimators", "nope"], ["--bogus"],
                                  ["--ns", "2"]])
def test_bad_options_exit_2(argv, capsys):
    assert cli(["bench", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_peers_fit_the_same_circles():
    """Every peer answers the same question: on the bench's points they agree with the project's
    fits of the same kind (algebraic peers with kasa/taubin/hyper, geometric with geometric)."""
    pts = bench.bench_points(6, n=8)
    kasa_c, kasa_r, _ = ESTIMATORS["kasa"](pts)
    for peer in (bench.numpy_batch_kasa, bench.numpy_batch_kasa_strided):
        c, r = peer(pts)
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


def test_compiled_twins_agree_with_rotref():
    """The compiled limit computes the same fits: the same reasons, centres and radii within 1e-12 mm
    of rotref's on the bench's points, and the same verdicts on degenerate and short-arc sets."""
    pytest.importorskip("numba")
    from rotref import _compiled

    for name in bench.COMPILED:
        fit = getattr(_compiled, name)
        for n in (3, 4, 16, 17, 64):
            pts = bench.bench_points(300, n)
            c0, r0, why0 = ESTIMATORS[name](pts)
            c1, r1, codes = fit(pts)
            assert (_compiled.reasons_of(codes) == why0).all()
            np.testing.assert_allclose(c1, c0, rtol=0, atol=1e-12)
            np.testing.assert_allclose(r1, r0, rtol=0, atol=1e-12)
        lines = bench.line_sets(0.0, 50, n=5)
        repeated = bench.bench_points(50, 6)
        repeated[:, 3] = repeated[:, 1]
        for pts in (lines, bench.line_sets(1e-12, 50, n=5), repeated, bench.arc_sets(0.01, 50)[0]):
            _, _, why0 = ESTIMATORS[name](pts)
            assert (_compiled.reasons_of(fit(pts)[2]) == why0).all()
    doc = bench.compiled_agreement(40, ns=(4,))
    assert set(doc) == set(bench.COMPILED)
    assert all(v["max_centre_diff_mm"] <= 1e-12 and v["reasons_differ"] == 0 for v in doc.values())

"""rotref.peers: the harness that runs third-party circle fits through the checker, the margin of a
verdict, and the verdicts themselves (only those decided with margin: a borderline one may come out
either way on another CPU, BLAS kernel or Python)."""

import json
import math
import os

import numpy as np
import pytest

from rotref import check, peers
from rotref.paper import DATA_DIR


@pytest.fixture(scope="module")
def vector_file():
    path = DATA_DIR / "vectors.json"
    return json.loads(path.read_text(encoding="utf-8")), check.load_vectors(str(path))


@pytest.fixture(scope="module")
def runs(vector_file):
    return peers.run_all(*vector_file)


def outcome(status, error=math.nan, tolerance=math.nan, vid="v"):
    return check.Outcome(vid, "circle_fit_2d", status, error, tolerance)


def test_captured_stderr_catches_file_descriptor_writes():
    sink = []
    with peers.captured_stderr(sink):
        os.write(2, b" ** On entry to DLASCL parameter number 4 had an illegal value\n")
        os.write(1, b"from fortran\n")
    assert "DLASCL" in "".join(sink) and "from fortran" in "".join(sink)


def test_project_to_plane_keeps_distances():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(6, 3)) * [10, 10, 0] + [100, -50, 20]
    c, e1, e2, uv = peers.project_to_plane(pts)
    assert np.allclose(c + uv[:, :1] * e1 + uv[:, 1:] * e2, pts, atol=1e-9)


def test_origin_shift_zero_for_invariant_fit():
    xy = [[0.0, 10.0], [10.0, 0.0], [0.0, -10.0], [-7.0, 7.1]]
    taubin = peers.fit_function("taubinSVD")
    assert peers.origin_shift(taubin, np.asarray(xy) + 5000.0) < 1e-9


def test_reason_refuses_unknown_failures():
    class O:
        id, detail, worst_field = "x", "something new", "radius"

    with pytest.raises(ValueError, match="no reason known"):
        peers.reason(peers.PEERS[3], O())


# ---- the margin of a verdict


@pytest.mark.parametrize("ratio, kind", [
    (0.0, "clear pass"), (0.0999, "clear pass"), (np.float64(0.05), "clear pass"),
    (peers.CLEAR_PASS_BELOW, "borderline"), (1.0, "borderline"), (peers.CLEAR_FAIL_ABOVE, "borderline"),
    (10.001, "clear fail"), (3, "borderline"), (math.inf, "clear fail"),
])
def test_margin_verdict_bands(ratio, kind):
    assert peers.margin_verdict(ratio) == kind


@pytest.mark.parametrize("bad", [math.nan, -0.5, "0.5", None, True, [1.0]])
def test_margin_verdict_rejects_what_is_not_a_ratio(bad):
    with pytest.raises(ValueError, match="margin_verdict needs"):
        peers.margin_verdict(bad)


def test_outcome_margin_decides_verdicts_without_a_number_by_what_happened():
    assert peers.outcome_margin(outcome("pass")) == "clear pass"  # refused as required
    assert peers.outcome_margin(outcome("fail")) == "clear fail"  # accepted an invalid input
    assert peers.outcome_margin(outcome("missing")) == "clear fail"
    assert peers.outcome_margin(outcome("pass", 3e-9, 1.9e-8)) == "borderline"
    assert peers.outcome_margin(outcome("fail", 1.0, 0.0)) == "clear fail"  # zero tolerance, nonzero error
    with pytest.raises(ValueError, match="no verdict"):
        peers.outcome_margin(outcome("skipped"))
    assert peers.margin_counts([outcome("pass"), outcome("pass", 0.5, 1.0), outcome("fail", 20.0, 1.0)]) == {
        "clear pass": 1, "borderline": 1, "clear fail": 1}


def test_record_mismatches_compares_only_verdicts_decided_with_margin():
    name = "circle_fit.taubinSVD"
    first, *rest = peers.EXPECTED[name]
    recorded = [outcome("fail", vid=vid) for vid in rest]  # the other recorded failures, as recorded
    others = {n: ([outcome("fail", vid=vid) for vid in ids], "", {}) for n, ids in peers.EXPECTED.items()}

    def mismatches(*outcomes):
        return peers.record_mismatches({**others, name: ([*outcomes, *recorded], "", {})})

    assert mismatches(outcome("fail", vid=first)) == []
    # a recorded failure that now passes at error / tolerance 0.5 is borderline: not compared
    assert mismatches(outcome("pass", 0.5, 1.0, first)) == []
    # the same passing by a factor of 100 is a mismatch, and so is a clear new failure
    assert mismatches(outcome("pass", 0.01, 1.0, first)) == [
        f"{name}: {first} is a clear pass (error / tolerance 0.01), recorded failing"]
    got = mismatches(outcome("fail", vid=first), outcome("fail", 50.0, 1.0, "new-vector"))
    assert len(got) == 1 and got[0].startswith(f"{name}: new-vector is a clear fail")
    assert mismatches() == [f"{name}: {first} is recorded failing but was not judged"]
    assert peers.record_mismatches({**others, "unknown": ([], "", {})})[0] == "unknown: no recorded verdicts"


# ---- the verdicts on the pinned versions (what the peers chapter shows)


def test_margin_decided_verdicts_agree_with_the_record(runs):
    assert peers.record_mismatches(runs) == []


def test_every_clear_failure_has_a_known_reason(runs):
    kinds = {peers.reason(p, o) for p in peers.PEERS for o in runs[p.name][0]
             if peers.outcome_margin(o) == "clear fail"}
    assert kinds <= set(peers.REASONS.values()) and len(kinds) >= 5


def test_lm_defaults_stop_early_and_tight_lm_reaches_the_objective(runs):
    # defaults: every clear failure with a certified objective is above it by more than ten rounding bounds
    for o in runs["circle_fit.lm (defaults)"][0]:
        if o.objective is not None and peers.outcome_margin(o) == "clear fail":
            certified, computed, rounding = o.objective
            assert computed - certified > 10 * rounding, o.id
    # a tight stopping rule: the certified objective to rounding on every vector that has one
    tight = [o for o in runs["circle_fit.lm (epsilon 1e-15)"][0] if o.objective is not None]
    assert tight and all(peers.objective_relation(o) == "equal to rounding" for o in tight)


def test_exactly_three_points_break_the_svd_fits_only(vector_file):
    doc, _ = vector_file
    xy = next(v for v in doc["vectors"] if v["id"] == "circle_fit_2d-three-pratt")["inputs"]["points"]
    for name in ("prattSVD", "hyperSVD"):
        with pytest.raises(IndexError):
            peers.fit_function(name)(xy)
    for name in ("taubinSVD", "hyperLSQ"):
        centre, radius = peers.fit_function(name)(xy)
        assert np.all(np.isfinite(centre)) and math.isfinite(radius)


def test_standard_lsq_depends_on_the_origin(vector_file):
    doc, _ = vector_file
    hard = next(v for v in doc["vectors"] if v["id"] == "circle_fit_2d-higher-kasa")["inputs"]["points"]
    moved = {name: peers.origin_shift(peers.fit_function(name), hard)
             for name in ("standardLSQ", "taubinSVD", "skimage")}
    assert moved["standardLSQ"] > 1e3 * max(moved["taubinSVD"], moved["skimage"])


def test_lapack_message_on_nan_input_is_captured_and_the_fit_refused(runs):
    outcomes, noise, _ = runs["skimage CircleModel.from_estimate"]
    assert "DLASCL" in noise
    nan_outcomes = [o for o in outcomes if "-nan-" in o.id]
    assert nan_outcomes and all(o.status == "pass" for o in nan_outcomes)

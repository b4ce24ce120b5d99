"""rotref.peers: the harness that runs third-party circle, sphere and plane fits through the checker,
the margin of a verdict, and the verdicts themselves (only those decided with margin: a borderline one
may come out either way on another CPU, BLAS kernel, Python or RANSAC seed)."""

import itertools
import json
import math
import os
import random

import numpy as np
import pytest

from rotref import check, peers
from rotref.fits.frame import orient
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
    name = next(n for n, ids in peers.EXPECTED.items() if len(ids) >= 2)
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
    assert set(peers.failing_ids(runs)) == set(peers.EXPECTED)


def test_every_clear_failure_has_a_known_reason(runs, vector_file):
    rows = peers.failure_rows(runs, vector_file[0])
    kinds = {r["reason"] for r in rows if r["margin"] == "clear fail"}
    assert kinds <= set(peers.REASONS.values()) and len(kinds) >= 8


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
    outcomes, noise, *_ = runs["skimage CircleModel.from_estimate"]
    assert "DLASCL" in noise
    nan_outcomes = [o for o in outcomes if "-nan-" in o.id]
    assert nan_outcomes and all(o.status == "pass" for o in nan_outcomes)


# ---- mapping each library's answer to the vector fields


def vector(doc, vid):
    return next(v for v in doc["vectors"] if v["id"] == vid)


def peer(name):
    return next(p for p in peers.PEERS if p.name == name)


def test_a_3d_circle_fit_gets_2d_vectors_in_the_plane_z_0(vector_file):
    doc, _ = vector_file
    vec, ransac = vector(doc, "circle_fit_2d-three-geometric"), peer("pyransac3d Circle")
    pts = peers.library_input(ransac, vec)
    assert pts.shape == (3, 3) and np.all(pts[:, 2] == 0)
    assert np.array_equal(pts[:, :2], np.asarray(vec["inputs"]["points"], dtype=float))
    entry = peers.to_entry(ransac, vec, (np.array([1.0, 2.0, 0.0]), 3.0))
    assert entry == {"center": [1.0, 2.0], "radius": 3.0}


def test_a_non_finite_answer_is_a_refusal_that_says_so(vector_file):
    doc, _ = vector_file
    vec = vector(doc, "circle_fit_2d-three-kasa")
    with pytest.raises(ValueError, match="non-finite answer"):
        peers.to_entry(peers.PEERS[0], vec, (np.array([np.nan, 0.0]), 1.0))
    assert peers.reaction({"error": f"ValueError: {peers.NON_FINITE}"}) == "returned NaN or inf"
    assert peers.reaction({"error": "IndexError: index 3"}) == "raised IndexError"
    assert peers.reaction({"center": [0, 0], "radius": 1}) == "answered"


def test_plane_normals_are_signed_by_the_vectors_rule_and_the_offset_follows(runs, vector_file):
    doc, _ = vector_file
    for name in ("skspatial Plane.best_fit", "pyransac3d Plane"):
        for vid, entry in runs[name][2].items():
            if "error" in entry:
                continue
            pts = np.asarray(vector(doc, vid)["inputs"]["points"], dtype=float)
            if not np.all(np.isfinite(pts)):
                continue  # an invalid vector answered: a failure the record holds, no sign to check
            n = np.asarray(entry["normal"])
            assert np.allclose(orient(n, pts), n) and math.isclose(np.linalg.norm(n), 1.0)
        agree, total = peers.sign_agreement(peer(name), doc, vector_file[1])
        assert 0 <= agree <= total == 7  # how many agree before signing depends on LAPACK or the seed


# ---- RANSAC: seeded, every point an inlier, judged over every sample


def test_ransac_runs_are_deterministic_and_leave_the_random_state_alone(vector_file):
    doc, _ = vector_file
    pts = np.asarray(vector(doc, "circle_fit-lower-geometric")["inputs"]["points"], dtype=float)
    random.seed(12345)
    before, numpy_before = random.getstate(), np.random.get_state()[1].copy()
    first = peers.ransac_run("Circle", pts)
    assert random.getstate() == before  # seeded for the run, restored after it
    assert np.array_equal(np.random.get_state()[1], numpy_before)  # numpy's global generator unused
    second = peers.ransac_run("Circle", pts)
    assert np.array_equal(first.center, second.center) and first.radius == second.radius


@pytest.mark.parametrize("shape, vid", [("Circle", "circle_fit-lower-geometric"),
                                        ("Plane", "plane-offset-arc6-svd"),
                                        ("Sphere", "classical_circle-paper-verification-sphere_center")])
def test_every_finite_sample_has_every_point_as_inlier_and_the_first_is_kept(vector_file, shape, vid):
    doc, _ = vector_file
    pts = np.asarray(vector(doc, vid)["inputs"]["points"], dtype=float)
    log = []
    with np.errstate(all="ignore"):
        full = peers.ransac_run(shape, pts, log=log, stop_early=False)
    assert len(log) == peers.RANSAC_ITERATIONS
    finite = [s for s in log if all(np.all(np.isfinite(np.asarray(x, dtype=float))) for x in s["model"].values())]
    assert finite and all(s["inliers"] == len(pts) for s in finite)
    kept = finite[0]["model"]
    stopped = peers.ransac_run(shape, pts)  # stopping at the first such sample changes nothing
    for key, value in kept.items():
        assert np.array_equal(np.asarray(value, dtype=float), np.asarray(getattr(full, key), dtype=float))
        assert np.array_equal(np.asarray(value, dtype=float), np.asarray(getattr(stopped, key), dtype=float))


def test_one_iteration_per_order_reaches_every_ordered_sample():
    pts = np.arange(12.0).reshape(4, 3)
    drawn = set()
    for order in itertools.permutations(range(4)):
        log = []
        with np.errstate(all="ignore"):
            peers.ransac_run("Sphere", pts[list(order)], iterations=1, log=log)
        drawn.add(tuple(order[i] for i in log[0]["sample"]))
    assert drawn == set(itertools.permutations(range(4)))


def test_a_ransac_verdict_that_another_seed_could_change_is_borderline(runs, vector_file):
    spread = {"clear pass": 6, "clear fail": 18}
    assert peers.outcome_margin(outcome("fail", 1e8, 1.0), spread) == "borderline"
    assert peers.outcome_margin(outcome("fail", 1e8, 1.0), {"clear fail": 24}) == "clear fail"
    assert peers.outcome_margin(outcome("pass"), {}) == "clear pass"  # refused whatever the seed
    dependent = peers.seed_dependent(runs)
    assert dependent and all(name.startswith("pyransac3d") for name, _ in dependent)
    # the paper's 4-point vectors: the circle through the first three points is one sample in four
    first3 = runs["pyransac3d Circle"][3]["classical_circle-paper-verification-circumcircle_first3"]
    assert set(first3) == {"clear pass", "clear fail"} and first3["clear fail"] >= 12
    # noisy vectors of more than three points: no sample is a least-squares fit of all of them
    for vid, counts in runs["pyransac3d Circle"][3].items():
        if ("-lower-" in vid or "-arc" in vid) and len(vector(vector_file[0], vid)["inputs"]["points"]) > 3:
            assert set(counts) == {"clear fail"}, vid


def test_pyransac_circle_gives_wrong_circles_on_noise_free_points(runs, vector_file):
    # Its centre comes from chord slopes, guarded only against a slope of exactly zero; which samples
    # meet a rounding-level slope depends on the last bits of the rotation, so the defect is asserted
    # over all the noise-free samples, not for one triple.
    doc, _ = vector_file
    spreads = runs["pyransac3d Circle"][3]
    noise_free = [vid for vid in spreads if "noisefree" in vid and vector(doc, vid)["result"] == "valid"]
    assert sum(spreads[vid].get("clear fail", 0) for vid in noise_free) > 0
    # each order of three points on a circle gives no model, the circle, or another circle; the
    # specification's cross-product formula gives the circle
    vec = vector(doc, "circle_fit-noisefree6-geometric")
    xyz = np.asarray(vec["inputs"]["points"], dtype=float)[[0, 1, 3]]
    radius = vec["expected"]["radius"]
    models = peers.sample_orders("Circle", xyz)
    assert len(models) == 6 and any(m is not None and abs(m[1] - radius) < 1e-9 for m in models)
    u, v = xyz[1] - xyz[0], xyz[2] - xyz[0]
    w = np.cross(u, v)
    centre = xyz[0] + np.cross(u @ u * v - v @ v * u, w) / (2 * w @ w)
    assert abs(np.linalg.norm(centre - xyz[0]) - radius) < 1e-9


def test_pyransac_sphere_loses_digits_on_uncentred_coordinates(vector_file):
    doc, _ = vector_file
    sphere = peer("pyransac3d Sphere")
    near = vector(doc, "classical_circle-nearly-coplanar-sphere_center")
    tol = near["tolerance"]["radius"]
    with np.errstate(all="ignore"):
        raw = sphere.fit(near["inputs"]["points"])[1]
        centred = peers.centred(sphere.fit, near["inputs"]["points"])[1]
        flat = vector(doc, "classical_circle-coplanar-sphere_center")["inputs"]["points"]
        assert math.isfinite(sphere.fit(flat)[1])  # exactly coplanar points: a sphere all the same
        with pytest.raises(ValueError, match="empty model"):
            peers.centred(sphere.fit, flat)
    assert abs(raw - near["expected"]["radius"]) > 100 * tol > 100 * abs(centred - near["expected"]["radius"])


def test_degenerate_input_reactions(runs, vector_file):
    rows = {r["function"]: r for r in peers.degenerate_rows(runs, vector_file[0])}
    assert set(rows["skspatial Plane.best_fit"]) == {"function", *peers.DEGENERATE_FLAGS}
    assert rows["skspatial Plane.best_fit"]["TooFewPoints"] == "answered"  # a plane through two points
    assert rows["pyransac3d Sphere"]["CoplanarPoints"] == "answered"
    # answered under every kernel; under Prescott one collinear vector gets NaN (PLATFORM_DEPENDENT)
    assert "answered" in rows["circle_fit.riemannSWFLa"]["CollinearPoints"].split(" / ")
    assert all("returned NaN or inf" in rows["circle_fit.hyperLSQ"][f]
               for f in ("TooFewPoints", "CollinearPoints", "NonFinite"))
    # a reaction per vector kind, several joined by " / " when the kind's vectors met different ones
    assert all("answered" in rows["circle_fit.kmh"][f].split(" / ") for f in ("CollinearPoints", "TooFewPoints"))
    assert "answered" in rows["circle_fit.standardLSQ"]["TooFewPoints"].split(" / ")
    assert "returned an empty model" in rows["pyransac3d Circle"]["NonFinite"].split(" / ")  # answered when a sample misses the NaN point
    assert rows["pyransac3d Circle"]["CollinearPoints"] == rows["pyransac3d Plane"]["CollinearPoints"] == (
        "returned an empty model")
    assert rows["skspatial Circle.best_fit"]["NonFinite"] == "raised ValueError"


def test_skspatial_uncentred_lstsq_costs_no_verdict_here(runs):
    outcomes = runs["skspatial Circle.best_fit"][0]
    assert all(peers.outcome_margin(o) == "clear pass" for o in outcomes if o.result == "valid")
    assert peers.worst_pass(outcomes)[1] < peers.CLEAR_PASS_BELOW


def test_every_peer_is_mapped_and_judged(runs):
    rows = peers.mapping_rows()
    assert [r["function"] for r in rows] == [p.name for p in peers.PEERS]
    assert {p.library for p in peers.PEERS} == set(peers.versions())
    assert all(runs[p.name][0] for p in peers.PEERS)


def test_platform_dependent_verdicts_are_named_and_recorded():
    for (name, vid), why in peers.PLATFORM_DEPENDENT.items():
        assert name in peers.EXPECTED and why and "kernel" in why

"""The oracle's test vectors: committed file up to date, coverage, and rotref's float code against them.

The expected values come from rotref.highprec (50-digit mpmath, written independently of the float
stages), so checking rotref.circle / rotref.camera against them is a cross-check of two
implementations.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rotref import camera, check, circle, estimators, highprec, iteration, photogrammetry, vectors, weighting

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "data" / "vectors.json"


@pytest.fixture(scope="module")
def doc():
    return json.loads(VECTORS.read_text(encoding="utf-8"))


def test_committed_file_is_current():
    """data/vectors.json equals a fresh run (regenerate: python -m rotref vectors --out data/vectors.json)."""
    fresh = vectors.dumps(vectors.build())
    assert VECTORS.read_text(encoding="utf-8") == fresh, \
        "data/vectors.json is out of date: run python -m rotref vectors --out data/vectors.json"


def test_coverage(doc):
    vecs = doc["vectors"]
    valid = [v for v in vecs if v["result"] == "valid"]
    invalid = [v for v in vecs if v["result"] == "invalid"]
    assert len(valid) >= 20 and len(invalid) >= 5
    assert len({v["stage"] for v in vecs}) >= 5
    assert len({v["id"] for v in vecs}) == len(vecs)
    assert doc["numberOfVectors"] == len(vecs)
    flags = {f for v in vecs for f in v["flags"]}
    assert flags == set(doc["notes"]), "every flag used is documented, and only those"
    for needed in ("PaperVerification", "PaperEngineering", "NoiseFree", "NoisyShortArc", "LargeOffset",
                   "NearlyCollinear", "NearlyCoplanar", "PlaneThroughOrigin", "TooFewPoints",
                   "RepeatedPoints", "CollinearPoints", "NonFinite"):
        assert needed in flags
    arcs = {len(v["inputs"]["points"]) for v in vecs if "NoisyShortArc" in v["flags"]}
    assert set(range(3, 11)) <= arcs
    for v in valid:  # every variant of the circle stages appears for both experiments
        assert set(v["tolerance"]) == set(v["expected"]) == set(v["accuracy"]) == set(v["sensitivity"])
    for exp in ("paper-verification", "paper-engineering"):
        got = {v["variant"] for v in vecs if v["stage"] == "classical_circle" and exp in v["id"]}
        assert got == set(circle.CLASSICAL_VARIANTS)
        got = {v["variant"] for v in vecs if v["stage"] == "equal_weight" and exp in v["id"]}
        assert got == set(highprec.EQUAL_WEIGHT_VARIANTS)


def test_variant_names_match_rotref():
    assert set(highprec.CLASSICAL_VARIANTS) == set(circle.CLASSICAL_VARIANTS)
    assert set(highprec.EQUAL_WEIGHT_VARIANTS) <= set(circle.EQUAL_WEIGHT_VARIANTS)
    for name, opts in highprec.EQUAL_WEIGHT_VARIANTS.items():
        v = circle.EQUAL_WEIGHT_VARIANTS[name]
        assert (v.plane, v.through, v.objective, v.radius_weights) == (
            opts["plane"], opts["through"], opts.get("objective", "squared"), opts["radius_weights"])
        assert getattr(v, "radius_from", "points") == opts.get("radius_from", "points")


def test_accuracy_is_full(doc):
    """The 50-digit values are correct to the last bit of a double (checked at 70 digits)."""
    for v in doc["vectors"]:
        if v["result"] == "valid":
            assert min(v["accuracy"].values()) == 15, v["id"]


def _rotref(stage, variant, inp):
    """Run rotref's float code on one vector's inputs; returns an object shaped like ``expected``."""
    if stage == "plane":
        point, normal = circle.fit_plane(inp["points"], variant)
        if variant == "svd":
            return {"normal": normal, "offset": -normal @ point}
        return {"coefficients": -normal / (normal @ point), "normal": normal}
    if stage == "classical_circle":
        c, r = circle.classical_fit(inp["points"], variant)
        return {"center": c, "radius": r}
    if stage == "bisectors":
        p, d = circle.bisectors(inp["points"], inp["normal"], variant)
        return {"points": p, "directions": d}
    if stage == "meeting_point":
        return {"center": circle.meeting_point(inp["line_points"], inp["directions"], inp.get("weights"),
                                               variant)}
    if stage == "weighted_radius":
        return {"radius": circle.weighted_radius(inp["points"], inp["center"], inp["weights"])}
    if stage == "equal_weight":
        fit = circle.equal_weight_fit(inp["points"], variant)
        return {"center": fit.centre, "radius": fit.radius}
    if stage == "distortion":
        xy, coef = inp["xy"], inp["coefficients"]
        return {"delta": camera.distortion_offset(xy, model=variant, **coef),
                "undistorted": camera.undistort_first_order(xy, model=variant, **coef)}
    if stage == "projection":
        return {"image": camera.project(inp["points"], inp["position"], inp["angles"], inp["focal_length"],
                                        inp["principal_point"], variant)}
    if stage == "intersection":
        res = photogrammetry.intersect(inp["image_points"], inp["cameras"], principal_point_sign=variant,
                                       distortion=None, distortion_units="none")
        return {"point": res.points}
    if stage == "resection":
        res = photogrammetry.resection(inp["object_points"], inp["image_points"], inp["focal_length"],
                                       inp["principal_point"], variant, distortion=None,
                                       distortion_units="none", initial=inp["initial"], in_front=False)
        return {"position": res.position, "angles": res.angles}
    if stage in ("circle_fit", "circle_fit_2d"):
        pts = np.asarray(inp["points"], dtype=float)
        if stage == "circle_fit":
            c, r, why = getattr(estimators, variant)(pts)
        else:
            c, r, why = estimators.circle_2d(pts, variant)
        if str(why):
            raise ValueError(str(why))
        return {"center": c, "radius": r}
    if stage == "weighting":
        w, doo = weighting.bisector_weights(None, inp["images"], inp["cameras"], inp["coefficients"], inp["center"],
                                            weighting.AS_PRINTED)
        return {"weights": w, "offsets": doo}
    if stage == "iteration":
        variant_ = iteration.IterationVariant(weighting.AS_PRINTED, "squared", "svd", "midpoints", "distance")
        fit = iteration.weighted_fit(inp["points"], inp["images"], inp["cameras"], inp["coefficients"], inp["center"],
                                     inp["threshold"], int(inp["max_iterations"]), variant_)
        res = fit.result
        return {"center": res.centre, "radius": res.radius, "qdyd": res.objective, "loop": res.loop}
    raise AssertionError(f"no rotref function for stage {stage}")


def _jsonable(tree):
    if isinstance(tree, dict):
        return {k: _jsonable(v) for k, v in tree.items()}
    return np.asarray(tree, dtype=float).tolist()


def rotref_results(doc):
    out = {}
    for v in doc["vectors"]:
        inp = vectors.decode_inputs(v["inputs"])
        try:
            out[v["id"]] = _jsonable(_rotref(v["stage"], v["variant"], inp))
        except ValueError as exc:
            out[v["id"]] = {"error": str(exc)}
    return out


#: vectors rotref's float code fails today, and why (findings of the cross-check, reported to the
#: owners of rotref.circle). The test fails when this set changes, in either direction.
KNOWN_ROTREF_FAILURES = {
    # rotref's float code must pass its own vectors; a vector listed here names a known limitation.
    # rotref.estimators.circle_2d (the 2D entry point) has no degeneracy check: it answers repeated
    # points with every method, and collinear points with Kasa (the 3D estimators refuse both).
    **{f"circle_fit_2d-repeated-{m}": "circle_2d accepts repeated points" for m in highprec.FIT_METHODS},
    "circle_fit_2d-collinear-kasa": "circle_2d's Kasa returns NaN without a reason on collinear points",
}


def test_rotref_float_code_against_vectors(doc, tmp_path, capsys):
    res = tmp_path / "rotref.json"
    res.write_text(json.dumps({"results": rotref_results(doc)}), encoding="utf-8")
    code = check.main([str(VECTORS), str(res), "--failures-only"])
    out = capsys.readouterr().out
    outcomes = check.compare(check.load_vectors(str(VECTORS)), check.load_results(str(res)))
    failed = {o.id for o in outcomes if o.failed}
    assert not failed - set(KNOWN_ROTREF_FAILURES), f"new failures:\n{out}"
    assert not set(KNOWN_ROTREF_FAILURES) - failed, \
        f"now passing, remove from KNOWN_ROTREF_FAILURES: {sorted(set(KNOWN_ROTREF_FAILURES) - failed)}"
    assert code == (1 if failed else 0)


#: refusals whose message does not name the problem (rotref.estimators.circle_2d); noticed when fixed
VAGUE_REFUSALS = {"circle_fit_2d-collinear-geometric": "no real circle"}


def test_invalid_vectors_refused_with_named_problem(doc):
    words = {"TooFewPoints": "point", "RepeatedPoints": "repeated", "CollinearPoints": ("collinear", "line"),
             "NonFinite": ("nan", "inf"), "CoplanarPoints": "coplanar", "PlaneThroughOrigin": "origin",
             "PointInCameraPlane": "plane"}
    for v in doc["vectors"]:
        if v["result"] != "invalid" or v["id"] in KNOWN_ROTREF_FAILURES:
            continue
        with pytest.raises(ValueError) as info:
            _rotref(v["stage"], v["variant"], vectors.decode_inputs(v["inputs"]))
        msg = str(info.value).lower()
        if v["id"] in VAGUE_REFUSALS:
            assert msg == VAGUE_REFUSALS[v["id"]], (v["id"], msg)
            continue
        for flag in v["flags"]:
            if flag in words:
                w = words[flag]
                assert any(x in msg for x in (w if isinstance(w, tuple) else (w,))), (v["id"], msg)


def test_noise_free_vectors_are_exact(doc):
    for v in doc["vectors"]:
        if "NoiseFree" in v["flags"] and "center" in v.get("expected", {}):
            c = np.array(v["expected"]["center"])
            pts = np.array(v["inputs"]["points"])
            r = np.linalg.norm(pts - c, axis=1)
            assert np.allclose(r, v["expected"]["radius"], rtol=1e-13, atol=0), v["id"]


def test_tolerance_rule(doc):
    """tolerance = max(1e-12 max(1, |expected|), 2e4 * rounding_bound, 4 * stopping), rounded up to 2
    digits; stopping is vectors.stopping_bound (iterative least-squares stages only, issue 18)."""
    for v in doc["vectors"]:
        stopping = vectors.stopping_bound(v["stage"], v["variant"], vectors.decode_inputs(v["inputs"]),
                                          v["expected"]) if "expected" in v else {}
        for f, tol in v.get("tolerance", {}).items():
            mag = max([abs(x) for x in np.ravel(v["expected"][f])] + [1.0])
            raw = max(1e-12 * mag, 2e4 * v["sensitivity"][f]["rounding_bound"], 4 * stopping.get(f, 0.0))
            assert raw * (1 - 1e-2) <= tol <= raw * 1.11, (v["id"], f)


# ----------------------------------------------------------------------------------------------
# format 2: test groups, tcIds, acceptable, objectives, grades


def test_test_groups_carry_the_spec(doc):
    from rotref import spec

    assert doc["version"] == vectors.FORMAT_VERSION == "2.0"
    assert [v["tcId"] for v in doc["vectors"]] == list(range(1, len(doc["vectors"]) + 1))
    by_tc = {v["tcId"]: v for v in doc["vectors"]}
    seen = []
    for g in doc["testGroups"]:
        assert g["model"] == spec.group_model(g["stage"], g["variant"]), (g["stage"], g["variant"])
        for t in g["tcIds"]:
            assert (by_tc[t]["stage"], by_tc[t]["variant"]) == (g["stage"], g["variant"])
        seen += g["tcIds"]
    assert sorted(seen) == list(by_tc)
    assert len({(g["stage"], g["variant"]) for g in doc["testGroups"]}) == len(doc["testGroups"])
    for g in doc["testGroups"]:  # every model is complete enough to implement from
        m = g["model"]
        assert m["model"] and m["formula"] and m["inputs"] and m["outputs"] and m["conventions"]
        valid = [by_tc[t] for t in g["tcIds"] if by_tc[t]["result"] != "invalid"]
        for v in valid:
            assert set(v["expected"]) == set(m["outputs"]), (v["id"], sorted(m["outputs"]))
            assert set(v["inputs"]) <= set(m["inputs"]), v["id"]


def test_version_1_fields_still_there(doc):
    """A client of format 1 reads the flat list with the same fields."""
    for v in doc["vectors"]:
        assert {"id", "stage", "variant", "inputs", "result", "flags", "comment"} <= set(v)
        if v["result"] == "valid":
            assert {"expected", "tolerance", "accuracy", "sensitivity"} <= set(v)


def test_acceptable_vectors_flagged(doc):
    acc = [v for v in doc["vectors"] if v["result"] == "acceptable"]
    assert acc
    for v in doc["vectors"]:
        assert ("RefusalAllowed" in v["flags"]) == (v["result"] == "acceptable"), v["id"]


def test_certified_objectives(doc):
    """'objective' is what the fit minimises, at the expected solution (recomputed here in floats)."""
    count = 0
    for v in doc["vectors"]:
        if "objective" not in v:
            assert not (v["stage"] in ("circle_fit", "circle_fit_2d") and v["variant"] in ("kasa", "geometric")
                        and v["result"] != "invalid"), v["id"]
            continue
        pts = np.asarray(v["inputs"]["points"], dtype=float)
        c, r = np.asarray(v["expected"]["center"]), v["expected"]["radius"]
        if pts.shape[1] == 3:
            mean = pts.mean(axis=0)
            _, _, vt = np.linalg.svd(pts - mean)
            pts, c = (pts - mean) @ vt[:2].T, (c - mean) @ vt[:2].T
        d = np.linalg.norm(pts - c, axis=1)
        kasa = v["variant"] in ("kasa", "kasa_plane")
        value = ((d ** 2 - r ** 2) ** 2).sum() if kasa else ((d - r) ** 2).sum()
        scale = (r ** 4 if kasa else r ** 2) * len(d)
        assert abs(value - v["objective"]) <= 1e-9 * scale + 1e-6 * v["objective"], (v["id"], value, v["objective"])
        count += 1
    assert count >= 20


def test_standard_fits_graded(doc):
    fits = [v for v in doc["vectors"] if v["stage"] in ("circle_fit", "circle_fit_2d")]
    assert {v["variant"] for v in fits} == set(highprec.FIT_METHODS) == {"kasa", "pratt", "taubin", "hyper", "geometric"}
    for stage in ("circle_fit", "circle_fit_2d"):
        for m in highprec.FIT_METHODS:
            grades = {v.get("difficulty") for v in fits if v["stage"] == stage and v["variant"] == m}
            assert {"lower", "average", "higher"} <= grades, (stage, m)
    for v in doc["vectors"]:
        assert ("difficulty" in v) == ("Graded" in v["flags"]), v["id"]
    # the grades follow conditioning: the relative tolerance grows from lower to higher
    rel = {g: max(v["tolerance"]["radius"] / v["expected"]["radius"] for v in fits if v.get("difficulty") == g)
           for g in ("lower", "average", "higher")}
    assert rel["lower"] < rel["average"] < rel["higher"], rel


def test_weighted_stages_use_the_record_readings():
    from rotref.reproduce import weighted as rw

    assert (rw.WEIGHTING, rw.MEETING, rw.RADIUS) == (weighting.AS_PRINTED, ("squared", "svd"),
                                                     ("midpoints", "distance"))


def test_highprec_is_independent_of_the_float_code():
    source = Path(highprec.__file__).read_text(encoding="utf-8")
    for name in ("numpy", "rotref.estimators", "rotref.circle", "rotref.camera", "rotref.weighting",
                 "rotref.iteration", "rotref.photogrammetry", "scipy"):
        assert f"import {name}" not in source and f"from {name}" not in source, name


def test_the_oracle_reads_the_paper_not_the_stages():
    """vectors takes its inputs from rotref.paper and its values from rotref.highprec, never from a float stage."""
    import ast

    tree = ast.parse(Path(vectors.__file__).read_text(encoding="utf-8"))
    used = {a.name for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)) for a in n.names}
    used |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    for name in ("weighting", "iteration", "photogrammetry", "camera", "circle", "estimators", "reproduce"):
        assert name not in used and f"rotref.{name}" not in used, name


def test_cases_are_registered_per_stage_in_file_order(doc):
    ids = [c["vid"] for c in vectors.cases()]
    assert ids == [v["id"] for v in doc["vectors"]]
    assert all(c["vid"].startswith(c["stage"] + "-") for c in vectors.cases())
    with pytest.raises(ValueError, match="registered twice"):
        vectors.cases_of("plane")(lambda: iter(()))


def test_one_tree_walker():
    from rotref import _tree

    tree = {"a": [1.0, [2.0, "NaN"]], "b": (3,)}
    assert list(_tree.leaves(tree)) == [(("a", 0), 1.0), (("a", 1, 0), 2.0), (("a", 1, 1), "NaN"), (("b", 0), 3)]
    assert _tree.get(tree, ("a", 1, 0)) == 2.0
    new = _tree.replace(tree, ("a", 1, 0), 5.0)
    assert new["a"][1][0] == 5.0 and tree["a"][1][0] == 2.0
    assert math.isnan(vectors.decode_inputs(tree)["a"][1][1])
    assert vectors._encode({"x": [math.inf, 1]}) == {"x": ["Infinity", 1.0]}
    deep: list = [1.0]
    for _ in range(20000):
        deep = [deep]
    with pytest.raises(_tree.TooDeep):
        list(_tree.leaves(deep, max_depth=10))
    assert len(list(_tree.leaves(deep))) == 1  # no recursion

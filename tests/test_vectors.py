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

from rotref import camera, check, circle, highprec, photogrammetry, vectors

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
        return {"center": fit.center, "radius": fit.radius}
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
                                       distortion_units="none", initial=inp["initial"])
        return {"position": res.position, "angles": res.angles}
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


def test_invalid_vectors_refused_with_named_problem(doc):
    words = {"TooFewPoints": "point", "RepeatedPoints": "repeated", "CollinearPoints": "collinear",
             "NonFinite": ("nan", "inf"), "CoplanarPoints": "coplanar", "PlaneThroughOrigin": "origin",
             "PointInCameraPlane": "plane"}
    for v in doc["vectors"]:
        if v["result"] != "invalid" or v["id"] in KNOWN_ROTREF_FAILURES:
            continue
        with pytest.raises(ValueError) as info:
            _rotref(v["stage"], v["variant"], vectors.decode_inputs(v["inputs"]))
        msg = str(info.value).lower()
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
    """tolerance = max(1e-12 max(1, |expected|), 2e4 * rounding_bound), rounded up to 2 digits."""
    for v in doc["vectors"]:
        for f, tol in v.get("tolerance", {}).items():
            mag = max([abs(x) for x in np.ravel(v["expected"][f])] + [1.0])
            raw = max(1e-12 * mag, 2e4 * v["sensitivity"][f]["rounding_bound"])
            assert raw * (1 - 1e-2) <= tol <= raw * 1.11, (v["id"], f)

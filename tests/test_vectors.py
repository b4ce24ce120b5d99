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


def test_certified_cache_is_current():
    """data/certified/ holds every group's certified values under its current hash (nothing to recompute);
    regenerate: python -m rotref vectors --out data/vectors.json (writes the groups that changed)."""
    all_cases = vectors.cases()
    committed = vectors.load_certified()
    grouped: dict = {}
    for c in all_cases:
        grouped.setdefault(f"{c['stage']}/{c['variant']}", []).append(c)
    assert set(committed) == set(grouped), "one cache entry per test group, and only those"
    for key, group in grouped.items():
        stage, variant = key.split("/", 1)
        assert committed[key]["hash"] == vectors.group_hash(stage, variant, group), f"{key}: stale certified values"
        assert list(committed[key]["vectors"]) == [c["vid"] for c in group], key


def test_cached_values_are_what_highprec_computes(tmp_path):
    """Recertifying cheap groups from scratch gives the cached entries exactly (the cache is not a copy
    of something else)."""
    committed = vectors.load_certified()
    picked = [c for c in vectors.cases() if (c["stage"], c["variant"]) in
              {("plane", "svd"), ("distortion", "printed"), ("circle_fit_2d", "kasa")}]
    entries, _, changed = vectors.certify_groups(picked, folder=tmp_path)  # an empty folder: computes all
    assert len(changed) == 3
    for c in picked:
        assert entries[c["vid"]] == committed[f"{c['stage']}/{c['variant']}"]["vectors"][c["vid"]], c["vid"]


def test_group_hash_follows_inputs_and_definitions():
    group = [c for c in vectors.cases() if (c["stage"], c["variant"]) == ("plane", "svd")]
    h = vectors.group_hash("plane", "svd", group)
    moved = [dict(group[0], inputs={"points": [[x + 1e-9, y, z] for x, y, z in group[0]["inputs"]["points"]]})]
    assert vectors.group_hash("plane", "svd", moved + group[1:]) != h
    assert vectors.group_hash("plane", "svd", group[1:]) != h
    assert vectors.group_hash("plane", "eq1", group) != h
    src = vectors._closure_source("highprec", ("_plane",))
    assert "def plane_svd" in src and "def _orient" in src and "def resect" not in src
    assert "def _certify" in vectors._closure_source("vectors", ("_certified",))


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


def test_rotref_float_code_against_vectors(doc, tmp_path, capsys):
    """rotref's float code passes every vector of its own file (no known failures: the last one,
    circle_fit_2d-collinear-kasa, went with the collinearity screen of rotref.fits.inplane.circle_2d)."""
    res = tmp_path / "rotref.json"
    res.write_text(json.dumps({"results": rotref_results(doc)}), encoding="utf-8")
    code = check.main([str(VECTORS), str(res), "--failures-only"])
    out = capsys.readouterr().out
    outcomes = check.compare(check.load_vectors(str(VECTORS)), check.load_results(str(res)))
    failed = {o.id for o in outcomes if o.failed}
    assert not failed, f"rotref fails vectors of its own file:\n{out}"
    assert code == 0
    assert len(outcomes) == len(doc["vectors"])


def test_invalid_vectors_refused_with_named_problem(doc):
    words = {"TooFewPoints": "point", "RepeatedPoints": "repeated", "CollinearPoints": ("collinear", "line"),
             "NonFinite": ("nan", "inf"), "CoplanarPoints": "coplanar", "PlaneThroughOrigin": "origin",
             "PointInCameraPlane": "plane"}
    for v in doc["vectors"]:
        if v["result"] != "invalid":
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

    assert doc["version"] == vectors.FORMAT_VERSION == "2.1"
    assert doc["algorithm"] == vectors.ALGORITHM
    assert [v["tcId"] for v in doc["vectors"]] == list(range(1, len(doc["vectors"]) + 1))
    by_tc = {v["tcId"]: v for v in doc["vectors"]}
    seen = []
    for g in doc["testGroups"]:
        assert g["model"] == spec.group_model(g["stage"], g["variant"]), (g["stage"], g["variant"])
        assert g["type"] == spec.GROUP_TYPES[g["stage"]]
        assert g["source"] == {"name": "rotref.highprec", "version": __import__("rotref").__version__,
                               "digits": highprec.DIGITS}
        assert g["tests"] == [by_tc[t] for t in g["tcIds"]], "the nested tests are the flat list's vectors"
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
        assert v["difficulty"] in ("lower", "average", "higher"), v["id"]
        if "Graded" in v["flags"]:
            assert v["id"].split("-")[1] == v["difficulty"], v["id"]
    # the grades follow conditioning: the relative tolerance grows from lower to higher
    rel = {g: max(v["tolerance"]["radius"] / v["expected"]["radius"] for v in fits
                  if v["difficulty"] == g and "Graded" in v["flags"])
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


# ----------------------------------------------------------------------------------------------
# format 2.1: notes as objects, difficulty everywhere, integers, certified objectives, start values


def test_notes_are_objects_with_a_bug_type(doc):
    from rotref import spec

    for flag, note in doc["notes"].items():
        assert set(note) <= {"bugType", "description", "effect", "links"}, flag
        assert note["bugType"] in spec.BUG_TYPES and note["description"] and note["effect"], flag
        assert note["description"] == spec.FLAGS[flag]
    assert set(spec.FLAG_TYPES) == set(spec.FLAGS)


def test_difficulty_rule_in_the_header(doc):
    assert vectors.DIFFICULTY_RULE in doc["header"]
    assert {v["difficulty"] for v in doc["vectors"]} == {"lower", "average", "higher"}
    for v in doc["vectors"]:
        if v["result"] == "acceptable":
            assert v["difficulty"] == "higher"
        if "IllConditioned" in v["flags"] and "Graded" not in v["flags"]:
            assert v["difficulty"] == "higher", v["id"]


def test_integers_are_integers(doc):
    seen = 0
    for v in doc["vectors"]:
        for tree in (v["inputs"], v.get("expected", {})):
            for k in ("max_iterations", "loop"):
                if k in tree:
                    assert type(tree[k]) is int, (v["id"], k)
                    seen += 1
    assert seen >= 4


def test_certified_objectives_for_every_fit_group(doc):
    """Every answered vector of a group that minimises something carries 'certified'; least-squares
    groups give dof and residual_sd = sqrt(objective / dof); the 2.0 'objective' agrees where both exist."""
    from rotref import spec

    n = 0
    for v in doc["vectors"]:
        fits = spec.group_model(v["stage"], v["variant"])["minimises"] is not None
        if v["result"] == "invalid" or not fits:
            assert "certified" not in v, v["id"]
            continue
        c = v["certified"]
        assert c["objective"] >= 0, v["id"]
        if "dof" in c:
            assert type(c["dof"]) is int and c["dof"] >= 0
            if c["dof"] > 0:
                assert math.isclose(c["residual_sd"], math.sqrt(c["objective"] / c["dof"]), rel_tol=1e-14), v["id"]
            else:
                assert c["objective"] == 0 and "residual_sd" not in c
        if "objective" in v and c.get("dof") != 0:  # with dof 0 the certified objective is exactly 0
            assert c["objective"] == v["objective"], v["id"]
        n += 1
    assert n >= 150


def test_certified_objective_recomputed_in_floats(doc):
    """The least-squares objectives agree with a float recomputation from the expected solution."""
    for v in doc["vectors"]:
        if "certified" not in v or "dof" not in v["certified"] or v["certified"]["dof"] == 0:
            continue
        inp, e = vectors.decode_inputs(v["inputs"]), v["expected"]
        if v["stage"] == "plane" and v["variant"] == "svd":
            r = np.asarray(inp["points"]) @ np.asarray(e["normal"]) + e["offset"]
        elif v["stage"] == "meeting_point":
            d = np.asarray(inp["directions"], dtype=float)
            u = d / np.linalg.norm(d, axis=1)[:, None]
            x = np.asarray(e["center"]) - np.asarray(inp["line_points"])
            perp = x - (x * u).sum(axis=1)[:, None] * u
            w = np.asarray(inp.get("weights", np.ones(len(u))), dtype=float)
            r = np.sqrt(w) * np.linalg.norm(perp, axis=1)
        elif v["stage"] == "circle_fit_2d" and v["variant"] == "geometric":
            r = np.linalg.norm(np.asarray(inp["points"]) - e["center"], axis=1) - e["radius"]
        else:
            continue
        value = float(r @ r)
        scale = float(np.abs(np.asarray(inp.get("points", inp.get("line_points")))).max()) ** 2 * len(r)
        assert abs(value - v["certified"]["objective"]) <= 1e-6 * v["certified"]["objective"] + 1e-12 * scale, \
            (v["id"], value, v["certified"]["objective"])


def test_start_values_for_the_iterative_groups(doc):
    assert vectors.START_RULE in doc["header"]
    n = 0
    for v in doc["vectors"]:
        iterative = v["variant"] in highprec.ITERATIVE_GROUPS.get(v["stage"], ())
        if v["result"] == "invalid" or not iterative:
            assert "start" not in v, v["id"]
            continue
        for where in ("near", "far"):  # the iterated fields (the radius of eq. 7 is computed, not iterated)
            assert v["start"][where] and set(v["start"][where]) <= set(v["expected"]), (v["id"], where)
        if v["stage"] == "resection":
            assert v["start"]["near"]["position"] + v["start"]["near"]["angles"] == v["inputs"]["initial"]
        n += 1
    assert n >= 30


# ----------------------------------------------------------------------------------------------
# a specification that suffices (issue 18 item 2): thresholds, a vector per refusal rule, anchors


def _degeneracy(v):
    """The measures of rotref.spec.REFUSAL_THRESHOLDS that apply to a vector's inputs: {name: value}."""
    inp = vectors.decode_inputs(v["inputs"])
    out = {}
    if "points" in inp and v["stage"] not in ("bisectors",):
        p = np.asarray(inp["points"], dtype=float)
        if len(p) >= 3 and np.all(np.isfinite(p)):
            s = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
            out["collinear"] = s[1] / s[0]
            if p.shape[1] == 3:
                if v["stage"] == "classical_circle" and v["variant"] == "sphere_center":
                    out["coplanar"] = s[2] / s[0]
                if v["variant"] in ("eq1", "sphere_plane_eq1", "as_printed"):
                    n = np.linalg.svd(p - p.mean(axis=0))[2][2]
                    out["origin"] = abs(n @ p.mean(axis=0)) / np.linalg.norm(p, axis=1).max()
    if v["stage"] == "meeting_point" and len(inp["directions"]) >= 2:
        d = np.asarray(inp["directions"], dtype=float)
        u = d / np.linalg.norm(d, axis=1)[:, None]
        w = np.asarray(inp.get("weights", np.ones(len(u))), dtype=float)
        if np.all(w >= 0):
            a = sum(wg * (np.eye(3) - np.outer(x, x)) for wg, x in zip(w, u))
            out["parallel"] = np.linalg.eigvalsh(a)[0] / w.sum()
    if v["stage"] == "bisectors":
        p, n = np.asarray(inp["points"], dtype=float), np.asarray(inp["normal"], dtype=float)
        ch = p[1:] - p[:-1]
        lengths = np.linalg.norm(ch, axis=1)
        if np.all(lengths > 0):
            out["chord"] = (np.linalg.norm(np.cross(ch, n), axis=1) / (lengths * np.linalg.norm(n))).min()
    return out


def test_refusal_thresholds_separate_the_vectors(doc):
    """Every valid or acceptable vector clears the specification's thresholds (1e-10) by a factor 100 at
    least, and every invalid vector refused for that degeneracy is below them: the thresholds decide."""
    from rotref import spec

    flag_of = {"collinear": "CollinearPoints", "coplanar": "CoplanarPoints", "origin": "PlaneThroughOrigin",
               "parallel": "ParallelLines", "chord": "ChordAlongNormal"}
    checked = {k: 0 for k in flag_of}
    for v in doc["vectors"]:
        for name, value in _degeneracy(v).items():
            refused_for_it = v["result"] == "invalid" and flag_of[name] in v["flags"]
            if refused_for_it:
                assert value <= spec.THRESHOLD, (v["id"], name, value)
                checked[name] += 1
            elif v["result"] != "invalid" and not (name == "coplanar" and "CoplanarPoints" in v["flags"]) \
                    and not (name == "origin" and "PlaneThroughOrigin" in v["flags"]):
                assert value >= 100 * spec.THRESHOLD, (v["id"], name, value)
    assert all(checked.values()), checked


def test_every_refusal_rule_has_a_vector(doc):
    """Each group's refusal rules are each exercised by a vector of that group (or named as unexercised)."""
    from rotref import spec

    by_group: dict = {}
    for v in doc["vectors"]:
        if v["result"] != "valid":
            by_group.setdefault((v["stage"], v["variant"]), set()).update(v["flags"])
    assert not vectors.UNEXERCISED_RULES  # every rule has a vector
    missing = []
    for stage in spec.stages():
        for variant in spec.variants(stage):
            for rule in spec.refusals(stage, variant):
                flag = vectors.REFUSAL_CASES[rule][2][0]
                if flag not in by_group.get((stage, variant), set()):
                    missing.append((stage, variant, rule))
    assert not missing, missing
    groups_with_rules = [(s, v) for s in spec.stages() for v in spec.variants(s) if spec.refusals(s, v)]
    with_invalid = {(v["stage"], v["variant"]) for v in doc["vectors"] if v["result"] != "valid"}
    assert set(groups_with_rules) <= with_invalid


def test_non_unit_directions_and_acceptable_repeats(doc):
    nonunit = [v for v in doc["vectors"] if "NonUnitDirections" in v["flags"] and v["result"] == "valid"]
    assert len(nonunit) >= 2
    for v in nonunit:
        lengths = np.linalg.norm(np.asarray(v["inputs"]["directions"], dtype=float), axis=1)
        assert np.any(np.abs(lengths - 1) > 0.1), v["id"]
    by_id = {v["id"]: v for v in doc["vectors"]}
    for v in nonunit:  # scaling the directions does not move the answer
        twin = by_id[v["id"].replace("-nonunit", "")]
        assert np.allclose(v["expected"]["center"], twin["expected"]["center"], rtol=0, atol=1e-9)
    from rotref import spec

    for stage, variants in spec.LSQ_REPEATS.items():  # least squares with a point counted twice
        for m in variants:
            v = by_id[f"{stage}-repeated-{m}"]
            assert v["result"] == "acceptable" and "RepeatedPoints" in v["flags"], v["id"]
            assert "two points equal" not in spec.refusals(stage, m)
            assert "fewer than 3 distinct points" in spec.refusals(stage, m)
    assert set(spec.LSQ_REPEATS["circle_fit"]) == set(highprec.FIT_METHODS)
    # every other repeated-point vector is refused, and its group lists the rule
    for v in doc["vectors"]:
        if "RepeatedPoints" in v["flags"] and v["variant"] not in spec.LSQ_REPEATS.get(v["stage"], ()):
            assert v["result"] == "invalid", v["id"]
    # counting the duplicate twice is not dropping it: the 3D acceptable vectors have four distinct points
    # and their answer differs from the same fit without the duplicate by more than the tolerance
    for stage, m, twin in (("plane", "svd", "plane-paper-verification-svd"),
                           ("classical_circle", "kasa_plane", "classical_circle-paper-verification-kasa_plane"),
                           ("classical_circle", "geometric_plane",
                            "classical_circle-paper-verification-geometric_plane")):
        v, w = by_id[f"{stage}-repeated-{m}"], by_id[twin]
        pts = [tuple(p) for p in v["inputs"]["points"]]
        assert len(set(pts)) == len(w["inputs"]["points"]) == len(pts) - 1
        assert set(pts) == {tuple(p) for p in w["inputs"]["points"]}
        assert any(abs(a - b) > v["tolerance"][f]
                   for f in v["expected"] for a, b in zip(np.ravel(v["expected"][f]), np.ravel(w["expected"][f])))


def test_specification_chapter_has_a_heading_per_stage():
    from rotref import spec

    text = (ROOT / "notebooks" / "specification.md").read_text(encoding="utf-8")
    for stage in spec.stages():
        assert f"(spec-{stage})=\n### " in text, stage
        assert f'show_stage("{stage}")' in text, stage
    assert "display(Math(" in text  # formulas typeset beside the words


def test_specification_closes_the_reported_gaps():
    """The texts say what an outside implementer had to guess (issue 18, points 1-6)."""
    from rotref import spec

    assert "not re-signed" in spec.group_model("classical_circle", "sphere_plane_eq1")["model"]
    assert "first point" in spec.group_model("equal_weight", "as_printed")["model"]
    assert "old weights" in spec.group_model("iteration", "record")["model"]
    assert "does not wrap round" in " ".join(spec.group_model("plane", "svd")["conventions"])
    thresholds = spec.REFUSAL_THRESHOLDS
    for words in ("one line", "coplanar", "through the origin", "all lines", "parallel to the normal"):
        assert words in thresholds, words
    assert spec.REFUSAL_THRESHOLDS in spec.group_model("meeting_point", "squared")["conventions"]
    for variant in ("geometric", "midpoint_squared_eq6", "midpoint_squared_eq6_feet"):
        assert "without cancellation" in spec.group_model("equal_weight", variant)["model"]


def test_cancellation_free_formula_passes_the_nearly_collinear_vector(doc):
    """The specification's rearrangement, in doubles, meets the tolerance of the nearly collinear
    geometric vector (the naive form sum (I - u u^T) o = ... does not: issue 18)."""
    v = next(v for v in doc["vectors"] if v["id"] == "equal_weight-nearly-collinear-geometric")
    p = np.asarray(v["inputs"]["points"], dtype=float)
    c = p.mean(axis=0)
    r = p - c
    n = np.linalg.eigh(r.T @ r)[1][:, 0]
    if np.cross(r[:-1], r[1:]).sum(axis=0) @ n < 0:
        n = -n
    m = (p[:-1] + p[1:]) / 2
    u = np.cross(p[1:] - p[:-1], n)
    u /= np.linalg.norm(u, axis=1)[:, None]
    t = np.cross(n, u)
    a = sum(np.outer(x, x) for x in t) + len(t) * np.outer(n, n)
    b = sum(np.outer(x, x) @ (q - c) for x, q in zip(t, m)) + np.outer(n, n) @ (m - c).sum(axis=0)
    o = c + np.linalg.solve(a, b)
    assert np.abs(o - v["expected"]["center"]).max() <= v["tolerance"]["center"]
    naive = np.linalg.solve(sum(np.eye(3) - np.outer(x, x) for x in u),
                            sum((np.eye(3) - np.outer(x, x)) @ q for x, q in zip(u, m)))
    assert np.abs(naive - v["expected"]["center"]).max() > v["tolerance"]["center"]


def test_circle_2d_collinearity_screen_is_the_spec_threshold():
    """rotref.estimators.circle_2d refuses points on one line by the specification's test (sigma_2 <=
    spec.THRESHOLD sigma_1, one home: rotref.fits.models.REFUSAL_THRESHOLD), a factor 100 either side."""
    from rotref import estimators, spec
    from rotref.fits import models

    assert spec.THRESHOLD == models.REFUSAL_THRESHOLD
    x = np.linspace(-1.0, 1.0, 7)
    bend = x * x - (x * x).mean()  # orthogonal to x: the second singular direction
    turn = np.array([[np.cos(0.5), np.sin(0.5)], [-np.sin(0.5), np.cos(0.5)]])
    for factor, refused in ((1e-2, True), (1e2, False)):
        target = factor * spec.THRESHOLD
        eps = target * np.linalg.norm(x) / np.linalg.norm(bend)
        pts = np.stack([x, eps * bend], axis=-1) @ turn + np.array([1000.0, -2000.0])
        s = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        assert 0.5 < s[1] / s[0] / target < 2
        for method in highprec.FIT_METHODS:
            why = str(estimators.circle_2d(pts, method)[2])
            assert (why == "collinear points") is refused, (factor, method, why)

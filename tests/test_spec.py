"""The vector file is self-describing: implementations written here from the test groups' model texts
alone (plain numpy, no rotref code) pass the checker on those groups; and the texts have one source."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rotref import check, spec

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "data" / "vectors.json"


@pytest.fixture(scope="module")
def doc():
    return json.loads(VECTORS.read_text(encoding="utf-8"))


def decode(tree):
    if isinstance(tree, list):
        return [decode(t) for t in tree]
    return {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}.get(tree, tree) \
        if isinstance(tree, str) else tree


def refuse_points(p):
    """The refusals the models of these least-squares groups list for point sets: fewer than 3 distinct
    points, non-finite, collinear (a point given twice counts twice)."""
    if not np.all(np.isfinite(p)):
        raise ValueError("non-finite coordinate")
    if len(np.unique(p, axis=0)) < 3:
        raise ValueError("fewer than 3 distinct points")
    s = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
    if s[1] <= 1e-12 * s[0]:
        raise ValueError("collinear points")


def plane_svd(points):
    """From the model of plane/svd: TLS normal, signed so that sum r_k x r_{k+1} . n > 0; offset = -n . c."""
    p = np.asarray(points, dtype=float)
    refuse_points(p)
    c = p.mean(axis=0)
    r = p - c
    n = np.linalg.eigh(r.T @ r)[1][:, 0]
    if np.cross(r[:-1], r[1:]).sum(axis=0) @ n < 0:
        n = -n
    return {"normal": n.tolist(), "offset": float(-n @ c)}


def kasa_2d(q):
    a = np.column_stack([2 * q, np.ones(len(q))])
    sol = np.linalg.lstsq(a, (q * q).sum(axis=1), rcond=None)[0]
    return sol[:2], math.sqrt(sol[2] + sol[:2] @ sol[:2])


def geometric_2d(q):
    """From the model: minimise sum (|q - c| - R)^2; Gauss-Newton from the Kasa circle."""
    c, r = kasa_2d(q)
    for _ in range(200):
        d = q - c
        dist = np.linalg.norm(d, axis=1)
        jac = np.column_stack([-d / dist[:, None], -np.ones(len(q))])
        step = np.linalg.lstsq(jac, -(dist - r), rcond=None)[0]
        c, r = c + step[:2], r + step[2]
        if np.abs(step).max() <= 1e-15 * r:
            break
    return c, r


def circle_2d(points, method):
    p = np.asarray(points, dtype=float)
    refuse_points(p)
    mean = p.mean(axis=0)  # the fits are translation invariant: work relative to the centroid
    c, r = (kasa_2d if method == "kasa" else geometric_2d)(p - mean)
    return {"center": (c + mean).tolist(), "radius": float(r)}


def results_for(doc, groups):
    out = {}
    for v in doc["vectors"]:
        key = (v["stage"], v["variant"])
        if key not in groups:
            continue
        try:
            out[v["id"]] = groups[key](decode(v["inputs"]["points"]))
        except ValueError as exc:
            out[v["id"]] = {"error": str(exc)}
    return out


def test_written_from_the_group_models_passes(doc, tmp_path, capsys):
    groups = {("plane", "svd"): plane_svd,
              ("circle_fit_2d", "kasa"): lambda p: circle_2d(p, "kasa"),
              ("circle_fit_2d", "geometric"): lambda p: circle_2d(p, "geometric")}
    models = {(g["stage"], g["variant"]): g["model"] for g in doc["testGroups"]}
    for key in groups:  # what this implementation was written from
        assert key in models and models[key]["formula"]
    res = tmp_path / "r.json"
    res.write_text(json.dumps({"results": results_for(doc, groups)}), encoding="utf-8")
    args = [str(VECTORS), str(res), "--stage", "plane,circle_fit_2d", "--variant", "svd,kasa,geometric"]
    code = check.main(args)
    out = capsys.readouterr().out
    assert code == 0, out
    n = sum((v["stage"], v["variant"]) in groups for v in doc["vectors"])
    assert out.count(" PASS ") + out.count(" SKIPPED ") == n and n >= 20
    for key in groups:  # the acceptable repeated-point vectors are answered, and the answers pass
        rep = next(v for v in doc["vectors"] if (v["stage"], v["variant"]) == key and "RepeatedPoints" in v["flags"]
                   and v["result"] == "acceptable")
        assert "error" not in json.loads(res.read_text(encoding="utf-8"))["results"][rep["id"]], rep["id"]


def test_one_source_for_the_texts(doc):
    for g in doc["testGroups"]:
        assert g["model"] == spec.group_model(g["stage"], g["variant"])
    with pytest.raises(ValueError, match="no specification"):
        spec.group_model("plane", "nope")
    for stage in spec.stages():
        for variant in spec.variants(stage):
            m = spec.group_model(stage, variant)
            assert m["model"] and m["formula"] and m["inputs"] and m["outputs"], (stage, variant)
            text = spec.variant_markdown(stage, variant, ["x-1"])
            assert m["model"] in text and "`x-1`" in text


@pytest.mark.parametrize("kind", sorted(spec.SCHEMA_FILES))
def test_committed_schemas_are_generated_from_the_registry(kind):
    """data/*.schema.json carry the registry's enumerations (rewrite: python -m rotref vectors --schemas)."""
    path = ROOT / "data" / spec.SCHEMA_FILES[kind]
    text = path.read_text(encoding="utf-8")
    build = spec.vectors_schema if kind == "vectors" else spec.report_schema
    assert spec.schema_text(build(json.loads(text))) == text, \
        f"{path.name} is out of step with rotref.spec: run python -m rotref vectors --schemas"


def test_schema_enumerations_follow_the_registry():
    import copy

    schema = json.loads((ROOT / "data" / spec.SCHEMA_FILES["vectors"]).read_text(encoding="utf-8"))
    d = schema["definitions"]
    assert d["stageName"]["enum"] == spec.stages()
    rules = {r["if"]["properties"]["stage"]["const"]: r["then"]["properties"] for r in d["vector"]["allOf"]
             if set(r["if"]["properties"]) == {"stage"} and "variant" in r["then"]["properties"]}
    for stage in spec.stages():
        assert rules[stage]["variant"]["enum"] == spec.variants(stage)
        assert rules[stage]["inputs"]["required"] == spec.required_inputs(stage)
    assert d["vector"]["properties"]["result"]["enum"] == list(spec.RESULTS)
    untyped = copy.deepcopy(schema)
    del untyped["definitions"]["inputs"]["properties"]["points"]
    with pytest.raises(ValueError, match="definitions/inputs"):
        spec.vectors_schema(untyped)


def test_the_evaluators_and_the_vectors_cover_the_registry():
    from rotref import highprec, vectors

    assert list(highprec.STAGES) == spec.stages()
    assert list(vectors.CASES) == spec.stages()
    assert set(highprec.CLASSICAL_VARIANTS) == set(spec.variants("classical_circle"))
    assert set(highprec.EQUAL_WEIGHT_VARIANTS) == set(spec.variants("equal_weight"))
    with pytest.raises(ValueError, match="unknown variant"):
        highprec.evaluate("plane", "nope", {"points": [[0, 0, 0]]})
    with pytest.raises(ValueError, match="no specification for stage"):
        vectors.cases_of("nope")
    for stage in spec.stages():
        for variant in spec.variants(stage):
            assert spec.outputs(stage, variant) and set(spec.outputs(stage, variant)) <= set(spec.output_fields())
            assert spec.refusals(stage, variant) == spec.group_model(stage, variant)["refuses"]


# ----------------------------------------------------------------------------------------------
# issue 18: tolerances with two bounds. (a) a second implementation written from the specification
# text with standard solvers (tests/independent.py) passes every vector; (b) every other reading of
# the same stage, on the same inputs, fails it, unless the readings coincide on that input.


def _independent():
    import independent  # tests/independent.py, a test-support module

    return independent


def _compare(doc, results):
    vecs = check.load_vectors(str(VECTORS))
    return check.compare(vecs, check.results_from_dict(results, vecs))


def test_independent_implementation_passes_every_vector(doc, tmp_path, capsys):
    """scipy least_squares with its forward-difference Jacobian (method 'lm', ftol = xtol = gtol =
    1e-15) for intersection, resection and the geometric fits; closed forms elsewhere; the sum of
    distances by bisection on the slope along each line: every vector of the file, the real checker."""
    res = tmp_path / "independent.json"
    res.write_text(json.dumps(_independent().results(doc)), encoding="utf-8")
    code = check.main([str(VECTORS), str(res), "--failures-only"])
    out = capsys.readouterr().out
    assert code == 0, out
    outcomes = _compare(doc, json.loads(res.read_text(encoding="utf-8")))
    assert len(outcomes) == len(doc["vectors"]) and not any(o.status in ("skipped", "missing") for o in outcomes)


@pytest.mark.parametrize("lsq", ["lm", "trf"])
def test_independent_passes_with_either_standard_method(doc, lsq):
    ind = _independent()
    opts = dict(ind.DEFAULT["lsq"], method=lsq)
    outcomes = _compare(doc, ind.results(doc, lsq=opts))
    assert not [o.id for o in outcomes if o.failed]


#: weaker readings issue 18 reports, and vectors each must fail: the tolerance is not so wide that
#: they pass (a check that cannot fail is no evidence)
WEAKER = {
    "naive meeting point": (dict(meeting="naive"), {"equal_weight-nearly-collinear-geometric"}),
    "bounded 1-D minimiser for the sum of distances": (dict(sum_method="bounded"),
                                                       {"meeting_point-paper-engineering-table18-sum",
                                                        "equal_weight-paper-verification-as_printed"}),
    "scipy's default stopping (trf, ftol 1e-8)": (dict(lsq=dict(method="trf")),
                                                 {"intersection-paper-engineering-da-minus"}),
}


@pytest.mark.parametrize("name", sorted(WEAKER))
def test_weaker_readings_fail(doc, name):
    changes, must_fail = WEAKER[name]
    outcomes = _compare(doc, _independent().results(doc, **changes))
    failed = {o.id for o in outcomes if o.failed}
    assert must_fail <= failed, sorted(must_fail - failed)


def _other_answer(stage, variant, inputs, certified):
    """The other reading's answer on these inputs: its certified values where the file has a vector of
    that variant with the same inputs, else rotref's own float code for that variant."""
    from test_vectors import _rotref

    from rotref import vectors

    key = (stage, variant, json.dumps(inputs, sort_keys=True))
    if key in certified:
        return certified[key]
    try:
        out = _rotref(stage, variant, vectors.decode_inputs(inputs))
    except ValueError:
        return None
    return {f: np.asarray(t, dtype=float).tolist() for f, t in out.items()}


def cross_variant_pairs(doc):
    """(vector, other variant, largest |difference| / tolerance, largest |difference| / rounding term)
    for every valid vector and every other variant of its stage that answers its inputs."""
    from rotref import _tree, vectors

    certified = {(v["stage"], v["variant"], json.dumps(v["inputs"], sort_keys=True)): v["expected"]
                 for v in doc["vectors"] if "expected" in v}
    rows = []
    for v in doc["vectors"]:
        if v["result"] == "invalid":
            continue
        for other in spec.variants(v["stage"]):
            if other == v["variant"]:
                continue
            ans = _other_answer(v["stage"], other, v["inputs"], certified)
            common = [f for f in v["expected"] if ans is not None and f in ans]
            if not common:
                continue  # a refusal or other fields: the checker fails it
            by_tol = by_rounding = 0.0
            for f in common:
                leaves = zip(_tree.leaves(ans[f]), _tree.leaves(v["expected"][f]))
                diff = max(abs(float(a) - float(b)) for (_, a), (_, b) in leaves)
                rounding = vectors.ROUNDING_FACTOR * v["sensitivity"][f]["rounding_bound"]
                by_tol = max(by_tol, diff / v["tolerance"][f])
                by_rounding = max(by_rounding, diff / rounding if rounding > 0 else math.inf * (diff > 0))
            rows.append((v["id"], other, by_tol, by_rounding))
    return rows


def test_every_other_reading_fails_the_vector(doc):
    """Every other variant of the same stage, on the same inputs, is outside the tolerance, unless the
    two readings coincide on that input (their answers differ by no more than the rounding term, as
    on noise-free circles or three points) or the vector declares why not (vectors.STOPPING_NOTES)."""
    from rotref import vectors

    rows = cross_variant_pairs(doc)
    told_apart = [r for r in rows if r[2] > 1]
    coincide = [r for r in rows if r[2] <= 1 and r[3] <= 1]
    blurred = [r for r in rows if r[2] <= 1 and r[3] > 1 and r[0] not in vectors.STOPPING_NOTES]
    assert not blurred, "readings the stopping term no longer tells apart:\n" + "\n".join(map(str, blurred))
    noted = [r for r in rows if r[0] in vectors.STOPPING_NOTES]
    assert len(told_apart) + len(coincide) + len(noted) >= len(rows)
    # every stage with two or more readings has vectors that tell each pair of its readings apart
    by_vector = {v["id"]: v for v in doc["vectors"]}
    apart = {(by_vector[r[0]]["stage"], by_vector[r[0]]["variant"], r[1]) for r in told_apart}
    missing = [(s, a, b) for s in spec.stages() for a in spec.variants(s) for b in spec.variants(s)
               if a != b and (s, a, b) not in apart and any(v["stage"] == s and v["variant"] == a
                                                            and v["result"] != "invalid" for v in doc["vectors"])]
    assert not missing, f"pairs of readings no vector tells apart: {missing}"


def test_group_minimum_lre_is_the_digits_every_pass_reaches(doc):
    """minimumLre (NIST StRD's digits agreed) of each group is what its tolerances guarantee: the
    smallest floor(-log10(tolerance / |expected|)) over its numbers larger than their tolerance."""
    from rotref import _tree, vectors

    by_tc = {v["tcId"]: v for v in doc["vectors"]}
    for g in doc["testGroups"]:
        vecs = [by_tc[t] for t in g["tcIds"]]
        assert g["minimumLre"] == vectors.minimum_lre(vecs), (g["stage"], g["variant"])
        lres = [math.floor(-math.log10(v["tolerance"][f] / abs(x))) for v in vecs for f in v.get("tolerance", {})
                for _, x in _tree.leaves(v["expected"][f]) if abs(x) > v["tolerance"][f]]
        assert not lres or min(min(lres), vectors.LRE_CAP) == g["minimumLre"]

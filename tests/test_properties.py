"""Property tests (hypothesis): the circle estimators' symmetries, exactness and refusals; the readers'
clean refusal of malformed input; every generated vector valid against the schema.

Symmetries: the centre of a circle estimator moves with a rigid motion ``x -> Q x + t`` of its points
and scales with ``x -> s x``; the radius is unchanged by the motion and scales by ``s``. Readings that
fit eq. 1's plane ``a X + b Y + c Z + 1 = 0`` depend on where the origin is, so for them only
rotations about the origin and scaling about it are symmetries (and noise-free circles, whose plane
every method recovers exactly).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rotref import check, circle, vectors

ROOT = Path(__file__).resolve().parent.parent
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _estimators():
    out = {}
    for name in circle.CLASSICAL_VARIANTS:
        out[f"classical:{name}"] = (lambda p, n=name: tuple(circle.classical_fit(p, n)),
                                    name.endswith("eq1"), name.startswith("sphere"))
    for name, v in circle.EQUAL_WEIGHT_VARIANTS.items():
        out[f"equal_weight:{name}"] = (lambda p, n=name: tuple(circle.equal_weight_fit(p, n)),
                                       v.plane == "eq1", False)
    return out


ESTIMATORS = _estimators()
"""name -> (fit(points) -> (centre, radius), origin-dependent?, needs 4 points?)"""

#: readings that do not return the circle even for exact points on it (findings, kept honest here)
NOT_EXACT = {
    "equal_weight:as_printed": "lines through X_g (eqs. 4-5 as printed) miss the centre",
    "equal_weight:midpoint_squared_eq6_feet": "radius measured to the chord midpoints, not to the points",
}


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _rotation(q):
    q = _unit(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


finite = st.floats(-1.0, 1.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).filter(lambda v: math.hypot(*v) > 0.1)
vec4 = st.tuples(finite, finite, finite, finite).filter(lambda v: math.sqrt(sum(x * x for x in v)) > 0.1)


@st.composite
def circles(draw, noisy=True, min_points=3):
    """(points, centre, radius): n points on an arc of 90-300 degrees, optional noise <= 0.2 % of R."""
    n = draw(st.integers(min_points, 8))
    centre = np.array(draw(st.tuples(*[st.floats(-500, 500)] * 3)))
    radius = draw(st.floats(20, 800))
    normal = _unit(draw(vec3))
    axis = np.eye(3)[int(np.argmin(np.abs(normal)))]
    e1 = _unit(np.cross(axis, normal))
    e2 = np.cross(normal, e1)
    start = draw(st.floats(0, 2 * math.pi))
    span = math.radians(draw(st.floats(90, 300)))
    t = start + span * np.arange(n) / (n - 1)
    pts = centre + radius * (np.cos(t)[:, None] * e1 + np.sin(t)[:, None] * e2)
    if noisy:
        sigma = 2e-3 * radius
        noise = draw(st.lists(st.tuples(finite, finite, finite), min_size=n, max_size=n))
        pts = pts + sigma * np.array(noise)
    return pts, centre, radius


@st.composite
def spheres(draw):
    """(points, centre, radius) of 4-8 points spread over a sphere (not nearly coplanar), tiny noise."""
    n = draw(st.integers(4, 8))
    centre = np.array(draw(st.tuples(*[st.floats(-500, 500)] * 3)))
    radius = draw(st.floats(20, 800))
    dirs = np.array([_unit(v) for v in draw(st.lists(vec3, min_size=n, max_size=n))])
    pts = centre + radius * dirs
    sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    assume(sv[-1] > 0.2 * radius and np.min(np.linalg.norm(dirs[:, None] - dirs[None], axis=-1)
                                          + np.eye(n)) > 0.2)
    return pts, centre, radius


def _fit(name, pts):
    fit, _, need4 = ESTIMATORS[name]
    if need4 and len(pts) < 4:
        return None
    c, r = fit(pts)
    return np.asarray(c, float), float(r)


def _symmetries(name, data, q, shift, scale):
    pts, centre, radius = data
    if ESTIMATORS[name][1]:  # eq. 1 cannot represent a plane through (or very near) the origin
        normal = np.linalg.svd(pts - pts.mean(axis=0))[2][-1]
        assume(abs(normal @ pts.mean(axis=0)) > 0.1 * (np.linalg.norm(centre) + radius))
    base = _fit(name, pts)
    if base is None:
        return
    c0, r0 = base
    Q = _rotation(q)
    origin_dependent = ESTIMATORS[name][1]
    t = np.zeros(3) if origin_dependent else np.array(shift)
    tol = 1e-7 * (np.abs(pts).max() + np.abs(t).max() + radius)
    c1, r1 = _fit(name, pts @ Q.T + t)
    assert np.allclose(c1, Q @ c0 + t, rtol=0, atol=tol), name
    assert math.isclose(r1, r0, rel_tol=1e-7), name
    c2, r2 = _fit(name, pts * scale)
    assert np.allclose(c2, scale * c0, rtol=0, atol=tol * scale), name
    assert math.isclose(r2, scale * r0, rel_tol=1e-7), name


MOTIONS = dict(q=vec4, shift=st.tuples(*[st.floats(-1e4, 1e4)] * 3), scale=st.floats(0.01, 100))
SPHERE_ONLY = "classical:sphere_center"


@pytest.mark.parametrize("name", sorted(set(ESTIMATORS) - {SPHERE_ONLY}))
@SETTINGS
@given(data=circles(), **MOTIONS)
def test_rigid_motion_and_scaling(name, data, q, shift, scale):
    _symmetries(name, data, q, shift, scale)


@SETTINGS
@given(data=spheres(), **MOTIONS)
def test_rigid_motion_and_scaling_sphere(data, q, shift, scale):
    """The sphere of eq. 2 on points spread over a sphere (on a noisy circle it is ill-conditioned:
    the vector classical_circle-nearly-coplanar-sphere_center has a sensitivity of 2e6)."""
    _symmetries(SPHERE_ONLY, data, q, shift, scale)
    c, r = _fit(SPHERE_ONLY, data[0])
    assert np.allclose(c, data[1], atol=1e-7 * (np.abs(data[0]).max())) and math.isclose(r, data[2], rel_tol=1e-9)


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
@SETTINGS
@given(data=circles(noisy=False), shift=st.tuples(*[st.floats(-1e4, 1e4)] * 3))
def test_recovers_noise_free_circles(name, data, shift):
    pts, centre, radius = data
    pts, centre = pts + shift, centre + shift
    if ESTIMATORS[name][1]:  # eq. 1 cannot represent a plane through (or very near) the origin
        normal = np.linalg.svd(pts - pts.mean(axis=0))[2][-1]
        assume(abs(normal @ centre) > 0.1 * (np.linalg.norm(centre) + radius))
    if name == "classical:sphere_center" and len(pts) >= 4:  # concyclic points do not fix eq. 2's sphere
        with pytest.raises(ValueError, match="coplanar"):
            _fit(name, pts)
        return
    got = _fit(name, pts)
    if got is None:
        return
    c, r = got
    tol = 1e-7 * (np.abs(pts).max() + radius)
    ok = np.allclose(c, centre, rtol=0, atol=tol) and math.isclose(r, radius, rel_tol=1e-7)
    if name in NOT_EXACT:
        return  # checked by test_not_exact_readings_are_not_exact
    assert ok, (name, c - centre, r - radius)


@pytest.mark.parametrize("name", sorted(NOT_EXACT))
def test_not_exact_readings_are_not_exact(name):
    """A concrete noise-free circle where the reading misses (so NOT_EXACT stays true)."""
    t = np.radians([10, 50, 90, 130, 170])
    centre, radius = np.array([100.0, -50.0, 30.0]), 80.0
    pts = centre + radius * np.c_[np.cos(t), np.sin(t), 0 * t]
    c, r = _fit(name, pts)
    assert np.linalg.norm(c - centre) > 1e-3 or abs(r - radius) > 1e-3


DEGENERATE = {
    "too few points": (np.array([[0.0, 0, 0], [1, 0, 0]]), ("at least", "points")),
    "repeated points": (np.array([[0.0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0]]), ("repeated",)),
    "collinear points": (np.array([[0.0, 0, 0], [1, 2, 3], [2, 4, 6], [3, 6, 9]]), ("collinear",)),
    "NaN": (np.array([[0.0, 0, 0], [1, np.nan, 0], [0, 1, 0], [1, 1, 1]]), ("nan",)),
    "infinite": (np.array([[0.0, 0, 0], [1, 0, np.inf], [0, 1, 0], [1, 1, 1]]), ("inf",)),
    "wrong shape": (np.array([[0.0, 0], [1, 0], [0, 1]]), ("shape", "coordinates")),
}


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
@pytest.mark.parametrize("case", sorted(DEGENERATE))
def test_refuses_degenerate_input(name, case):
    pts, words = DEGENERATE[case]
    with pytest.raises(ValueError) as info:
        ESTIMATORS[name][0](pts)
    msg = str(info.value).lower()
    assert any(w in msg for w in words), (name, case, msg)


@SETTINGS
@given(data=circles(noisy=False, min_points=4), lam=st.sampled_from([0.0, 1e-12, 1e-8, 1e-5, 1e-3, 0.1]))
def test_squeezed_towards_a_line(data, lam):
    """Points squeezed towards a line by a factor lam: refused at lam = 0 (collinear), answered for
    lam >= 1e-3; in between either answered or refused with a message naming the degeneracy."""
    pts, _, _ = data
    mean = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - mean)
    squeezed = mean + (pts - mean) @ vt.T @ np.diag([1.0, lam, 1.0]) @ vt
    try:
        c, r = circle.equal_weight_fit(squeezed, "geometric")
    except ValueError as exc:
        assert lam < 1e-3, exc
        # squeezed onto a line, points of a symmetric arc can also land on each other (repeated)
        assert any(w in str(exc) for w in ("collinear", "parallel", "repeated")), exc
        return
    assert lam > 0 and np.all(np.isfinite(c)) and np.isfinite(r)


# ----------------------------------------------------------------------------------------------
# readers


@SETTINGS
@given(blob=st.binary(max_size=300))
def test_results_reader_refuses_garbage_cleanly(tmp_path_factory, blob):
    p = tmp_path_factory.mktemp("r") / "r.dat"
    p.write_bytes(blob)
    try:
        out = check.load_results(str(p))
    except ValueError:
        return
    assert isinstance(out, dict)


json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False) | st.integers() | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=20)


@SETTINGS
@given(obj=json_values, wrap=st.booleans())
def test_results_reader_json_structures(tmp_path_factory, obj, wrap):
    p = tmp_path_factory.mktemp("r") / "r.json"
    p.write_text(json.dumps({"results": obj} if wrap else obj), encoding="utf-8")
    try:
        out = check.load_results(str(p))
    except ValueError:
        return
    for entry in out.values():
        assert all(isinstance(v, (float, str)) for v in entry.values())


@SETTINGS
@given(cut=st.integers(1, 20000))
def test_vector_reader_refuses_truncation(tmp_path_factory, cut):
    text = (ROOT / "data" / "vectors.json").read_text(encoding="utf-8")
    p = tmp_path_factory.mktemp("v") / "v.json"
    p.write_text(text[:cut], encoding="utf-8")
    with pytest.raises(ValueError):
        check.load_vectors(str(p))


@SETTINGS
@given(rows=st.lists(st.lists(st.text(max_size=10), min_size=0, max_size=5), max_size=6))
def test_results_reader_csv_rows(tmp_path_factory, rows):
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["id", "field", "value"])
    for r in rows:
        w.writerow(r)
    p = tmp_path_factory.mktemp("r") / "r.csv"
    p.write_text(buf.getvalue(), encoding="utf-8")
    try:
        check.load_results(str(p))
    except ValueError:
        pass


# ----------------------------------------------------------------------------------------------
# schema


@pytest.fixture(scope="module")
def schema():
    s = json.loads((ROOT / "data" / "vectors.schema.json").read_text(encoding="utf-8"))
    jsonschema.Draft7Validator.check_schema(s)
    return s


@pytest.fixture(scope="module")
def committed():
    return json.loads((ROOT / "data" / "vectors.json").read_text(encoding="utf-8"))


def test_every_vector_validates(schema, committed):
    validator = jsonschema.Draft7Validator(schema)
    errors = sorted(validator.iter_errors(committed), key=lambda e: list(e.path))
    assert not errors, [f"{list(e.path)}: {e.message}" for e in errors[:5]]


@pytest.mark.parametrize("mutation", ["unknown_top", "unknown_vector", "unknown_input", "unknown_expected",
                                      "invalid_with_expected", "valid_without_tolerance", "bad_result",
                                      "bad_stage_variant", "nan_expected", "missing_stage_field"])
def test_schema_is_strict(schema, committed, mutation):
    # the committed file's top level with one of its test groups and two of its vectors (validating the
    # whole file in pure Python for each mutation took 2 s; test_every_vector_validates does it once):
    # the unmutated document validates, so the mutation is what fails it
    valid = next(v for v in committed["vectors"] if v["result"] == "valid" and v["stage"] == "equal_weight")
    invalid = next(v for v in committed["vectors"] if v["result"] == "invalid")
    doc = json.loads(json.dumps({**committed, "testGroups": committed["testGroups"][:1], "vectors": [valid, invalid]}))
    validator = jsonschema.Draft7Validator(schema)
    assert validator.is_valid(doc)
    valid, invalid = doc["vectors"]
    if mutation == "unknown_top":
        doc["extra"] = 1
    elif mutation == "unknown_vector":
        valid["weight"] = 1
    elif mutation == "unknown_input":
        valid["inputs"]["pointz"] = []
    elif mutation == "unknown_expected":
        valid["expected"]["diameter"] = 2.0
    elif mutation == "invalid_with_expected":
        invalid["expected"] = {"radius": 1.0}
    elif mutation == "valid_without_tolerance":
        del valid["tolerance"]
    elif mutation == "bad_result":
        valid["result"] = "acceptable"
    elif mutation == "bad_stage_variant":
        valid["variant"] = "svd"
    elif mutation == "nan_expected":
        valid["expected"]["radius"] = "NaN"
    elif mutation == "missing_stage_field":
        del valid["expected"]["radius"]
    with pytest.raises(jsonschema.ValidationError):
        validator.validate(doc)


def test_generated_vectors_validate_each(schema, committed):
    """Each vector on its own validates as the 'vector' definition."""
    vec_schema = dict(schema["definitions"]["vector"], definitions=schema["definitions"])
    validator = jsonschema.Draft7Validator(vec_schema)
    for v in committed["vectors"]:
        assert validator.is_valid(v), v["id"]
    assert all(f in vectors.NOTES for v in committed["vectors"] for f in v["flags"])

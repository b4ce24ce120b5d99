"""rotref.circle: exact recovery of noise-free circles, invariance, batching and input checks."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from rotref import circle as C

# the sphere of eq. 2 is not determined by concyclic points: 'sphere_center' refuses them
EXACT_CLASSICAL = [v for v in C.CLASSICAL_VARIANTS if v != "sphere_center"]
# readings whose centre is exact on a noise-free circle (lines through the first point are not)
EXACT_EQUAL = [v for v in C.EQUAL_WEIGHT_VARIANTS.values() if v.through == "midpoint"]
RTOL = 1e-9


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def circle_points(seed, n=4, radius=500.0, offset=1e4, span=1.6):
    rng = np.random.default_rng(seed)
    q = random_rotation(rng)
    centre = rng.uniform(-offset, offset, 3)
    t = np.sort(rng.uniform(0.0, span, n)) + rng.uniform(0, 2 * np.pi)
    t = t + np.arange(n) * 0.05  # keep adjacent points apart
    pts = centre + radius * (np.cos(t)[:, None] * q[0] + np.sin(t)[:, None] * q[1])
    return pts, centre, radius, q[2]


seeds = st.integers(min_value=0, max_value=2**31 - 1)


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(min_value=4, max_value=8), st.floats(min_value=1.0, max_value=2000.0))
def test_every_estimator_recovers_exact_circle(seed, n, radius):
    pts, centre, r, normal = circle_points(seed, n=n, radius=radius)
    for v in EXACT_CLASSICAL:
        fit = C.classical_fit(pts, v)
        assert np.linalg.norm(fit.centre - centre) <= RTOL * np.linalg.norm(centre), v
        assert abs(fit.radius - r) <= RTOL * r, v
        assert abs(abs(fit.normal @ normal) - 1) <= 1e-9, v
    for v in EXACT_EQUAL:
        fit = C.equal_weight_fit(pts, v)
        assert np.linalg.norm(fit.centre - centre) <= RTOL * np.linalg.norm(centre), v.name
        if v.radius_from == "points":
            assert abs(fit.radius - r) <= RTOL * r, v.name


def test_sphere_center_refuses_concyclic_points():
    pts, *_ = circle_points(0, n=5, radius=300.0)
    with pytest.raises(ValueError, match="coplanar"):
        C.classical_fit(pts, "sphere_center")
    # the sphere-and-plane readings still recover the circle: every sphere through it cuts the plane there
    assert np.isfinite(C.classical_fit(pts, "sphere_plane_svd").radius)


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_sum_objective_and_eq1_plane_recover_exact_circle(seed):
    pts, centre, r, _ = circle_points(seed)
    for plane in C.PLANE_METHODS:
        v = C.EqualWeightVariant("t", plane=plane, through="midpoint", objective="sum", radius_weights="equal")
        fit = C.equal_weight_fit(pts, v)
        assert np.linalg.norm(fit.centre - centre) <= RTOL * np.linalg.norm(centre)
        assert abs(fit.radius - r) <= RTOL * r


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_feet_radius_is_the_chord_apothem(seed):
    pts, centre, r, _ = circle_points(seed)
    fit = C.equal_weight_fit(pts, C.EQUAL_WEIGHT_VARIANTS["midpoint_squared_eq6_feet"])
    half = np.linalg.norm(pts[1:] - pts[:-1], axis=-1) / 2
    apothems = np.sqrt(r**2 - half**2)
    assert np.all(np.linalg.norm(fit.line_points - centre, axis=-1) - apothems <= 1e-9 * r)
    assert fit.radius < r


def test_lines_through_first_point_miss_the_centre():
    pts, centre, r, _ = circle_points(3)
    fit = C.equal_weight_fit(pts, "as_printed")
    assert np.linalg.norm(fit.centre - centre) > 0.01 * r


@settings(max_examples=30, deadline=None)
@given(seeds, seeds)
def test_rigid_motion_invariance(seed, seed2):
    rng = np.random.default_rng(seed2)
    pts = circle_points(seed)[0] + rng.normal(scale=2.0, size=(4, 3))
    q = random_rotation(rng)
    t = rng.uniform(-1e4, 1e4, 3)
    moved = pts @ q.T + t
    # the sphere of four nearly coplanar points is ill-conditioned: looser tolerance for the sphere
    # reading (the free sphere of 'sphere_center' is too ill-conditioned to test this way)
    for v in ["sphere_plane_svd", "kasa_plane", "geometric_plane", "circumcircle_first3"]:
        tol = 1e-6 if v.startswith("sphere") else 1e-8
        a, b = C.classical_fit(pts, v), C.classical_fit(moved, v)
        assert np.allclose(a.centre @ q.T + t, b.centre, rtol=0, atol=tol * 10 * (1 + abs(a.radius))), v
        assert np.isclose(a.radius, b.radius, rtol=tol), v
    for name in ["geometric", "midpoint_squared_eq6", "midpoint_squared_eq6_feet"]:
        a, b = C.equal_weight_fit(pts, name), C.equal_weight_fit(moved, name)
        assert np.allclose(a.centre @ q.T + t, b.centre, rtol=0, atol=1e-7 * (1 + abs(a.radius))), name
        assert np.isclose(a.radius, b.radius, rtol=1e-9), name
        assert np.allclose(a.distances, b.distances, rtol=1e-6, atol=1e-9)


def test_batch_axes_lead():
    batch = np.stack([np.stack([circle_points(10 * i + j)[0] for j in range(3)]) for i in range(2)])
    assert batch.shape == (2, 3, 4, 3)
    fit = C.equal_weight_fit(batch, "midpoint_squared_eq6")
    assert fit.centre.shape == (2, 3, 3) and fit.radius.shape == (2, 3)
    assert fit.line_points.shape == (2, 3, 3, 3) and fit.weights.shape == (2, 3, 3)
    single = C.equal_weight_fit(batch[1, 2], "midpoint_squared_eq6")
    assert np.allclose(fit.centre[1, 2], single.centre, rtol=1e-12)
    cf = C.classical_fit(batch, "sphere_plane_eq1")
    assert cf.centre.shape == (2, 3, 3)
    pt, n = C.fit_plane(batch, "eq1")
    assert pt.shape == (2, 3, 3) and np.allclose(np.linalg.norm(n, axis=-1), 1)
    m = C.meeting_point(fit.line_points, fit.directions, objective="sum")
    assert m.shape == (2, 3, 3)


def test_fit_plane_methods_agree_on_exact_plane_and_eq1_rejects_origin():
    pts, centre, r, normal = circle_points(5)
    for method in C.PLANE_METHODS:
        p, n = C.fit_plane(pts, method)
        assert abs(abs(n @ normal) - 1) < 1e-12
        assert abs((pts - p) @ n).max() < 1e-9 * np.abs(pts).max()
    through_origin = pts - centre  # plane through the origin
    with pytest.raises(ValueError, match="origin"):
        C.fit_plane(through_origin, "eq1")
    C.fit_plane(through_origin, "svd")


def test_bisectors_are_perpendicular_in_plane_and_through_midpoints():
    pts, centre, r, normal = circle_points(7, n=5)
    p, d = C.bisectors(pts, normal)
    chords = pts[1:] - pts[:-1]
    assert p.shape == (4, 3) and d.shape == (4, 3)
    assert np.allclose(np.einsum("ij,ij->i", d, chords), 0, atol=1e-9)
    assert np.allclose(d @ normal, 0, atol=1e-12)
    assert np.allclose(np.linalg.norm(d, axis=-1), 1)
    assert np.allclose(C.line_distances(centre, p, d), 0, atol=1e-9 * r)
    p1, _ = C.bisectors(pts, normal, "first_point")
    assert np.array_equal(p1, pts[:-1])


def test_line_distances_cancellation_safe():
    # a point 1e-6 mm off a line 1e8 mm away along the line: the naive formula loses it
    p = np.array([[1e8, 0.0, 0.0]])
    d = np.array([[1.0, 0.0, 0.0]])
    assert np.isclose(C.line_distances(np.array([0.0, 1e-6, 0.0]), p, d)[0], 1e-6, rtol=1e-9)


def test_meeting_point_sum_of_distances_is_a_vertex():
    # three lines in the z = 0 plane forming a triangle; with weights 1, 1, 3 the minimum of the
    # weighted sum of distances lies on line 3 at a vertex
    p = np.array([[0.0, 0, 0], [0, 0, 0], [0, 1, 0]])
    d = np.array([[1.0, 0, 0], [0, 1, 0], [1, -1, 0]])
    w = np.array([1.0, 1.0, 3.0])
    x = C.meeting_point(p, d, w, "sum")
    obj = lambda c: (w * C.line_distances(c, p, d)).sum()  # noqa: E731
    assert abs(C.line_distances(x, p, d)[2]) < 1e-9
    grid = np.stack(np.meshgrid(np.linspace(-1, 2, 61), np.linspace(-1, 2, 61), [0.0]), -1).reshape(-1, 3)
    assert obj(x) <= min(obj(g) for g in grid) + 1e-9
    xs = C.meeting_point(p, d, w, "squared")
    assert obj(x) <= obj(xs)


def test_weighted_radius_equation_7_and_bounds():
    pts = np.array([[10.0, 0, 0], [0, 11, 0], [-12, 0, 0], [0, -13, 0]])
    o = np.zeros(3)
    assert np.isclose(C.weighted_radius(pts, o), (10.5 + 11.5 + 12.5) / 3)
    assert np.isclose(C.weighted_radius(pts, o, [1, 0, 0]), 10.5)
    assert np.isclose(C.weighted_radius(pts, o, [2, 0, 2]), 11.5)  # weights normalised
    w = np.random.default_rng(0).uniform(size=(50, 3))
    r = C.weighted_radius(pts, o, w)
    assert np.all((r >= 10) & (r <= 13))


def test_distance_weights_rules():
    d = np.array([1.0, 2.0, 5.0])
    assert np.allclose(C.distance_weights(d), d / 8)
    assert np.allclose(C.distance_weights(d, "inverse_distance"), (1 / d) / (1 / d).sum())
    assert np.allclose(C.distance_weights(d, "equal"), 1 / 3)
    assert np.allclose(C.distance_weights([0.0, 2.0, 0.0], "inverse_distance"), [0.5, 0, 0.5])
    with pytest.raises(ValueError, match="rule"):
        C.distance_weights(d, "bogus")


def test_circumcircle_matches_fit_of_three_points():
    pts, centre, r, _ = circle_points(11, n=3)
    c, rad, n = C.circumcircle(pts)
    assert np.linalg.norm(c - centre) < 1e-9 * np.linalg.norm(centre) and abs(rad - r) < 1e-9 * r


BAD = {
    "two points": (np.zeros((2, 3)), "at least 3"),
    "NaN": (np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0], [0, 2, 0]]), "NaN"),
    "wrong shape": (np.zeros((4, 2)), "3 coordinates"),
    "collinear": (np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3.0]]), "collinear"),
    "repeated": (np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0.0]]), "repeated"),
    "not numeric": ([["a", "b", "c"]] * 4, "numeric"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_raises_value_error(case):
    pts, msg = BAD[case]
    for call in (lambda: C.fit_plane(pts), lambda: C.classical_fit(pts, "kasa_plane"),
                 lambda: C.equal_weight_fit(pts), lambda: C.classical_fit(pts, "circumcircle_first3")):
        with pytest.raises(ValueError, match=msg):
            call()


def test_bad_options_raise_value_error():
    pts = circle_points(1)[0]
    with pytest.raises(ValueError, match="variant"):
        C.classical_fit(pts, "nope")
    with pytest.raises(ValueError, match="variant"):
        C.equal_weight_fit(pts, "nope")
    with pytest.raises(ValueError, match="method"):
        C.fit_plane(pts, "lsq")
    with pytest.raises(ValueError, match="through"):
        C.bisectors(pts, [0, 0, 1.0], "centre")
    with pytest.raises(ValueError, match="objective"):
        C.meeting_point(pts[:2], pts[:2], objective="max")
    with pytest.raises(ValueError, match="parallel"):
        C.meeting_point(np.array([[0, 0, 0], [0, 1, 0.0]]), np.array([[1, 0, 0], [2, 0, 0.0]]))
    with pytest.raises(ValueError, match="weights"):
        C.meeting_point(pts[:3], np.eye(3), weights=[1, -1, 1])
    with pytest.raises(ValueError, match="weights"):
        C.weighted_radius(pts, pts[0], [1, 2])
    with pytest.raises(ValueError, match="radius_from"):
        C.EqualWeightVariant("x", radius_from="centre")


def test_agrees_with_the_derived_equations():
    """The float bisectors (eq. 3) and line distances (eqs. 4-5) against the SymPy derivations."""
    sp = pytest.importorskip("sympy")
    from rotref.symbolic import bisector, distance

    direction = sp.lambdify(bisector.A_PT.T.tolist()[0] + bisector.B_PT.T.tolist()[0]
                            + bisector.NORMAL.T.tolist()[0], list(bisector.derived_direction()), "numpy")
    dist_of = sp.lambdify((distance.px, distance.py, distance.pz, distance.lx, distance.ly, distance.lz,
                           distance.m, distance.n, distance.p), distance.derived_distance(), "numpy")
    pts, centre, r, normal = circle_points(21, n=5)
    pts = pts + np.random.default_rng(2).normal(scale=1.0, size=pts.shape)
    _, n = C.fit_plane(pts)
    p, d = C.bisectors(pts, n)
    a, b = pts[:-1], pts[1:]
    g = np.stack(np.broadcast_arrays(*direction(*a.T, *b.T, *np.broadcast_to(n, a.shape).T)), axis=-1)
    assert np.allclose(g / np.linalg.norm(g, axis=-1, keepdims=True), d, rtol=0, atol=1e-12)
    o = centre + 3.0
    dist = dist_of(*np.broadcast_to(o, p.shape).T, *p.T, *d.T)
    assert np.allclose(dist, C.line_distances(o, p, d), rtol=1e-12)


@settings(max_examples=15, deadline=None)
@given(seeds)
def test_sum_objective_reaches_the_minimum(seed):
    """The 'sum' meeting point is not beaten by a derivative-free search started around it."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    pts = circle_points(seed, radius=150.0, offset=300.0)[0] + rng.normal(scale=1.0, size=(4, 3))
    _, n = C.fit_plane(pts)
    p, d = C.bisectors(pts, n)
    w = rng.uniform(0.2, 1.0, 3)
    x = C.meeting_point(p, d, w, "sum")
    f = lambda c: float((w * C.line_distances(c, p, d)).sum())  # noqa: E731
    best = min(minimize(f, x + rng.normal(scale=0.5, size=3), method="Nelder-Mead",
                        options=dict(xatol=1e-10, fatol=1e-13, maxiter=20000, maxfev=40000)).fun
               for _ in range(3))
    assert f(x) <= best * (1 + 1e-6) + 1e-9  # accuracy stated in meeting_point's docstring

"""rotref.estimators: exact recovery, batch shapes, per-member degeneracy, agreement with references."""

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings, strategies as st

from rotref import circle as C
from rotref import estimators as E
from rotref.bench import loop_fit_geometric
from rotref.crb import arc_angles, sample_arc_points
from rotref.paper import table

# paper_sphere_plane is undetermined on exactly coplanar points (tested separately)
EXACT = [k for k in E.ESTIMATORS if k != "paper_sphere_plane"]
IN_PLANE = ["kasa", "pratt", "taubin", "hyper", "geometric"]


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def circles(seed, batch, n, radius, span, sigma=0.0, offset=1e3):
    """Batch of points on circles with random centres and planes (one geometry per member)."""
    rng = np.random.default_rng(seed)
    q = np.stack([random_rotation(rng) for _ in range(batch)])
    centre = rng.uniform(-offset, offset, (batch, 3))
    t = np.linspace(0.0, span, n)[None, :] + rng.uniform(0, 2 * np.pi, (batch, 1))
    pts = centre[:, None, :] + radius * (np.cos(t)[..., None] * q[:, None, 0, :]
                                         + np.sin(t)[..., None] * q[:, None, 1, :])
    return pts + sigma * rng.normal(size=pts.shape), centre


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(3, 10), st.floats(1.0, 5000.0), st.floats(0.3, 6.0))
def test_exact_circles_recovered(seed, n, radius, span):
    pts, centre = circles(seed, 6, n, radius, span)
    for name in EXACT:
        c, r, why = E.ESTIMATORS[name](pts)
        assert list(why) == [""] * 6, name
        np.testing.assert_allclose(r, radius, rtol=1e-7, err_msg=name)
        np.testing.assert_allclose(c, centre, atol=1e-7 * (radius + 1e3), err_msg=name)


def test_sphere_plane_needs_four_non_coplanar_points():
    pts, _ = circles(1, 3, 4, 100.0, 2.0)
    _, r, why = E.paper_sphere_plane(pts)
    assert set(why) == {"sphere undetermined"} and np.all(np.isnan(r))
    _, r, why = E.paper_sphere_plane(pts[:, :3])
    assert set(why) == {"sphere undetermined"}
    noisy, _ = circles(1, 3, 4, 100.0, 2.0, sigma=0.5)
    c, r, why = E.paper_sphere_plane(noisy)
    ref = [C.classical_fit(p, "sphere_plane_svd") for p in noisy]
    np.testing.assert_allclose(r, [f.radius for f in ref], rtol=1e-8)
    np.testing.assert_allclose(c, np.stack([f.centre for f in ref]), rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize("name", list(E.ESTIMATORS))
def test_leading_batch_axes_and_single_member(name):
    pts, _ = circles(3, 6, 5, 50.0, 1.5, sigma=0.1)
    c, r, why = E.ESTIMATORS[name](pts.reshape(2, 3, 5, 3))
    assert c.shape == (2, 3, 3) and r.shape == (2, 3) and why.shape == (2, 3)
    c1, r1, _ = E.ESTIMATORS[name](pts[0])
    assert c1.shape == (3,) and r1.shape == ()
    # the sums of a lone member may round in another order than in a batch; the iterative fit
    # stops within its step tolerance (1e-10 of the scale), so it agrees to that, the others to 1e-12
    np.testing.assert_allclose(r1, r.reshape(-1)[0], rtol=1e-9 if name == "geometric" else 1e-12)


@pytest.mark.parametrize("name", list(E.ESTIMATORS))
def test_degenerate_members_flagged_not_fatal(name):
    pts, _ = circles(4, 4, 4, 80.0, 1.5, sigma=0.2)
    pts[1] = np.linspace([0.0, 0, 0], [3.0, 1, 2], 4)        # collinear
    pts[2, 1] = pts[2, 0]                                     # repeated point
    c, r, why = E.ESTIMATORS[name](pts)
    assert why[1] == "collinear points" and why[2] == "repeated points"
    assert np.all(np.isnan(r[1:3])) and np.all(np.isnan(c[1:3]))
    assert why[0] == "" and why[3] == "" and np.all(np.isfinite(r[[0, 3]]))
    assert set(why) <= set(E.REASONS)


@pytest.mark.parametrize("bad, msg", [
    (np.zeros((4, 2)), "3 coordinates"), (np.zeros(3), "shape"), (np.zeros((2, 3)), "at least 3"),
    (np.full((4, 3), np.nan), "NaN"), ("abc", "numeric"),
])
def test_bad_input_raises(bad, msg):
    for f in E.ESTIMATORS.values():
        with pytest.raises(ValueError, match=msg):
            f(bad)


@pytest.mark.parametrize("tab", [9, 12])
def test_paper_estimators_agree_with_rotref_circle(tab):
    pts = table(tab).loc[:, ["X (mm)", "Y (mm)", "Z (mm)"]].to_numpy()
    pairs = [("paper_classical", C.classical_fit(pts, "circumcircle_first3")),
             ("paper_sphere_plane", C.classical_fit(pts, "sphere_plane_svd")),
             ("paper_equal_weight", C.equal_weight_fit(pts, "geometric")),
             ("paper_equal_weight_eq6", C.equal_weight_fit(pts, "midpoint_squared_eq6")),
             ("kasa", C.classical_fit(pts, "kasa_plane")),
             ("geometric", C.classical_fit(pts, "geometric_plane"))]
    for name, ref in pairs:
        c, r, why = E.ESTIMATORS[name](pts[None])
        assert why[0] == ""
        np.testing.assert_allclose(r[0], ref.radius, rtol=1e-9, err_msg=name)
        np.testing.assert_allclose(c[0], ref.centre, rtol=1e-10, atol=1e-8, err_msg=name)


def test_batch_equals_rotref_circle_on_noisy_batch():
    pts, _ = circles(5, 50, 6, 300.0, 1.2, sigma=2.0)
    c, r, _ = E.paper_equal_weight(pts)
    ref = C.equal_weight_fit(pts, "geometric")
    np.testing.assert_allclose(r, ref.radius, rtol=1e-9)
    np.testing.assert_allclose(c, ref.centre, rtol=1e-9, atol=1e-7)


def test_geometric_matches_scipy_least_squares():
    pts, _ = circles(6, 25, 5, 125.0, 1.0, sigma=2.0)
    c, r, why = E.geometric(pts)
    ref = [loop_fit_geometric(p) for p in pts]
    assert set(why) == {""}
    # scipy stops at its default xtol/ftol = 1e-8; ours goes further, so compare costs and loosely values
    np.testing.assert_allclose(r, [x[1] for x in ref], rtol=1e-5)
    np.testing.assert_allclose(c, np.stack([x[0] for x in ref]), atol=1e-2)

    def cost(p, centre, radius):
        _, normal, _ = E.fit_plane(p)
        rel = p - centre
        in_plane = rel - np.outer(rel @ normal, normal)
        return np.sum((np.linalg.norm(in_plane, axis=1) - radius) ** 2)

    for k in range(len(pts)):
        assert cost(pts[k], c[k], r[k]) <= cost(pts[k], *ref[k]) * (1 + 1e-10)


def _reference_algebraic(q, kind):
    """Direct generalised eigenproblem M a = eta N a (scipy), smallest non-negative finite eta."""
    x, y = q[:, 0], q[:, 1]
    z = x * x + y * y
    zm = np.stack([z, x, y, np.ones_like(x)], axis=1)
    m = zm.T @ zm / len(x)
    mz, mx, my = z.mean(), x.mean(), y.mean()
    if kind == "pratt":
        n = np.array([[0, 0, 0, -2], [0, 1, 0, 0], [0, 0, 1, 0], [-2, 0, 0, 0.0]])
    elif kind == "taubin":
        n = np.array([[4 * mz, 2 * mx, 2 * my, 0], [2 * mx, 1, 0, 0], [2 * my, 0, 1, 0], [0, 0, 0, 0.0]])
    else:
        n = np.array([[8 * mz, 4 * mx, 4 * my, 2], [4 * mx, 1, 0, 0], [4 * my, 0, 1, 0], [2, 0, 0, 0.0]])
    eta, vec = scipy.linalg.eig(m, n)
    eta = np.real(eta)
    ok = np.isfinite(eta) & (eta > -1e-12)
    a = np.real(vec[:, np.flatnonzero(ok)[np.argmin(eta[ok])]])
    centre = -a[1:3] / (2 * a[0])
    return centre, np.sqrt(a[1] ** 2 + a[2] ** 2 - 4 * a[0] * a[3]) / (2 * abs(a[0]))


@pytest.mark.parametrize("kind", ["pratt", "taubin", "hyper"])
def test_algebraic_fits_match_generalised_eigenproblem(kind):
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 1.5, 6)
    q = np.stack([3 + 10 * np.cos(t), -2 + 10 * np.sin(t)], axis=-1) + 0.3 * rng.normal(size=(20, 6, 2))
    c, r, why = E.circle_2d(q, kind)
    for k in range(20):
        cr, rr = _reference_algebraic(q[k], kind)
        np.testing.assert_allclose(r[k], rr, rtol=1e-8)
        np.testing.assert_allclose(c[k], cr, rtol=1e-8, atol=1e-8)


def test_algebraic_fits_differ_from_each_other_on_noisy_data():
    rng = np.random.default_rng(8)
    t = np.linspace(0.0, 1.0, 5)
    q = np.stack([10 * np.cos(t), 10 * np.sin(t)], axis=-1) + 0.5 * rng.normal(size=(10, 5, 2))
    radii = {k: E.circle_2d(q, k)[1] for k in IN_PLANE}
    for a in IN_PLANE:
        for b in IN_PLANE:
            if a < b:
                assert np.max(np.abs(radii[a] - radii[b])) > 1e-6, (a, b)


def test_short_arc_bias_order():
    """Kasa shrinks the radius on short arcs; Hyper removes the essential bias (Al-Sharadqah & Chernov)."""
    rng = np.random.default_rng(9)
    pts = sample_arc_points(100.0, arc_angles(np.radians(60), 8), 1.0, 4000, rng)
    bias = {k: np.nanmedian(E.ESTIMATORS[k](pts)[1]) - 100.0 for k in ("kasa", "hyper", "geometric")}
    assert bias["kasa"] < -1.0
    assert abs(bias["hyper"]) < abs(bias["kasa"]) / 3


def test_fit_plane_and_round_trip():
    pts, _ = circles(10, 8, 5, 40.0, 2.0, sigma=0.5)
    centroid, normal, basis = E.fit_plane(pts)
    ref = np.linalg.svd(pts - pts.mean(axis=1, keepdims=True))[2][:, -1]
    np.testing.assert_allclose(np.abs(np.einsum("bi,bi->b", normal, ref)), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("bki,bi->bk", basis, normal), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("bki,bli->bkl", basis, basis), np.broadcast_to(np.eye(2), (8, 2, 2)),
                               atol=1e-12)
    uv = E.to_plane(pts, centroid, basis)
    back = E.from_plane(uv[:, :1], centroid, basis)[:, 0]
    off = pts[:, 0] - back
    np.testing.assert_allclose(np.cross(off, normal), 0.0, atol=1e-9)


def test_bisector_meeting_point_weights_and_normal():
    pts, centre = circles(11, 5, 5, 60.0, 2.0)
    o, singular = E.bisector_meeting_point(pts, weights=np.full((5, 4), 0.25))
    assert not singular.any()
    np.testing.assert_allclose(o, centre, atol=1e-8)
    _, normal, _ = E.fit_plane(pts)
    o2, _ = E.bisector_meeting_point(pts, normal=normal)
    np.testing.assert_allclose(o2, centre, atol=1e-8)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_rigid_motion_equivariance(seed):
    pts, _ = circles(seed, 4, 6, 90.0, 1.8, sigma=1.0)
    rng = np.random.default_rng(seed + 1)
    q = random_rotation(rng)
    shift = rng.uniform(-500, 500, 3)
    moved = pts @ q.T + shift
    for name in E.ESTIMATORS:
        c, r, _ = E.ESTIMATORS[name](pts)
        c2, r2, _ = E.ESTIMATORS[name](moved)
        np.testing.assert_allclose(r2, r, rtol=1e-7, err_msg=name)
        np.testing.assert_allclose(c2, c @ q.T + shift, atol=1e-6 * 600, err_msg=name)


def test_paper_weighted_wrapper_runs_per_member():
    from rotref.crb import paper_geometry
    from rotref.weighting import printed_inputs

    values, _, unpack = printed_inputs("verification")
    pts9, _, cameras, distortion = unpack(values)
    g = paper_geometry(pts9, 125.0)
    rng = np.random.default_rng(12)
    pts = sample_arc_points(125.0, g["angles"], 0.5, 4, rng, g["centre"], g["normal"], g["e1"])
    pts[2, 1] = pts[2, 0]  # a degenerate member is reported, not fatal
    img = E.measured_images(pts, cameras, distortion)
    assert img.shape == (4, 2, 4, 2)
    c, r, why = E.paper_weighted(pts, img, cameras, distortion)
    assert why[2] == "repeated points" and np.isnan(r[2])
    ok = [0, 1, 3]
    assert all(why[k] == "" for k in ok)
    _, r_eq, _ = E.paper_equal_weight(pts)
    # weighted and equal-weight radii differ only by the reweighting of three bisectors
    np.testing.assert_allclose(r[ok], r_eq[ok], atol=3.0)
    # noise-free points: every reading returns the true circle
    clean = sample_arc_points(125.0, g["angles"], 1e-9, 1, rng, g["centre"], g["normal"], g["e1"])
    c0, r0, _ = E.paper_weighted(clean, E.measured_images(clean, cameras, distortion), cameras, distortion)
    np.testing.assert_allclose(r0, 125.0, atol=1e-6)
    np.testing.assert_allclose(c0[0], g["centre"], atol=1e-6)


@pytest.mark.parametrize("kind", ["pratt", "hyper"])
def test_pratt_hyper_moment_path_matches_svd_path(kind):
    """Pratt and Hyper take the moments (Newton on the characteristic polynomial) on well-spread sets
    and the SVD of the design matrix elsewhere; where the moment path is taken both give the same
    circle to 1e-12 (normalised units), and short arcs are left to the SVD path."""
    from rotref.fits import inplane as IP

    rng = np.random.default_rng(12)
    for span, sigma, want_moments in ((1.5, 0.3, True), (3.0, 0.05, True), (0.05, 0.01, False)):
        t = np.linspace(0.0, span, 7)
        q = np.stack([3 + 10 * np.cos(t), -2 + 10 * np.sin(t)], axis=-1) + sigma * rng.normal(size=(50, 7, 2))
        qx, qy, _, _ = IP._normalise_2d(np.ascontiguousarray(q[..., 0].T), np.ascontiguousarray(q[..., 1].T))
        *_, ok = IP._algebraic_newton(qx, qy, kind)
        assert ok.all() == want_moments and (ok.any() or not want_moments)
        a = IP._constrained_algebraic(qx, qy, kind)
        b = IP._pratt_hyper_2d(qx, qy, kind)
        for x, y in zip(a[:3], b[:3]):
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-12)
        assert (a[3] == b[3]).all()


@pytest.mark.parametrize("n", [3, 4, 16, 64])
def test_batch_geometric_is_at_the_minimum(n):
    # the batch face (Newton fast path, damped solver for the rest) against the strict face (SVD
    # Gauss-Newton to rounding): both at the minimum to rounding. The damped solver alone stopped up
    # to 5e-7 mm (4e-9 R) short of it on 4 points over 90 degrees at 0.5 mm (grid.csv's bias moved by
    # 8e-9 mm when that was mended), so this fails if the fast path stops early again.
    rng = np.random.default_rng(7)
    pts = np.concatenate([sample_arc_points(125.0, arc_angles(np.radians(span), n), sigma, 300, rng,
                                            centre=(250.0, -40.0, 120.0), normal=(0.1, -0.2, 1.0))
                          for span, sigma in ((90, 0.5), (180, 2.0), (360, 5.0), (60, 1.0))])
    c, r, why = E.geometric(pts)
    ok = why == ""
    assert ok.mean() > 0.95
    ref_c, ref_r, _ = C.geometric_circle(pts[ok])
    np.testing.assert_allclose(r[ok], ref_r, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c[ok], ref_c, rtol=0, atol=1e-9)


def test_batch_geometric_does_not_depend_on_the_chunking():
    from rotref.fits import inplane
    rng = np.random.default_rng(8)
    pts = sample_arc_points(125.0, arc_angles(np.radians(40), 5), 3.0, 9000, rng)   # some members redone
    c, r, why = E.geometric(pts)
    kernel_redo = inplane.in_chunks(inplane._geometric_kernel, np.ascontiguousarray(pts))[3]
    assert 0 < kernel_redo.sum() < len(pts)        # both paths are exercised
    # a member's numbers may differ in the last bits with its place in a chunk (SIMD body or tail),
    # which the damped solver's stopping rule can turn into 1e-9 R: compare within that
    for part in (slice(0, 1), slice(17, 400), slice(4000, 9000)):
        c1, r1, why1 = E.geometric(pts[part])
        np.testing.assert_array_equal(why1, why[part])
        np.testing.assert_allclose(r1, r[part], rtol=1e-8, atol=0)
        np.testing.assert_allclose(c1, c[part], rtol=1e-8, atol=0)

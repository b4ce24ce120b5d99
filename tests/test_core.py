"""The shared geometry core (rotref.circle): one code for the reference and the batch estimators.

Properties over random circles, arcs down to 0.01 degree, exactly collinear and near-collinear sets
and offsets up to 1e4 mm (hypothesis, derandomised in conftest.py); the figures of issue 12 as
fixed cases (rotref.bench.robustness).
"""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from rotref import bench
from rotref import circle as C
from rotref import estimators as E
from rotref.fits.frame import _pairwise_min

R = 125.0
ALL = list(E.ESTIMATORS)
COPLANAR_OK = [k for k in ALL if k != "paper_sphere_plane"]  # the sphere is undetermined on a circle


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def arc(seed, batch, n, span_deg, radius=R, offset=0.0):
    rng = np.random.default_rng(seed)
    q = np.stack([_rotation(rng) for _ in range(batch)])
    centre = rng.uniform(-1.0, 1.0, (batch, 3)) * offset
    t = np.deg2rad(span_deg) * np.linspace(0.0, 1.0, n)[None] + rng.uniform(0, 2 * np.pi, (batch, 1))
    pts = centre[:, None] + radius * (np.cos(t)[..., None] * q[:, None, 0] + np.sin(t)[..., None] * q[:, None, 1])
    return pts, centre


# ----------------------------------------------------------------------------------------------
# the plane frame against an SVD of the centred points


@settings(max_examples=40)
@given(st.integers(0, 2**31 - 1), st.integers(3, 40), st.sampled_from([1.0, 1e-3, 1e-6, 1e-9, 0.0]),
       st.sampled_from([1.0, 1e-4, 1e-8]), st.sampled_from([0.0, 1e2, 1e4]))
def test_plane_frame_matches_svd(seed, n, thin, flat, offset):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(20, n, 3)) * [1.0, thin, thin * flat] @ _rotation(rng).T + offset
    _, sv, vt = np.linalg.svd(pts - pts.mean(axis=1, keepdims=True))
    _, frame, coords, spread2 = C.plane_frame(C.components(pts))
    frame = np.transpose(frame, (2, 0, 1))
    np.testing.assert_allclose(np.einsum("bki,bli->bkl", frame, frame), np.broadcast_to(np.eye(3), (20, 3, 3)),
                               atol=1e-14)
    tol = 1e-12 * sv[:, :1] + 1e-15 * (1 + offset) * np.sqrt(n)
    assert np.all(np.abs(np.sqrt(spread2.T) - sv[:, :3]) <= tol)
    # directions where the spreads are separated agree with the SVD's
    for k in range(3):
        gap = np.min([np.abs(sv[:, k] - sv[:, j]) for j in range(3) if j != k], axis=0)
        sep = gap > 1e-3 * sv[:, 0]
        cos = np.abs(np.einsum("bi,bi->b", frame[:, k], vt[:, k]))
        assert np.all(cos[sep] > 1 - 1e-9)


# ----------------------------------------------------------------------------------------------
# same verdicts, and a degenerate member never fails the batch


@settings(max_examples=30)
@given(st.integers(0, 2**31 - 1), st.integers(3, 24), st.sampled_from([0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3]),
       st.sampled_from([0.0, 1e2, 1e4]))
def test_reference_refuses_what_the_batch_flags(seed, n, side, offset):
    rng = np.random.default_rng(seed)
    b = 8
    t = rng.uniform(-500.0, 500.0, (b, n))
    q = np.stack([_rotation(rng) for _ in range(b)])
    pts = (rng.uniform(-1, 1, (b, 1, 3)) * offset + t[..., None] * q[:, None, 0]
           + side * rng.choice([-1.0, 1.0], (b, n))[..., None] * q[:, None, 1])
    if n > 3:
        pts[0, 2] = pts[0, 0]  # a repeated point
    verdict = C.degeneracy(pts)
    for name in ALL:
        _, r, why = E.ESTIMATORS[name](pts)
        refused = verdict != ""
        assert np.all(why[refused] == verdict[refused]), name
        assert np.all(np.isnan(r[refused]))
    _, _, why = E.paper_equal_weight(pts)
    for k in range(b):  # the per-fit reference refuses exactly these (same words for degeneracy)
        if verdict[k]:
            with pytest.raises(ValueError, match=verdict[k]):
                C.equal_weight_fit(pts[k], "geometric")
            continue
        try:
            C.equal_weight_fit(pts[k], "geometric")
        except ValueError as exc:  # bisectors (nearly) parallel: flagged by the batch too
            assert "parallel" in str(exc) and why[k] == "collinear points"
        else:
            assert why[k] == ""


@pytest.mark.parametrize("name", ALL)
def test_exactly_collinear_sets_flagged_by_every_estimator(name):
    pts = bench.line_sets(0.0, 200, n=5)
    _, r, why = E.ESTIMATORS[name](pts)
    assert set(why) == {"collinear points"} and np.all(np.isnan(r))


@pytest.mark.parametrize("name", ALL)
def test_one_singular_member_of_1000_leaves_999(name):
    pts, centre = bench.arc_sets(60.0, 1000)
    pts = pts + 0.01 * np.random.default_rng(0).normal(size=pts.shape)
    pts[123] = np.linspace([0.0, 0, 0], [3.0, 1, 2], 4)
    c, r, why = E.ESTIMATORS[name](pts)
    assert why[123] == "collinear points"
    good = np.delete(np.arange(1000), 123)
    assert np.all(why[good] == "") and np.all(np.isfinite(r[good]))
    assert np.all(np.linalg.norm(c[good] - centre[good], axis=1) < 0.05 * R)  # 0.01 mm noise


# ----------------------------------------------------------------------------------------------
# accuracy on noise-free data


@settings(max_examples=25)
@given(st.integers(0, 2**31 - 1), st.integers(3, 32), st.floats(1.0, 5000.0), st.floats(1.0, 360.0),
       st.sampled_from([0.0, 1e3, 1e4]))
def test_noise_free_circles_within_1e_6_R(seed, n, radius, span, offset):
    """Arcs of at least 1 degree: every unflagged result within 1e-6 R (centre and radius)."""
    pts, centre = arc(seed, 6, n, min(span, 360.0 * (n - 1) / n), radius, offset)
    for name in COPLANAR_OK:
        c, r, why = E.ESTIMATORS[name](pts)
        ok = why == ""
        assert ok.sum() >= 5 or name == "geometric", (name, why)
        assert np.all(np.linalg.norm(c[ok] - centre[ok], axis=1) <= 1e-6 * radius), name
        assert np.all(np.abs(r[ok] - radius) <= 1e-6 * radius), name


@settings(max_examples=20)
@given(st.integers(0, 2**31 - 1), st.integers(3, 16), st.sampled_from([0.01, 0.03, 0.1, 0.3]),
       st.sampled_from([0.0, 250.0, 1e4]))
# drawn only when other modules are imported first (hypothesis mines the literals of the loaded local
# modules): three of 14 points on 0.01 degree at 1e4 mm, the circumcircle of paper_classical 0.018 mm off
@example(seed=0, n=14, span=0.01, offset=1e4)
def test_short_arcs_within_1e_4_R_or_flagged(seed, n, span, offset):
    pts, centre = arc(seed, 20, n, span, R, offset)
    for name in COPLANAR_OK:
        c, _, why = E.ESTIMATORS[name](pts)
        ok = why == ""
        err = np.linalg.norm(c[ok] - centre[ok], axis=1)
        assert np.all(err <= 1e-4 * R), (name, err.max())


def _exact_circumcentre(p):
    """Circumcentre of three float points in exact rational arithmetic (what the data determine)."""
    a, b, c = ([Fraction(float(x)) for x in q] for q in p)
    u, v = [y - x for x, y in zip(a, b)], [y - x for x, y in zip(a, c)]
    w = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    uu, vv, ww = (sum(x * x for x in q) for q in (u, v, w))
    m = [uu * y - vv * x for x, y in zip(u, v)]
    rel = [m[1] * w[2] - m[2] * w[1], m[2] * w[0] - m[0] * w[2], m[0] * w[1] - m[1] * w[0]]
    return np.array([float(x + r / (2 * ww)) for x, r in zip(a, rel)])


@pytest.mark.parametrize("seed, n, span, offset", [(0, 14, 0.01, 1e4), (1, 16, 0.01, 1e4), (2, 8, 0.03, 1e4),
                                                   (3, 5, 0.01, 250.0), (4, 40, 1.0, 1e4), (5, 4, 60.0, 0.0)])
def test_circumcentre_rounding_bound(seed, n, span, offset):
    """The bound of rotref.circle.circumcentre_rounding_bound exceeds the error of the exact circle
    through the first three (rounded) points; paper_classical flags exactly where it passes
    CIRCUMCENTRE_RTOL, and is otherwise as accurate as the data."""
    pts, centre = arc(seed, 20, n, span, R, offset)
    c, _, why = E.paper_classical(pts)
    _, frame, coords, _ = C.plane_frame(C.components(pts[:, :3]))
    u = (coords[0][1] - coords[0][0], coords[1][1] - coords[1][0])
    v = (coords[0][2] - coords[0][0], coords[1][2] - coords[1][0])
    bound = C.circumcentre_rounding_bound(u, v, np.abs(pts[:, :3]).max(axis=(1, 2)))
    exact_err = np.array([np.linalg.norm(_exact_circumcentre(p[:3]) - t) for p, t in zip(pts, centre)]) / R
    assert np.all(exact_err <= bound)
    np.testing.assert_array_equal(why == "nearly collinear points", bound > C.CIRCUMCENTRE_RTOL)
    ok = why == ""
    assert np.all(np.linalg.norm(c[ok] - centre[ok], axis=1) <= R * (bound[ok] + 1e-12))
    if (seed, n) == (0, 14):  # the case of the ordering failure: the data themselves miss 1e-4 R
        assert exact_err.max() > 1e-4 and not ok.any()


def test_acceptance_figures_of_issue_12():
    """Noise-free 0.01-degree arcs of R = 125 mm: every unflagged centre within 1e-4 R; exactly
    collinear sets (and those at 1e-12 mm) flagged; near-collinear sets the reference refuses
    flagged with its reason; a singular member leaves the rest fitted."""
    fig = bench.robustness(300)
    for name, res in fig.items():
        for span in ("1", "0.1", "0.01"):
            assert res[f"arc {span} deg"]["unflagged_off_1e-4_R"] == 0, name
        for off in ("0", "1e-12"):
            assert res[f"line offset {off} mm"]["unflagged"] == 0, name
        for off in ("0", "1e-12", "1e-06"):
            line = res[f"line offset {off} mm"]
            assert line["flagged_with_same_reason"] == line["refused_by_reference"], name
        assert res["one singular member"]["fitted"] == 299, name
    # the reference's accuracy at 0.01 degree, and the estimators within a small factor of it
    pts, centre = bench.arc_sets(0.01, 100)
    ref = np.stack([C.classical_fit(p, "kasa_plane").centre for p in pts])
    ref_err = np.linalg.norm(ref - centre, axis=1).max()
    for name in ("kasa", "paper_equal_weight", "taubin"):
        c, _, _ = E.ESTIMATORS[name](pts)
        assert np.linalg.norm(c - centre, axis=1).max() <= 10 * ref_err, name


# ----------------------------------------------------------------------------------------------
# one code: the batch paths are the reference's


def test_equal_weight_batch_is_the_reference():
    pts, _ = arc(5, 30, 6, 80.0, R, 1e3)
    pts = pts + 0.3 * np.random.default_rng(1).normal(size=pts.shape)
    c, r, _ = E.paper_equal_weight(pts)
    ref = C.equal_weight_fit(pts, "geometric")
    np.testing.assert_allclose(c, ref.centre, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r, ref.radius, rtol=1e-12)
    c6, r6, _ = E.paper_equal_weight_eq6(pts)
    ref6 = C.equal_weight_fit(pts, "midpoint_squared_eq6")
    np.testing.assert_allclose(r6, ref6.radius, rtol=1e-11)
    # and the generic 3D meeting point of the same lines agrees with the in-plane closed form
    lp, ld = C.bisectors(pts, ref.normal)
    np.testing.assert_allclose(C.meeting_point(lp, ld), ref.centre, atol=1e-8)


def test_degeneracy_is_linear_beyond_16_points():
    """Beyond 16 points the repeated-point verdict comes from sorted gaps; it agrees with the
    all-pairs comparison, also when the repeated points are far apart in the order."""
    pts, _ = arc(7, 50, 64, 300.0)
    pts[3, 40] = pts[3, 2]
    pts[4, 63] = pts[4, 0] + 1e-12
    pts[5, 10] = pts[5, 11] + 1e-6  # close but not repeated at rtol 1e-9 of 125 mm
    got = C.degeneracy(pts)
    pair = _pairwise_min(C.components(pts))
    scale = np.linalg.norm(pts - pts.mean(axis=1, keepdims=True), axis=-1).max(axis=1)
    expect = np.where(pair <= 1e-9 * scale, "repeated points", "")
    assert list(got) == list(expect)
    assert got[3] == got[4] == "repeated points" and got[5] == ""


@pytest.mark.parametrize("spectrum", [(1.0, 0.5, 1e-3), (1.0, 1.0 - 1e-9, 1e-4), (1.0, 1.0, 0.0), (1.0, 0.04, 1e-5),
                                      (1.0, 0.01, 0.00999), (1.0, 0.5, 0.49995), (1.0, 0.5, 0.5 * (1 - 1e-8)),
                                      (1.0, 1e-3, 5e-4), (1.0, 1e-6, 1e-9)])
def test_plane_frame_normal_to_rounding_near_degenerate_scatter(spectrum):
    """The plane frame's normal (closed form, or Jacobi where the two smallest eigenvalues are close,
    refined on short arcs) is as accurate as the data allow: within a small multiple of
    ``eps * lambda_1 / (lambda_2 - lambda_3)`` of the 40-digit eigenvector of the points' scatter, also
    for near-equal eigenvalues (a disk, a near-double smallest pair)."""
    import mpmath

    from rotref.fits.frame import components, plane_frame

    mpmath.mp.dps = 40
    rng = np.random.default_rng(11)
    sets = []
    for _ in range(12):
        z = np.linalg.qr(np.column_stack([np.ones(8), rng.normal(size=(8, 3))]))[0][:, 1:]  # zero-mean columns
        q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        sets.append(300.0 * (z * np.sqrt(spectrum)) @ q.T + rng.uniform(-500, 500, 3))
    pts = np.array(sets)
    _, frame, _, _ = plane_frame(components(pts))
    lam1, lam2, lam3 = spectrum
    bound = 1e-16 * lam1 / max(lam2 - lam3, 1e-300) + 1e-16
    for k, p in enumerate(pts):
        m = mpmath.matrix(p.tolist())
        c = [sum(m[i, j] for i in range(8)) / 8 for j in range(3)]
        d = [[m[i, j] - c[j] for j in range(3)] for i in range(8)]
        s = mpmath.matrix(3, 3)
        for a in range(3):
            for b in range(3):
                s[a, b] = sum(d[i][a] * d[i][b] for i in range(8))
        e, v = mpmath.eigsy(s)
        j = min(range(3), key=lambda i: e[i])
        ref = np.array([float(v[i, j]) for i in range(3)])
        got = frame[2, :, k]
        err = min(np.linalg.norm(got - ref), np.linalg.norm(got + ref))
        assert err <= 20 * bound, (spectrum, err, bound)

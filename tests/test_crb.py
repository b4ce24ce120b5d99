"""rotref.crb: the reduced Fisher information (Schur complement, SymPy), and the bound against Monte Carlo."""

import numpy as np
import pytest

from rotref import crb
from rotref import estimators as E


def test_reduced_information_is_schur_complement_numeric():
    rng = np.random.default_rng(0)
    for n in (3, 4, 7):
        phi = np.sort(rng.uniform(0, 3, n))
        full = crb.full_fisher_information(80.0, phi, 0.7)
        a, b, d = full[:3, :3], full[:3, 3:], full[3:, 3:]
        schur = a - b @ np.linalg.solve(d, b.T)
        np.testing.assert_allclose(crb.fisher_information(80.0, phi, 0.7), schur, rtol=1e-10, atol=1e-12)


def test_per_point_sigma():
    phi = np.array([0.0, 0.4, 1.1, 1.5])
    sig = np.array([0.5, 1.0, 2.0, 1.0])
    full = crb.full_fisher_information(40.0, phi, sig)
    a, b, d = full[:3, :3], full[:3, 3:], full[3:, 3:]
    np.testing.assert_allclose(crb.fisher_information(40.0, phi, sig), a - b @ np.linalg.solve(d, b.T),
                               rtol=1e-10, atol=1e-12)
    same = crb.circle_crb(40.0, phi, np.full(4, 0.7))
    np.testing.assert_allclose(same.radius_var, crb.circle_crb(40.0, phi, 0.7).radius_var, rtol=1e-12)
    pts = crb.sample_arc_points(40.0, phi, sig, 20000, np.random.default_rng(1))
    clean = crb.sample_arc_points(40.0, phi, 1e-300, 1, np.random.default_rng(1))[0]
    np.testing.assert_allclose((pts - clean).std(axis=(0, 2)), sig, rtol=0.03)


def test_reduced_information_symbolic():
    """Derive the Schur complement with SymPy (test-time only) and compare it entry by entry."""
    sp = pytest.importorskip("sympy")
    n = 3
    a, b, r, s = sp.symbols("a b R sigma", positive=True)
    phis = sp.symbols(f"phi1:{n + 1}", real=True)
    params = [a, b, r, *phis]
    model = []
    for p in phis:
        model += [a + r * sp.cos(p), b + r * sp.sin(p)]
    jac = sp.Matrix(model).jacobian(params)
    fisher = (jac.T * jac) / s**2
    A, B, D = fisher[:3, :3], fisher[:3, 3:], fisher[3:, 3:]
    schur = sp.simplify(A - B * D.inv() * B.T)
    w = [sp.Matrix([sp.cos(p), sp.sin(p), 1]) for p in phis]
    expected = sum((v * v.T for v in w), sp.zeros(3, 3)) / s**2
    assert sp.simplify(schur - expected) == sp.zeros(3, 3)
    values = {a: 1.0, b: 2.0, r: 50.0, s: 0.3, phis[0]: 0.1, phis[1]: 0.9, phis[2]: 1.7}
    num = np.array(expected.subs(values).evalf(), dtype=float)
    np.testing.assert_allclose(crb.fisher_information(50.0, [0.1, 0.9, 1.7], 0.3), num, rtol=1e-12)


def test_full_circle_closed_form():
    # n equally spaced points round the whole circle: var(R) = sigma^2 / n, var(a) = var(b) = 2 sigma^2 / n
    b = crb.circle_crb(10.0, crb.arc_angles(2 * np.pi, 8), 0.5)
    np.testing.assert_allclose(b.radius_var, 0.25 / 8, rtol=1e-12)
    np.testing.assert_allclose(b.centre_var, 2 * 2 * 0.25 / 8, rtol=1e-12)
    np.testing.assert_allclose(b.normal_var, 0.25 / 8, rtol=1e-12)


def test_bound_grows_for_short_arcs_and_scales_with_sigma():
    v = [float(crb.circle_crb(100.0, crb.arc_angles(np.radians(s), 4), 1.0).radius_var) for s in (30, 90, 180)]
    assert v[0] > v[1] > v[2]
    b1 = crb.circle_crb(100.0, crb.arc_angles(1.0, 5), 1.0)
    b2 = crb.circle_crb(100.0, crb.arc_angles(1.0, 5), 3.0)
    np.testing.assert_allclose(b2.radius_var, 9 * b1.radius_var, rtol=1e-12)


@pytest.mark.parametrize("span_deg, n", [(90, 4), (60, 6), (180, 3)])
def test_monte_carlo_geometric_fit_attains_bound(span_deg, n):
    """At small noise the geometric (ML) fit's radius RMSE and 3D centre RMS error match the CRB."""
    rng = np.random.default_rng(span_deg * 10 + n)
    phi = crb.arc_angles(np.radians(span_deg), n)
    sigma, radius, trials = 0.02, 125.0, 3000
    centre = np.array([250.0, -40.0, 120.0])
    pts = crb.sample_arc_points(radius, phi, sigma, trials, rng, centre=centre, normal=(0.3, -0.1, 1.0))
    c, r, why = E.geometric(pts)
    assert set(why) == {""}
    bound = crb.circle_crb(radius, phi, sigma)
    eff_r = np.sqrt(np.mean((r - radius) ** 2) / bound.radius_var)
    eff_c = np.sqrt(np.mean(np.sum((c - centre) ** 2, axis=1)) / bound.centre_var_3d)
    # Monte Carlo standard error of an RMSE ratio from 3000 draws is about 1.3 %
    assert 0.94 < eff_r < 1.06
    assert 0.94 < eff_c < 1.06


def test_chord_angles_inverts_sampling():
    phi = np.array([0.0, 0.3, 0.7, 1.2])
    pts = crb.sample_arc_points(55.0, phi, 1e-12, 1, np.random.default_rng(0))[0]
    np.testing.assert_allclose(crb.chord_angles(pts, 55.0), phi, atol=1e-9)
    with pytest.raises(ValueError, match="diameter"):
        crb.chord_angles(pts, 1.0)


def test_error_summary():
    est = np.array([1.0, 3.0, np.nan, 2.0, 2.0])
    s = crb.error_summary(est, 2.0, crb_std=0.5, trim=0.25)
    assert s["failures"] == pytest.approx(0.2)
    assert s["bias"] == pytest.approx(0.0)
    assert s["rmse"] == pytest.approx(np.sqrt(0.5))
    assert s["median_abs"] == pytest.approx(0.5)
    assert s["trimmed_rmse"] == pytest.approx(np.sqrt(1 / 3))
    assert s["efficiency"] == pytest.approx(np.sqrt(0.5) / 0.5)
    assert all(isinstance(v, float) for v in s.values())


@pytest.mark.parametrize("call, msg", [
    (lambda: crb.circle_crb(-1.0, [0, 1, 2], 1.0), "radius"),
    (lambda: crb.circle_crb(1.0, [0, 1], 1.0), "n >= 3"),
    (lambda: crb.circle_crb(1.0, [0, 1, 2], 0.0), "sigma"),
    (lambda: crb.circle_crb(1.0, [0, 0, 0], 1.0), "singular"),
    (lambda: crb.circle_crb(1.0, [0, 1, 2], 1.0, dim=4), "dim"),
    (lambda: crb.arc_angles(0.0, 4), "span"),
])
def test_bad_input(call, msg):
    with pytest.raises(ValueError, match=msg):
        call()


def test_paper_geometry_and_monte_carlo_rows():
    from rotref.paper import table

    pts = table(9).loc[:, ["X (mm)", "Y (mm)", "Z (mm)"]].to_numpy()
    g = crb.paper_geometry(pts, 125.0)
    assert g["angles"][0] == 0 and np.all(np.diff(g["angles"]) > 0)
    assert 85 < g["span_deg"] < 92  # chords of about 64 mm on a 125 mm circle: three steps of ~29.5 deg
    clean = crb.sample_arc_points(125.0, g["angles"], 1e-12, 1, np.random.default_rng(0), g["centre"],
                                  g["normal"], g["e1"])[0]
    # the simulated first point lies in the direction of the printed point A from the centre
    d_sim, d_pt = clean[0] - g["centre"], pts[0] - g["centre"]
    assert np.dot(d_sim, d_pt) / np.linalg.norm(d_sim) / np.linalg.norm(d_pt) > 0.999
    rows = crb.monte_carlo(125.0, g["angles"], 0.5, 200, 3, ["kasa", "geometric"], g["centre"], g["normal"],
                           g["e1"])
    assert [r["estimator"] for r in rows] == ["kasa", "geometric"]
    again = crb.monte_carlo(125.0, g["angles"], 0.5, 200, 3, ["kasa", "geometric"], g["centre"], g["normal"],
                            g["e1"])
    assert rows == again  # seeded
    for r in rows:
        assert r["n"] == 4 and r["failures"] == 0.0 and 0.7 < r["efficiency"] < 1.3

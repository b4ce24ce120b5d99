"""Derivations of eqs. 1-16 (rotref.symbolic): verdicts and every equation-level finding.

Each test named in data/inconsistencies/equations.csv asserts that the print and the derivation
differ exactly as recorded, so it fails if they stop differing or start differing elsewhere.
"""

from __future__ import annotations

import math

import pytest

sp = pytest.importorskip("sympy")

from rotref import symbolic  # noqa: E402
from rotref.symbolic import bisector, camera, distance, distortion, eq14, plane, sphere, weights  # noqa: E402

EXPECTED_VERDICTS = {
    1: "differs", 2: "differs", 3: "unreadable", 4: "differs", 5: "differs", 6: "differs",
    7: "identical", 8: "differs", 9: "identical", 10: "differs", 11: "differs", 12: "differs",
    13: "differs", 14: "unreadable", 15: "identical", 16: "differs",
}


def test_verdict_table_covers_all_16_equations():
    got = {e.eq: e.verdict for e in symbolic.equations()}
    assert got == EXPECTED_VERDICTS
    for e in symbolic.equations():
        if e.verdict in ("differs", "unreadable"):
            assert e.counterexample, f"eq {e.eq} needs a counterexample"


def test_every_finding_names_an_existing_test():
    here = globals()
    ids = [fid for fid, _ in symbolic.findings()]
    assert ids == [f"E{j:02d}" for j in range(1, len(ids) + 1)]
    for _, f in symbolic.findings():
        path, name = f.test.split("::")
        assert path == "tests/test_symbolic.py" and callable(here.get(name)), f.test
        assert f.severity in (1, 2, 3)


def test_records_in_step_with_derivations():
    assert symbolic.main(["--check"]) == 0


def test_bad_cli_arguments_raise_value_error():
    with pytest.raises(ValueError):
        symbolic.main(["--nonsense"])
    with pytest.raises(ValueError):
        symbolic.equation(17)


# ---------------------------------------------------------------- eq. 1
def test_eq1_printed_lacks_inverse():
    v = symbolic.equation(1).values
    assert v["true"] == plane.SAMPLE_TRUE
    assert v["literal"] != v["true"]
    assert all(abs(x) > 1000 for x in v["literal"])   # a product of moments, not a solution


def test_eq1_entry_23_misprint():
    v = symbolic.equation(1).values
    assert v["entries_differing_from_minus_M"] == [(2, 3)]
    assert v["with_inverse"] != v["true"] and v["with_inverse"] != tuple(-x for x in v["true"])


def test_eq1_sign_pattern():
    v = symbolic.equation(1).values
    assert v["inverse_and_entry_fixed"] == tuple(-x for x in v["true"])


def test_eq1_origin_plane_singular():
    assert symbolic.equation(1).values["det_origin_plane"] == 0


def test_eq1_normal_equations_from_gradient():
    M, r = plane.derived_normal_equations()
    assert M == M.T
    assert sp.simplify(M[1, 2] - plane.S(plane.Y[plane.k] * plane.Z[plane.k])) == 0
    assert r[0] == -plane.S(plane.X[plane.k])


# ---------------------------------------------------------------- eq. 2
def test_eq2_printed_lacks_inverse():
    v = symbolic.equation(2).values
    assert v["true"] == sphere.SAMPLE_TRUE
    assert v["u_true"] == (2, 4, 6, 11)
    assert v["literal"] != v["u_true"]


def test_eq2_entry_misprints():
    v = symbolic.equation(2).values
    assert v["entries_differing_from_minus_N"] == [(2, 3), (4, 4)]
    assert v["centre_radius_inverse"][:3] != (1, 2, 3)


def test_eq2_sign_pattern():
    v = symbolic.equation(2).values
    assert v["inverse_fix_all"] == (-2, -4, -6, -11)          # = -u: centre negated, last unknown right
    assert v["centre_radius_fix_all"] == (-1, -2, -3, 5)


def test_eq2_coplanar_singular():
    v = symbolic.equation(2).values
    assert v["det_coplanar"] == 0
    assert v["cond_near_coplanar"] > 1e7
    assert v["cond_near_coplanar_offset"] > 1e16          # beyond float64 at Table 2 coordinates


# ---------------------------------------------------------------- eq. 3
def test_eq3_literal_reading_leaves_plane():
    v = symbolic.equation(3).values
    assert v["checks"] == {"perpendicular_to_chord": 0, "in_plane": 0}
    assert v["literal_cos_to_normal"] == 1          # literal reading is along the plane normal
    assert v["derived"] == (100, 100, 0)


def test_eq3_printed_line_is_a_plane():
    e = symbolic.equation(3)
    rel = e.printed
    X, Y, Z = sp.symbols("X Y Z")
    expr = sp.together(rel.lhs - rel.rhs)
    num = sp.numer(expr)
    assert sp.Poly(num, X, Y, Z).total_degree() == 1      # one linear equation in X, Y, Z: a plane
    assert len(sp.solve(rel, X)) == 1 and sp.solve(rel, X)[0].has(Y, Z)


# ---------------------------------------------------------------- eqs. 4, 5, 8, 16
def test_distance_formula_equivalent():
    assert distance.formula_equivalence() == 0


def test_eq4_anchor_at_fitting_point():
    v = symbolic.equation(4).values
    assert v["dyd_derived"] == 0
    assert sp.simplify(v["dyd_printed"] - (sp.sqrt(10) / 2 + 2 * sp.sqrt(5))) == 0
    assert v["distances_point"] == v["half_chords"]


def test_eq4_sum_of_distances_minimum_at_a_crossing():
    v = symbolic.equation(4).values
    assert v["l1_argmin"] == (0.0, 0.0)
    assert math.isclose(v["l1_min"], 1 / math.sqrt(2)) and v["l1_centroid"] > v["l1_min"] + 0.1


def test_eq5_same_term_as_eq4():
    e5, e4 = symbolic.equation(5), symbolic.equation(4)
    assert e5.values["printed"] == e4.values["distances_point"]
    assert e5.values["derived"] == [0, 0, 0]
    assert "dd_m" in e5.findings[0].evidence


def test_eq8_index_typo():
    v = symbolic.equation(8).values
    assert sp.simplify(v["literal_factor"] - sp.Symbol("T_g") * (sp.Symbol("i", integer=True, positive=True) - 1)) == 0
    assert v["qdyd_derived"] == 0 and float(v["qdyd_printed"]) > 2


def test_eq16_stopping_rule_differs():
    v = symbolic.equation(16).values
    assert v["derived_stops"] and not v["printed_stops"]


# ---------------------------------------------------------------- eqs. 6, 7, 15
def test_eq6_weights_proportional_not_inverse():
    v = symbolic.equation(6).values
    assert v["printed"] == (sp.Rational(1, 7), sp.Rational(2, 7), sp.Rational(4, 7))
    assert v["derived"] == (sp.Rational(4, 7), sp.Rational(2, 7), sp.Rational(1, 7))


def test_eq7_and_eq15_identical():
    assert symbolic.equation(7).verdict == "identical"
    assert symbolic.equation(15).verdict == "identical"
    assert sum(symbolic.equation(15).values["example"]) == 1


# ---------------------------------------------------------------- eq. 9
def test_eq9_rotation_orthonormal_and_printed_entries():
    ch = camera.checks()
    assert ch == {"orthonormal": True, "det": 1, "entries_match": True}


def test_eq9_principal_point_sign():
    v = symbolic.equation(9).values
    assert v["two_dx"] == sp.Rational(1574, 10000) and v["two_dy"] == sp.Rational(2484, 10000)
    x_pr, _ = camera.printed_xy()
    x_der, _ = camera.derived_xy()
    assert sp.simplify(x_pr - x_der) == -camera.dx_pp       # the print subtracts Delta x


# ---------------------------------------------------------------- eqs. 10-13
def test_eq10_11_radial_per_axis():
    (rx, dx_, tx), (ry, dy_, ty) = distortion.term_differences()
    x, y, k1, k2, q2 = distortion.x, distortion.y, distortion.k1, distortion.k2, distortion.q2
    r2 = x ** 2 + y ** 2
    assert sp.expand(rx + k2 * x * r2 ** 2) == 0
    assert sp.expand(ry - ((k2 - k1) * y * r2 - k2 * y * r2 ** 2)) == 0
    assert dx_ == 0 and tx == 0 and ty == 0
    assert sp.expand(dy_ - 2 * q2 * (x ** 2 - y ** 2)) == 0
    nm = symbolic.equation(10).values["paper"]["normalised"]
    assert abs(nm["printed"][1] - nm["brown"][1]) > 0.1          # y offset at the corner: 0.023 vs 0.19 mm


def test_eq11_decentering_y_term():
    pr, br = symbolic.equation(11).values["decentering"]
    assert math.isclose(pr, 0.0325) and math.isclose(br, 0.0175)


def test_eq10_table4_units():
    mm = symbolic.equation(10).values["paper"]["mm"]
    assert abs(mm["printed"][0]) > 900                      # larger than the 36 mm sensor
    assert mm["k1r2"] < -50


def test_eq12_13_first_order_error():
    v = symbolic.equation(12).values
    nm = v["paper"]["normalised"]
    assert 0.005 < abs(nm["first_order_error"][0]) < 0.02   # about 0.01 mm at the corner
    assert v["paper"]["mm"]["contraction"] > 1
    lead = v["leading_error_radial"][0]
    x, y, k1, k2 = distortion.x, distortion.y, distortion.k1, distortion.k2
    assert sp.expand(lead - k1 * x * (x ** 2 + y ** 2) * (3 * k1 * x ** 2 + k1 * y ** 2 + 2 * k2 * y ** 2)) == 0
    ex, _ = distortion.exact_inverse_series(2)
    assert sp.expand(ex.coeff(distortion.tau, 1) + distortion.printed_offset()[0]) == 0   # first order = eq. 12


# ---------------------------------------------------------------- eq. 14
def test_eq14_printed_ratio_is_one():
    v = symbolic.equation(14).values
    assert eq14.printed_expression() == 0
    assert v["printed"] == 0
    assert abs(float(v["derived"]) - 0.020001) < 1e-6
    assert abs(float(v["derived"] - v["derived_arccos"])) < 1e-15


def test_every_equation_renders_latex():
    for e in symbolic.equations():
        assert e.latex("printed") and e.latex("derived")


def test_eq14_atan2_form_accurate_at_small_angles():
    v = symbolic.equation(14).values
    assert v["float_rel_error_arccos"] > 1e-4 and v["float_rel_error_atan2"] < 1e-15

"""Equations 4, 5, 8 and 16 (Sections II-B-3, II-B-4, II-C-1, II-D): distance from the predicted centre
to the perpendicular bisectors, and the (weighted) sums of those distances.

Functional model: the distance from a point ``P`` to the line through ``L`` with direction
``d = (m, n, p)`` is ``|(P - L) x d| / |d|`` (mm). The print writes it as the length of ``P`` minus its
foot point ``L + d (d.(P - L)) / |d|^2``, which is algebraically the same but loses digits at large
coordinates. The bisector of chord ``P_g P_{g+1}`` passes through the chord midpoint (eq. 3); the
print anchors it at the fitting point ``P_g``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import sympy as sp

from ._core import Equation, Finding, cross, fmt, fmt_vec

__all__ = ["QL", "YZ", "CIRCLE", "CIRCLE_NORMAL", "CE_WEIGHTS", "printed_term", "derived_distance",
           "formula_equivalence", "printed_dyd", "derived_dyd", "bisector_distances", "cancellation_demo",
           "l1_vertex_demo", "equation_4", "equation_5", "equation_8", "equation_16"]

Vec: TypeAlias = Sequence[sp.Expr] | sp.Matrix
"""A point or vector: a sequence of SymPy numbers or expressions, or a column Matrix."""
from .bisector import derived_direction

px, py, pz, lx, ly, lz, m, n, p = sp.symbols("px py pz lx ly lz m n p", real=True)
P_, L_, D_ = sp.Matrix([px, py, pz]), sp.Matrix([lx, ly, lz]), sp.Matrix([m, n, p])

g = sp.Symbol("g", integer=True, positive=True)
i = sp.Symbol("i", integer=True, positive=True)
eps = sp.Symbol("varepsilon", integer=True, positive=True)
Xo, Yo, Zo = sp.symbols("X_o Y_o Z_o", real=True)
Xg, Yg, Zg = sp.IndexedBase("X"), sp.IndexedBase("Y"), sp.IndexedBase("Z")
mg, ng, pg = sp.IndexedBase("m"), sp.IndexedBase("n"), sp.IndexedBase("p")
QL = sp.IndexedBase("QL")
YZ = sp.Symbol("YZ_RD", positive=True)


def printed_term(P: Vec = P_, L: Vec = L_, d: Vec = D_) -> sp.Expr:
    """Distance term of eqs. 4, 5, 6, 8, 16 as printed: |P - (L + d t)| with t = d.(P - L)/|d|^2."""
    P, L, d = sp.Matrix(P), sp.Matrix(L), sp.Matrix(d)
    t = d.dot(P - L) / d.dot(d)
    return sp.sqrt(sum((P[j] - (d[j] * t + L[j])) ** 2 for j in range(3)))


def derived_distance(P: Vec = P_, L: Vec = L_, d: Vec = D_) -> sp.Expr:
    """|(P - L) x d| / |d|: cancellation-safe point-to-line distance."""
    P, L, d = sp.Matrix(P), sp.Matrix(L), sp.Matrix(d)
    c = cross(P - L, d)
    return sp.sqrt(c.dot(c)) / sp.sqrt(d.dot(d))


def formula_equivalence() -> sp.Expr:
    """printed_term^2 - derived_distance^2, simplified (0 when the two formulas agree)."""
    return sp.simplify(sp.together(sp.expand(printed_term() ** 2 - derived_distance() ** 2)))


def _O() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    return (Xo, Yo, Zo)


def _Pg(j: sp.Expr = g) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    return (Xg[j], Yg[j], Zg[j])


def _Dg() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    return (mg[g], ng[g], pg[g])


def _mid() -> tuple[sp.Expr, ...]:
    return tuple((B[g] + B[g + 1]) / 2 for B in (Xg, Yg, Zg))


def printed_dyd() -> sp.Expr:
    return sp.Sum(printed_term(_O(), _Pg(), _Dg()), (g, 1, i - 1))


def derived_dyd() -> sp.Expr:
    return sp.Sum(derived_distance(_O(), _mid(), _Dg()), (g, 1, i - 1))


#: exact circle x^2 + y^2 = 25 in z = 0, four fitting points; centre (0, 0, 0)
CIRCLE = tuple(tuple(map(sp.Integer, q)) for q in ((5, 0, 0), (3, 4, 0), (0, 5, 0), (-4, 3, 0)))
CIRCLE_NORMAL = (0, 0, 1)
CE_WEIGHTS = (sp.Rational(1, 2), sp.Rational(3, 10), sp.Rational(1, 5))


def bisector_distances(O: Vec, points: Sequence[Vec] = CIRCLE, normal: Vec = CIRCLE_NORMAL,
                       anchor: str = "midpoint") -> list[sp.Expr]:
    """Distances from O to the bisectors of consecutive chords (exact SymPy numbers)."""
    out = []
    for P1, P2 in zip(points[:-1], points[1:]):
        d = derived_direction(P1, P2, normal)
        L = [(u + v) / 2 for u, v in zip(P1, P2)] if anchor == "midpoint" else P1
        out.append(sp.nsimplify(sp.simplify(derived_distance(O, L, d))))
    return out


def cancellation_demo() -> tuple[float, float, float]:
    """Float64 relative errors of the printed foot-point form and the cross-product form at 1e4 mm
    coordinates, against 50-digit mpmath (a paper-scale point 0.3 mm from a line through a point 100 mm away)."""
    import mpmath
    vals = (10000.3, -2000.1, 1500.2, 10100.0, -2000.0, 1500.0, 0.001, 1.0, 0.0005)
    args = (px, py, pz, lx, ly, lz, m, n, p)
    f_pr = sp.lambdify(args, printed_term(), "math")
    f_dr = sp.lambdify(args, derived_distance(), "math")
    ref_f = sp.lambdify(args, derived_distance(), "mpmath")
    with mpmath.workdps(50):
        ref = ref_f(*[mpmath.mpf(v) for v in vals])
        e_pr = abs((f_pr(*vals) - ref) / ref)
        e_dr = abs((f_dr(*vals) - ref) / ref)
    return float(e_pr), float(e_dr), float(ref)


def l1_vertex_demo(n: int = 401) -> tuple[float, tuple[float, float], float]:
    """Sum of distances to three coplanar lines x = 0, y = 0, x + y = 1, minimised on a grid over
    [-0.5, 1.5]^2: returns (minimum, argmin, value at the centroid of the triangle)."""
    import numpy as np
    g = np.linspace(-0.5, 1.5, n)
    X, Y = np.meshgrid(g, g, indexing="ij")
    F = np.abs(X) + np.abs(Y) + np.abs(X + Y - 1) / np.sqrt(2)
    j = np.unravel_index(np.argmin(F), F.shape)
    c = 1 / 3
    return float(F[j]), (float(X[j]), float(Y[j])), float(abs(c) + abs(c) + abs(2 * c - 1) / np.sqrt(2))


def equation_4() -> Equation:
    eq0 = formula_equivalence()
    assert eq0 == 0
    O = (0, 0, 0)
    d_mid = bisector_distances(O)
    d_pt = bisector_distances(O, anchor="point")
    half_chords = [sp.sqrt(sum((u - v) ** 2 for u, v in zip(P1, P2))) / 2 for P1, P2 in zip(CIRCLE[:-1], CIRCLE[1:])]
    assert [sp.simplify(u - v) for u, v in zip(d_pt, half_chords)] == [0, 0, 0]
    e_pr, e_dr, ref = cancellation_demo()
    l1_min, l1_arg, l1_centroid = l1_vertex_demo()
    values = dict(l1_min=l1_min, l1_argmin=l1_arg, l1_centroid=l1_centroid,distances_midpoint=d_mid, distances_point=d_pt, dyd_derived=sum(d_mid),
                  dyd_printed=sum(d_pt), half_chords=half_chords, float_rel_error_printed=e_pr,
                  float_rel_error_cross=e_dr)
    pts_txt = "; ".join(fmt_vec(q) for q in CIRCLE)
    findings = [
        Finding("eq4_anchor", "Section II-B-2 (line through point a) and eqs. 4, 5, 6, 8, 16 (X_g)",
                "method_mismatch", 2,
                "The distance terms measure the distance to a line through the fitting point P_g, but the "
                "perpendicular bisector passes through the chord midpoint. A line through P_g perpendicular to "
                "the chord is at half the chord length from the true centre, so the printed DYD does not vanish "
                "on an exact circle and its minimiser is not the centre.",
                f"exact circle x^2+y^2 = 25, points {pts_txt}, centre (0,0,0): distances to the lines through "
                f"the midpoints {fmt_vec(d_mid)}, through P_g {fmt_vec(d_pt)} (= half chords); DYD derived "
                f"{fmt(sum(d_mid))}, printed {fmt(sum(d_pt))}",
                "tests/test_symbolic.py::test_eq4_anchor_at_fitting_point"),
    ]
    return Equation(
        eq=4, name="DYD: sum of centre-to-bisector distances",
        printed=sp.Eq(sp.Symbol("DYD"), printed_dyd()), derived=sp.Eq(sp.Symbol("DYD"), derived_dyd()),
        verdict="differs",
        printed_reading="DYD = sum over g = 1..i-1 of the length of O minus its foot point on the line through "
                        "(X_g, Y_g, Z_g) with direction (m_g, n_g, p_g); a sum of distances (power 1/2 "
                        "outside the squares), not of squared distances.",
        derived_summary="DYD(O) = sum_g |(O - M_g) x d_g| / |d_g| with M_g = (P_g + P_g+1)/2 the chord midpoint "
                        "and d_g from eq. 3; the distance formula itself equals the printed foot-point form "
                        "(difference of squares simplifies to 0).",
        counterexample=f"exact circle x^2+y^2 = 25 through {pts_txt}, O = centre: derived DYD = {fmt(sum(d_mid))}, "
                       f"printed (anchor P_g) = {fmt(sum(d_pt))}",
        notes="Sum of distances (an L1-type, non-smooth objective), as the text says. For lines lying in one "
              "plane it is piecewise linear there, so its minimum sits where two bisectors cross (lines x = 0, y = 0, "
              f"x + y = 1: minimum {fmt(l1_min, 4)} at {fmt_vec(l1_arg, 3)}, against {fmt(l1_centroid, 4)} at the "
              "centroid). The foot-point "
              "form loses digits at 1e4 mm coordinates: float64 relative error "
              f"{fmt(e_pr, 2)} against {fmt(e_dr, 2)} for |(P-L) x d|/|d| (distance {fmt(ref, 4)} mm).",
        garbled=("line anchored at fitting point X_g instead of chord midpoint",),
        findings=findings, values=values,
    )


def equation_5() -> Equation:
    O = (0, 0, 0)
    d_mid = bisector_distances(O)
    d_pt = bisector_distances(O, anchor="point")
    findings = [
        Finding("eq5_index", "Section II-B-4, text before eq. 5", "typo", 3,
                "The text introduces the distance as dd_m while eq. 5 and the rest of the section use dd_g.",
                "dd_m (text) against dd_g (eq. 5)", "tests/test_symbolic.py::test_eq5_same_term_as_eq4"),
    ]
    ddg = sp.IndexedBase("dd")[g]
    return Equation(
        eq=5, name="dd_g: distance from the equal-weight centre to bisector g",
        printed=sp.Eq(ddg, printed_term(_O(), _Pg(), _Dg())), derived=sp.Eq(ddg, derived_distance(_O(), _mid(), _Dg())),
        verdict="differs",
        printed_reading="dd_g = the g-th term of eq. 4 (line through the fitting point X_g).",
        derived_summary="dd_g = |(O_m - M_g) x d_g| / |d_g| with M_g the chord midpoint (same distance formula).",
        counterexample=f"same circle as eq. 4, O = centre: derived dd = {fmt_vec(d_mid)}, printed {fmt_vec(d_pt)}",
        notes="Identical to one term of eq. 4 and differs from the derivation for the same reason (anchor).",
        garbled=("anchor X_g",), findings=findings,
        values=dict(derived=d_mid, printed=d_pt),
    )


def _weighted(terms: Sequence[sp.Expr], w: Sequence[sp.Expr]) -> sp.Expr:

    return sum(wi * ti for wi, ti in zip(w, terms))


def equation_8() -> Equation:
    O = (0, 0, 0)
    d_mid = bisector_distances(O)
    d_pt = bisector_distances(O, anchor="point")
    q_der, q_pr = _weighted(d_mid, CE_WEIGHTS), _weighted(d_pt, CE_WEIGHTS)
    printed = sp.Eq(sp.Symbol("QDYD"), sp.Sum(QL[g] * printed_term(_O(), _Pg(), _Dg()), (eps, 1, i - 1)))
    derived = sp.Eq(sp.Symbol("QDYD"), sp.Sum(QL[g] * derived_distance(_O(), _mid(), _Dg()), (g, 1, i - 1)))
    # as printed, the summand does not depend on the summation index: the sum is (i - 1) times one term
    literal_factor = sp.simplify(sp.Sum(sp.Symbol("T_g"), (eps, 1, i - 1)).doit())
    findings = [
        Finding("eq8_index", "Section II-C-1, eq. 8 (summation index)", "typo", 3,
                "The sum runs over epsilon while the summand is indexed by g; read literally the sum is (i - 1) "
                "copies of one term with g free. Read as a sum over g.",
                f"literal sum of T_g over epsilon = 1..i-1 evaluates to {literal_factor}",
                "tests/test_symbolic.py::test_eq8_index_typo"),
    ]
    return Equation(
        eq=8, name="QDYD: weighted sum of centre-to-bisector distances",
        printed=printed, derived=derived, verdict="differs",
        printed_reading="QDYD = sum over epsilon = 1..i-1 of QL_g times the eq. 4 term (index read as g; line "
                        "through X_g).",
        derived_summary="QDYD(O) = sum_g QL_g |(O - M_g) x d_g| / |d_g| with QL_g from eq. 15 and M_g the chord "
                        "midpoint.",
        counterexample=f"circle of eq. 4, O = centre, QL = {fmt_vec(CE_WEIGHTS)}: derived QDYD = {fmt(q_der)}, "
                       f"printed (anchor X_g) = {fmt(q_pr)}",
        notes="Index typo (epsilon for g) and the X_g anchor of eq. 4.",
        garbled=("summation index epsilon", "anchor X_g"), findings=findings,
        values=dict(qdyd_derived=q_der, qdyd_printed=q_pr, literal_factor=literal_factor),
    )


def equation_16() -> Equation:
    O = (0, 0, 0)
    d_mid = bisector_distances(O)
    d_pt = bisector_distances(O, anchor="point")
    q_der, q_pr = _weighted(d_mid, CE_WEIGHTS), _weighted(d_pt, CE_WEIGHTS)
    threshold = sp.Integer(4)   # Section III-D: termination threshold 4 mm
    printed = sp.Le(sp.Sum(QL[g] * printed_term(_O(), _Pg(), _Dg()), (g, 1, i - 1)), YZ)
    derived = sp.Le(sp.Sum(QL[g] * derived_distance(_O(), _mid(), _Dg()), (g, 1, i - 1)), YZ)
    scale = 10  # the same circle scaled to radius 50 mm
    return Equation(
        eq=16, name="stopping rule QDYD <= YZ_RD",
        printed=printed, derived=derived, verdict="differs",
        printed_reading="stop when the weighted sum of eq. 8 (index g, line through X_g) is at most YZ_RD; "
                        "otherwise stop after n iterations and keep the iterate with the smallest QDYD.",
        derived_summary="stop when QDYD(O_k) <= YZ_RD with QDYD from the derived eq. 8 (midpoint anchor); keep "
                        "the iterate of smallest QDYD when the iteration limit is reached.",
        counterexample=f"circle of eq. 4 scaled to radius 50 mm, O = centre, QL = {fmt_vec(CE_WEIGHTS)}, "
                       f"YZ_RD = 4 mm: derived QDYD = {fmt(scale * q_der)} (stops), printed = "
                       f"{fmt(scale * q_pr)} (does not stop at the true centre)",
        notes="Same structure as eq. 8; inherits its anchor difference. Threshold 4 mm and at most 10 "
              "iterations are stated in Section III-D.",
        garbled=("anchor X_g",),
        values=dict(derived_stops=bool(scale * q_der <= threshold), printed_stops=bool(scale * q_pr <= threshold),
                    qdyd_derived=scale * q_der, qdyd_printed=scale * q_pr),
    )

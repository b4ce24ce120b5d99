"""Equations 6, 7 and 15 (Sections II-B-4, II-C-2): weights of the bisectors and the weighted radius.

Functional models:
- eq. 6: weight of bisector g from its distance dd_g to the equal-weight centre. The text calls dd_g
  inversely related to reliability, so the derived weight is ``(1/dd_g) / sum_h (1/dd_h)``; the
  print uses ``dd_g / sum_h dd_h``.
- eq. 7: ``R = sum_g QO_g (r_g + r_{g+1}) / 2`` with ``r_g = |O - P_g|`` (mm): per bisector, the
  mean of its two endpoint radii, then the weighted mean over bisectors.
- eq. 15: ``QL_g = (sum_t DOO_gt)^-1 / sum_h (sum_t DOO_ht)^-1``, normalised inverse-sum weights.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from ._core import Equation, Finding, fmt, fmt_vec

__all__ = ["QO", "DOO", "CE_DD", "printed_qo", "derived_qo", "radius", "derived_rdq", "printed_rdq",
           "derived_ql", "printed_ql", "equation_6", "equation_7", "equation_15"]

g, h, t = sp.symbols("g h t", integer=True, positive=True)
i, pp = sp.symbols("i p", integer=True, positive=True)
dd = sp.IndexedBase("dd")
QO = sp.IndexedBase("QO")
DOO = sp.IndexedBase("DOO")
Xo, Yo, Zo = sp.symbols("X_o Y_o Z_o", real=True)
X, Y, Z = sp.IndexedBase("X"), sp.IndexedBase("Y"), sp.IndexedBase("Z")

#: distances dd_g (mm) used for the eq. 6 counterexample
CE_DD = (sp.Rational(1, 2), sp.Integer(1), sp.Integer(2))


def printed_qo(values: Sequence[sp.Expr] | None = None) -> sp.Expr | tuple[sp.Expr, ...]:
    """eq. 6 as printed: proportional to dd_g."""
    if values is None:
        return dd[g] / sp.Sum(dd[h], (h, 1, i - 1))
    s = sum(values)
    return tuple(v / s for v in values)


def derived_qo(values: Sequence[sp.Expr] | None = None) -> sp.Expr | tuple[sp.Expr, ...]:
    """eq. 6 derived from the text: inversely proportional to dd_g, normalised to sum 1."""
    if values is None:
        return (1 / dd[g]) / sp.Sum(1 / dd[h], (h, 1, i - 1))
    s = sum(1 / v for v in values)
    return tuple((1 / v) / s for v in values)


def radius(j: sp.Expr) -> sp.Expr:
    return sp.sqrt((Xo - X[j]) ** 2 + (Yo - Y[j]) ** 2 + (Zo - Z[j]) ** 2)


def derived_rdq() -> sp.Expr:
    """eq. 7: weighted mean over bisectors of the mean endpoint radius."""
    return sp.Sum(QO[g] * (radius(g) + radius(g + 1)) / 2, (g, 1, i - 1))


def printed_rdq() -> sp.Expr:
    return sp.Sum(QO[g] * (radius(g) + radius(g + 1)) / 2, (g, 1, i - 1))


def derived_ql(values: Sequence[Sequence[sp.Expr]] | None = None) -> sp.Expr | tuple[sp.Expr, ...]:
    """eq. 15: normalised inverses of the per-bisector sums of DOO over the photographs."""
    if values is None:
        return (1 / sp.Sum(DOO[g, t], (t, 1, pp))) / sp.Sum(1 / sp.Sum(DOO[h, t], (t, 1, pp)), (h, 1, i - 1))
    sums = [sp.nsimplify(sum(row)) for row in values]
    s = sum(1 / v for v in sums)
    return tuple((1 / v) / s for v in sums)


def printed_ql() -> sp.Expr:
    return sp.Sum(DOO[g, t], (t, 1, pp)) ** -1 / sp.Sum(sp.Sum(DOO[g, t], (t, 1, pp)) ** -1, (g, 1, i - 1))


def equation_6() -> Equation:
    w_pr, w_der = printed_qo(CE_DD), derived_qo(CE_DD)
    # the most reliable bisector (smallest dd) gets the smallest printed weight
    assert w_pr[0] == min(w_pr) and w_der[0] == max(w_der)
    findings = [
        Finding("eq6_weight_direction", "Section II-B-4, eq. 6 against the text before eq. 5",
                "method_mismatch", 2,
                "The text says a larger distance dd_g means a less reliable bisector, but eq. 6 makes the weight "
                "proportional to dd_g, so the least reliable bisector gets the largest weight; inverse weights "
                "(as eq. 15 uses) match the text.",
                f"dd = {fmt_vec(CE_DD)} mm: printed QO = {fmt_vec(w_pr)}, inverse weights {fmt_vec(w_der)}",
                "tests/test_symbolic.py::test_eq6_weights_proportional_not_inverse"),
    ]
    return Equation(
        eq=6, name="QO_g: normalised bisector weights for the radius",
        printed=sp.Eq(QO[g], printed_qo()), derived=sp.Eq(QO[g], derived_qo()), verdict="differs",
        printed_reading="QO_g = dd_g / sum_g dd_g with dd_g written out as in eq. 5 (line through X_g).",
        derived_summary="QO_g = (1/dd_g) / sum_h (1/dd_h): reliability falls as dd_g grows (text of Section "
                        "II-B-4), normalised to sum 1; dd_g from the derived eq. 5.",
        counterexample=f"dd = {fmt_vec(CE_DD)} mm: printed {fmt_vec(w_pr)}, derived {fmt_vec(w_der)}",
        notes="Direct weights contradict the stated inverse relation; dd_g also carries the X_g anchor of eq. 5. "
              "A zero distance makes the inverse weight undefined (the bisector through the centre should then "
              "take all the weight).",
        garbled=("weight proportional instead of inversely proportional", "anchor X_g"),
        findings=findings, values=dict(printed=w_pr, derived=w_der),
    )


def equation_7() -> Equation:
    same = sp.srepr(printed_rdq()) == sp.srepr(derived_rdq())
    assert same
    # end points enter with half the weight of an interior point
    w = sp.symbols("w1:4")
    per_point = [w[0] / 2, (w[0] + w[1]) / 2, (w[1] + w[2]) / 2, w[2] / 2]
    return Equation(
        eq=7, name="R_DQ: weighted radius",
        printed=sp.Eq(sp.Symbol("R_DQ"), printed_rdq()), derived=sp.Eq(sp.Symbol("R_DQ"), derived_rdq()),
        verdict="identical",
        printed_reading="R_DQ = sum_g QO_g (|O - P_g| + |O - P_g+1|)/2.",
        derived_summary="per bisector the mean of the radii of its two endpoints; weighted mean over the bisectors "
                        "(weights of eq. 6 sum to 1).",
        counterexample="",
        notes="Each interior fitting point enters through two bisectors, the end points through one: with 4 "
              f"points and weights w1..w3 the per-point weights are {per_point}.",
        values=dict(per_point_weights=per_point),
    )


def equation_15() -> Equation:
    pr, de = printed_ql(), derived_ql()
    ex = ((1, 2), (sp.Rational(1, 2), sp.Rational(1, 2)), (3, 1))
    w = derived_ql(ex)
    assert sum(w) == 1
    # same expression up to the name of the denominator's bound index: compare after evaluating the sums
    rep = {DOO[a + 1, b + 1]: sp.nsimplify(ex[a][b]) for a in range(3) for b in range(2)}
    same = all(sp.simplify((pr - de).subs({i: 4, pp: 2}).subs(g, gg).doit().xreplace(rep)) == 0
               for gg in (1, 2, 3))
    return Equation(
        eq=15, name="QL_g: normalised inverse-sum weights",
        printed=sp.Eq(sp.IndexedBase("QL")[g], pr), derived=sp.Eq(sp.IndexedBase("QL")[g], de),
        verdict="identical" if same else "differs",
        printed_reading="QL_g = (sum_t DOO_gt)^-1 / sum_g (sum_t DOO_gt)^-1 over the p photographs.",
        derived_summary="weights inversely proportional to the summed image-plane distances |o1 o2| of eq. 14, "
                        "normalised to sum 1.",
        counterexample="",
        notes=f"Consistent with an inverse-reliability weighting (unlike eq. 6). Example DOO = {ex}: QL = "
              f"{fmt_vec(w)}. The summation index g is reused as the bound variable of the denominator.",
        values=dict(example=w),
    )

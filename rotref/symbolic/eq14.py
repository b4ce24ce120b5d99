"""Equation 14 (Section II-C-2, Figs. 7-8): image-plane distance between the ideal centre o1 and the
predicted centre o2.

Construction (as the text describes Figs. 7-8), with its assumptions:
A1. h1 (image of the chord midpoint) is the apex of a triangle h1-o1-o2;
A2. o1 lies on the ideal bisector through h1 with direction u (the line H1-o1 is taken to pass
    through h1 because the distortion offsets are small against the chord);
A3. the legs are equal, |h1 o1| = |h1 o2| (the text's |H1o1| ~ |H1o2| ~ |h1o2|);
A4. theta is the angle at h1 between the bisector line (direction u) and h1 -> o2, taken in [0, pi/2]
    (the orientation of u does not matter).
Then o1 o2 is the base of an isosceles triangle: ``|o1 o2| = 2 |h1 o2| sin(theta / 2)`` with
``cos theta = |u . v| / (|u| |v|)``, v = o2 - h1. The code evaluates theta as
``atan2(|u x v|, |u . v|)``, which is accurate for small angles where arccos is not.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import sympy as sp

from ._core import Equation, Finding, fmt

__all__ = ["CE", "derived_distance", "derived_distance_arccos", "printed_expression", "small_angle_demo",
           "equation"]

Vec: TypeAlias = Sequence[sp.Expr] | sp.Matrix
"""A point or vector: a sequence of SymPy numbers or expressions, or a column Matrix."""

h1x, h1y, o2x, o2y, ux, uy = sp.symbols("h1x h1y o2x o2y ux uy", real=True)
LH, L = sp.symbols(r"|\vec{H_1h_1}| |\vec{h_1o_2}|", positive=True)

CE = dict(h1=(0, 0), o2=(sp.Rational(2, 100), 1), u=(0, 1))


def derived_distance(h1: Vec = (h1x, h1y), o2: Vec = (o2x, o2y), u: Vec = (ux, uy)) -> sp.Expr:
    vx, vy = o2[0] - h1[0], o2[1] - h1[1]
    leg = sp.sqrt(vx ** 2 + vy ** 2)
    theta = sp.atan2(sp.Abs(u[0] * vy - u[1] * vx), sp.Abs(u[0] * vx + u[1] * vy))
    return 2 * leg * sp.sin(theta / 2)


def derived_distance_arccos(h1: Vec = (h1x, h1y), o2: Vec = (o2x, o2y), u: Vec = (ux, uy)) -> sp.Expr:
    """Same construction with theta = arccos(|u.v| / (|u||v|)), the form closest to the print."""
    vx, vy = o2[0] - h1[0], o2[1] - h1[1]
    leg = sp.sqrt(vx ** 2 + vy ** 2)
    cos_t = sp.Abs(u[0] * vx + u[1] * vy) / (sp.sqrt(u[0] ** 2 + u[1] ** 2) * leg)
    return 2 * leg * sp.sin(sp.acos(cos_t) / 2)


def printed_expression() -> sp.Expr:
    """eq. 14 as printed with O2 read as o2: the arccos argument is |H1h1||h1o2| / (|H1h1||h1o2|)."""
    return 2 * L * sp.sin(sp.acos(LH * L / (LH * L)) / 2)


def small_angle_demo(offset: float = 1e-7) -> tuple[float, float]:
    """Float64 relative errors of the arccos and atan2 forms against 50 digits, for o2 at ``offset`` mm
    beside the bisector, 1 mm from h1 (theta about ``offset`` rad)."""
    import mpmath
    args = (h1x, h1y, o2x, o2y, ux, uy)
    vals = (0.0, 0.0, offset, 1.0, 0.0, 1.0)
    f_acos = sp.lambdify(args, derived_distance_arccos(), "math")
    f_atan = sp.lambdify(args, derived_distance(), "math")
    ref = sp.lambdify(args, derived_distance(), "mpmath")
    with mpmath.workdps(50):
        r = ref(*[mpmath.mpf(v) for v in vals])
        return float(abs((f_acos(*vals) - r) / r)), float(abs((f_atan(*vals) - r) / r))


def equation() -> Equation:
    pr = printed_expression()           # SymPy reduces the ratio to 1 and the whole expression to 0
    assert pr == 0
    h1, o2, u = CE["h1"], CE["o2"], CE["u"]
    d = sp.simplify(derived_distance(h1, o2, u))
    d_acos = sp.simplify(derived_distance_arccos(h1, o2, u))
    o1 = (0, sp.sqrt(o2[0] ** 2 + o2[1] ** 2))     # A2 + A3: |h1 o1| = |h1 o2| along u
    chord = sp.sqrt((o1[0] - o2[0]) ** 2 + (o1[1] - o2[1]) ** 2)
    assert abs(sp.N(d - chord, 40)) < 1e-35 and abs(sp.N(d - d_acos, 40)) < 1e-35
    findings = [Finding(
        "eq14_ratio_is_one", "Section II-C-2, eq. 14", "garbled_equation", 2,
        "The arccos argument is printed as a ratio of two products of the same norms (|h1O2| and |h1o2| differ "
        "only in case), which is identically 1, so the angle is 0 and every DOO_gt, hence every weight of "
        "eq. 15, is 0 or undefined. Read as the angle between the ideal bisector and h1 -> o2 from their "
        "normalised dot product.",
        f"h1 = (0, 0), o2 = (0.02, 1) mm, bisector direction (0, 1): printed |o1o2| = {pr}; derived "
        f"{fmt(d, 8)} mm (= the distance from o2 to o1 = (0, |h1o2|))",
        "tests/test_symbolic.py::test_eq14_printed_ratio_is_one")]
    err_acos, err_atan = small_angle_demo()
    Lsym, th = sp.symbols(r"|\vec{h_1o_2}| theta", positive=True)
    return Equation(
        eq=14, name="|o1 o2| from the simplified triangle of Fig. 8",
        printed=sp.Eq(sp.Symbol(r"|\vec{o_1o_2}|"), sp.UnevaluatedExpr(2 * Lsym) * sp.sin(sp.Symbol(
            r"\frac{1}{2}\arccos\left(\frac{|\vec{H_1h_1}| \cdot |\vec{h_1O_2}|}{|\vec{H_1h_1}| \cdot |\vec{h_1o_2}|}\right)"))),
        derived=sp.Eq(sp.Symbol(r"|\vec{o_1o_2}|"), derived_distance()),
        verdict="unreadable",
        printed_reading="|o1o2| = 2 |h1o2| sin(arccos(ratio)/2) with ratio = (|H1h1| |h1O2|)/(|H1h1| |h1o2|) = 1 "
                        "(O2 read as o2), i.e. |o1o2| = 0 for every input. Reading chosen: theta = arccos of the "
                        "normalised dot product of the bisector direction and h1 -> o2 (assumptions A1-A4 in "
                        "rotref/symbolic/eq14.py).",
        derived_summary="|o1o2| = 2 |h1o2| sin(theta/2), cos theta = |u.v|/(|u||v|), v = o2 - h1, u the ideal "
                        "bisector direction in the image (isosceles triangle h1 o1 o2 with |h1o1| = |h1o2|).",
        counterexample=f"h1 = (0,0), o2 = (0.02, 1) mm, u = (0, 1): printed 0, derived {fmt(d, 8)} mm",
        notes="Assumptions: (A1) h1 is the apex of the triangle h1 o1 o2; (A2) o1 lies on the ideal bisector "
              "through h1 (direction u); (A3) equal legs |h1 o1| = |h1 o2|; (A4) theta is the angle between "
              "the line u and h1 -> o2, in [0, pi/2], so the orientation of u does not matter. The code "
              "evaluates theta with atan2(|u x v|, |u . v|), equal to the arccos form but accurate for small "
              "angles: at theta = 1e-7 rad the float64 arccos form is off by "
              f"{fmt(err_acos, 2)} relative, the atan2 form by {fmt(err_atan, 2)}.",
        garbled=("arccos argument identically 1", "O2 / o2 case"),
        findings=findings, values=dict(printed=pr, derived=d, derived_arccos=d_acos, float_rel_error_arccos=err_acos,
                                        float_rel_error_atan2=err_atan),
        printed_latex=r"|\vec{o_1o_2}| = 2 \cdot |\vec{h_1o_2}| \cdot \sin \left[\frac{1}{2} \cdot \arccos "
                      r"\left(\frac{|\vec{H_1h_1}| \cdot |\vec{h_1O_2}|}{|\vec{H_1h_1}| \cdot |\vec{h_1o_2}|} "
                      r"\right) \right] \equiv 0",
        derived_latex=r"|\vec{o_1o_2}| = 2\,|\vec{h_1o_2}|\,\sin\frac{\theta}{2},\quad \cos\theta = "
                      r"\frac{|\mathbf{u}\cdot\vec{h_1o_2}|}{|\mathbf{u}|\,|\vec{h_1o_2}|};\quad "
                      + sp.latex(derived_distance()),
    )

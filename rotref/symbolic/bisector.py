"""Equation 3 (Section II-B-2): direction of the perpendicular bisector of a chord.

Functional model: for fitting points ``a`` and ``b`` (mm) and the normal ``n = (A, B, C)`` of the plane
fitted by eq. 1, the bisector lies in the plane (``d . n = 0``) and is perpendicular to the chord
(``d . (b - a) = 0``), so ``d = (b - a) x n``; it passes through the chord midpoint ``(a + b) / 2``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import sympy as sp

from ._core import Equation, Finding, cross, fmt_vec

__all__ = ["CE", "derived_direction", "literal_reading", "checks", "equation"]

Vec: TypeAlias = Sequence[sp.Expr] | sp.Matrix
"""A point or vector: a sequence of SymPy numbers or expressions, or a column Matrix."""

ax, ay, az, bx, by, bz, nx, ny, nz = sp.symbols("ax ay az bx by bz nx ny nz", real=True)
A_PT, B_PT, NORMAL = sp.Matrix([ax, ay, az]), sp.Matrix([bx, by, bz]), sp.Matrix([nx, ny, nz])


def derived_direction(a: Vec = A_PT, b: Vec = B_PT, n: Vec = NORMAL) -> sp.Matrix:
    """``(m, n, p) = (b - a) x n``: in the fitted plane and perpendicular to the chord."""
    return cross(sp.Matrix(b) - sp.Matrix(a), n)


def literal_reading(a: Vec = A_PT, b: Vec = B_PT) -> sp.Matrix:
    """The only literal reading of the printed product: chord (a - b) crossed with the midpoint vector."""
    return cross(sp.Matrix(a) - sp.Matrix(b), (sp.Matrix(a) + sp.Matrix(b)) / 2)


def checks() -> dict[str, sp.Expr]:
    d = derived_direction()
    return dict(perpendicular_to_chord=sp.simplify(d.dot(B_PT - A_PT)),
                in_plane=sp.simplify(d.dot(NORMAL)))


#: counterexample: chord from (100, 0, 0) to (0, 100, 0) in the plane z = 0
CE = dict(a=(100, 0, 0), b=(0, 100, 0), n=(0, 0, 1))


def equation() -> Equation:
    ch = checks()
    assert ch["perpendicular_to_chord"] == 0 and ch["in_plane"] == 0
    a_, b_, n_ = (sp.Matrix(CE[key]) for key in ("a", "b", "n"))
    d_der = derived_direction(a_, b_, n_)
    d_lit = literal_reading(a_, b_)
    lit_dot_n = d_lit.dot(n_)
    lit_unit_dot_n = lit_dot_n / (d_lit.norm() * n_.norm())
    values = dict(derived=tuple(d_der), literal=tuple(d_lit), literal_dot_normal=lit_dot_n,
                  literal_cos_to_normal=lit_unit_dot_n, checks=ch)
    m, n, p, t = sp.symbols("m n p t")
    XA, YA, ZA = sp.symbols("X_A Y_A Z_A")
    Xs, Ys, Zs = sp.symbols("X Y Z")
    printed_line = sp.Eq((Xs - XA) / m + (Ys - YA) / n + (Zs - ZA) / p, t)
    findings = [
        Finding("eq3_unreadable", "Section II-B-2, eq. 3", "garbled_equation", 2,
                "The printed product of two 2x3 arrays (chord and midpoint; coordinate sums and 2s) has no "
                "meaning as a vector operation; the only literal reading, chord x midpoint, gives a direction "
                "normal to the fitted plane instead of one lying in it. Read as (b - a) x n with n the normal of "
                "eq. 1, the one direction satisfying both stated conditions.",
                f"chord (100,0,0)-(0,100,0) in z = 0: literal reading {fmt_vec(d_lit)} (cosine to the plane "
                f"normal {lit_unit_dot_n}); derived {fmt_vec(d_der)} (in the plane, perpendicular to the chord)",
                "tests/test_symbolic.py::test_eq3_literal_reading_leaves_plane"),
        Finding("eq3_line_form", "Section II-B-2, line equation before eq. 3", "garbled_equation", 3,
                "The parametric form is printed as one equation, the sum of the three ratios equal to t, which "
                "is a plane, not a line; a line needs the three ratios each equal to t.",
                "sum of ratios = t has two free coordinates for every t (a plane)",
                "tests/test_symbolic.py::test_eq3_printed_line_is_a_plane"),
    ]
    return Equation(
        eq=3, name="perpendicular bisector direction",
        printed=printed_line, derived=sp.Eq(sp.Matrix([m, n, p]), derived_direction(), evaluate=False),
        verdict="unreadable",
        printed_reading="(m, n, p) = [a - b ; (a + b)/2] (x) [a + b ; 2]: a product of two 2x3 arrays that is "
                        "not a defined vector operation. Reading chosen: (m, n, p) = (b - a) x (A, B, C), the "
                        "unique direction (up to scale) perpendicular to the chord and lying in the plane of "
                        "eq. 1, which is what the text asks for. The line is printed through point a.",
        derived_summary="(m, n, p) = (b - a) x n with n = (A, B, C) from eq. 1; the bisector passes through "
                        "(a + b)/2; d.(b - a) = 0 and d.n = 0 hold identically.",
        counterexample=f"a = (100,0,0), b = (0,100,0), plane z = 0: derived {fmt_vec(d_der)}; literal reading "
                       f"(a - b) x (a + b)/2 = {fmt_vec(d_lit)}, which is along the plane normal",
        notes="The printed parametric line (sum of ratios = t) is a plane; a line needs each ratio = t. The "
              "print anchors the line at point a rather than at the chord midpoint (see eq. 4).",
        garbled=("product of two 2x3 arrays", "line written as a sum of ratios", "anchor at point a"),
        findings=findings, values=values,
        printed_latex=r"\begin{bmatrix} m & n & p \end{bmatrix} = \begin{bmatrix} X_A - X_B & Y_A - Y_B & Z_A - Z_B"
                      r"\\ \frac{X_A + X_B}{2} & \frac{Y_A + Y_B}{2} & \frac{Z_A + Z_B}{2} \end{bmatrix} \otimes "
                      r"\begin{bmatrix} X_A + X_B & Y_A + Y_B & Z_A + Z_B \\ 2 & 2 & 2 \end{bmatrix}"
                      r",\qquad " + sp.latex(printed_line),
        derived_latex=r"\begin{bmatrix} m \\ n \\ p \end{bmatrix} = (\mathbf{b} - \mathbf{a}) \times \mathbf{n} = "
                      + sp.latex(derived_direction()) + r",\qquad \text{through } \tfrac{1}{2}(\mathbf{a} + \mathbf{b})",
    )

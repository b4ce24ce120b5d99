"""Equation 1 (Section II-B-1): least-squares plane through the fitting points.

Functional model: the plane ``A X + B Y + C Z + D = 0`` is divided by ``D`` (so ``D = 1``), giving
unknowns ``u = (a, b, c) = (A/D, B/D, C/D)``. The objective is ``S(u) = sum_k (a X_k + b Y_k + c Z_k + 1)^2``
(algebraic residuals, mm). Its normal equations ``dS/du = 0`` are obtained here by differentiating
``S``, never typed in.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import sympy as sp

from ._core import Equation, Finding, fmt, fmt_vec

__all__ = ["UNKNOWNS", "SAMPLE_POINTS", "SAMPLE_TRUE", "S", "objective", "derived_normal_equations",
           "printed_matrix", "printed_vector", "evaluate", "entry_differences", "origin_plane_determinant",
           "equation"]

Vec: TypeAlias = Sequence[sp.Expr] | sp.Matrix
"""A point or vector: a sequence of SymPy numbers or expressions, or a column Matrix."""

k = sp.Symbol("k", integer=True, positive=True)
i = sp.Symbol("i", integer=True, positive=True)
X, Y, Z = sp.IndexedBase("X"), sp.IndexedBase("Y"), sp.IndexedBase("Z")
a, b, c = sp.symbols("a b c", real=True)
UNKNOWNS = (a, b, c)

#: exact sample points on the plane 2X - Y + 4Z - 20 = 0, i.e. (a, b, c) = (-1/10, 1/20, -1/5)
SAMPLE_POINTS = tuple(
    (sp.Integer(x), sp.Integer(y), sp.Rational(20 - 2 * x + y, 4))
    for x, y in ((0, 0), (10, 0), (0, 4), (2, 8), (6, 2))
)
SAMPLE_TRUE = (sp.Rational(-1, 10), sp.Rational(1, 20), sp.Rational(-1, 5))


def S(expr: sp.Expr) -> sp.Expr:
    """``sum_{k=1}^{i} expr`` as an unevaluated SymPy Sum."""
    return sp.Sum(expr, (k, 1, i))


def objective() -> sp.Expr:
    """Summand of the least-squares objective of eq. 1 (algebraic distance with D = 1)."""
    return (a * X[k] + b * Y[k] + c * Z[k] + 1) ** 2


def derived_normal_equations() -> tuple[sp.Matrix, sp.Matrix]:
    """Normal equations ``M u = r`` of eq. 1, from ``d/du_j`` of the objective (halved).

    Returns ``(M, r)`` with entries as Sums over the fitting points.
    """
    f = objective()
    grads = [sp.expand(sp.diff(f, u) / 2) for u in UNKNOWNS]
    zero = {u: 0 for u in UNKNOWNS}
    M = sp.Matrix(3, 3, lambda j, l: S(sp.expand(sp.diff(grads[j], UNKNOWNS[l]))))
    r = sp.Matrix(3, 1, lambda j, _: -S(grads[j].subs(zero)))
    return M, r


def printed_matrix() -> sp.Matrix:
    """The 3x3 matrix of eq. 1 as printed (entry (2,3) reads sum Y X)."""
    return sp.Matrix([
        [-S(X[k] ** 2), -S(X[k] * Y[k]), -S(X[k] * Z[k])],
        [-S(X[k] * Y[k]), -S(Y[k] ** 2), -S(Y[k] * X[k])],
        [-S(X[k] * Z[k]), -S(Y[k] * Z[k]), -S(Z[k] ** 2)],
    ])


def printed_vector() -> sp.Matrix:
    return sp.Matrix([-S(X[k]), -S(Y[k]), -S(Z[k])])


def evaluate(expr: sp.Basic, points: Sequence[Vec]) -> sp.Basic:
    """Substitute concrete points into an expression or Matrix containing the Sums."""
    n = len(points)
    rep = {}
    for j, (x, y, z) in enumerate(points, start=1):
        rep[X[j]], rep[Y[j]], rep[Z[j]] = x, y, z
    return sp.simplify(expr.subs(i, n).doit().xreplace(rep))


def entry_differences(P: sp.Matrix, M: sp.Matrix) -> list[tuple[int, int]]:
    """List of (row, col) (1-based) where ``P`` differs from ``M`` after simplification."""
    out = []
    for j in range(P.rows):
        for l in range(P.cols):
            d = (P[j, l] - M[j, l]).doit()
            if sp.simplify(d) != 0:
                out.append((j + 1, l + 1))
    return out


def origin_plane_determinant() -> sp.Expr:
    """det of the derived normal matrix for four points on the plane X + Y + Z = 0 (through the origin)."""
    M, _ = derived_normal_equations()
    pts = [(1, -1, 0), (0, 1, -1), (1, 0, -1), (2, -1, -1)]
    return evaluate(M, [tuple(map(sp.Integer, p)) for p in pts]).det()


def equation() -> Equation:
    M, r = derived_normal_equations()
    P, v = printed_matrix(), printed_vector()
    u = sp.Matrix(UNKNOWNS)
    pts = SAMPLE_POINTS
    Mn, rn, Pn, vn = (evaluate(m, pts) for m in (M, r, P, v))
    true = Mn.LUsolve(rn)
    literal = Pn * vn                       # as printed: no inverse
    with_inverse = Pn.LUsolve(vn)           # inverse restored
    P_fixed = P.copy()
    P_fixed[1, 2] = -S(Y[k] * Z[k])
    Pf = evaluate(P_fixed, pts)
    inv_fixed = Pf.LUsolve(vn)              # inverse restored and entry (2,3) corrected
    diffs_vs_minus_M = entry_differences(P, -M)
    det_origin = origin_plane_determinant()
    values = dict(true=tuple(true), literal=tuple(literal), with_inverse=tuple(with_inverse),
                  inverse_and_entry_fixed=tuple(inv_fixed), entries_differing_from_minus_M=diffs_vs_minus_M,
                  det_origin_plane=det_origin)
    assert tuple(true) == SAMPLE_TRUE
    printed = sp.Eq(u, sp.MatMul(P, v, evaluate=False), evaluate=False)
    derived = sp.Eq(u, sp.MatMul(sp.Inverse(sp.MatrixSymbol("M", 3, 3)), sp.MatrixSymbol("r", 3, 1)), evaluate=False)
    pts_txt = "; ".join(fmt_vec(p) for p in pts)
    findings = [
        Finding("eq1_no_inverse", "Section II-B-1, eq. 1", "garbled_equation", 2,
                "The unknowns are printed as the matrix of point moments times the vector of coordinate sums; "
                "the normal equations need the inverse of that matrix.",
                f"points {pts_txt} lie on 2X - Y + 4Z - 20 = 0, so (A/D, B/D, C/D) = {fmt_vec(true)}; the printed "
                f"product (no inverse) gives {fmt_vec(literal)}",
                "tests/test_symbolic.py::test_eq1_printed_lacks_inverse"),
        Finding("eq1_entry_23", "Section II-B-1, eq. 1 (row 2, column 3)", "typo", 2,
                "Entry (2,3) of the printed matrix is the sum of Y X; the symmetric normal matrix needs the sum of Y Z "
                "(entry (3,2) is printed correctly).",
                f"printed matrix differs from minus the derived one only at {diffs_vs_minus_M}; with the inverse "
                f"restored but the entry left as printed the same points give {fmt_vec(with_inverse)}",
                "tests/test_symbolic.py::test_eq1_entry_23_misprint"),
        Finding("eq1_sign", "Section II-B-1, eq. 1", "garbled_equation", 2,
                "Both the matrix and the right-hand vector are printed negated, so even with the inverse restored "
                "and entry (2,3) corrected the result is minus (A/D, B/D, C/D); exactly one of the two should carry "
                "the minus sign.",
                f"inverse restored and entry fixed: {fmt_vec(inv_fixed)} = -{fmt_vec(true)}",
                "tests/test_symbolic.py::test_eq1_sign_pattern"),
        Finding("eq1_origin", "Section II-B-1, eq. 1", "missing_information", 2,
                "Normalising D to 1 cannot represent a plane through the origin: for points on such a plane the "
                "normal matrix is singular (its null vector is the plane normal), and near the origin it is "
                "ill-conditioned.",
                f"four points on X + Y + Z = 0: det of the normal matrix = {fmt(det_origin)}",
                "tests/test_symbolic.py::test_eq1_origin_plane_singular"),
    ]
    return Equation(
        eq=1, name="space plane fit (normal equations)",
        printed=printed, derived=derived, verdict="differs",
        printed_reading="(A/D, B/D, C/D) = P . v with P the 3x3 matrix of negated second moments (entry (2,3) "
                        "printed as -sum Y X) and v = -(sum X, sum Y, sum Z); no inverse is printed.",
        derived_summary="minimise sum (a X + b Y + c Z + 1)^2 with (a,b,c) = (A/D,B/D,C/D): "
                        "M (a,b,c)^T = -(sum X, sum Y, sum Z)^T with M = sum of [X,Y,Z]^T [X,Y,Z]; "
                        "(a,b,c) = -M^-1 (sum X, sum Y, sum Z).",
        counterexample=f"points {pts_txt}: derived {fmt_vec(true)}; printed without inverse {fmt_vec(literal)}; "
                       f"with inverse {fmt_vec(with_inverse)}; with inverse and entry (2,3) fixed {fmt_vec(inv_fixed)}",
        notes="Three independent misprints (missing inverse, entry (2,3), one sign too many). D = 1 excludes "
              "planes through the origin (singular normal matrix).",
        garbled=("missing inverse", "entry (2,3): sum Y X for sum Y Z", "sign of matrix and vector both negative"),
        findings=findings, values=values,
        printed_latex=sp.latex(u) + " = " + sp.latex(P) + r" \cdot " + sp.latex(v),
        derived_latex=sp.latex(u) + " = " + sp.latex(M) + "^{-1}" + sp.latex(r),
    )

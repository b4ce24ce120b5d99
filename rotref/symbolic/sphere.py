"""Equation 2 (Section II-B-2): linearised least-squares sphere through the fitting points.

Functional model: ``|P_k|^2 = 2a X_k + 2b Y_k + 2c Z_k + (R^2 - a^2 - b^2 - c^2)`` is linear in
``u = (2a, 2b, 2c, R^2 - a^2 - b^2 - c^2)``; minimise ``sum_k (|P_k|^2 - [X_k, Y_k, Z_k, 1] u)^2`` (mm^4).
The normal equations are obtained by differentiating that objective.
"""

from __future__ import annotations

import mpmath
from collections.abc import Sequence
from typing import TypeAlias

import sympy as sp

from .. import paper
from ._core import Equation, Finding, fmt, fmt_vec

__all__ = ["sphere_through_printed", "U_MEANING", "SAMPLE_POINTS", "SAMPLE_TRUE", "TABLE2_SCALE_OFFSET", "PRINTED_LHS",
           "derived_normal_equations", "printed_matrix", "printed_vector", "centre_radius_from_printed_lhs",
           "centre_radius_from_u", "coplanar_determinant", "near_coplanar_condition", "equation"]

Vec: TypeAlias = Sequence[sp.Expr] | sp.Matrix
"""A point or vector: a sequence of SymPy numbers or expressions, or a column Matrix."""
from .plane import S, X, Y, Z, evaluate, entry_differences, i, k

a, b, c, R = sp.symbols("a b c R", real=True)
U = sp.symbols("u1:5", real=True)
#: meaning of the linear unknowns
U_MEANING = (2 * a, 2 * b, 2 * c, R ** 2 - a ** 2 - b ** 2 - c ** 2)

#: exact points on the sphere with centre (1, 2, 3) and radius 5 (not coplanar)
SAMPLE_POINTS = tuple(tuple(map(sp.Integer, p)) for p in
                      ((6, 2, 3), (1, 7, 3), (1, 2, 8), (1, 2, -2), (4, 6, 3)))
SAMPLE_TRUE = (1, 2, 3, 5)
#: a centre at the coordinate scale of Table 2 (mm)
TABLE2_SCALE_OFFSET = (-10000.0, -1000.0, 1500.0)


def derived_normal_equations() -> tuple[sp.Matrix, sp.Matrix]:
    """Normal equations ``N u = v`` of the linearised sphere fit (from the gradient, halved)."""
    w = X[k] ** 2 + Y[k] ** 2 + Z[k] ** 2
    row = (X[k], Y[k], Z[k], 1)
    f = (w - sum(r * u for r, u in zip(row, U))) ** 2
    grads = [sp.expand(-sp.diff(f, u) / 2) for u in U]   # = row_j * (w - row.u)
    zero = {u: 0 for u in U}
    N = sp.Matrix(4, 4, lambda j, l: S(sp.expand(-sp.diff(grads[j], U[l]))))
    v = sp.Matrix(4, 1, lambda j, _: S(sp.expand(grads[j].subs(zero))))
    return N, v


def printed_matrix() -> sp.Matrix:
    """The 4x4 matrix of eq. 2 as printed (entry (2,3) reads -sum Y X, entry (4,4) reads +i)."""
    return sp.Matrix([
        [-S(X[k] ** 2), -S(X[k] * Y[k]), -S(X[k] * Z[k]), -S(X[k])],
        [-S(X[k] * Y[k]), -S(Y[k] ** 2), -S(Y[k] * X[k]), -S(Y[k])],
        [-S(X[k] * Z[k]), -S(Y[k] * Z[k]), -S(Z[k] ** 2), -S(Z[k])],
        [-S(X[k]), -S(Y[k]), -S(Z[k]), i],
    ])


def printed_vector() -> sp.Matrix:
    w = X[k] ** 2 + Y[k] ** 2 + Z[k] ** 2
    return sp.Matrix([S(X[k] * w), S(Y[k] * w), S(Z[k] * w), S(w)])


PRINTED_LHS = sp.Matrix([2 * a, 2 * b, 2 * c, a ** 2 + b ** 2 + c ** 2 - R ** 2])


def centre_radius_from_printed_lhs(lhs: Vec) -> tuple[sp.Expr, sp.Expr, sp.Expr, sp.Expr]:
    """(a, b, c, R) implied by a value of the printed left-hand side (NaN-free: R may be imaginary)."""
    aa, bb, cc = (sp.nsimplify(x) / 2 for x in lhs[:3])
    r2 = aa ** 2 + bb ** 2 + cc ** 2 - lhs[3]
    return (aa, bb, cc, sp.sqrt(r2))


def centre_radius_from_u(u: Vec) -> tuple[sp.Expr, sp.Expr, sp.Expr, sp.Expr]:
    aa, bb, cc = (x / 2 for x in u[:3])
    return (aa, bb, cc, sp.sqrt(u[3] + aa ** 2 + bb ** 2 + cc ** 2))


def coplanar_determinant() -> sp.Expr:
    """det N for four exactly concyclic (hence coplanar) points: the circle x^2 + y^2 = 25, z = 0."""
    N, _ = derived_normal_equations()
    pts = [(5, 0, 0), (3, 4, 0), (0, 5, 0), (-4, 3, 0)]
    return evaluate(N, [tuple(map(sp.Integer, p)) for p in pts]).det()


def near_coplanar_condition(z_noise: Sequence[float] = (0.0, 0.05, -0.05, 0.02), radius: float = 550.0,
                            offset: Sequence[float] = (0.0, 0.0, 0.0)) -> float:
    """2-norm condition number of N for four points at 0, 30, 60, 90 deg on a circle of ``radius`` mm
    whose heights are perturbed by ``z_noise`` mm (a paper-like case: RD = 1100 mm, four points),
    the circle centred at ``offset`` (mm)."""
    with mpmath.workdps(50):
        pts = []
        for ang, dz in zip((0, 30, 60, 90), z_noise):
            t = mpmath.radians(ang)
            pts.append((offset[0] + radius * mpmath.cos(t), offset[1] + radius * mpmath.sin(t),
                        offset[2] + mpmath.mpf(dz)))
        A = mpmath.matrix([[p[0], p[1], p[2], 1] for p in pts])
        N = A.T * A
        s = mpmath.svd_r(N, compute_uv=False)
        return float(max(s) / min(s))


def equation() -> Equation:
    N, v = derived_normal_equations()
    P, pv = printed_matrix(), printed_vector()
    pts = SAMPLE_POINTS
    Nn, vn, Pn, pvn = (evaluate(m, pts) for m in (N, v, P, pv))
    u_true = Nn.LUsolve(vn)
    true = centre_radius_from_u(u_true)
    assert tuple(true) == SAMPLE_TRUE
    literal = Pn * pvn
    with_inverse = Pn.LUsolve(pvn)
    P_fix = P.copy()
    P_fix[1, 2] = -S(Y[k] * Z[k])
    inv_fix23 = evaluate(P_fix, pts).LUsolve(pvn)
    P_fix2 = P_fix.copy()
    P_fix2[3, 3] = -i
    inv_fix_all = evaluate(P_fix2, pts).LUsolve(pvn)
    diffs = entry_differences(P, -N)
    det_cop = coplanar_determinant()
    cond = near_coplanar_condition()
    cond_offset = near_coplanar_condition(offset=TABLE2_SCALE_OFFSET)
    on_paper = {n: sphere_through_printed(n) for n in (9, 12)}
    read_inv = centre_radius_from_printed_lhs(with_inverse)
    read_fix23 = centre_radius_from_printed_lhs(inv_fix23)
    read_all = centre_radius_from_printed_lhs(inv_fix_all)
    values = dict(true=true, u_true=tuple(u_true), literal=tuple(literal), with_inverse=tuple(with_inverse),
                  inverse_fix23=tuple(inv_fix23), inverse_fix_all=tuple(inv_fix_all),
                  entries_differing_from_minus_N=diffs, det_coplanar=det_cop, cond_near_coplanar=cond, cond_near_coplanar_offset=cond_offset,
                  centre_radius_inverse=read_inv, centre_radius_fix23=read_fix23, centre_radius_fix_all=read_all)
    pts_txt = "; ".join(fmt_vec(p) for p in pts)
    findings = [
        Finding("eq2_no_inverse", "Section II-B-2, eq. 2", "garbled_equation", 2,
                "As in eq. 1 the solution is printed as a matrix times a vector; the normal equations need the "
                "inverse of the 4x4 matrix.",
                f"points {pts_txt} lie on the sphere centre (1, 2, 3), R = 5, so the left side should be "
                f"(2, 4, 6, -11); the printed product gives {fmt_vec(literal)}",
                "tests/test_symbolic.py::test_eq2_printed_lacks_inverse"),
        Finding("eq2_entries", "Section II-B-2, eq. 2 (entries (2,3) and (4,4))", "typo", 2,
                "The printed matrix equals minus the derived normal matrix except at entry (2,3), printed as the "
                "sum of Y X instead of Y Z, and entry (4,4), printed +i where the sign pattern needs -i.",
                f"entries differing from -N: {diffs}; inverse restored, entries as printed: centre "
                f"{fmt_vec(read_inv[:3])}, R = {fmt(read_inv[3])}; only (2,3) fixed: centre "
                f"{fmt_vec(read_fix23[:3])}, R = {fmt(read_fix23[3])}",
                "tests/test_symbolic.py::test_eq2_entry_misprints"),
        Finding("eq2_sign", "Section II-B-2, eq. 2 (left-hand side)", "garbled_equation", 2,
                "With both entries fixed the printed matrix is -N, which returns -u: the last unknown "
                "(a^2+b^2+c^2-R^2) then comes out right but 2a, 2b, 2c come out negated, so no single reading "
                "makes the print consistent.",
                f"inverse restored, both entries fixed: left side = {fmt_vec(inv_fix_all)} against the true "
                f"(2, 4, 6, -11); implied centre {fmt_vec(read_all[:3])}",
                "tests/test_symbolic.py::test_eq2_sign_pattern"),
        Finding("eq2_coplanar", "Section II-B-2, eq. 2 with Section III data (4 points per circle)",
                "missing_information", 2,
                "Points on one circle are coplanar, so the sphere through them is not unique: the 4x4 normal "
                "matrix is singular for exactly concyclic points and badly conditioned for the paper's few, "
                "nearly coplanar points; the sphere centre is then fixed by the noise along the circle's axis. "
                "At the coordinate scale of Table 2 the unscaled normal equations are beyond float64 (condition "
                "number above 1/eps = 4.5e15) unless the coordinates are centred first. On the paper's own four "
                f"points the sphere of eq. 2 is far from the circle: radius {on_paper[9][1]:.2f} mm through "
                f"Table 9's, {on_paper[12][1]:.2f} mm through Table 12's, many times the circles' radii (Tables 10 "
                "and 13); only its cut with the plane gives the circle.",
                f"sphere of eq. 2 through Table 9's points: centre {_vec2(on_paper[9][0])}, R {on_paper[9][1]:.2f} "
                f"mm; through Table 12's: centre {_vec2(on_paper[12][0])}, R {on_paper[12][1]:.2f} mm; "
                f"det N = {fmt(det_cop)} for 4 points on x^2+y^2 = 25, z = 0; condition number "
                f"{fmt(cond, 3)} for 4 points on a 550 mm circle with heights perturbed by at most 0.05 mm, "
                f"{fmt(cond_offset, 3)} for the same circle centred at {fmt_vec(TABLE2_SCALE_OFFSET)} mm "
                f"(the scale of Table 2)",
                "tests/test_symbolic.py::test_eq2_coplanar_singular"),
    ]
    u = sp.Matrix(U_MEANING)
    return Equation(
        eq=2, name="linearised sphere fit (normal equations)",
        printed=sp.Eq(PRINTED_LHS, sp.MatMul(P, pv, evaluate=False), evaluate=False),
        derived=sp.Eq(u, sp.MatMul(sp.Inverse(sp.MatrixSymbol("N", 4, 4)), sp.MatrixSymbol("v", 4, 1)), evaluate=False),
        verdict="differs",
        printed_reading="(2a, 2b, 2c, a^2+b^2+c^2-R^2) = P . v with P the negated 4x4 moment matrix except "
                        "P(4,4) = +i and P(2,3) = -sum Y X; v = (sum X|P|^2, sum Y|P|^2, sum Z|P|^2, sum |P|^2); "
                        "no inverse printed.",
        derived_summary="N u = v with N = sum [X,Y,Z,1]^T [X,Y,Z,1], v = sum [X,Y,Z,1]^T |P|^2, "
                        "u = (2a, 2b, 2c, R^2-a^2-b^2-c^2); u = N^-1 v.",
        counterexample=f"sphere centre (1,2,3), R = 5 through {pts_txt}: derived u = {fmt_vec(u_true)}; printed "
                       f"product {fmt_vec(literal)}; inverse restored {fmt_vec(with_inverse)}; "
                       f"(2,3) and (4,4) fixed {fmt_vec(inv_fix_all)}",
        notes="Missing inverse, two misprinted entries, inconsistent signs. With points from one circle the "
              "sphere is undetermined (singular N); with 4 nearly coplanar points it is ill-posed.",
        garbled=("missing inverse", "entry (2,3): sum Y X", "entry (4,4): +i", "sign of the left-hand side"),
        findings=findings, values=values,
        printed_latex=sp.latex(PRINTED_LHS) + " = " + sp.latex(P) + r" \cdot " + sp.latex(pv),
        derived_latex=sp.latex(u) + " = " + sp.latex(N) + "^{-1}" + sp.latex(v),
    )


def sphere_through_printed(table: int) -> tuple[tuple[float, float, float], float]:
    """The sphere of eq. 2 through the four printed points of Table ``table`` (9 or 12), exactly: with
    four points the linearised fit interpolates, x^2 + y^2 + z^2 + D x + E y + F z + G = 0 solved in
    rationals from the printed digits. Returns the centre (mm) and the radius (mm) as floats."""
    rows = paper.printed(table).to_numpy()
    if rows.shape != (4, 3):
        raise ValueError(f"Table {table} does not hold four points of three coordinates")
    pts = [[sp.Rational(str(v)) for v in row] for row in rows]
    A = sp.Matrix([[x, y, z, 1] for x, y, z in pts])
    b = sp.Matrix([-(x * x + y * y + z * z) for x, y, z in pts])
    D, E, F, G = A.LUsolve(b)
    centre = (-D / 2, -E / 2, -F / 2)
    r2 = sum(c * c for c in centre) - G
    return (float(centre[0]), float(centre[1]), float(centre[2])), float(sp.sqrt(r2))


def _vec2(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:.2f}" for x in v) + ")"

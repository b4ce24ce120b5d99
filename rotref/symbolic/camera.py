"""Equation 9 (Section II-C-2): collinearity equations with the phi-omega-kappa rotation.

Functional model: ``R = R_phi(Y) R_omega(X) R_kappa(Z)`` with entries laid out as
``[[a1, a2, a3], [b1, b2, b3], [c1, c2, c3]]``; the camera-frame vector of an object point is
``R^T (P - S)`` (S = projection centre, mm); the ideal image point (no principal point, no distortion)
is ``x = -f (a1 dX + b1 dY + c1 dZ) / (a3 dX + b3 dY + c3 dZ)`` and the same with a2, b2, c2 for y, in
the units of ``f`` (image-plane mm).
"""

from __future__ import annotations

import sympy as sp

from ._core import Equation, Finding, GeneratedFunction, fmt

__all__ = ["PIXEL_MM", "LATEX_NAMES", "JAC_PARAMS", "r_phi", "r_omega", "r_kappa", "derived_rotation",
           "printed_rotation", "derived_xy", "derived_depth", "printed_xy", "derived_jacobian", "checks",
           "equation", "codegen_specs"]

phi, omega, kappa = sp.symbols("phi omega kappa", real=True)
X, Y, Z, Xs, Ys, Zs, f = sp.symbols("X Y Z Xs Ys Zs f", real=True)
dx_pp, dy_pp = sp.symbols(r"\Delta_x \Delta_y", real=True)

#: Table 4 principal-point offsets (mm) and Table 3 pixel pitch (mm)
TABLE4_DX, TABLE4_DY = sp.Rational(-787, 10000), sp.Rational(-1242, 10000)
PIXEL_MM = sp.Rational(414, 100000)


def r_phi(t: sp.Expr = phi) -> sp.Matrix:
    """Primary rotation about the Y axis (phi)."""
    return sp.Matrix([[sp.cos(t), 0, -sp.sin(t)], [0, 1, 0], [sp.sin(t), 0, sp.cos(t)]])


def r_omega(t: sp.Expr = omega) -> sp.Matrix:
    """Secondary rotation about the X axis (omega)."""
    return sp.Matrix([[1, 0, 0], [0, sp.cos(t), -sp.sin(t)], [0, sp.sin(t), sp.cos(t)]])


def r_kappa(t: sp.Expr = kappa) -> sp.Matrix:
    """Tertiary rotation about the Z axis (kappa)."""
    return sp.Matrix([[sp.cos(t), -sp.sin(t), 0], [sp.sin(t), sp.cos(t), 0], [0, 0, 1]])


def derived_rotation() -> sp.Matrix:
    return r_phi() * r_omega() * r_kappa()


def printed_rotation() -> sp.Matrix:
    """a1..c3 as printed below eq. 9, laid out [[a1,a2,a3],[b1,b2,b3],[c1,c2,c3]]."""
    cp, sp_, co, so, ck, sk = (sp.cos(phi), sp.sin(phi), sp.cos(omega), sp.sin(omega), sp.cos(kappa), sp.sin(kappa))
    return sp.Matrix([
        [cp * ck - sp_ * so * sk, -cp * sk - sp_ * so * ck, -sp_ * co],
        [co * sk, co * ck, -so],
        [sp_ * ck + cp * so * sk, -sp_ * sk + cp * so * ck, cp * co],
    ])


def derived_xy(R: sp.Matrix | None = None) -> tuple[sp.Expr, sp.Expr]:
    """Ideal image coordinates (x, y) from the collinearity condition, no principal point."""
    R = derived_rotation() if R is None else R
    d = sp.Matrix([X - Xs, Y - Ys, Z - Zs])
    cam = R.T * d
    return (-f * cam[0] / cam[2], -f * cam[1] / cam[2])


def derived_depth(R: sp.Matrix | None = None) -> sp.Expr:
    """The denominator of eq. 9, ``w = a3 dX + b3 dY + c3 dZ``: the third camera-frame coordinate of
    ``R^T (P - S)`` (mm), negative for a point in front of the camera."""
    R = derived_rotation() if R is None else R
    return (R.T * sp.Matrix([X - Xs, Y - Ys, Z - Zs]))[2]


def printed_xy() -> tuple[sp.Expr, sp.Expr]:
    """eq. 9 as printed, with the principal-point term ``- Delta x``, ``- Delta y``."""
    x, y = derived_xy(printed_rotation())
    return (x - dx_pp, y - dy_pp)


LATEX_NAMES = {Xs: "X_S", Ys: "Y_S", Zs: "Z_S"}

JAC_PARAMS = (Xs, Ys, Zs, phi, omega, kappa, X, Y, Z)


def derived_jacobian() -> sp.Matrix:
    x, y = derived_xy()
    return sp.Matrix([[sp.diff(e, q) for q in JAC_PARAMS] for e in (x, y)])


def checks() -> dict[str, object]:
    R = derived_rotation()
    return dict(
        orthonormal=sp.simplify(R.T * R - sp.eye(3)) == sp.zeros(3, 3),
        det=sp.simplify(R.det()),
        entries_match=sp.simplify(R - printed_rotation()) == sp.zeros(3, 3),
    )


def equation() -> Equation:
    ch = checks()
    assert ch["orthonormal"] and ch["det"] == 1 and ch["entries_match"]
    x_pr, _ = printed_xy()
    x_der, _ = derived_xy()
    # standard form: x = x_p - f(...) with x_p the principal point; the print has -Delta x
    xp = sp.Symbol("x_p")
    diff_if_offset = sp.simplify((x_der + xp).subs(xp, TABLE4_DX) - x_pr.subs(dx_pp, TABLE4_DX))
    dy_if_offset = 2 * TABLE4_DY
    findings = [
        Finding("eq9_principal_point_sign", "Section II-C-2, eq. 9 and Table 4", "missing_information", 2,
                "The principal-point term enters eq. 9 as -Delta x, -Delta y, while Table 4 calls Delta x, Delta y "
                "the offset of the image centre. If they are the principal point itself (the usual x - x_p = "
                "-f(...) form) the sign is reversed; the paper does not say which convention the values follow.",
                f"with Table 4 values the two readings differ by 2 Delta x = {fmt(abs(diff_if_offset))} mm "
                f"({fmt(abs(diff_if_offset) / PIXEL_MM, 4)} px) and 2 Delta y = {fmt(abs(dy_if_offset))} mm "
                f"({fmt(abs(dy_if_offset) / PIXEL_MM, 4)} px)",
                "tests/test_symbolic.py::test_eq9_principal_point_sign"),
    ]
    R = derived_rotation()
    return Equation(
        eq=9, name="collinearity equations, phi-omega-kappa rotation",
        printed=(sp.Eq(sp.Symbol("x_o2"), x_pr), sp.Eq(sp.Symbol("y_o2"), printed_xy()[1])),
        derived=(sp.Eq(sp.Symbol("x"), x_der), sp.Eq(sp.Symbol("y"), derived_xy()[1])),
        verdict="identical",
        printed_reading="x = -f (a1 dX + b1 dY + c1 dZ)/(a3 dX + b3 dY + c3 dZ) - Delta x and likewise y with "
                        "a2, b2, c2 (the -f is printed on its own line); a1..c3 as listed below the equation.",
        derived_summary="R = R_phi(Y) R_omega(X) R_kappa(Z); every printed a1..c3 equals the product entry; "
                        "R^T R = I and det R = 1 hold symbolically; x = -f (R^T dP)_1 / (R^T dP)_3.",
        counterexample="",
        notes="Rotation and projection match the print term by term. The sign of the principal-point term "
              "depends on an unstated convention (see finding). The printed equation has the -f separated from "
              "the fraction by a line break (layout only).",
        findings=findings,
        values=dict(checks=ch, two_dx=abs(diff_if_offset), two_dy=abs(dy_if_offset)),
        printed_latex=r",\quad ".join(sp.latex(e, symbol_names=LATEX_NAMES) for e in (
            sp.Eq(sp.Symbol("x_o2"), x_pr), sp.Eq(sp.Symbol("y_o2"), printed_xy()[1]))),
        derived_latex=(r"R = R_\varphi R_\omega R_\kappa = " + sp.latex(R) + r",\quad x = "
                       + sp.latex(x_der, symbol_names=LATEX_NAMES) + r",\quad y = "
                       + sp.latex(derived_xy()[1], symbol_names=LATEX_NAMES)),
    )


def codegen_specs() -> list[GeneratedFunction]:
    R = derived_rotation()
    x, y = derived_xy()
    J = derived_jacobian()
    common_args = (X, Y, Z, Xs, Ys, Zs, phi, omega, kappa, f)
    return [
        GeneratedFunction(
            name="rotation_matrix", args=(phi, omega, kappa), outputs=tuple(R), kind="array", shape=(3, 3),
            doc="Rotation matrix R = R_phi(Y) R_omega(X) R_kappa(Z) (angles in rad).\n\n"
                "Layout ``[[a1, a2, a3], [b1, b2, b3], [c1, c2, c3]]`` as listed below eq. 9; the\n"
                "camera-frame vector of an object point P is ``R^T (P - S)``. Returns shape (..., 3, 3).\n\n"
                "Paper: Section II-C-2, eq. 9.",
            equation="9", module="rotref.symbolic.camera"),
        GeneratedFunction(
            name="collinearity_xy", args=common_args, outputs=(x, y), kind="tuple",
            doc="Ideal image coordinates (x, y) of object point (X, Y, Z) by the collinearity equations.\n\n"
                "Functional model: ``x = -f (a1 dX + b1 dY + c1 dZ) / (a3 dX + b3 dY + c3 dZ)``, ``y`` with\n"
                "a2, b2, c2, where dX = X - Xs etc. (object mm), angles in rad, f in image-plane mm; no\n"
                "principal point and no distortion. Result in the units of f.\n\n"
                "Paper: Section II-C-2, eq. 9 (without the -Delta x, -Delta y terms).",
            equation="9", module="rotref.symbolic.camera"),
        GeneratedFunction(
            name="collinearity_depth", args=common_args[:-1], outputs=(derived_depth(),), kind="scalar",
            doc="Depth w of object point (X, Y, Z) in the camera frame: the denominator of eq. 9.\n\n"
                "Functional model: ``w = a3 dX + b3 dY + c3 dZ`` with dX = X - Xs etc. (object mm) and a3, b3,\n"
                "c3 the third column of R (angles in rad); ``w < 0`` for a point in front of the camera.\n\n"
                "Paper: Section II-C-2, eq. 9 (the denominator of both collinearity equations).",
            equation="9", module="rotref.symbolic.camera"),
        GeneratedFunction(
            name="collinearity_jacobian", args=common_args, outputs=tuple(J), kind="array", shape=(2, 9),
            doc="Jacobian of the ideal image coordinates (x, y) of eq. 9.\n\n"
                "Rows (x, y); columns d/d(Xs, Ys, Zs, phi, omega, kappa, X, Y, Z). Units: image mm per object\n"
                "mm for positions, image mm per rad for the angles. Returns shape (..., 2, 9).\n\n"
                "Paper: Section II-C-2, eq. 9 (derivatives of the derived collinearity equations).",
            equation="9", module="rotref.symbolic.camera"),
    ]

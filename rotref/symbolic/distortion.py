"""Equations 10-13 (Section II-C-2, Definition 3): lens distortion offsets and their inverse.

Functional models (image-plane coordinates x, y; r^2 = x^2 + y^2):
- printed eqs. 10-11: ``dx = k1 x r^2 + [q1 (3x^2 + y^2) + 2 q2 x y] + s1 r^2``,
  ``dy = k2 y r^2 + [q2 (3x^2 + y^2) + 2 q1 x y] + s2 r^2`` (k1 on x, k2 on y).
- standard Brown-Conrady with thin prism (the reference model): radial ``(x, y) (k1 r^2 + k2 r^4)``,
  decentering ``p1 (r^2 + 2x^2) + 2 p2 x y`` and ``p2 (r^2 + 2y^2) + 2 p1 x y``, thin prism ``s1 r^2``,
  ``s2 r^2``.
- printed eqs. 12-13: ``x_A = x_a - dx(x_a, y_a)``: one fixed-point step towards the exact inverse
  ``x_a = x_A + dx(x_A, y_A)`` of the forward model.
"""

from __future__ import annotations

from typing import TypeAlias

import mpmath
import sympy as sp

from ._core import Equation, Finding, GeneratedFunction, factor, fmt, fmt_vec

__all__ = ["TABLE5_F1", "CORNER", "printed_offset", "brown_offset", "printed_terms", "brown_terms",
           "term_differences", "printed_first_order", "exact_inverse_series", "first_order_error_leading",
           "exact_inverse_numeric", "paper_scale_numbers", "equation_10_11", "equation_12_13",
           "codegen_specs"]

Num: TypeAlias = sp.Expr | float
"""A SymPy expression or a number."""

x, y, k1, k2, q1, q2, s1, s2, p1, p2 = sp.symbols("x y k1 k2 q1 q2 s1 s2 p1 p2", real=True)
tau = sp.Symbol("tau", positive=True)   # bookkeeping scale of all distortion coefficients

#: Table 4 (k1, k2; the other coefficients are 0), Table 5 f1 (mm), Table 3 sensor half-size (mm)
TABLE4_K1, TABLE4_K2 = -0.1097, -0.0137
TABLE5_F1 = 57.30
CORNER = (8688 * 4.14e-3 / 2, 5792 * 4.14e-3 / 2)


def printed_offset(x: Num = x, y: Num = y, k1: Num = k1, k2: Num = k2, q1: Num = q1, q2: Num = q2, s1: Num = s1,
                   s2: Num = s2) -> tuple[sp.Expr, sp.Expr]:
    r2 = x ** 2 + y ** 2
    dx = k1 * x * r2 + (q1 * (3 * x ** 2 + y ** 2) + 2 * q2 * x * y) + s1 * r2
    dy = k2 * y * r2 + (q2 * (3 * x ** 2 + y ** 2) + 2 * q1 * x * y) + s2 * r2
    return dx, dy


def brown_offset(x: Num = x, y: Num = y, k1: Num = k1, k2: Num = k2, p1: Num = p1, p2: Num = p2, s1: Num = s1,
                 s2: Num = s2) -> tuple[sp.Expr, sp.Expr]:
    r2 = x ** 2 + y ** 2
    radial = k1 * r2 + k2 * r2 ** 2
    dx = x * radial + (p1 * (r2 + 2 * x ** 2) + 2 * p2 * x * y) + s1 * r2
    dy = y * radial + (p2 * (r2 + 2 * y ** 2) + 2 * p1 * x * y) + s2 * r2
    return dx, dy


def printed_terms() -> tuple[tuple[sp.Expr, ...], tuple[sp.Expr, ...]]:
    """Printed (radial, decentering, thin prism) terms per axis."""
    r2 = x ** 2 + y ** 2
    return ((k1 * x * r2, q1 * (3 * x ** 2 + y ** 2) + 2 * q2 * x * y, s1 * r2),
            (k2 * y * r2, q2 * (3 * x ** 2 + y ** 2) + 2 * q1 * x * y, s2 * r2))


def brown_terms(p1: Num = q1, p2: Num = q2) -> tuple[tuple[sp.Expr, ...], tuple[sp.Expr, ...]]:
    """Standard (radial, decentering, thin prism) terms per axis (decentering coefficients named q)."""
    r2 = x ** 2 + y ** 2
    radial = k1 * r2 + k2 * r2 ** 2
    return ((x * radial, p1 * (r2 + 2 * x ** 2) + 2 * p2 * x * y, s1 * r2),
            (y * radial, p2 * (r2 + 2 * y ** 2) + 2 * p1 * x * y, s2 * r2))


def term_differences() -> tuple[tuple[sp.Expr, ...], ...]:
    """Printed minus standard per axis and per term: ((radial, decentering, thin prism) for x, for y)."""
    return tuple(tuple(factor(sp.expand(u - v)) for u, v in zip(pa, ba))
                 for pa, ba in zip(printed_terms(), brown_terms()))


def printed_first_order(xa: Num = x, ya: Num = y, **coef: Num) -> tuple[sp.Expr, sp.Expr]:
    dx, dy = printed_offset(xa, ya, **coef)
    return xa - dx, ya - dy


def exact_inverse_series(order: int = 2) -> tuple[sp.Expr, sp.Expr]:
    """Exact inverse of the printed forward model as a series in the coefficient scale tau.

    Returns (x_A, y_A) to ``O(tau^(order+1))``, with the measured point (x, y).
    """
    e = [[sp.Symbol(f"ex{j}"), sp.Symbol(f"ey{j}")] for j in range(1, order + 1)]
    xA = x + sum(e[j][0] * tau ** (j + 1) for j in range(order))
    yA = y + sum(e[j][1] * tau ** (j + 1) for j in range(order))
    dx, dy = printed_offset(xA, yA, *(tau * c for c in (k1, k2, q1, q2, s1, s2)))
    rx = sp.expand(xA + dx - x)
    ry = sp.expand(yA + dy - y)
    sol: dict = {}
    for j in range(order):
        cx = sp.expand(rx.coeff(tau, j + 1).subs(sol))
        cy = sp.expand(ry.coeff(tau, j + 1).subs(sol))
        s = sp.solve([cx, cy], e[j], dict=True)[0]
        sol.update({kk: sp.expand(v) for kk, v in s.items()})
    return sp.expand(xA.subs(sol)), sp.expand(yA.subs(sol))


def first_order_error_leading() -> tuple[sp.Expr, sp.Expr]:
    """Leading term (order tau^2) of exact inverse minus eqs. 12-13: J(x) . delta(x)."""
    ex, ey = exact_inverse_series(2)
    return factor(ex.coeff(tau, 2)), factor(ey.coeff(tau, 2))


def exact_inverse_numeric(xa: float, ya: float, k1v: float, k2v: float,
                          scale: float = 1.0) -> tuple[float, float] | None:
    """Solve ``x_a = x_A + dx(x_A, y_A)`` (printed model, q = s = 0) at 50 digits.

    Coordinates are divided by ``scale`` before the model is applied (``scale = f`` for coefficients
    defined on normalised coordinates) and multiplied back. Returns (x_A, y_A) or None if no root.
    """
    with mpmath.workdps(50):
        u, v = mpmath.mpf(xa) / scale, mpmath.mpf(ya) / scale
        F = lambda X, Y: [X + k1v * X * (X * X + Y * Y) - u, Y + k2v * Y * (X * X + Y * Y) - v]
        try:
            root = mpmath.findroot(F, (u, v))
        except (ValueError, ZeroDivisionError):
            return None
        return float(root[0] * scale), float(root[1] * scale)


def paper_scale_numbers() -> dict[str, dict]:
    """Distortion size and first-order error at the sensor corner for two unit readings of Table 4."""
    cx, cy = CORNER
    out = {}
    # reading 1: coefficients apply to image-plane mm
    dx, dy = (float(v) for v in printed_offset(cx, cy, TABLE4_K1, TABLE4_K2, 0, 0, 0, 0))
    bx, by = (float(v) for v in brown_offset(cx, cy, TABLE4_K1, TABLE4_K2, 0, 0, 0, 0))
    r2 = cx * cx + cy * cy
    out["mm"] = dict(printed=(dx, dy), brown=(bx, by), k1r2=TABLE4_K1 * r2,
                     contraction=abs(TABLE4_K1) * 3 * r2)
    # reading 2: coefficients on coordinates normalised by f (as in the MATLAB toolbox)
    F = TABLE5_F1
    u, v = cx / F, cy / F
    dxn, dyn = (float(w) * F for w in printed_offset(u, v, TABLE4_K1, TABLE4_K2, 0, 0, 0, 0))
    bxn, byn = (float(w) * F for w in brown_offset(u, v, TABLE4_K1, TABLE4_K2, 0, 0, 0, 0))
    xa, ya = cx + dxn, cy + dyn            # a distorted corner point
    fo_n = [float(w) for w in printed_first_order(xa / F, ya / F, k1=TABLE4_K1, k2=TABLE4_K2,
                                                   q1=0, q2=0, s1=0, s2=0)]
    fo = (fo_n[0] * F, fo_n[1] * F)
    ex = exact_inverse_numeric(xa, ya, TABLE4_K1, TABLE4_K2, scale=F)
    if ex is None:
        raise ValueError("the exact inverse of the distortion at the sensor corner has no root")
    out["normalised"] = dict(printed=(dxn, dyn), brown=(bxn, byn), k1r2=TABLE4_K1 * (u * u + v * v),
                             distorted=(xa, ya), first_order=fo, exact=ex,
                             first_order_error=(fo[0] - ex[0], fo[1] - ex[1]))
    return out


def equation_10_11(eq: int) -> Equation:
    diffs = term_differences()
    nums = paper_scale_numbers()
    mm, nm = nums["mm"], nums["normalised"]
    # decentering-only counterexample for the y term
    pt, qv = (10.0, 5.0), 1e-4
    dec_pr = float(printed_offset(*pt, 0, 0, 0, qv, 0, 0)[1])
    dec_br = float(brown_offset(*pt, 0, 0, 0, qv, 0, 0)[1])
    axis = "x" if eq == 10 else "y"
    j = 0 if eq == 10 else 1
    findings = []
    if eq == 10:
        findings = [
            Finding("eq10_radial", "Section II-C-2, eqs. 10-11 (radial terms)", "method_mismatch", 2,
                    "The radial term is printed as k1 x r^2 for x and k2 y r^2 for y, as if k1, k2 were per-axis "
                    "coefficients; in the standard model (and in the toolbox named in Section III-A) k1 and k2 are "
                    "the r^2 and r^4 coefficients shared by both axes.",
                    f"Table 4 at the sensor corner {fmt_vec(CORNER)} mm, coefficients on normalised coordinates "
                    f"(f = {TABLE5_F1} mm): printed ({fmt(nm['printed'][0])}, {fmt(nm['printed'][1])}) mm, "
                    f"standard ({fmt(nm['brown'][0])}, {fmt(nm['brown'][1])}) mm",
                    "tests/test_symbolic.py::test_eq10_11_radial_per_axis"),
            Finding("eq11_decentering", "Section II-C-2, eq. 11 (decentering term)", "typo", 2,
                    "The y decentering term is printed q2 (3x^2 + y^2); the standard term is q2 (x^2 + 3y^2) "
                    "(x and y exchanged). No effect on the paper's numbers since q1 = q2 = 0 in Table 4.",
                    f"x = {pt[0]}, y = {pt[1]}, q2 = {qv}: printed {fmt(dec_pr)}, standard {fmt(dec_br)}",
                    "tests/test_symbolic.py::test_eq11_decentering_y_term"),
            Finding("eq10_units", "Table 4 with eqs. 10-11", "missing_information", 2,
                    "The units of k1, k2 are not given. Applied to image-plane mm, Table 4 implies offsets far "
                    "larger than the sensor; applied to coordinates normalised by f they are plausible.",
                    f"at the corner {fmt_vec(CORNER)} mm: k1 r^2 = {fmt(mm['k1r2'])}, printed offset "
                    f"{fmt_vec(mm['printed'])} mm if in mm; {fmt_vec(nm['printed'])} mm if normalised by "
                    f"f = {TABLE5_F1} mm",
                    "tests/test_symbolic.py::test_eq10_table4_units"),
        ]
    dx_pr, dy_pr = printed_offset()
    dx_br, dy_br = brown_offset()
    d = sp.Symbol(rf"\delta_{axis}")
    return Equation(
        eq=eq, name=f"distortion offset, {axis} axis",
        printed=sp.Eq(d, (dx_pr, dy_pr)[j]), derived=sp.Eq(d, (dx_br, dy_br)[j]), verdict="differs",
        printed_reading=("dx = k1 x r^2 + [q1(3x^2+y^2) + 2 q2 x y] + s1 r^2" if eq == 10 else
                         "dy = k2 y r^2 + [q2(3x^2+y^2) + 2 q1 x y] + s2 r^2"),
        derived_summary=("dx = x(k1 r^2 + k2 r^4) + p1(r^2+2x^2) + 2 p2 x y + s1 r^2 (Brown-Conrady + thin prism)"
                         if eq == 10 else
                         "dy = y(k1 r^2 + k2 r^4) + p2(r^2+2y^2) + 2 p1 x y + s2 r^2 (Brown-Conrady + thin prism)"),
        counterexample=(f"printed - standard: radial {sp.sstr(diffs[j][0])}, decentering {sp.sstr(diffs[j][1])}, "
                        f"thin prism {sp.sstr(diffs[j][2])}; Table 4 at the corner (normalised reading): "
                        f"printed {fmt(nm['printed'][j])} mm, standard {fmt(nm['brown'][j])} mm"),
        notes=("Decentering and thin-prism x terms agree with the standard; only the radial term differs."
               if eq == 10 else
               "Radial term uses k2 alone; decentering term has x and y exchanged; thin prism agrees."),
        findings=findings,
        values=dict(difference=sum(diffs[j]), term_differences=diffs[j], paper=nums, decentering=(dec_pr, dec_br)),
    )


def equation_12_13(eq: int) -> Equation:
    lead = first_order_error_leading()
    lead_radial = tuple(factor(v.subs({q1: 0, q2: 0, s1: 0, s2: 0})) for v in lead)
    nums = paper_scale_numbers()
    nm, mm = nums["normalised"], nums["mm"]
    j = 0 if eq == 12 else 1
    axis = "x" if eq == 12 else "y"
    fo, ex = nm["first_order"], nm["exact"]
    err = nm["first_order_error"]
    findings = []
    if eq == 12:
        findings = [Finding(
            "eq12_first_order", "Section II-C-2, eqs. 12-13", "method_mismatch", 2,
            "Eqs. 12-13 subtract the offset evaluated at the distorted point; for the forward model of eqs. 10-11 "
            "this is one fixed-point step, exact only to first order in the coefficients (error about "
            "3|k r^2| times the offset). With Table 4 taken in image mm the step does not converge at all.",
            f"corner point distorted to ({fmt(nm['distorted'][0])}, {fmt(nm['distorted'][1])}) mm (normalised "
            f"reading): eqs. 12-13 give ({fmt(fo[0])}, {fmt(fo[1])}), exact inverse ({fmt(ex[0])}, {fmt(ex[1])}), "
            f"error ({fmt(err[0], 3)}, {fmt(err[1], 3)}) mm; mm reading: 3|k1| r^2 = {fmt(mm['contraction'], 4)} > 1",
            "tests/test_symbolic.py::test_eq12_13_first_order_error")]
    xA = sp.Symbol(rf"{axis}_A")
    xa_s = sp.Symbol(rf"{axis}_a")
    pr = printed_first_order()[j].subs({x: sp.Symbol("x_a"), y: sp.Symbol("y_a")})
    return Equation(
        eq=eq, name=f"first-order undistortion, {axis} axis",
        printed=sp.Eq(xA, pr),
        derived=sp.Eq(xa_s, xA + printed_offset(sp.Symbol("x_A"), sp.Symbol("y_A"))[j]),
        verdict="differs",
        printed_reading=f"{axis}_A = {axis}_a - delta_{axis}(x_a, y_a) with delta from eq. {10 + j}.",
        derived_summary=f"exact inverse: solve {axis}_a = {axis}_A + delta_{axis}(x_A, y_A); eq. {eq} is its "
                        f"first-order (one fixed-point step) approximation; its error is second order in the "
                        f"coefficients, radial part (q = s = 0) = {sp.sstr(lead_radial[j])}.",
        counterexample=f"Table 4, normalised reading, distorted corner point: eq. {eq} gives {fmt(fo[j])} mm, "
                       f"exact {fmt(ex[j])} mm (difference {fmt(err[j], 3)} mm)",
        notes="Exact if eqs. 10-11 are read as a correction model evaluated at measured points; as a forward "
              "(ideal to distorted) model, the step is first order with error O(k^2 r^5).",
        findings=findings,
        values=dict(leading_error=lead, leading_error_radial=lead_radial, paper=nums),
    )


def codegen_specs() -> list[GeneratedFunction]:
    dx, dy = printed_offset()
    bx, by = brown_offset()
    return [
        GeneratedFunction(
            name="distortion_offset_printed", args=(x, y, k1, k2, q1, q2, s1, s2), outputs=(dx, dy), kind="tuple",
            doc="Distortion offsets (dx, dy) exactly as printed in eqs. 10-11.\n\n"
                "Functional model: ``dx = k1 x r^2 + q1 (3x^2 + y^2) + 2 q2 x y + s1 r^2``,\n"
                "``dy = k2 y r^2 + q2 (3x^2 + y^2) + 2 q1 x y + s2 r^2`` with r^2 = x^2 + y^2. Units follow x, y\n"
                "(image-plane mm, or normalised coordinates if the coefficients are defined on those).\n\n"
                "Paper: Section II-C-2, eqs. 10-11 (as printed; differs from the standard model).",
            equation="10, 11", module="rotref.symbolic.distortion"),
        GeneratedFunction(
            name="distortion_offset_brown", args=(x, y, k1, k2, p1, p2, s1, s2), outputs=(bx, by), kind="tuple",
            doc="Distortion offsets (dx, dy) of the standard Brown-Conrady model with thin prism.\n\n"
                "Functional model: radial ``(x, y) (k1 r^2 + k2 r^4)``; decentering\n"
                "``p1 (r^2 + 2x^2) + 2 p2 x y`` (x) and ``p2 (r^2 + 2y^2) + 2 p1 x y`` (y); thin prism\n"
                "``s1 r^2``, ``s2 r^2``; r^2 = x^2 + y^2. Offsets are added to ideal coordinates to get\n"
                "distorted ones. Units follow x, y.\n\n"
                "Paper: reference model for Section II-C-2, eqs. 10-11.",
            equation="10, 11", module="rotref.symbolic.distortion"),
    ]

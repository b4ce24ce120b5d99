"""The model texts of every fit, stated once: what the specification, the vectors and the book say.

Each fit's module (:mod:`rotref.fits.plane`, ...) states its functional model, objective and
residuals in its docstring and implements it; the texts that the oracle carries (``model``,
``formula``, ``minimises``, ``objective``, ``refuses`` per variant) are here, in a module without
NumPy, so that :mod:`rotref.spec` and :mod:`rotref.highprec` (the 50-digit certifier, independent of
the float code) import them without importing the float code. :data:`MODELS` maps each stage with
vectors to its variants' texts; :func:`models_text` renders them for a docstring.
"""

from __future__ import annotations

from typing import Required, TypedDict

__all__ = ["ModelText", "REASONS", "REFUSAL_THRESHOLD", "POINTS_REFUSED", "NORMAL_SIGN", "SVD_PLANE", "PLANE",
           "CIRCUMCIRCLE", "SPHERE", "ALGEBRAIC", "IN_PLANE", "IN_PLANE_FITS", "CLASSICAL", "BISECTORS", "MEETING_POINT",
           "WEIGHTED_RADIUS", "EQUAL_WEIGHT_CONVENTIONS", "EQUAL_WEIGHT", "MODELS", "models_text"]


class ModelText(TypedDict, total=False):
    """One variant's model texts: the functional ``model``, its ``formula`` (LaTeX), what it ``minimises``
    (None: a construction), the ``objective`` reported (in-plane fits), its ``outputs`` with units and the
    inputs it ``refuses``."""

    model: Required[str]
    formula: Required[str]
    minimises: Required[str | None]
    objective: str | None
    outputs: dict[str, str]
    refuses: list[str]


# ----------------------------------------------------------------------------------------------
# the refusals every fit shares

REASONS = {
    "": "good fit",
    "repeated points": "two points coincide",
    "collinear points": "all points on one line; no circle",
    "fit is a line": "the algebraic fit degenerated to a straight line (infinite radius)",
    "no real circle": "the fitted conic has a negative squared radius",
    "did not converge": "geometric least squares did not converge within the iteration limit",
    "radius diverged": "geometric least squares ran off to an (almost) straight line",
    "nearly collinear points": ("the three points of the circumcircle lie so close to a line that the rounding of "
                                "their coordinates alone may move its centre by more than 1e-4 R"),
    "sphere undetermined": "points coplanar (or fewer than 4): the sphere of eq. 2 is not defined",
    "sphere misses plane": "the fitted sphere does not reach the fitted plane",
}
"""Every reason a flagging face may report, with its meaning (the strict faces raise with the same words)."""

REFUSAL_THRESHOLD = 1e-10
"""The relative threshold of every refusal of the specification that is not an exact equality (stated once:
:data:`rotref.spec.THRESHOLD` is this number, and the float screens that implement a rule of the
specification use it, e.g. the collinearity screen of :func:`rotref.fits.inplane.circle_2d`: points on one
line when sigma_2 <= REFUSAL_THRESHOLD sigma_1)."""

POINTS_REFUSED = ["fewer than 3 points", "two points equal", "all points on one line",
                  "a NaN or infinite coordinate"]
"""The inputs every circle fit refuses (the vectors' ``refuses`` list; :func:`circle_points` and
:func:`prepare` implement it)."""


# ----------------------------------------------------------------------------------------------
# the plane (rotref.fits.plane)

NORMAL_SIGN = ("Plane-normal sign rule: with r_k = P_k - c the points relative to their centroid c, the normal n "
               "is oriented so that sum_k (r_k x r_{k+1}) . n > 0 (the points run counter-clockwise seen from "
               "the tip of n); the sum is never zero for the vectors given.")
"""The sign convention of every fitted normal (:func:`rotref.fits.frame.orient`)."""

SVD_PLANE = ("The plane is the total-least-squares plane: through the centroid c, normal n = the eigenvector of "
             "the smallest eigenvalue of the scatter matrix sum_k (P_k - c)(P_k - c)^T, signed by the "
             "plane-normal sign rule.")
"""The model of the ``'svd'`` plane, as the specification states it."""

PLANE: dict[str, ModelText] = {
    "svd": {
        "model": SVD_PLANE + " The plane is n . X + offset = 0: offset = -n . c (mm) is the signed "
                             "distance of the origin from the plane along n.",
        "formula": r"\min_{|n|=1} \sum_k \left(n \cdot (P_k - c)\right)^2, \quad "
                   r"\mathrm{offset} = -n \cdot c",
        "minimises": "sum_k (n . (P_k - c))^2, the squared orthogonal distances (mm^2)",
        "outputs": {"normal": "(3,), unit", "offset": "mm"},
        "refuses": POINTS_REFUSED,
    },
    "eq1": {
        "model": "Eq. 1 with D = 1: the coefficients (a, b, c) of a X + b Y + c Z + 1 = 0 minimise the "
                 "algebraic residual, i.e. solve (sum_k P_k P_k^T) (a, b, c)^T = -sum_k P_k. normal is "
                 "(a, b, c) / |(a, b, c)| signed by the plane-normal sign rule.",
        "formula": r"\min_{a,b,c} \sum_k (a X_k + b Y_k + c Z_k + 1)^2",
        "minimises": "sum_k (a X_k + b Y_k + c Z_k + 1)^2 (dimensionless)",
        "outputs": {"coefficients": "(3,), 1/mm", "normal": "(3,), unit"},
        "refuses": POINTS_REFUSED + ["a plane through the origin (D = 1 cannot represent it)"],
    },
}
"""Per method: the functional model, formula, what is minimised, outputs and refusals (the texts of
:mod:`rotref.spec` and the vectors)."""


# ----------------------------------------------------------------------------------------------
# the circle through three points (rotref.fits.circumcircle)

_CIRCUMCIRCLE_FORMULA = r"o = A + \frac{(|u|^2 v - |v|^2 u) \times w}{2 |w|^2}, \quad r = |o - A|"

CIRCUMCIRCLE: dict[str, ModelText] = {
    "circumcircle_first3": {
        "model": "The circle through the first three points (the others are ignored): with u = B - A, "
                 "v = C - A, w = u x v the centre is A + ((|u|^2 v - |v|^2 u) x w) / (2 |w|^2).",
        "formula": _CIRCUMCIRCLE_FORMULA,
        "minimises": None,
        "refuses": POINTS_REFUSED,
    },
    "circumcircle_last3": {
        "model": "As circumcircle_first3 with the last three points.",
        "formula": _CIRCUMCIRCLE_FORMULA,
        "minimises": None,
        "refuses": POINTS_REFUSED,
    },
}
"""The classical readings that are a circle through three points (texts of :mod:`rotref.spec`)."""


# ----------------------------------------------------------------------------------------------
# the sphere of eq. 2 (rotref.fits.sphere)

_SPHERE_REFUSED = POINTS_REFUSED + ["fewer than 4 points"]

SPHERE: dict[str, ModelText] = {
    "sphere_center": {
        "model": "Eq. 2: the linearised sphere fit |P|^2 = 2 s . P + (R^2 - |s|^2) in least squares; the "
                 "output is the sphere's centre s and radius R.",
        "formula": r"\min_{s,k} \sum_k \left(|P_k|^2 - 2 s \cdot P_k - k\right)^2, \quad R^2 = k + |s|^2",
        "minimises": "sum_k (|P_k|^2 - 2 s . P_k - k)^2 (mm^4)",
        "refuses": _SPHERE_REFUSED + ["coplanar points (the sphere is not determined)"],
    },
    "sphere_plane_svd": {
        "model": "The sphere of eq. 2 cut with the total-least-squares plane: centre = foot of s on the "
                 "plane, radius sqrt(R^2 - h^2), h the distance of s from the plane. For exactly coplanar "
                 "points every sphere fitting equally well gives the same cut, the Kasa circle of the "
                 "points in their plane, which is the output.",
        "formula": r"o = s - h n, \quad r = \sqrt{R^2 - h^2}, \quad h = n \cdot s + \mathrm{offset}",
        "minimises": "as sphere_center, then a construction",
        "refuses": _SPHERE_REFUSED + ["a sphere that does not reach the plane"],
    },
    "sphere_plane_eq1": {
        "model": "As sphere_plane_svd, with the plane of eq. 1 (D = 1).",
        "formula": r"o = s - h n, \quad r = \sqrt{R^2 - h^2}, \quad h = (u \cdot s + 1)/|u|",
        "minimises": "as sphere_center, then a construction",
        "refuses": _SPHERE_REFUSED + ["a plane through the origin"],
    },
}
"""The classical readings built on the sphere of eq. 2 (texts of :mod:`rotref.spec`)."""


# ----------------------------------------------------------------------------------------------
# the in-plane fits (rotref.fits.inplane)

ALGEBRAIC = ("The circle A (x^2 + y^2) + B x + C y + D = 0 with centre (-B / 2A, -C / 2A) and radius "
             "sqrt(B^2 + C^2 - 4 A D) / (2 |A|); the coefficient vector a = (A, B, C, D) minimises the "
             "algebraic distance a^T M a, M = sum_k z_k z_k^T with z_k = (x_k^2 + y_k^2, x_k, y_k, 1), subject "
             "to a^T N a = 1: the generalised eigenvector of M a = eta N a for the smallest non-negative eta.")
"""The model shared by the constrained algebraic fits (Pratt, Taubin, Hyper)."""

IN_PLANE = ("The points are projected on the total-least-squares plane and expressed in any orthonormal basis "
            "(e1, e2) of it with origin c; the circle is fitted to those 2D coordinates and its centre mapped "
            "back, c + u e1 + v e2. The result does not depend on the basis chosen.")
"""What every fit of this module does with 3D points."""

IN_PLANE_FITS: dict[str, ModelText] = {
    "kasa": {
        "model": "Kasa fit: the algebraic circle of least squares in the squared radii.",
        "formula": r"\min_{c,R} \sum_k \left(|q_k - c|^2 - R^2\right)^2",
        "minimises": "sum_k (|q_k - c|^2 - R^2)^2 (mm^4), linear in (c, R^2 - |c|^2)",
        "objective": "sum_k (|q_k - c|^2 - R^2)^2 at the solution, mm^4",
    },
    "pratt": {
        "model": "Pratt fit: " + ALGEBRAIC + " Pratt's constraint is B^2 + C^2 - 4 A D = 1, N = [[0, 0, 0, -2], "
                 "[0, 1, 0, 0], [0, 0, 1, 0], [-2, 0, 0, 0]].",
        "formula": r"\min_a a^\top M a \quad \text{s.t.} \quad B^2 + C^2 - 4AD = 1",
        "minimises": "the algebraic distance sum_k (A z_k + B x_k + C y_k + D)^2 under B^2 + C^2 - 4AD = 1",
        "objective": None,
    },
    "taubin": {
        "model": "Taubin fit: " + ALGEBRAIC + " Taubin's constraint is the mean squared gradient of the "
                 "algebraic residual, 4 A^2 mean(x^2 + y^2) + 4 A B mean(x) + 4 A C mean(y) + B^2 + C^2 = 1.",
        "formula": r"\min_a a^\top M a \quad \text{s.t.} \quad \tfrac1n \sum_k |\nabla (a^\top z_k)|^2 = 1",
        "minimises": "the algebraic distance under Taubin's gradient normalisation",
        "objective": None,
    },
    "hyper": {
        "model": "Hyper fit (Al-Sharadqah and Chernov, 2009): " + ALGEBRAIC + " Its constraint matrix is "
                 "N = 2 N_Taubin - N_Pratt, which removes the essential bias to second order in the noise.",
        "formula": r"\min_a a^\top M a \quad \text{s.t.} \quad a^\top (2 N_T - N_P) a = 1",
        "minimises": "the algebraic distance under the Hyper constraint",
        "objective": None,
    },
    "geometric": {
        "model": "Geometric (orthogonal) least squares: the circle minimising the sum of squared distances of the "
                 "points from it; the global minimum is meant (on the vectors given it is the one reached from "
                 "the Kasa circle by Gauss-Newton).",
        "formula": r"\min_{c,R} \sum_k \left(|q_k - c| - R\right)^2",
        "minimises": "sum_k (|q_k - c| - R)^2 (mm^2)",
        "objective": "sum_k (|q_k - c| - R)^2 at the solution, mm^2",
    },
}
"""Per fit: the functional model, formula, what is minimised and the objective reported (the texts of
:mod:`rotref.spec` and the vectors)."""


# ----------------------------------------------------------------------------------------------
# the classical fit's readings (rotref.fits.classical)

def _in_plane_model(fit: str, name: str) -> ModelText:
    """A classical reading that projects the points on their plane, then fits circle ``fit`` there (a fit
    that minimises and reports an objective: a ValueError otherwise)."""
    m = IN_PLANE_FITS[fit]
    minimises, objective = m["minimises"], m.get("objective")
    if minimises is None or objective is None:
        raise ValueError(f"circle fit {fit!r} states no objective; a classical reading needs one")
    return {"model": IN_PLANE + f" The circle is the {name} fit.",
            "formula": m["formula"],
            "minimises": minimises + ", in the plane",
            "objective": objective + ", q_k the in-plane coordinates",
            "refuses": POINTS_REFUSED}

CLASSICAL: dict[str, ModelText] = {
    "sphere_center": SPHERE["sphere_center"],
    "sphere_plane_svd": SPHERE["sphere_plane_svd"],
    "sphere_plane_eq1": SPHERE["sphere_plane_eq1"],
    "kasa_plane": _in_plane_model("kasa", "Kasa"),
    "geometric_plane": _in_plane_model("geometric", "geometric (orthogonal) least-squares"),
    "circumcircle_first3": CIRCUMCIRCLE["circumcircle_first3"],
    "circumcircle_last3": CIRCUMCIRCLE["circumcircle_last3"],
}
"""Per reading: the functional model, formula, what is minimised and the refusals (the texts of
:mod:`rotref.spec` and the vectors)."""


# ----------------------------------------------------------------------------------------------
# bisectors, meeting point, radius (rotref.fits.bisector)

_LINES_REFUSED = ["fewer than 2 lines", "parallel lines", "negative or all-zero weights"]

BISECTORS: dict[str, ModelText] = {
    "midpoint": {"model": "Line g passes through the chord midpoint (P_g + P_{g+1}) / 2 with direction "
                          "(P_{g+1} - P_g) x n / |(P_{g+1} - P_g) x n|.",
                 "formula": r"p_g = \tfrac12 (P_g + P_{g+1}), \quad u_g = \frac{(P_{g+1} - P_g) \times n}"
                            r"{|(P_{g+1} - P_g) \times n|}",
                 "minimises": None,
                 "refuses": ["two adjacent points equal", "a chord parallel to the normal"]},
    "first_point": {"model": "As midpoint, but line g passes through P_g (the point eq. 4 names).",
                    "formula": r"p_g = P_g, \quad u_g = \frac{(P_{g+1} - P_g) \times n}"
                               r"{|(P_{g+1} - P_g) \times n|}",
                    "minimises": None,
                    "refuses": ["two adjacent points equal", "a chord parallel to the normal"]},
}
"""The bisectors of eq. 3 per ``through`` reading (texts of :mod:`rotref.spec` and the vectors)."""

MEETING_POINT: dict[str, ModelText] = {
    "squared": {"model": "The point minimising the weighted sum of squared distances to the lines: solve "
                         "sum_g w_g (I - u_g u_g^T) o = sum_g w_g (I - u_g u_g^T) p_g.",
                "formula": r"\min_o \sum_g w_g\, d_g(o)^2",
                "minimises": "sum_g w_g d_g(o)^2 (mm^2)",
                "refuses": _LINES_REFUSED},
    "sum": {"model": "The point minimising the weighted sum of plain distances (eqs. 4 and 8 as printed); "
                     "convex, and its minimum usually lies on one of the lines.",
            "formula": r"\min_o \sum_g w_g\, d_g(o)",
            "minimises": "sum_g w_g d_g(o) (mm)",
            "refuses": _LINES_REFUSED},
}
"""The meeting point of eqs. 4 and 8 per objective."""

WEIGHTED_RADIUS: dict[str, ModelText] = {
    "eq7": {"model": "The weighted mean, over the chords, of the mean distance of the centre from the two "
                     "chord ends, with the weights normalised to sum 1.",
            "formula": r"R = \sum_g \frac{w_g}{\sum_h w_h} \cdot \frac{|o - P_g| + |o - P_{g+1}|}{2}",
            "minimises": None,
            "refuses": ["a weight count other than n - 1", "negative or all-zero weights"]},
}
"""The weighted radius of eq. 7."""


# ----------------------------------------------------------------------------------------------
# the equal-weight readings (rotref.fits.equal_weight)

EQUAL_WEIGHT_CONVENTIONS = [NORMAL_SIGN, "dd_g = d_g(o), the distance of the centre from bisector g (eq. 5)."]
"""The conventions of the equal-weight readings (the specification's)."""

EQUAL_WEIGHT: dict[str, ModelText] = {
    "geometric": {"model": "Plane: svd. Lines: bisectors through the chord midpoints. Centre: the squared "
                           "meeting point with equal weights. Radius: eq. 7 with equal weights.",
                  "formula": r"o = \arg\min_o \sum_g d_g(o)^2, \quad R = \tfrac{1}{n-1} \sum_g "
                             r"\tfrac12 (|o - P_g| + |o - P_{g+1}|)",
                  "minimises": "sum_g d_g(o)^2 for the centre",
                  "refuses": POINTS_REFUSED},
    "midpoint_squared_eq6": {"model": "As geometric, but eq. 7's weights are eq. 6 as printed, QO_g = dd_g / "
                                      "sum dd; when every dd_g is exactly 0 (the lines meet) equal weights "
                                      "are used, the limit.",
                             "formula": r"QO_g = dd_g / \sum_h dd_h",
                             "minimises": "sum_g d_g(o)^2 for the centre",
                             "refuses": POINTS_REFUSED},
    "midpoint_squared_eq6_feet": {"model": "As midpoint_squared_eq6, but the radius is the weighted mean "
                                           "distance of the centre from the chord midpoints (the feet of "
                                           "the bisectors).",
                                  "formula": r"R = \sum_g QO_g\, |o - \tfrac12 (P_g + P_{g+1})|",
                                  "minimises": "sum_g d_g(o)^2 for the centre",
                                  "refuses": POINTS_REFUSED},
    "as_printed": {"model": "Eqs. 1, 4-7 read literally: the eq. 1 plane, lines through the first point of "
                            "each chord, the sum of plain distances (meeting_point 'sum') and eq. 6's "
                            "weights in eq. 7.",
                   "formula": r"o = \arg\min_o \sum_g d_g(o), \quad QO_g = dd_g / \sum_h dd_h",
                   "minimises": "sum_g d_g(o) for the centre",
                   "refuses": POINTS_REFUSED + ["a plane through the origin"]},
}
"""Per reading: the functional model, formula, what is minimised and the refusals (the texts of
:mod:`rotref.spec` and the vectors)."""


MODELS: dict[str, dict[str, ModelText]] = {
    "plane": PLANE,
    "classical_circle": CLASSICAL,
    "bisectors": BISECTORS,
    "meeting_point": MEETING_POINT,
    "weighted_radius": WEIGHTED_RADIUS,
    "equal_weight": EQUAL_WEIGHT,
    "circle_fit": IN_PLANE_FITS,
}
"""Stage -> variant -> the fit's model texts (``model``, ``formula``, ``minimises``, ...), as the
specification (:mod:`rotref.spec`) and the vectors carry them; ``circle_fit_2d`` shares ``circle_fit``'s."""


def models_text(indent: str = "    ") -> str:
    """:data:`MODELS` as a numpydoc-style definition list (``stage, ``variant````, then the model), for
    docstrings (:mod:`rotref.highprec`)."""
    import textwrap

    lines = []
    for stage, variants in MODELS.items():
        for name, m in variants.items():
            lines.append(f"{stage}, ``{name}``")
            lines += textwrap.wrap(m["model"], 100, initial_indent=indent, subsequent_indent=indent)
    return "\n".join(lines)

"""The functional model of every stage and variant that has test vectors: the one source of the texts.

The vector file (``data/vectors.json``, each test group's ``model``) and the book's Specification
chapter are both written from :func:`group_model`, so that what a client reads in the file and what
the book prints are the same words. An implementer needs nothing else: each model states the inputs
and outputs with units, the conventions (sign rules, angle reduction, rotation convention), the
formula, what is minimised, and when an input must be refused.

Conventions common to every stage (:data:`COMMON`) are stated once and carried by every group.

This module is also the oracle's registry: the stage and variant names, their inputs (required or
optional, :data:`OPTIONAL_INPUTS`) and output fields, the results a vector may require
(:data:`RESULTS`, the refusal flag :data:`REFUSAL_ALLOWED`), the checker's verdicts, the grades and
every flag (:data:`FLAGS`) are stated here once. :mod:`rotref.highprec` evaluates the stages named
here, :mod:`rotref.vectors` registers their vectors, :mod:`rotref.check` judges by these results, and
the JSON Schemas' enumerations are written from here (:func:`vectors_schema`, :func:`report_schema`;
``python -m rotref vectors --schemas``), a test holding the committed files to them.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rotref.fits import models as _fits
from rotref.fits.models import POINTS_REFUSED as _POINTS_REFUSED

_NORMAL_SIGN = _fits.NORMAL_SIGN + (" The sum runs over k = 1 .. n-1 and does not wrap round (there is no "
                                    "r_n x r_1 term).")
"""The plane-normal sign rule of :mod:`rotref.fits.models`, with the range of its sum stated."""

THRESHOLD = _fits.REFUSAL_THRESHOLD
"""The relative threshold of every refusal that is not an exact equality (:data:`REFUSAL_THRESHOLDS`; its one
home is :data:`rotref.fits.models.REFUSAL_THRESHOLD`, which rotref's float screens read too)."""

REFUSAL_THRESHOLDS = (
    f"Refusal thresholds (double precision; every refused vector is degenerate exactly or to rounding, every valid "
    f"one clears its threshold by orders of magnitude): all points on one line: sigma_2 <= {THRESHOLD:g} sigma_1, "
    f"with sigma_1 >= sigma_2 >= sigma_3 the singular values of the points less their centroid (for 2D points the "
    f"two of them); coplanar points (the sphere of eq. 2): sigma_3 <= {THRESHOLD:g} sigma_1; a plane through the "
    f"origin (eq. 1): |n . c| <= {THRESHOLD:g} max_k |P_k|, with n and c the normal and centroid of the svd "
    f"plane; parallel lines: all lines with w_g > 0 parallel, i.e. the smallest eigenvalue of sum_g w_g (I - u_g "
    f"u_g^T) <= {THRESHOLD:g} sum_g w_g (some parallel lines among others are not refused); a chord parallel to "
    f"the normal: |(P_{{g+1}} - P_g) x n| <= {THRESHOLD:g} |P_{{g+1}} - P_g| |n|. Equal points, zero-length "
    f"chords or image directions, w = 0 in eq. 9, zero offsets and non-finite numbers are exact tests (no "
    f"threshold)."
)
"""The numeric test behind every refusal (one of the conventions every group carries)."""

__all__ = ["COMMON", "STAGES", "OPTIONAL_INPUTS", "NON_FINITE", "RESULTS", "ANSWERED", "CERTIFIED_FIELDS",
           "REFUSAL_ALLOWED", "VERDICTS", "DIFFICULTIES", "FLAGS", "stages", "variants", "inputs",
           "required_inputs", "outputs", "output_fields", "refusals", "group_model", "stage_markdown",
           "variant_markdown", "BUG_TYPES", "FLAG_TYPES", "GROUP_TYPES", "INTEGER_FIELDS", "note", "CAMERA_KEYS", "DISTORTION_KEYS", "POINTS_2D_STAGES", "SCHEMA_FILES",
           "vectors_schema", "report_schema", "schema_text", "write_schemas", "bullets_markdown", "LSQ_REPEATS"]

COMMON = [
    "Numbers in `inputs` are IEEE doubles and are taken as exact; non-finite ones are written as the strings "
    "'NaN', 'Infinity', '-Infinity'. Object-space lengths are in mm, image coordinates in mm on the image "
    "plane, angles in radians.",
    "Points are used in the order given (adjacent points form the chords g = 1 .. n-1).",
    "Output fields are numbers or nested lists of numbers with the shape stated; an implementation is "
    "compared number by number with the field's absolute tolerance.",
    "A refusal is written {\"error\": \"<message>\"}; any message is accepted.",
    REFUSAL_THRESHOLDS,
]
"""Conventions shared by every stage."""

_ROTATION = ("Rotation convention: R = R_y(phi) R_x(omega) R_z(kappa) with R_y(phi) = [[cos phi, 0, -sin phi], "
             "[0, 1, 0], [sin phi, 0, cos phi]], R_x(omega) = [[1, 0, 0], [0, cos omega, -sin omega], "
             "[0, sin omega, cos omega]], R_z(kappa) = [[cos kappa, -sin kappa, 0], [sin kappa, cos kappa, 0], "
             "[0, 0, 1]]; its rows are (a1 a2 a3), (b1 b2 b3), (c1 c2 c3) of eq. 9, and (u, v, w) = R^T (X - X_S), "
             "i.e. u = a1 dX + b1 dY + c1 dZ, v = a2 dX + b2 dY + c2 dZ, w = a3 dX + b3 dY + c3 dZ.")
_PP_SIGN = ("Principal-point sign (the variant): x = -f u / w + s dx, y = -f v / w + s dy with (dx, dy) the "
            "input principal_point and s = -1 for 'minus' (eq. 9 as printed), +1 for 'plus', 0 for 'none'.")
_ANGLE_REDUCTION = ("Angle reduction: (phi, omega, kappa) and (phi + pi, pi - omega, kappa + pi) give the same "
                    "rotation and each angle counts modulo 2 pi; the output is the representative with omega in "
                    "[-pi/2, pi/2] and phi, kappa in (-pi, pi].")
_CAMERA_IN = {"position": "projection centre X_S (3,), mm",
              "angles": "(phi, omega, kappa) (3,), rad",
              "focal_length": "f > 0, mm",
              "principal_point": "(dx, dy) (2,), mm"}
_DISTORTION_IN = {"coefficients": "object with k1, k2, q1, q2, s1, s2 (applied to image coordinates in mm)"}

_LSQ_POINTS_REFUSED = ["fewer than 3 distinct points", "all points on one line", "a NaN or infinite coordinate"]
"""The refusals of the least-squares point fits (the standard fits, the svd plane, the classical circles fitted
in the svd plane, :data:`LSQ_REPEATS`): least squares is defined with a point given twice (it counts twice), so
a repeated point is no refusal rule; its vectors are 'acceptable' (an implementation may refuse them). Fewer
than 3 distinct points is an exact test (points equal in every coordinate); 3 or more distinct points on one
line fall under the collinearity threshold of :data:`REFUSAL_THRESHOLDS`."""

_COUNTS_TWICE = (" A point given twice counts twice; an implementation may refuse repeated points (their vectors "
                 "are 'acceptable').")
"""What the model text of a least-squares point fit adds about repeated points."""

LSQ_REPEATS: dict[str, tuple[str, ...]] = {
    "plane": ("svd",), "classical_circle": ("kasa_plane", "geometric_plane"),
    "circle_fit": tuple(_fits.IN_PLANE_FITS), "circle_fit_2d": tuple(_fits.IN_PLANE_FITS),
}
"""stage -> the variants whose least squares is defined with a repeated point (refusals
:data:`_LSQ_POINTS_REFUSED`): they count it twice and refuse only fewer than 3 distinct points. The other
point fits refuse any two equal points: a zero-length chord has no bisector (the equal-weight readings, the
bisectors, the iteration), a circle through three points needs three distinct ones, and eq. 1 and the sphere
of eq. 2 keep the paper's classical refusals."""

STAGES: dict[str, dict[str, Any]] = {
    "plane": {
        "title": "Plane through the points (Section II-B-1, eq. 1)",
        "inputs": {"points": "(n, 3), mm, n >= 3"},
        "conventions": [_NORMAL_SIGN],
        "variants": _fits.PLANE,
    },
    "classical_circle": {
        "title": "Classical space circle (Section II-B-2, eqs. 1-2) under its readings",
        "inputs": {"points": "(n, 3), mm"},
        "outputs": {"center": "(3,), mm", "radius": "mm"},
        "conventions": [_NORMAL_SIGN],
        "variants": _fits.CLASSICAL,
    },
    "bisectors": {
        "title": "Perpendicular bisectors of adjacent chords (Section II-B-2, eq. 3)",
        "inputs": {"points": "(n, 3), mm", "normal": "(3,), the plane normal (used as given)"},
        "outputs": {"points": "(n-1, 3), mm, a point of each line",
                    "directions": "(n-1, 3), unit, (P_{g+1} - P_g) x n normalised (this sign)"},
        "variants": _fits.BISECTORS,
    },
    "meeting_point": {
        "title": "Meeting point of lines (Section II-B-3, eqs. 4-5 and 8)",
        "inputs": {"line_points": "(m, 3), mm", "directions": "(m, 3), need not be unit",
                   "weights": "(m,), optional (all 1 when absent), non-negative, not all 0"},
        "outputs": {"center": "(3,), mm"},
        "conventions": ["d_g(o) is the distance from o to line g: |(I - u_g u_g^T)(o - p_g)| with u_g the unit "
                        "direction."],
        "variants": _fits.MEETING_POINT,
    },
    "weighted_radius": {
        "title": "Weighted radius (Section II-B-4, eq. 7)",
        "inputs": {"points": "(n, 3), mm", "center": "(3,), mm", "weights": "(n-1,), one per chord"},
        "outputs": {"radius": "mm"},
        "variants": _fits.WEIGHTED_RADIUS,
    },
    "equal_weight": {
        "title": "The equal-weight method (Section II-B, eqs. 3-7) under its readings",
        "inputs": {"points": "(n, 3), mm"},
        "outputs": {"center": "(3,), mm", "radius": "mm"},
        "conventions": [_NORMAL_SIGN if c == _fits.NORMAL_SIGN else c for c in _fits.EQUAL_WEIGHT_CONVENTIONS],
        "variants": _fits.EQUAL_WEIGHT,
    },
    "distortion": {
        "title": "Lens distortion and its first-order correction (Section II-C-2, eqs. 10-13)",
        "inputs": {"xy": "(n, 2), image mm", **_DISTORTION_IN},
        "outputs": {"delta": "(n, 2), mm, the offsets (dx, dy)", "undistorted": "(n, 2), mm, xy - delta"},
        "conventions": ["r^2 = x^2 + y^2 of the input point; the correction evaluates the offset at the "
                        "measured point (first order)."],
        "variants": {
            "printed": {"model": "Eqs. 10-11 as printed: dx = k1 x r^2 + q1 (3x^2 + y^2) + 2 q2 x y + s1 r^2, "
                                 "dy = k2 y r^2 + q2 (3x^2 + y^2) + 2 q1 x y + s2 r^2.",
                        "formula": r"\delta_x = k_1 x r^2 + q_1 (3x^2 + y^2) + 2 q_2 x y + s_1 r^2",
                        "minimises": None, "refuses": []},
            "brown": {"model": "Brown's model: dx = x (k1 r^2 + k2 r^4) + q1 (3x^2 + y^2) + 2 q2 x y + s1 r^2, "
                               "dy = y (k1 r^2 + k2 r^4) + q2 (x^2 + 3y^2) + 2 q1 x y + s2 r^2.",
                      "formula": r"\delta_x = x (k_1 r^2 + k_2 r^4) + q_1 (3x^2 + y^2) + 2 q_2 x y + s_1 r^2",
                      "minimises": None, "refuses": []},
        },
    },
    "projection": {
        "title": "Collinearity equations (Section II-C-2, eq. 9)",
        "inputs": {"points": "(n, 3), mm", **_CAMERA_IN},
        "outputs": {"image": "(n, 2), image mm"},
        "conventions": [_ROTATION, _PP_SIGN],
        "variants": {s: {"model": f"Eq. 9 with principal-point sign '{s}'.",
                         "formula": r"x = -f\,\frac{u}{w} + s\,\Delta x, \quad y = -f\,\frac{v}{w} + s\,\Delta y",
                         "minimises": None,
                         "refuses": ["a point with w = 0 (in the plane through X_S parallel to the image)",
                                     "f <= 0"]}
                     for s in ("minus", "plus", "none")},
    },
    "intersection": {
        "title": "Forward intersection (Section III, eq. 9 in least squares)",
        "inputs": {"image_points": "(p, 2), image mm: the point's image in each photo",
                   "cameras": "p >= 2 objects with " + ", ".join(f"{k} ({v})" for k, v in _CAMERA_IN.items())},
        "outputs": {"point": "(3,), mm"},
        "conventions": [_ROTATION, _PP_SIGN, "No distortion correction is applied."],
        "variants": {s: {"model": f"The object point minimising the squared image residuals of eq. 9 (sign '{s}') "
                                  "over all photos; the global minimum near the rays' meeting point.",
                         "formula": r"\min_X \sum_t |x_t - x_t^{\mathrm{model}}(X)|^2",
                         "minimises": "sum over photos of the squared image residual (mm^2)",
                         "refuses": ["fewer than 2 photos", "non-finite image points"]}
                     for s in ("minus", "plus", "none")},
    },
    "resection": {
        "title": "Space resection of one photo (Section III, eq. 9 in least squares)",
        "inputs": {"object_points": "(n, 3), mm, control points", "image_points": "(n, 2), image mm",
                   "focal_length": _CAMERA_IN["focal_length"], "principal_point": _CAMERA_IN["principal_point"],
                   "initial": "(6,) = (X_S, Y_S, Z_S, phi, omega, kappa), a start near the answer (not data)"},
        "outputs": {"position": "(3,), mm", "angles": "(3,), rad, reduced"},
        "conventions": [_ROTATION, _PP_SIGN, _ANGLE_REDUCTION, "No distortion correction is applied."],
        "variants": {s: {"model": f"The exterior orientation minimising the squared image residuals of eq. 9 "
                                  f"(sign '{s}') of the control points; the minimum reached from 'initial'. No "
                                  f"condition is put on the side of the camera the control points lie on (w < 0 "
                                  f"in front): the engineering vectors' minimum, next to the printed orientation, "
                                  f"has them behind it (w > 0).",
                         "formula": r"\min_{X_S, \varphi, \omega, \kappa} \sum_i |x_i - x_i^{\mathrm{model}}|^2",
                         "minimises": "sum_i of the squared image residual (mm^2)",
                         "refuses": ["fewer than 3 control points", "image and object point counts differ"]}
                     for s in ("minus", "plus", "none")},
    },
    "circle_fit": {
        "title": "The field's standard circle fits, for 3D points, in their plane",
        "inputs": {"points": "(n, 3), mm, n >= 3"},
        "outputs": {"center": "(3,), mm", "radius": "mm"},
        "conventions": [_fits.IN_PLANE],
        "variants": dict(_fits.IN_PLANE_FITS),
    },
    "circle_fit_2d": {
        "title": "The field's standard circle fits, for 2D points",
        "inputs": {"points": "(n, 2), mm, n >= 3"},
        "outputs": {"center": "(2,), mm", "radius": "mm"},
        "conventions": ["q_k are the input points themselves. Every fit here is invariant under translation and "
                        "rotation of the points (an implementation whose answer depends on where the origin is "
                        "fails the LargeOffset vectors)."],
        "variants": dict(_fits.IN_PLANE_FITS),
    },
    "weighting": {
        "title": "Bisector weights from lens distortion (Section II-C-2, eqs. 12-15)",
        "inputs": {"images": "(p, n, 2), image mm: the measured image of each fitting point in each photo",
                   "cameras": "p objects with " + ", ".join(f"{k} ({v})" for k, v in _CAMERA_IN.items()),
                   **_DISTORTION_IN, "center": "(3,), mm, the current circle centre"},
        "outputs": {"weights": "(n-1,), sum 1", "offsets": "(p, n-1), image mm, DOO_gt"},
        "conventions": [_ROTATION, _PP_SIGN],
        "variants": {
            "as_printed": {
                "model": "Per photo t and chord g: measured image points a, b; ideal points A = a - delta(a), "
                         "B = b - delta(b) (distortion 'printed', coefficients on mm); h1 = (a + b) / 2, "
                         "H1 = (A + B) / 2; o2 = the image of center by eq. 9 with sign 'minus'; theta = the "
                         "unsigned angle between h1 - H1 and o2 - h1; DOO_gt = 2 |o2 - h1| sin(theta / 2) (the base "
                         "of the isosceles triangle of Fig. 8); weights QL_g = (sum_t DOO_gt)^-1 / sum_h "
                         "(sum_t DOO_ht)^-1 (eq. 15).",
                "formula": r"DOO_{gt} = 2\,|o_2 - h_1| \sin\tfrac{\theta}{2}, \quad QL_g = \frac{(\sum_t DOO_{gt})"
                           r"^{-1}}{\sum_h (\sum_t DOO_{ht})^{-1}}",
                "minimises": None,
                "refuses": ["fewer than 3 points", "a chord with zero offset in every photo",
                            "coincident image points"],
            },
        },
    },
    "iteration": {
        "title": "The weighted iteration (Section II-D, Fig. 9, eqs. 7, 8, 16)",
        "inputs": {"points": "(n, 3), mm, the fitting points", "images": "(p, n, 2), image mm",
                   "cameras": "p camera objects as for 'weighting'", **_DISTORTION_IN,
                   "center": "(3,), mm, the start (the equal-weight centre)",
                   "threshold": "YZ_RD of eq. 16, mm", "max_iterations": "the loop cap (an integer)"},
        "outputs": {"center": "(3,), mm", "radius": "mm", "qdyd": "mm, eq. 16's value at the chosen loop",
                    "loop": "the chosen loop, 1-based (an integer)"},
        "conventions": [_NORMAL_SIGN, _ROTATION, _PP_SIGN],
        "variants": {
            "record": {
                "model": "The readings of the reproduction record: lines = bisectors through the chord midpoints "
                         "in the svd plane; loop k = 1, 2, ...: weights QL_g from the current centre by "
                         "'weighting/as_printed', new centre = squared meeting point with those weights, QDYD = "
                         "sum_g QL_g d_g(centre), radius = sum_g QO_g |centre - M_g| with M_g the chord midpoints "
                         "and QO_g = dd_g / sum dd (eq. 6; equal when every dd_g is 0). The output is the first "
                         "loop with QDYD <= threshold, or the loop with the smallest QDYD when none is within "
                         "max_iterations.",
                "formula": r"o_{k} = \arg\min_o \sum_g QL_g(o_{k-1})\, d_g(o)^2, \quad QDYD_k = \sum_g QL_g\, "
                           r"d_g(o_k) \le YZ_{RD}",
                "minimises": "per loop, sum_g QL_g d_g(o)^2",
                "refuses": _POINTS_REFUSED + ["a chord with zero offset in every photo"],
            },
        },
    },
}
"""stage -> title, inputs, outputs, conventions, and per variant: model, formula (LaTeX), minimises,
objective (definition of the certified objective, when the fit has one), refuses."""

_CANCELLATION_FREE_LINES = (
    " In double precision form each projector without cancellation: I - u u^T = a a^T + b b^T with a = unit(u x "
    "e_j) for the coordinate axis e_j least aligned with u and b = u x a, and solve relative to the mean line "
    "point p0, sum_g w_g (a_g a_g^T + b_g b_g^T)(o - p0) = sum_g w_g (a_g a_g^T + b_g b_g^T)(p_g - p0); forming "
    "1 - u_j^2 directly loses digits when the lines are nearly parallel.")
_CANCELLATION_FREE_BISECTORS = (
    " In double precision solve the centre's normal equations without cancellation: with t_g = n x u_g (the unit "
    "in-plane part of chord g, perpendicular to line g) the squared distance is d_g(o)^2 = (t_g . (o - p_g))^2 + "
    "(n . (o - p_g))^2, so [sum_g t_g t_g^T + (n - 1) n n^T] (o - c) = sum_g t_g t_g^T (p_g - c) + n n^T sum_g "
    "(p_g - c), where p_g are the line points, c the centroid of the points and n - 1 the number of lines. The "
    "general form sum_g (I - u_g u_g^T) o = ... loses about half the digits when two bisectors cross at a small "
    "angle (nearly collinear points; equal_weight-nearly-collinear-geometric fails by a factor 7 with it).")
_AMENDMENTS: dict[tuple[str, str], str] = {
    ("classical_circle", "sphere_plane_eq1"): (
        " Here n = u / |u| with u = (a, b, c) the eq. 1 coefficients as solved: n is not re-signed by the "
        "plane-normal sign rule, so that h = (u . s + 1) / |u| is the signed distance of s from the plane along "
        "this n and o = s - h n is the foot of s."),
    ("equal_weight", "as_printed"): (
        " Eq. 6's distances dd_g are measured from the centre to these lines, the line through P_g (the chord's "
        "first point) along u_g, not to the bisector through the chord's midpoint; eq. 7 then takes the mean "
        "distance from the two chord ends as in every variant."),
    ("iteration", "record"): (
        " Within loop k the weights QL_g are the ones computed from the previous centre o_{k-1} (the start for "
        "k = 1); both the new centre o_k and QDYD_k use these old weights: QDYD_k = sum_g QL_g(o_{k-1}) d_g(o_k). "
        "The next loop recomputes the weights from o_k."),
    ("meeting_point", "squared"): _CANCELLATION_FREE_LINES,
    ("equal_weight", "geometric"): _CANCELLATION_FREE_BISECTORS,
    ("equal_weight", "midpoint_squared_eq6"): _CANCELLATION_FREE_BISECTORS,
    ("equal_weight", "midpoint_squared_eq6_feet"): _CANCELLATION_FREE_BISECTORS,
}
"""What the specification adds to the model texts of :mod:`rotref.fits.models` (each closes a gap an outside
implementer met: issue 18's points 1-3 and the cancellation-free formulas)."""

for _s in {_s for _s, _ in _AMENDMENTS}:  # copies: the texts of rotref.fits.models stay as they are
    STAGES[_s]["variants"] = dict(STAGES[_s]["variants"])
for (_s, _v), _extra in _AMENDMENTS.items():
    STAGES[_s]["variants"][_v] = dict(STAGES[_s]["variants"][_v], model=STAGES[_s]["variants"][_v]["model"] + _extra)
# the sphere of eq. 2 always reaches the svd plane (the linearised fit gives mean_k |P_k - s|^2 = R^2, so the
# centroid, which the plane contains, is within R of s); it can miss the plane of eq. 1
_sphere = STAGES["classical_circle"]["variants"]
_sphere["sphere_plane_svd"] = dict(
    _sphere["sphere_plane_svd"],
    model=_sphere["sphere_plane_svd"]["model"] + " The sphere always reaches this plane: the linearised fit gives "
    "mean_k |P_k - s|^2 = R^2, so the centroid, which the plane contains, is within R of s.",
    refuses=[r for r in _sphere["sphere_plane_svd"]["refuses"] if r != "a sphere that does not reach the plane"])
_sphere["sphere_plane_eq1"] = dict(_sphere["sphere_plane_eq1"], refuses=_sphere["sphere_plane_eq1"]["refuses"]
                                   + ["a sphere that does not reach the plane"])
for _s, _names in LSQ_REPEATS.items():  # copies: the texts of rotref.fits.models stay as they are
    STAGES[_s]["variants"] = dict(STAGES[_s]["variants"])
    for _name in _names:
        _m = STAGES[_s]["variants"][_name]
        STAGES[_s]["variants"][_name] = dict(_m, model=_m["model"] + _COUNTS_TWICE,
                                             refuses=_LSQ_POINTS_REFUSED + [r for r in _m.get("refuses", [])
                                                                            if r not in _POINTS_REFUSED
                                                                            and r not in _LSQ_POINTS_REFUSED])


# ----------------------------------------------------------------------------------------------
# the registry's structure: names, fields, results and flags (the schemas' enumerations come from here)

OPTIONAL_INPUTS: dict[str, tuple[str, ...]] = {"meeting_point": ("weights",)}
"""stage -> the inputs a vector may leave out (every other input of :data:`STAGES` is required)."""

NON_FINITE: dict[str, float] = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
"""How a non-finite number is written in a vector or results file (JSON has no such numbers)."""

RESULTS: tuple[str, ...] = ("valid", "invalid", "acceptable")
"""What a vector requires: an answer within tolerance, a refusal, or either."""

ANSWERED: tuple[str, ...] = ("valid", "acceptable")
"""The results whose vectors carry ``expected``, ``tolerance``, ``accuracy`` and ``sensitivity``."""

CERTIFIED_FIELDS: tuple[str, ...] = ("expected", "tolerance", "accuracy", "sensitivity")
"""The per-field objects of an answered vector (one entry per output field)."""

REFUSAL_ALLOWED = "RefusalAllowed"
"""The flag every ``acceptable`` vector carries, and only those (a refusal passes, so does an answer)."""

VERDICTS: tuple[str, ...] = ("pass", "fail", "missing", "skipped")
"""The checker's verdict on one vector (``fail`` and ``missing`` fail the run)."""

DIFFICULTIES: tuple[str, ...] = ("lower", "average", "higher")
"""The NIST StRD grades of the graded data sets."""

FLAGS = {
    "PaperVerification": "Inputs are the printed numbers of the paper's verification test: the test points A-D of "
                         "Table 9 (forward intersection), with Table 8, 14 and 16 where a stage needs a camera, "
                         "a centre or weights.",
    "PaperEngineering": "Inputs are the printed numbers of the paper's simulated engineering test: the test points "
                        "of Table 12 (about 1e4 mm from the origin, spanning about 700 mm), with Tables 11 and 18.",
    "NoiseFree": "The points lie exactly (in binary) on a known circle built from integer vectors, so the exact "
                 "centre and radius are known; the generator checks that the 50-digit result equals them.",
    "LinesMeet": "The bisectors of a noise-free circle meet exactly, so every line distance dd_g is 0 and eq. 6's "
                 "weights are 0/0; the radius is then taken with equal weights (its limit, since every pair "
                 "radius is the same). rotref.circle does the same.",
    "NoisyShortArc": "3 to 10 points on a short arc with seeded Gaussian noise (Python's random.Random), rounded "
                     "to 1e-4 mm: the situation the paper targets (few points, short arc).",
    "LargeOffset": "Coordinates about 1e4 mm from the origin with a span of about 1e2 mm: sums of squares and "
                   "uncentred normal equations lose digits to cancellation.",
    "NearlyCollinear": "The points are almost on a line (a very short arc of a very large circle): the centre "
                       "and radius are ill-conditioned.",
    "NearlyCoplanar": "The sphere fit of eq. 2 on points that are almost coplanar: the sphere is barely "
                      "determined and its centre extremely sensitive (the classical method's breakdown).",
    "NearOrigin": "The fitted plane passes close to the origin: eq. 1's coefficients (a, b, c) with D = 1 are "
                  "large and ill-conditioned.",
    "IllConditioned": "Added automatically when some field's relative condition number, rounding_bound / "
                      "(2^-53 * largest |expected| of the field), exceeds 1e6: the expected value is still "
                      "correct to the stated accuracy, but a float implementation loses six or more digits and "
                      "the tolerance is correspondingly wide.",
    "PlaneThroughOrigin": "The points lie on a plane through the origin. Valid for the svd plane; invalid for "
                          "eq. 1, whose normalisation D = 1 cannot represent such a plane.",
    "TooFewPoints": "Fewer points than the stage needs (3 for a plane or circle, 4 for the sphere of eq. 2).",
    "RepeatedPoints": "Two input points coincide exactly.",
    "CollinearPoints": "All points lie exactly on one line: no plane or circle is determined.",
    "CoplanarPoints": "Exactly coplanar points given to the sphere fit of eq. 2. The sphere is not determined "
                      "(a one-parameter family of spheres fits equally well), so sphere_center must refuse them; "
                      "every sphere of the family cuts the plane in the same circle (the Kasa circle of the "
                      "points in their plane), so the sphere_plane readings are valid and give that circle.",
    "NonFinite": "An input coordinate is NaN or infinite (written as the string 'NaN', 'Infinity' or "
                 "'-Infinity').",
    "TooFewPhotos": "A forward intersection from a single photo: one ray does not fix a point.",
    "PointInCameraPlane": "An object point lies in the plane through the projection centre parallel to the "
                          "image (w = 0 in eq. 9): it has no image.",
    "PaperCalibration": "Distortion coefficients of Table 4 applied to image coordinates in mm as eqs. 10-13 "
                        "print them (Table 4's values are probably for normalised coordinates; the offsets are "
                        "then large, which the vector records rather than judges).",
    "Synthetic": "Constructed inputs (no paper numbers).",
    "RefusalAllowed": "The input is so close to degenerate that refusing it is as defensible as answering "
                      "(result 'acceptable'): a refusal passes, and an answer passes when it is within tolerance "
                      "of the certified one.",
    "StandardFit": "One of the field's standard circle fits (Kasa, Pratt, Taubin, Hyper, geometric) that "
                   "rotref.estimators implements and third-party libraries offer.",
    "Graded": "A data set of the NIST StRD kind graded by difficulty ('difficulty' field): lower = long arc, small "
              "noise, near the origin; average = quarter arc, more noise, about 1e3 mm away; higher = short arc, "
              "more noise, about 1e4 mm from the origin.",
    "ExactlyThreePoints": "Exactly three points: every circle fit must return the circle through them (a "
                          "least-squares solver must not refuse a square system).",
    "PointsBehindCamera": "The certified least-squares minimum has the control points behind the camera (w > 0 "
                          "in eq. 9); it is the one next to the printed orientation, which a solver that insists "
                          "on points in front (w < 0) will not return.",
    "PaperWeighting": "Inputs of the weighted stages from the paper's printed tables (image points of Table 6/7, "
                      "photos of Table 8/11, f of Table 5, distortion of Table 4) under the readings of the "
                      "reproduction record.",
    "ChordAlongNormal": "A chord is parallel to the given plane normal: its bisector direction (P_{g+1} - P_g) x n "
                        "is the zero vector.",
    "TooFewLines": "A single line given to the meeting point: a line does not fix a point.",
    "ParallelLines": "Every line is parallel to the others: the meeting point is not determined (the normal "
                     "equations are singular along the common direction).",
    "NonUnitDirections": "Line directions that are not unit vectors: the stage must normalise them (the "
                         "specification says directions need not be unit).",
    "BadWeights": "A weight is negative, or every weight is zero.",
    "CountMismatch": "Two inputs that must have matching lengths do not (weights per chord, image points per "
                     "control point).",
    "NonPositiveFocalLength": "The focal length is zero or negative: eq. 9 has no meaning.",
    "SphereMissesPlane": "The sphere of eq. 2 does not reach the fitted plane (h > R): the cut circle has no "
                         "real radius.",
    "CoincidentImagePoints": "A chord's measured and ideal image midpoints coincide (here: every distortion "
                             "coefficient 0), so the angle of eq. 14 is undefined.",
    "ZeroOffset": "A chord's offset DOO_gt of eq. 14 is exactly 0 in every photo (the centre's image lies on the "
                  "ray from the chord's ideal image midpoint through its measured one, so theta = 0): the "
                  "reciprocal weight of eq. 15 is infinite.",
}
"""Every flag a vector can carry, and what it means (the file's ``notes`` carry those used)."""


BUG_TYPES: tuple[str, ...] = ("BASIC", "EDGE_CASE", "MODIFIED_PARAMETER", "MISSING_STEP", "KNOWN_BUG",
                              "FUNCTIONALITY", "WRONG_PRIMITIVE", "DEFINED", "PAPER")
"""The ``bugType`` of a note (Project Wycheproof's vocabulary, plus PAPER for the paper's numbers)."""

FLAG_TYPES: dict[str, tuple[str, str]] = {
    "PaperVerification": ("PAPER", "an implementation that reads the paper's method or its verification tables "
                                   "differently gets other numbers"),
    "PaperEngineering": ("PAPER", "an implementation that reads the paper's method or its engineering tables "
                                  "differently gets other numbers"),
    "PaperCalibration": ("PAPER", "an implementation that rescales Table 4's coefficients (normalised "
                                  "coordinates) gets much smaller offsets"),
    "PaperWeighting": ("PAPER", "an implementation of another reading of eqs. 12-16 gets other weights and "
                                "another centre"),
    "NoiseFree": ("BASIC", "a wrong formula or sign misses the exact circle"),
    "Synthetic": ("BASIC", "none by itself: it marks constructed inputs"),
    "StandardFit": ("FUNCTIONALITY", "a library fit that is not the named estimator, or an estimator with a "
                                     "defect, misses its certified circle"),
    "Graded": ("FUNCTIONALITY", "an implementation that works on uncentred sums loses digits on the average and "
                                "higher grades and misses the tolerance"),
    "NoisyShortArc": ("EDGE_CASE", "a fit that is unstable on short arcs, or a different reading, moves the "
                                   "centre by far more than the tolerance"),
    "LargeOffset": ("EDGE_CASE", "uncentred normal equations lose digits to cancellation and miss the tolerance"),
    "NearlyCollinear": ("EDGE_CASE", "a formula that cancels (such as the uncentred normal equations of the "
                                     "meeting point) loses most digits; a loose collinearity test refuses a valid "
                                     "input"),
    "NearlyCoplanar": ("EDGE_CASE", "a sphere fit without centring or with a loose coplanarity test returns "
                                    "another sphere or refuses"),
    "NearOrigin": ("EDGE_CASE", "eq. 1's coefficients are large: a loose plane-through-origin test refuses a "
                                "valid input"),
    "IllConditioned": ("DEFINED", "none by itself: the tolerance is wide because the problem amplifies rounding"),
    "PlaneThroughOrigin": ("EDGE_CASE", "eq. 1 with D = 1 divides by (almost) zero: without the refusal it returns "
                                        "huge or infinite coefficients"),
    "TooFewPoints": ("MISSING_STEP", "without the count check it crashes, or returns a circle of too few points"),
    "RepeatedPoints": ("EDGE_CASE", "a zero-length chord has no bisector: without the check it returns NaN, or "
                                    "refuses a least-squares fit that is well defined"),
    "CollinearPoints": ("MISSING_STEP", "without the degeneracy test it returns an infinite or NaN circle"),
    "CoplanarPoints": ("EDGE_CASE", "the sphere of eq. 2 is not determined: without the test sphere_center "
                                    "returns an arbitrary sphere, and the sphere_plane readings refuse a valid "
                                    "input if they insist on the sphere"),
    "NonFinite": ("MISSING_STEP", "without the finiteness check NaN propagates into the answer"),
    "TooFewPhotos": ("MISSING_STEP", "one ray does not fix a point: without the check the normal equations are "
                                     "singular"),
    "PointInCameraPlane": ("MISSING_STEP", "eq. 9 divides by w = 0: without the check it returns infinities"),
    "RefusalAllowed": ("DEFINED", "none: both a refusal and an answer within tolerance pass"),
    "ExactlyThreePoints": ("EDGE_CASE", "a least-squares solver that requires more equations than unknowns "
                                        "refuses a square system"),
    "PointsBehindCamera": ("EDGE_CASE", "a solver that insists on points in front of the camera returns another "
                                        "minimum"),
    "LinesMeet": ("EDGE_CASE", "eq. 6's weights are 0/0: without the limit rule the radius is NaN"),
    "ChordAlongNormal": ("MISSING_STEP", "without the check the bisector direction is 0/0 (NaN)"),
    "TooFewLines": ("MISSING_STEP", "without the count check the normal equations are singular"),
    "ParallelLines": ("EDGE_CASE", "without the test the solve returns an arbitrary or infinite point"),
    "NonUnitDirections": ("MODIFIED_PARAMETER", "an implementation that assumes unit directions gets wrong "
                                                "projectors and another point"),
    "BadWeights": ("MISSING_STEP", "without the check negative weights make the objective unbounded or the "
                                   "normalisation divides by zero"),
    "CountMismatch": ("MISSING_STEP", "without the check the inputs are silently truncated or mispaired"),
    "NonPositiveFocalLength": ("MISSING_STEP", "without the check eq. 9 returns a mirrored or zero image"),
    "SphereMissesPlane": ("MISSING_STEP", "without the check the radius is the square root of a negative "
                                          "number (NaN)"),
    "CoincidentImagePoints": ("MISSING_STEP", "without the check the angle of eq. 14 is atan2(0, 0)"),
    "ZeroOffset": ("MISSING_STEP", "without the check eq. 15 divides by zero: an infinite weight, or NaN weights "
                                   "after the normalisation"),
}
"""flag -> (bugType, effect: what an implementation that fails the vector gets wrong)."""

GROUP_TYPES: dict[str, str] = {
    "plane": "PlaneFitTest", "classical_circle": "SphereFitTest", "bisectors": "BisectorTest",
    "meeting_point": "MeetingPointTest", "weighted_radius": "RadiusTest", "equal_weight": "CircleFitTest",
    "distortion": "DistortionTest", "projection": "ProjectionTest", "intersection": "IntersectionTest",
    "resection": "ResectionTest", "circle_fit": "StandardCircleFitTest", "circle_fit_2d": "StandardCircleFit2DTest",
    "weighting": "WeightingTest", "iteration": "IterationTest",
}
"""stage -> the test group's ``type`` (one per stage, Wycheproof style)."""

INTEGER_FIELDS: tuple[str, ...] = ("max_iterations", "loop")
"""Inputs and output fields that are integers (written as JSON integers)."""


def note(flag: str) -> dict[str, str]:
    """The file's note on ``flag``: ``{"bugType", "description", "effect"}``."""
    bug, effect = FLAG_TYPES[flag]
    return {"bugType": bug, "description": FLAGS[flag], "effect": effect}


def stages() -> list[str]:
    """The stage names, in the order of :data:`STAGES`."""
    return list(STAGES)


def variants(stage: str) -> list[str]:
    """The variant names of ``stage``, in the order of :data:`STAGES`."""
    return list(_stage(stage)["variants"])


def _stage(stage: str) -> dict:
    try:
        return STAGES[stage]
    except KeyError:
        raise ValueError(f"no specification for stage {stage!r}") from None


def inputs(stage: str) -> list[str]:
    """The input names of ``stage``."""
    return list(_stage(stage)["inputs"])


def required_inputs(stage: str) -> list[str]:
    """The inputs every vector of ``stage`` carries (those of :func:`inputs` not in :data:`OPTIONAL_INPUTS`)."""
    return [k for k in inputs(stage) if k not in OPTIONAL_INPUTS.get(stage, ())]


def outputs(stage: str, variant: str) -> list[str]:
    """The output fields of one variant (its own ``outputs``, else the stage's)."""
    s = _stage(stage)
    if variant not in s["variants"]:
        raise ValueError(f"no specification for stage {stage!r} variant {variant!r}")
    return list(s["variants"][variant].get("outputs", s.get("outputs", {})))


def output_fields() -> list[str]:
    """Every output field of every stage and variant, in order of first appearance."""
    out: dict[str, None] = {}
    for stage in STAGES:
        for variant in variants(stage):
            out.update(dict.fromkeys(outputs(stage, variant)))
    return list(out)


def refusals(stage: str, variant: str) -> list[str]:
    """What an implementation of one variant must refuse (the words of the vector file)."""
    return group_model(stage, variant)["refuses"]


def group_model(stage: str, variant: str) -> dict:
    """The functional model of one test group, as the vector file carries it (JSON-ready)."""
    try:
        s = STAGES[stage]
        v = s["variants"][variant]
    except KeyError:
        raise ValueError(f"no specification for stage {stage!r} variant {variant!r}") from None
    return {
        "title": s["title"],
        "model": v["model"],
        "formula": v["formula"],
        "minimises": v.get("minimises"),
        "objective": v.get("objective"),
        "inputs": dict(s["inputs"]),
        "outputs": dict(v.get("outputs", s.get("outputs", {}))),
        "conventions": list(COMMON) + list(s.get("conventions", [])),
        "refuses": list(v.get("refuses", [])),
    }


# ----------------------------------------------------------------------------------------------
# rendering for the book's Specification chapter (CommonMark; formulas separately as LaTeX)


def bullets_markdown(items: Iterable[str]) -> str:
    """``items`` as a Markdown bullet list, one ``- item`` a line."""
    return "\n".join(f"- {x}" for x in items)


def stage_markdown(stage: str) -> str:
    """The stage's title, inputs, outputs and conventions as CommonMark (from :data:`STAGES`)."""
    s = STAGES[stage]
    lines = [f"**{s['title']}** (stage `{stage}`)", "", "Inputs:", "",
             bullets_markdown(f"`{k}`: {v}" for k, v in s["inputs"].items())]
    if s.get("outputs"):
        lines += ["", "Outputs:", "", bullets_markdown(f"`{k}`: {v}" for k, v in s["outputs"].items())]
    if s.get("conventions"):
        lines += ["", "Conventions:", "", bullets_markdown(s["conventions"])]
    return "\n".join(lines)


def variant_markdown(stage: str, variant: str, vector_ids: Iterable[str] = ()) -> str:
    """One variant's model, what it minimises, its refusals and its vectors, as CommonMark."""
    m = group_model(stage, variant)
    lines = [f"*Variant `{variant}`.* {m['model']}"]
    if STAGES[stage]["variants"][variant].get("outputs"):
        lines += ["", "Outputs: " + "; ".join(f"`{k}`: {v}" for k, v in m["outputs"].items()) + "."]
    lines += ["", f"Minimised: {m['minimises'] or 'nothing (a closed-form construction)'}."]
    if m["objective"]:
        lines += ["", f"Certified objective (`objective` of the vectors): {m['objective']}."]
    lines += ["", "Refused: " + ("; ".join(m["refuses"]) if m["refuses"] else "nothing beyond malformed input") + "."]
    ids = list(vector_ids)
    lines += ["", f"Vectors ({len(ids)}): " + (", ".join(f"`{i}`" for i in ids) if ids else "none yet") + "."]
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# the JSON Schemas' enumerations, generated from the registry (data/*.schema.json are written from here)

CAMERA_KEYS: tuple[str, ...] = tuple(_CAMERA_IN)
"""The fields of a camera object (``cameras`` inputs)."""

DISTORTION_KEYS: tuple[str, ...] = ("k1", "k2", "q1", "q2", "s1", "s2")
"""The fields of a ``coefficients`` input (eqs. 10-11)."""

POINTS_2D_STAGES: tuple[str, ...] = ("circle_fit_2d",)
"""The stages whose ``points`` are 2D (every other stage's are 3D)."""

SCHEMA_FILES: dict[str, str] = {"vectors": "vectors.schema.json", "report": "check-report.schema.json"}
"""The schema files in ``data/``: the vector file's and the check report's."""


def _stage_rules(stage: str) -> list[dict]:
    """The schema's conditions for one stage: its variants, required inputs and output fields."""
    names = variants(stage)
    rules: list[dict] = [{"if": {"properties": {"stage": {"const": stage}}},
                          "then": {"properties": {"variant": {"enum": names},
                                                  "inputs": {"required": required_inputs(stage)}}}}]
    answered = {"result": {"enum": list(ANSWERED)}}
    own = [v for v in names if "outputs" in STAGES[stage]["variants"][v]]
    groups = [(v, outputs(stage, v)) for v in names] if own else [(None, outputs(stage, names[0]))]
    for variant, fields in groups:
        when = {"stage": {"const": stage}, **({"variant": {"const": variant}} if variant else {}), **answered}
        rules.append({"if": {"properties": when},
                      "then": {"properties": {"expected": {"required": fields, "propertyNames": {"enum": fields}}}}})
    return rules


def _result_rules() -> list[dict]:
    """The schema's conditions on the result: the points' dimension, the refusal flag, the certified fields."""
    return [
        {"if": {"properties": {"stage": ({"const": POINTS_2D_STAGES[0]} if len(POINTS_2D_STAGES) == 1
                                         else {"enum": list(POINTS_2D_STAGES)})}},
         "then": {"properties": {"inputs": {"properties": {"points": {"$ref": "#/definitions/points2"}}}}},
         "else": {"properties": {"inputs": {"properties": {"points": {"$ref": "#/definitions/points3"}}}}}},
        {"if": {"properties": {"result": {"const": "acceptable"}}},
         "then": {"properties": {"flags": {"contains": {"const": REFUSAL_ALLOWED}}}},
         "else": {"properties": {"flags": {"not": {"contains": {"const": REFUSAL_ALLOWED}}}}}},
        {"if": {"properties": {"result": {"enum": list(ANSWERED)}}},
         "then": {"required": list(CERTIFIED_FIELDS)},
         "else": {"not": {"anyOf": [{"required": [f]} for f in CERTIFIED_FIELDS]}}},
    ]


def _same_keys(where: str, given: Iterable[str], registry: Iterable[str]) -> None:
    given, registry = list(given), list(registry)
    if given != registry:
        raise ValueError(f"schema {where}: the template has {given}, the registry {registry}")


def vectors_schema(template: dict) -> dict:
    """``data/vectors.schema.json`` with every enumeration and per-stage rule taken from the registry.

    ``template`` is the schema as committed: its structure (types, descriptions) is kept; the stage
    and variant names, required inputs, output fields, results, difficulties, the non-finite strings,
    the camera and distortion fields and the test groups' model fields are written from
    :data:`STAGES` and the constants above. The input types cannot be generated: a ValueError names an
    input the registry has and the template does not type (or the reverse).
    """
    out = copy.deepcopy(template)
    d = out["definitions"]
    d["coordinate"]["oneOf"][1]["enum"] = list(NON_FINITE)
    d["stageName"]["enum"] = stages()
    all_inputs = list(dict.fromkeys(k for s in STAGES for k in inputs(s)))
    _same_keys("definitions/inputs", d["inputs"]["properties"], all_inputs)
    _same_keys("definitions/camera", d["camera"]["properties"], CAMERA_KEYS)
    d["camera"]["required"] = list(CAMERA_KEYS)
    coef = d["inputs"]["properties"]["coefficients"]
    _same_keys("definitions/inputs/coefficients", coef["properties"], DISTORTION_KEYS)
    coef["required"] = list(DISTORTION_KEYS)
    vec = d["vector"]
    for name in CERTIFIED_FIELDS:
        vec["properties"][name]["propertyNames"]["enum"] = output_fields()
    vec["properties"]["difficulty"]["enum"] = list(DIFFICULTIES)
    for where in ("near", "far"):
        vec["properties"]["start"]["properties"][where]["propertyNames"]["enum"] = output_fields()
    out["properties"]["notes"]["additionalProperties"]["properties"]["bugType"]["enum"] = list(BUG_TYPES)
    d["testGroup"]["properties"]["type"]["enum"] = list(dict.fromkeys(GROUP_TYPES[s] for s in STAGES))
    vec["properties"]["result"]["enum"] = list(RESULTS)
    vec["allOf"] = [rule for stage in STAGES for rule in _stage_rules(stage)] + _result_rules()
    model = d["testGroup"]["properties"]["model"]
    fields = list(group_model(stages()[0], variants(stages()[0])[0]))
    _same_keys("definitions/testGroup/model", model["properties"], fields)
    model["required"] = fields
    return out


def report_schema(template: dict) -> dict:
    """``data/check-report.schema.json`` with the results and verdicts taken from the registry."""
    out = copy.deepcopy(template)
    outcome = out["properties"]["outcomes"]["items"]["properties"]
    outcome["result"]["enum"] = list(RESULTS)
    outcome["verdict"]["enum"] = list(VERDICTS)
    return out


def schema_text(schema: dict) -> str:
    """The text of a schema file as committed (one-space indent, a final newline)."""
    return json.dumps(schema, indent=1, ensure_ascii=False) + "\n"


def write_schemas(folder: Path) -> list[Path]:
    """Rewrite the schema files in ``folder`` from the registry; returns the paths written."""
    written = []
    for kind, build in (("vectors", vectors_schema), ("report", report_schema)):
        path = Path(folder) / SCHEMA_FILES[kind]
        text = schema_text(build(json.loads(path.read_text(encoding="utf-8"))))
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written

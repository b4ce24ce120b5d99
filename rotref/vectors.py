"""The oracle's test vectors: ``python -m rotref vectors [--out FILE]``.

Each vector gives one stage of the method (plane, classical circle, bisectors, meeting point, radius,
equal-weight fit, distortion, projection) an input and, for a valid input, the values an
implementation must return, computed independently at 50 significant digits by
:mod:`rotref.highprec` and rounded to the nearest double. The file format is described by
``data/vectors.schema.json`` and in the book's oracle chapter; in short, per vector:

``id``
    stable name ``<stage>-<case>-<variant>``;
``stage``, ``variant``
    the stage and the named reading of the paper it follows (names as in :mod:`rotref.circle` and
    :mod:`rotref.camera`);
``inputs``
    the stage's arguments; numbers are doubles taken as exact; a non-finite number is written as the
    string ``"NaN"``, ``"Infinity"`` or ``"-Infinity"`` (JSON has no such numbers);
``expected``
    (valid vectors) the output fields, numbers or nested lists of numbers;
``tolerance``
    per output field, the largest accepted absolute error of any of its numbers:
    ``max(1e-12 * max(1, |expected|), 2e4 * B)`` rounded up to two significant digits, where
    ``B = 2^-53 * sum_i |d expected / d input_i| * |input_i|`` is the first-order change caused by
    rounding every input to double precision (``sensitivity.rounding_bound``); the factor 2e4 leaves
    room for float algorithms about four digits less accurate than a backward-stable one;
``accuracy``
    per field, the number of correct significant digits of the double in ``expected`` (compared with a
    70-digit recomputation), capped at 15 as in NIST StRD;
``sensitivity``
    per field, ``max_abs_partial``: the largest ``|d expected / d input_i|`` (central differences at
    60 digits over every numeric input), and ``rounding_bound`` (``B`` above);
``tcId``
    an integer, 1, 2, ... in file order (Wycheproof's test-case id), beside the string ``id``;
``result``
    ``valid``, or ``invalid`` when an implementation must refuse the input; it passes an invalid
    vector by reporting ``{"error": "<message>"}`` instead of numbers; ``acceptable`` when either is
    defensible (its flags say why; every acceptable vector carries ``RefusalAllowed``): a refusal
    passes, and so does an answer within tolerance of ``expected``;
``objective``
    (fits that have one) the certified value of what the fit minimises at the expected solution, as
    NIST StRD gives the residual sum of squares: a solver that stops early shows a larger value;
``difficulty``
    (graded data sets) ``lower``, ``average`` or ``higher``, the NIST StRD grades, by conditioning:
    arc length, noise and distance from the origin;
``flags``, ``comment``
    why the vector exists; every flag is explained in the file's ``notes``.

Test groups
-----------
``testGroups`` lists one group per stage and variant, in order of first appearance, with the
functional model of :func:`rotref.spec.group_model` (words, formula, what is minimised, units,
conventions, refusals) and the ``tcIds`` of its vectors; the flat ``vectors`` list stays as it was
in version 1 (with the new fields added), so a client of version 1 keeps working.

Output is deterministic: the same rotref and mpmath give the same file, byte for byte.
"""

from __future__ import annotations

import itertools
import json
import math
import random
import sys
from pathlib import Path

import mpmath

from rotref import __version__, highprec, spec
from rotref._cli import ArgumentParser

__all__ = ["FORMAT_VERSION", "NOTES", "build", "dumps", "main", "encode_number", "decode_inputs"]

FORMAT_VERSION = "2.0"
SCHEMA_NAME = "vectors.schema.json"
ACCURACY_CAP = 15
MIN_ACCURACY = 14
TOLERANCE_FACTOR = 2e4
RELATIVE_FLOOR = 1e-12
SENSITIVITY_DIGITS = 60
CHECK_DIGITS = 70
UNIT_ROUNDOFF = 2.0 ** -53
ILL_CONDITIONED = 1e6
DIFFICULTIES = ("lower", "average", "higher")

NOTES = {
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
}
"""Every flag a vector can carry, and what it means."""

HEADER = [
    "Test vectors for rotref, the reference implementation of Lu et al., IEEE Access 9 (2021), "
    "DOI 10.1109/ACCESS.2021.3117079 (Section II, eqs. 1-13; Section III for the photogrammetry).",
    "Expected values are computed at 50 significant digits with mpmath (rotref.highprec), independently of "
    "rotref's float code, and rounded to the nearest double.",
    "A valid vector passes when every number of every expected field is within that field's tolerance "
    "(absolute error). An invalid vector passes when the implementation refuses it: in a results file, "
    "the vector's entry is {\"error\": \"<message>\"} (CSV: a row id,error,<message>).",
    "Results file for 'python -m rotref check VECTORS RESULTS': JSON {\"results\": {\"<id>\": {<field>: "
    "<value>}}} or CSV with header id,field,value, where field is a path such as center.0 or "
    "directions.1.2. 'python -m rotref vectors --template' writes a skeleton.",
    "Each test group (testGroups) states the functional model of one stage and variant: an implementation can "
    "be written from it alone. A vector with result 'acceptable' passes when refused or when answered within "
    "tolerance. 'objective' is the certified value of what a fit minimises; 'difficulty' grades data sets as "
    "NIST StRD does.",
]


# ----------------------------------------------------------------------------------------------
# encoding

def encode_number(x):
    """A float for JSON: finite numbers as floats, NaN and infinities as strings."""
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Infinity" if x > 0 else "-Infinity"
    return x


def _encode(tree):
    if isinstance(tree, dict):
        return {k: _encode(v) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [_encode(v) for v in tree]
    if isinstance(tree, str):
        return tree
    return encode_number(tree)


_SPECIAL = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def decode_inputs(tree):
    """Inverse of the encoding: strings 'NaN', 'Infinity', '-Infinity' back to floats."""
    if isinstance(tree, dict):
        return {k: decode_inputs(v) for k, v in tree.items()}
    if isinstance(tree, list):
        return [decode_inputs(v) for v in tree]
    if isinstance(tree, str) and tree in _SPECIAL:
        return _SPECIAL[tree]
    return tree


def _leaves(tree, path=()):
    """(path, value) of every number in a tree of dicts and lists."""
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(tree, (list, tuple)):
        for j, v in enumerate(tree):
            yield from _leaves(v, path + (j,))
    else:
        yield path, tree


def _replace(tree, path, value):
    if not path:
        return value
    if isinstance(tree, dict):
        out = dict(tree)
    else:
        out = list(tree)
    out[path[0]] = _replace(tree[path[0]], path[1:], value)
    return out


def _to_float(tree):
    if isinstance(tree, dict):
        return {k: _to_float(v) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [_to_float(v) for v in tree]
    return float(tree)


def _round_up(x: float, digits: int = 2) -> float:
    if x <= 0:
        return 0.0
    e = math.floor(math.log10(x)) - (digits - 1)
    m = math.ceil(x / 10.0 ** e - 1e-9)
    return float(f"{m}e{e}")


def _sig(x, digits: int = 3) -> float:
    return float(f"{float(x):.{digits}g}")


# ----------------------------------------------------------------------------------------------
# certification of one vector


def _numeric_paths(inputs):
    return [p for p, v in _leaves(inputs) if isinstance(v, (int, float)) and not isinstance(v, bool)]


def _certify(stage, variant, inputs):
    """expected, tolerance, accuracy, sensitivity, auto flags of a valid vector."""
    exact = highprec.evaluate(stage, variant, inputs)
    expected = _to_float(exact)
    check = highprec.evaluate(stage, variant, inputs, dps=CHECK_DIGITS)
    paths = [p for p in _numeric_paths(inputs) if p[0] != "initial"]  # a starting value is not data
    if stage == "resection":  # differentiate from the solution itself: Gauss-Newton then takes 2-3 steps
        inputs = dict(inputs, initial=list(exact["position"]) + list(exact["angles"]))
    fields = list(exact)
    max_partial = {f: mpmath.mpf(0) for f in fields}
    bound = {f: mpmath.mpf(0) for f in fields}
    with mpmath.workdps(SENSITIVITY_DIGITS):
        per_leaf = {}
        for path in paths:
            x = mpmath.mpf(_get(inputs, path))
            h = mpmath.mpf(10) ** -25 * max(1, abs(x))
            up = highprec.evaluate(stage, variant, _replace(inputs, path, x + h), dps=SENSITIVITY_DIGITS)
            dn = highprec.evaluate(stage, variant, _replace(inputs, path, x - h), dps=SENSITIVITY_DIGITS)
            for f in fields:
                for (lp, a), (_, b) in zip(_leaves(up[f]), _leaves(dn[f])):
                    d = abs((a - b) / (2 * h))
                    max_partial[f] = max(max_partial[f], d)
                    key = (f, lp)
                    per_leaf[key] = per_leaf.get(key, mpmath.mpf(0)) + d * abs(x)
        for (f, _), s in per_leaf.items():
            bound[f] = max(bound[f], s * UNIT_ROUNDOFF)
    tolerance, accuracy, sensitivity, flags = {}, {}, {}, []
    scale = max([abs(float(_get(inputs, p))) for p in paths] + [1.0])
    for f in fields:
        vals = [abs(v) for _, v in _leaves(expected[f])]
        mag = max(vals) if vals else 0.0
        tol = max(RELATIVE_FLOOR * max(1.0, mag), TOLERANCE_FACTOR * float(bound[f]))
        tolerance[f] = _round_up(tol)
        digits = ACCURACY_CAP
        for (_, e), (_, c) in zip(_leaves(expected[f]), _leaves(check[f])):
            with mpmath.workdps(CHECK_DIGITS):
                err = abs(mpmath.mpf(e) - c)
                if err != 0:
                    ref = abs(c) if c != 0 else mpmath.mpf(1)
                    digits = min(digits, int(mpmath.floor(-mpmath.log10(err / ref))))
        accuracy[f] = max(0, digits)
        if digits < MIN_ACCURACY:
            raise RuntimeError(f"{stage}/{variant}: {f} agrees to only {digits} digits between {highprec.DIGITS} and "
                               f"{CHECK_DIGITS}-digit runs (not certified)")
        sensitivity[f] = {"max_abs_partial": _sig(max_partial[f]), "rounding_bound": _sig(bound[f])}
        if mag > 1e-25 * scale and float(bound[f]) > ILL_CONDITIONED * UNIT_ROUNDOFF * mag:
            flags.append("IllConditioned")
    return expected, tolerance, accuracy, sensitivity, sorted(set(flags))


def _get(tree, path):
    for p in path:
        tree = tree[p]
    return tree


def _vector(vid, stage, variant, inputs, flags, comment, result="valid", exact=None, difficulty=None):
    """Build one vector; ``result`` is what the generator asserts the 50-digit code finds (an
    ``acceptable`` vector is one it answers)."""
    inputs = _floats(inputs)
    try:
        highprec.evaluate(stage, variant, inputs)
        found = "valid"
    except ValueError as exc:
        found, reason = "invalid", str(exc)
    if found != ("valid" if result == "acceptable" else result):
        raise RuntimeError(f"vector {vid}: expected {result}, the 50-digit code says {found}")
    if (result == "acceptable") != ("RefusalAllowed" in flags):
        raise RuntimeError(f"vector {vid}: an acceptable vector, and only one, carries the flag RefusalAllowed")
    vec = {"id": vid, "stage": stage, "variant": variant, "inputs": _encode(inputs)}
    if result != "invalid":
        expected, tol, acc, sens, auto = _certify(stage, variant, inputs)
        if exact is not None:
            _assert_exact(vid, expected, exact, tol)
        vec.update(expected=expected, tolerance=tol, accuracy=acc, sensitivity=sens)
        rss = highprec.objective(stage, variant, inputs)
        if rss is not None:
            vec["objective"] = float(rss)
        flags = list(flags) + [f for f in auto if f not in flags]
    else:
        comment = f"{comment} (refused by rotref.highprec: {reason})"
    if difficulty is not None:
        if difficulty not in DIFFICULTIES:
            raise RuntimeError(f"vector {vid}: difficulty must be one of {DIFFICULTIES}")
        vec["difficulty"] = difficulty
    unknown = [f for f in flags if f not in NOTES]
    if unknown:
        raise RuntimeError(f"vector {vid}: undocumented flags {unknown}")
    vec.update(result=result, flags=list(flags), comment=comment)
    return vec


def _assert_exact(vid, expected, exact, tol):
    for f, val in exact.items():
        for (p, e), (_, x) in zip(_leaves(expected[f]), _leaves(val)):
            if abs(e - x) > 1e-12 * max(1.0, abs(x)):
                raise RuntimeError(f"vector {vid}: {f}{list(p)} = {e!r}, exact answer {x!r}")


def _floats(tree):
    if isinstance(tree, dict):
        return {k: _floats(v) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [_floats(v) for v in tree]
    return float(tree)


# ----------------------------------------------------------------------------------------------
# inputs

def _paper_points(n):
    from rotref.paper import table

    return table(n).to_numpy().tolist()


def _paper_values(n):
    from rotref.paper import table

    return table(n)


def _circle(center, u, v, pairs, scale=1):
    """Points ``center + (a u + b v) * scale`` for integer ``(a, b)`` on a circle, ``|u| = |v|``."""
    return [[c + scale * (a * ui + b * vi) for c, ui, vi in zip(center, u, v)] for a, b in pairs]


def _unit3(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def _cross3(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def noisy_arc(seed, n, radius, span_deg, sigma, offset=(0.0, 0.0, 0.0), decimals=4):
    """``n`` points on an arc (random plane and start), Gaussian noise ``sigma`` (mm), rounded."""
    rng = random.Random(seed)
    normal = _unit3([rng.gauss(0, 1) for _ in range(3)])
    axis = [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0]
    e1 = _unit3(_cross3(axis, normal))
    e2 = _cross3(normal, e1)
    centre = [o + rng.uniform(-100, 100) for o in offset]
    start = rng.uniform(0, 2 * math.pi)
    span = math.radians(span_deg)
    pts = []
    for k in range(n):
        t = start + span * k / (n - 1)
        p = [c + radius * (math.cos(t) * a + math.sin(t) * b) + rng.gauss(0, sigma)
             for c, a, b in zip(centre, e1, e2)]
        pts.append([round(x, decimals) for x in p])
    return pts


# Pythagorean pairs on the circle of radius 5 (in units of |u| = |v| = 3)
PAIRS5 = [(5, 0), (3, 4), (0, 5), (-3, 4), (-4, -3), (4, -3)]
U_TILT, V_TILT = (1, 2, 2), (2, 1, -2)  # orthogonal, both of length 3; normal along (-2, 2, -1)


def _cases():
    """Yield the keyword arguments of every vector, in file order."""
    pv, pe = _paper_points(9), _paper_points(12)
    paper = (("paper-verification", pv, "PaperVerification"), ("paper-engineering", pe, "PaperEngineering"))
    classical = highprec.CLASSICAL_VARIANTS
    equal = tuple(highprec.EQUAL_WEIGHT_VARIANTS)

    # --- the paper's two experiments, every variant of every stage
    for case, pts, flag in paper:
        where = "Table 9" if flag == "PaperVerification" else "Table 12"
        for variant in ("svd", "eq1"):
            yield dict(vid=f"plane-{case}-{variant}", stage="plane", variant=variant, inputs={"points": pts},
                       flags=[flag], comment=f"plane of the test points A-D of {where}")
        for variant in classical:
            yield dict(vid=f"classical_circle-{case}-{variant}", stage="classical_circle", variant=variant,
                       inputs={"points": pts}, flags=[flag],
                       comment=f"classical space circle of {where}, reading {variant}")
        normal = _to_float(highprec.evaluate("plane", "svd", {"points": pts})["normal"])
        for variant in ("midpoint", "first_point"):
            yield dict(vid=f"bisectors-{case}-{variant}", stage="bisectors", variant=variant,
                       inputs={"points": pts, "normal": normal}, flags=[flag],
                       comment=f"bisectors of the chords AB, BC, CD of {where} in the svd plane")
        for variant in equal:
            yield dict(vid=f"equal_weight-{case}-{variant}", stage="equal_weight", variant=variant,
                       inputs={"points": pts}, flags=[flag],
                       comment=f"equal-weight method on {where}, reading {variant}")
        lines = _to_float(highprec.evaluate("bisectors", "midpoint", {"points": pts, "normal": normal}))
        wtable = 16 if flag == "PaperVerification" else 18
        weights = _paper_values(wtable).iloc[0].to_list()
        yield dict(vid=f"meeting_point-{case}-equal", stage="meeting_point", variant="squared",
                   inputs={"line_points": lines["points"], "directions": lines["directions"]}, flags=[flag],
                   comment=f"squared meeting point of the midpoint bisectors of {where}, equal weights (eq. 4)")
        yield dict(vid=f"meeting_point-{case}-table{wtable}", stage="meeting_point", variant="squared",
                   inputs={"line_points": lines["points"], "directions": lines["directions"],
                           "weights": weights}, flags=[flag],
                   comment=f"squared meeting point (eq. 8) with the loop-1 weights of Table {wtable}")
        yield dict(vid=f"meeting_point-{case}-table{wtable}-sum", stage="meeting_point", variant="sum",
                   inputs={"line_points": lines["points"], "directions": lines["directions"],
                           "weights": weights}, flags=[flag],
                   comment=f"sum-of-distances meeting point (eq. 8 as printed) with the loop-1 weights of Table "
                           f"{wtable}")
        centre = highprec.evaluate("meeting_point", "squared",
                                   {"line_points": lines["points"], "directions": lines["directions"]})
        yield dict(vid=f"weighted_radius-{case}-table{wtable}", stage="weighted_radius", variant="eq7",
                   inputs={"points": pts, "center": _to_float(centre["center"]), "weights": weights},
                   flags=[flag], comment=f"eq. 7 radius about the equal-weight centre with the loop-1 weights "
                                         f"of Table {wtable}")

    # --- noise-free circles with exact answers
    flat = _circle((10, 20, 30), (1, 0, 0), (0, 1, 0), PAIRS5[:4])
    tilted = _circle((7, -4, 12), U_TILT, V_TILT, PAIRS5)
    offset = _circle((10000, -10000, 5000), U_TILT, V_TILT, PAIRS5[:5], scale=4)
    exact_sets = (
        ("noisefree-flat4", flat, [10, 20, 30], 5, [], "4 points of the circle centre (10, 20, 30), radius 5, "
                                                       "in the plane Z = 30"),
        ("noisefree-tilted6", tilted, [7, -4, 12], 15, [], "6 points of the circle centre (7, -4, 12), radius "
                                                          "15, in the plane with normal (-2, 2, -1)/3"),
        ("noisefree-offset5", offset, [10000, -10000, 5000], 60, ["LargeOffset"],
         "5 points of the circle centre (1e4, -1e4, 5e3), radius 60, tilted plane"),
    )
    for case, pts, c, r, extra, text in exact_sets:
        ex = {"center": c, "radius": r}
        for variant in ("circumcircle_first3", "kasa_plane", "geometric_plane"):
            yield dict(vid=f"classical_circle-{case}-{variant}", stage="classical_circle", variant=variant,
                       inputs={"points": pts}, flags=["NoiseFree", "Synthetic"] + extra, comment=text, exact=ex)
        for variant in equal:
            fl = ["NoiseFree", "Synthetic"] + extra + (["LinesMeet"] if variant == "midpoint_squared_eq6" else [])
            if variant == "midpoint_squared_eq6_feet":
                # the lines meet, so eq. 6's weights are 0/0, and unlike the point radius the foot radius
                # depends on them (the chords differ): no certified value, so no vector
                continue
            if variant == "as_printed":
                # lines through X_g miss the centre; on these symmetric exact sets the sum of distances has
                # no unique minimiser (the generator refuses uncertified values), so no vector
                continue
            yield dict(vid=f"equal_weight-{case}-{variant}", stage="equal_weight", variant=variant,
                       inputs={"points": pts}, flags=fl, comment=text, exact=ex)
        for variant in ("sphere_plane_svd", "sphere_plane_eq1"):
            yield dict(vid=f"classical_circle-{case}-{variant}", stage="classical_circle", variant=variant,
                       inputs={"points": pts}, flags=["NoiseFree", "CoplanarPoints", "Synthetic"] + extra,
                       comment=text + "; the sphere of eq. 2 is not determined but its cut with the plane is",
                       exact=ex)
        yield dict(vid=f"plane-{case}-svd", stage="plane", variant="svd", inputs={"points": pts},
                   flags=["NoiseFree", "Synthetic"] + extra, comment=text)
    # plane coefficients known exactly: Z = 30 -> (0, 0, -1/30) is not a double; use Z = 32 instead
    yield dict(vid="plane-noisefree-z32-eq1", stage="plane", variant="eq1",
               inputs={"points": _circle((10, 20, 32), (1, 0, 0), (0, 1, 0), PAIRS5[:4])},
               flags=["NoiseFree", "Synthetic"], comment="plane Z = 32: eq. 1 coefficients (0, 0, -1/32)",
               exact={"coefficients": [0, 0, -1 / 32]})
    yield dict(vid="bisectors-noisefree-tilted6-midpoint", stage="bisectors", variant="midpoint",
               inputs={"points": tilted, "normal": [-2 / 3, 2 / 3, -1 / 3]}, flags=["NoiseFree", "Synthetic"],
               comment="bisectors of a tilted noise-free circle; every line passes through (7, -4, 12)")

    # --- noisy short arcs of 3-10 points
    for n in range(3, 11):
        seed = 100 + n
        radius = 250.0 + 50 * n
        span = 40.0 + 8 * n
        pts = noisy_arc(seed, n, radius, span, 0.1)
        text = (f"seed {seed}: {n} points on a {span:g} degree arc of radius {radius:g} mm, noise sigma 0.1 mm, "
                f"rounded to 1e-4 mm")
        yield dict(vid=f"equal_weight-arc{n}-midpoint_squared_eq6", stage="equal_weight",
                   variant="midpoint_squared_eq6", inputs={"points": pts}, flags=["NoisyShortArc", "Synthetic"],
                   comment=text)
        yield dict(vid=f"equal_weight-arc{n}-geometric", stage="equal_weight", variant="geometric",
                   inputs={"points": pts}, flags=["NoisyShortArc", "Synthetic"], comment=text)
        variants = ("kasa_plane", "geometric_plane") + (("sphere_plane_svd",) if n >= 4 else ())
        for variant in variants:
            yield dict(vid=f"classical_circle-arc{n}-{variant}", stage="classical_circle", variant=variant,
                       inputs={"points": pts}, flags=["NoisyShortArc", "Synthetic"]
                       + (["NearlyCoplanar"] if variant.startswith("sphere") else []), comment=text)
    big = noisy_arc(7, 6, 400.0, 50.0, 0.05, offset=(12000.0, -8000.0, 3000.0))
    for variant in equal:
        yield dict(vid=f"equal_weight-offset-arc6-{variant}", stage="equal_weight", variant=variant,
                   inputs={"points": big}, flags=["LargeOffset", "NoisyShortArc", "Synthetic"],
                   comment="seed 7: 6 points on a 50 degree arc of radius 400 mm about 1.4e4 mm from the origin")
    for variant in ("svd", "eq1"):
        yield dict(vid=f"plane-offset-arc6-{variant}", stage="plane", variant=variant, inputs={"points": big},
                   flags=["LargeOffset", "NoisyShortArc", "Synthetic"],
                   comment="seed 7: 6 points about 1.4e4 mm from the origin")

    # --- near-degenerate
    # 3 exact points of the circle centre (0, 1000001, 0), radius 1000001 (from the triple 2000, 999999,
    # 1000001): chord 4000 mm, sagitta 2 mm
    far = [[-2000, 2, 0], [0, 0, 0], [2000, 2, 0]]
    yield dict(vid="classical_circle-nearly-collinear-circumcircle_first3", stage="classical_circle",
               variant="circumcircle_first3", inputs={"points": far}, flags=["NearlyCollinear", "Synthetic"],
               comment="3 exact points of a circle of radius 1000001 mm on a chord of 4000 mm (sagitta 2 mm)",
               exact={"center": [0, 1000001, 0], "radius": 1000001})
    yield dict(vid="equal_weight-nearly-collinear-geometric", stage="equal_weight", variant="geometric",
               inputs={"points": far}, flags=["NearlyCollinear", "NoiseFree", "Synthetic"],
               comment="the same 3 points: two bisectors crossing at a very small angle",
               exact={"center": [0, 1000001, 0], "radius": 1000001})
    lift = [[x, y, z + dz] for (x, y, z), dz in zip(flat, (0.0, 1e-6, -1e-6, 2e-6))]
    for variant in ("sphere_center", "sphere_plane_svd"):
        acceptable = variant == "sphere_center"
        yield dict(vid=f"classical_circle-nearly-coplanar-{variant}", stage="classical_circle", variant=variant,
                   inputs={"points": lift},
                   flags=["NearlyCoplanar", "Synthetic"] + (["RefusalAllowed"] if acceptable else []),
                   comment="the 4 points of noisefree-flat4 moved off their plane by at most 2e-6 mm"
                   + ("; the sphere's centre is about 1e6 times as sensitive as the points, so refusing is as "
                      "defensible as answering" if acceptable else ""),
                   result="acceptable" if acceptable else "valid")
    origin_plane = [[1, 2, -3], [4, -1, -3], [-2, 5, -3], [3, 3, -6]]
    yield dict(vid="plane-origin-svd", stage="plane", variant="svd", inputs={"points": origin_plane},
               flags=["PlaneThroughOrigin", "Synthetic"], comment="4 points of the plane X + Y + Z = 0",
               exact={"normal": [-(3 ** -0.5)] * 3, "offset": 0})
    near = [[x, y, z + 1 / 64] for x, y, z in origin_plane]
    yield dict(vid="plane-near-origin-eq1", stage="plane", variant="eq1", inputs={"points": near},
               flags=["NearOrigin", "Synthetic"], comment="4 points of the plane X + Y + Z = 1/64",
               exact={"coefficients": [-64, -64, -64]})

    # --- camera: distortion (eqs. 10-13) and projection (eq. 9)
    t4 = _paper_values(4).iloc[:, 0]
    coef = {"k1": t4["k_1"], "k2": t4["k_2"], "q1": t4["q_1"], "q2": t4["q_2"], "s1": t4["s_1"], "s2": t4["s_2"]}
    t6 = _paper_values(6)
    left = t6[["x-left (mm)", "y-left (mm)"]].loc[["A", "B", "C", "D"]].to_numpy().tolist()
    for variant in ("printed", "brown"):
        yield dict(vid=f"distortion-paper-verification-left-{variant}", stage="distortion", variant=variant,
                   inputs={"xy": left, "coefficients": coef}, flags=["PaperVerification", "PaperCalibration"],
                   comment="Table 6 left-photo image points of A-D with the Table 4 coefficients")
    synth = {"k1": 2e-5, "k2": -3e-5, "q1": 1e-5, "q2": -2e-5, "s1": 5e-6, "s2": -4e-6}
    grid = [[-12.0, 8.5], [0.0, 0.0], [3.25, -7.75], [17.9, 11.9]]
    for variant in ("printed", "brown"):
        yield dict(vid=f"distortion-synthetic-{variant}", stage="distortion", variant=variant,
                   inputs={"xy": grid, "coefficients": synth}, flags=["Synthetic"],
                   comment="small synthetic coefficients on four image points (mm) of a full-frame sensor")
    t8, t5 = _paper_values(8), _paper_values(5)
    cam = t8["left photo"].to_list()
    pp = [_paper_values(4).iloc[0, 0], _paper_values(4).iloc[1, 0]]
    for variant in ("minus", "plus", "none"):
        yield dict(vid=f"projection-paper-verification-left-{variant}", stage="projection", variant=variant,
                   inputs={"points": pv, "position": cam[:3], "angles": cam[3:], "focal_length": t5.iloc[0, 0],
                           "principal_point": pp}, flags=["PaperVerification"],
                   comment="Table 9 points through the left photo of Table 8 (f_1 of Table 5, offset of Table 4), "
                           f"principal-point sign {variant}")
    t11 = _paper_values(11)
    cam_e = t11["Left photo"].to_list()
    yield dict(vid="projection-paper-engineering-left-minus", stage="projection", variant="minus",
               inputs={"points": pe, "position": cam_e[:3], "angles": cam_e[3:], "focal_length": t5.iloc[1, 0],
                       "principal_point": pp}, flags=["PaperEngineering"],
               comment="Table 12 points through the left photo of Table 11 (angles as printed, not reduced)")

    # --- forward intersection (eq. 9, least squares on the image residuals)
    for exp, table_img, table_eo, f_row, labels, flag in (
            ("verification", 6, 8, 0, "ABCD", "PaperVerification"),
            ("engineering", 7, 11, 1, ("DA", "DB", "DC", "DD"), "PaperEngineering")):
        img_t, eo = _paper_values(table_img), _paper_values(table_eo)
        cams = [{"position": eo[c].to_list()[:3], "angles": eo[c].to_list()[3:],
                 "focal_length": t5.iloc[f_row, 0], "principal_point": pp} for c in eo.columns]
        variants = ("minus", "plus", "none") if exp == "verification" else ("minus",)
        for label in labels:
            obs = [[img_t.loc[label, "x-left (mm)"], img_t.loc[label, "y-left (mm)"]],
                   [img_t.loc[label, "x-right (mm)"], img_t.loc[label, "y-right (mm)"]]]
            for variant in (variants if label in ("A", "DA") else ("minus",)):
                yield dict(vid=f"intersection-paper-{exp}-{label.lower()}-{variant}", stage="intersection",
                           variant=variant, inputs={"image_points": obs, "cameras": cams}, flags=[flag],
                           comment=f"point {label}: image coordinates of Table {table_img}, photos of Table "
                                   f"{table_eo}, f of Table 5, principal point of Table 4 (sign {variant}), "
                                   f"no distortion correction")

    # --- space resection (eq. 9, least squares on the image residuals), verification photos
    t1 = _paper_values(1)
    control = t1.to_numpy().tolist()
    for side, col in enumerate(t8.columns):
        img = t6.loc[list(t1.index)].iloc[:, 2 * side:2 * side + 2].to_numpy().tolist()
        for variant in ("minus",):
            yield dict(vid=f"resection-paper-verification-{col.split()[0]}-{variant}", stage="resection",
                       variant=variant, inputs={"object_points": control, "image_points": img,
                                                "focal_length": t5.iloc[0, 0], "principal_point": pp,
                                                "initial": t8[col].to_list()},
                       flags=["PaperVerification"],
                       comment=f"{col}: control points 1-4, a, b of Table 1 with their Table 6 image points, f_1, "
                               f"principal point of Table 4 (sign {variant}), no distortion correction; Gauss-Newton "
                               f"from the printed orientation of Table 8 (input 'initial', not differentiated)")

    # --- invalid inputs
    bad = [
        ("equal_weight-too-few-geometric", "equal_weight", "geometric", {"points": pv[:2]}, ["TooFewPoints"],
         "two points of Table 9"),
        ("classical_circle-too-few-sphere_center", "classical_circle", "sphere_center", {"points": pv[:3]},
         ["TooFewPoints"], "three points of Table 9 for the 4-parameter sphere of eq. 2"),
        ("plane-too-few-svd", "plane", "svd", {"points": pv[:2]}, ["TooFewPoints"], "two points"),
        ("equal_weight-repeated-midpoint_squared_eq6", "equal_weight", "midpoint_squared_eq6",
         {"points": [pv[0], pv[1], pv[1], pv[3]]}, ["RepeatedPoints"], "Table 9 with B given twice"),
        ("classical_circle-repeated-circumcircle_first3", "classical_circle", "circumcircle_first3",
         {"points": [pv[0], pv[0], pv[2]]}, ["RepeatedPoints"], "A, A, C of Table 9"),
        ("equal_weight-collinear-geometric", "equal_weight", "geometric",
         {"points": [[0, 0, 0], [1, 2, 3], [2, 4, 6], [3, 6, 9]]}, ["CollinearPoints", "Synthetic"],
         "4 points on the line through the origin with direction (1, 2, 3)"),
        ("classical_circle-collinear-kasa_plane", "classical_circle", "kasa_plane",
         {"points": [[10, 0, 0], [20, 0, 0], [35, 0, 0]]}, ["CollinearPoints", "Synthetic"], "3 points on the X axis"),
        ("plane-collinear-svd", "plane", "svd", {"points": [[0, 0, 0], [1, 1, 1], [2, 2, 2]]},
         ["CollinearPoints", "Synthetic"], "3 points on a line"),
        ("classical_circle-coplanar-sphere_center", "classical_circle", "sphere_center", {"points": flat},
         ["CoplanarPoints", "Synthetic"], "the 4 coplanar points of noisefree-flat4"),
        ("plane-origin-eq1", "plane", "eq1", {"points": origin_plane}, ["PlaneThroughOrigin", "Synthetic"],
         "4 points of the plane X + Y + Z = 0"),
        ("equal_weight-nan-geometric", "equal_weight", "geometric",
         {"points": [pv[0], [pv[1][0], math.nan, pv[1][2]], pv[2], pv[3]]}, ["NonFinite"], "Table 9 with Y_B NaN"),
        ("equal_weight-inf-midpoint_squared_eq6", "equal_weight", "midpoint_squared_eq6",
         {"points": [pv[0], pv[1], pv[2], [math.inf, pv[3][1], pv[3][2]]]}, ["NonFinite"],
         "Table 9 with X_D infinite"),
        ("classical_circle-inf-circumcircle_first3", "classical_circle", "circumcircle_first3",
         {"points": [pv[0], [pv[1][0], pv[1][1], -math.inf], pv[2]]}, ["NonFinite"], "Table 9 with Z_B = -inf"),
        ("intersection-one-photo-minus", "intersection", "minus",
         {"image_points": [[0.704, -0.711]], "cameras": [{"position": [3597.183, 958.45, 1146.403],
                                                           "angles": [-1.277, -0.196, 0.066],
                                                           "focal_length": 57.3, "principal_point": [0, 0]}]},
         ["TooFewPhotos", "PaperVerification"], "point A seen in the left photo only"),
        ("projection-camera-plane-minus", "projection", "minus",
         {"points": [[1, 2, 10], [3, 4, 0]], "position": [0, 0, 0], "angles": [0, 0, 0], "focal_length": 50,
          "principal_point": [0, 0]}, ["PointInCameraPlane", "Synthetic"],
         "camera at the origin looking along -Z; the second point has Z = 0"),
    ]
    for vid, stage, variant, inputs, flags, text in bad:
        yield dict(vid=vid, stage=stage, variant=variant, inputs=inputs, flags=flags, comment=text, result="invalid")


def noisy_arc_2d(seed, n, radius, span_deg, sigma, offset=(0.0, 0.0), decimals=4):
    """``n`` 2D points on an arc (random start), Gaussian noise ``sigma`` (mm), rounded."""
    rng = random.Random(seed)
    centre = [o + rng.uniform(-100, 100) for o in offset]
    start = rng.uniform(0, 2 * math.pi)
    span = math.radians(span_deg)
    pts = []
    for k in range(n):
        t = start + span * k / (n - 1)
        pts.append([round(c + radius * f(t) + rng.gauss(0, sigma), decimals)
                    for c, f in zip(centre, (math.cos, math.sin))])
    return pts


#: StRD-style grades of the standard-fit data sets: (points, radius mm, arc degrees, noise mm, offset mm)
GRADES = {
    "lower": (10, 100.0, 300.0, 0.01, 0.0),
    "average": (8, 500.0, 90.0, 0.1, 1e3),
    "higher": (6, 1000.0, 20.0, 0.2, 1e4),
}


def _standard_fit_cases():
    """Vectors of the field's standard fits (rotref.estimators.kasa ... geometric), 2D and 3D in-plane."""
    methods = highprec.FIT_METHODS
    sets = []
    for k, (grade, (n, radius, span, sigma, off)) in enumerate(GRADES.items()):
        extra = (["LargeOffset"] if off else []) + (["NoisyShortArc"] if span <= 90 else [])
        text = (f"seed {200 + k}: {n} points on a {span:g} degree arc of radius {radius:g} mm, noise sigma {sigma:g} "
                f"mm, rounded to 1e-4 mm, about {off:g} mm from the origin")
        sets.append((f"{grade}", "circle_fit_2d", noisy_arc_2d(200 + k, n, radius, span, sigma, (off, -off)),
                     ["Graded"] + extra, text, None, grade))
        sets.append((f"{grade}", "circle_fit", noisy_arc(300 + k, n, radius, span, sigma, (off, -off, off / 2)),
                     ["Graded"] + extra, text.replace(f"seed {200 + k}", f"seed {300 + k}") + ", tilted plane",
                     None, grade))
    three2 = [[8, -2], [6, 2], [-1, 1]]
    three3 = _circle((10, 20, 30), U_TILT, V_TILT, PAIRS5[:3])
    sets.append(("three", "circle_fit_2d", three2, ["ExactlyThreePoints", "NoiseFree"],
                 "3 points of the circle centre (3, -2), radius 5", {"center": [3, -2], "radius": 5}, None))
    sets.append(("three", "circle_fit", three3, ["ExactlyThreePoints", "NoiseFree"],
                 "3 points of the circle centre (10, 20, 30), radius 15, tilted plane",
                 {"center": [10, 20, 30], "radius": 15}, None))
    exact2 = [[1000 + 8 * a, -2000 + 8 * b] for a, b in PAIRS5]
    sets.append(("noisefree6", "circle_fit_2d", exact2, ["NoiseFree", "LargeOffset"],
                 "6 points of the circle centre (1000, -2000), radius 40", {"center": [1000, -2000], "radius": 40},
                 None))
    sets.append(("noisefree6", "circle_fit", _circle((7, -4, 12), U_TILT, V_TILT, PAIRS5), ["NoiseFree"],
                 "6 points of the circle centre (7, -4, 12), radius 15, normal (-2, 2, -1)/3",
                 {"center": [7, -4, 12], "radius": 15}, None))
    for case, stage, pts, flags, text, exact, grade in sets:
        for m in methods:
            yield dict(vid=f"{stage}-{case}-{m}", stage=stage, variant=m, inputs={"points": pts},
                       flags=["StandardFit"] + flags + ["Synthetic"], comment=text, exact=exact, difficulty=grade)
    bad2 = {"repeated": ([[0, 0], [30, 40], [30, 40], [50, 0]], ["RepeatedPoints"], "the second point twice"),
            "collinear": ([[0, 0], [1, 2], [2, 4], [5, 10]], ["CollinearPoints"], "4 points on the line y = 2x"),
            "nan": ([[0, 0], [30, math.nan], [50, 0]], ["NonFinite"], "a NaN coordinate"),
            "too-few": ([[0, 0], [30, 40]], ["TooFewPoints"], "two points")}
    for case, (pts, flags, text) in bad2.items():
        for m in methods:
            yield dict(vid=f"circle_fit_2d-{case}-{m}", stage="circle_fit_2d", variant=m, inputs={"points": pts},
                       flags=["StandardFit"] + flags + ["Synthetic"], comment=text, result="invalid")
    rep3 = [[0, 0, 0], [30, 40, 0], [30, 40, 0], [50, 0, 0]]
    for m in methods:
        yield dict(vid=f"circle_fit-repeated-{m}", stage="circle_fit", variant=m, inputs={"points": rep3},
                   flags=["StandardFit", "RepeatedPoints", "Synthetic"], comment="the second point twice",
                   result="invalid")


def _weighted_cases():
    """Vectors of the weighting stage, the weighted iteration and the engineering resection."""
    from rotref import paper
    from rotref import weighting as rw

    for exp, table in (("verification", 14), ("engineering", None)):
        values, _, unpack = rw.printed_inputs(exp)
        points, images, cameras, distortion = unpack(values)
        points, images = points.tolist(), images.tolist()
        cams = [{"position": list(map(float, c["position"])), "angles": list(map(float, c["angles"])),
                 "focal_length": float(c["focal_length"]), "principal_point": list(map(float, c["principal_point"]))}
                for c in cameras]
        coef = {k: float(v) for k, v in distortion.items()}
        if table is not None:
            start = paper.table(table).iloc[0, :3].to_numpy().tolist()
            where = f"the equal-weight centre of Table {table}"
        else:
            start = _to_float(highprec.evaluate("equal_weight", "geometric", {"points": points})["center"])
            where = "the 50-digit equal-weight centre (squared meeting point of the midpoint bisectors), rounded"
        flag = "PaperVerification" if exp == "verification" else "PaperEngineering"
        yield dict(vid=f"weighting-paper-{exp}-as_printed", stage="weighting", variant="as_printed",
                   inputs={"images": images, "cameras": cams, "coefficients": coef, "center": start},
                   flags=[flag, "PaperWeighting", "PaperCalibration"],
                   comment=f"loop-1 weights of the {exp} test from {where}")
        yield dict(vid=f"iteration-paper-{exp}-record", stage="iteration", variant="record",
                   inputs={"points": points, "images": images, "cameras": cams, "coefficients": coef,
                           "center": start, "threshold": float(paper.fact("termination_threshold")),
                           "max_iterations": float(paper.fact("max_iterations"))},
                   flags=[flag, "PaperWeighting", "PaperCalibration"],
                   comment=f"Fig. 9 on the {exp} test from {where}, threshold and cap of Section II-D")
    # engineering resection (Table 2 control points, Table 7 image points, f_2, start Table 11)
    t2, t7, t11, t5, t4 = (paper.table(k) for k in (2, 7, 11, 5, 4))
    pp = [t4.iloc[0, 0], t4.iloc[1, 0]]
    for side, col in enumerate(t11.columns):
        img = t7.loc[list(t2.index)].iloc[:, 2 * side:2 * side + 2].to_numpy().tolist()
        yield dict(vid=f"resection-paper-engineering-{col.split()[0].lower()}-minus", stage="resection",
                   variant="minus", inputs={"object_points": t2.to_numpy().tolist(), "image_points": img,
                                            "focal_length": t5.iloc[1, 0], "principal_point": pp,
                                            "initial": t11[col].to_list()},
                   flags=["PaperEngineering", "PointsBehindCamera"],
                   comment=f"{col}: control points of Table 2 with their Table 7 image points, f_2, principal point "
                           f"of Table 4 (sign minus), no distortion correction; Gauss-Newton from the printed "
                           f"orientation of Table 11 (input 'initial', not differentiated)")


_ORDER = ("id", "tcId", "stage", "variant", "inputs", "expected", "tolerance", "accuracy", "sensitivity",
          "objective", "difficulty", "result", "flags", "comment")


def test_groups(vectors: list[dict]) -> list[dict]:
    """One group per (stage, variant), in order of first appearance: the model and the group's tcIds."""
    groups: dict = {}
    for v in vectors:
        key = (v["stage"], v["variant"])
        if key not in groups:
            groups[key] = {"stage": v["stage"], "variant": v["variant"],
                           "model": spec.group_model(v["stage"], v["variant"]), "tcIds": []}
        groups[key]["tcIds"].append(v["tcId"])
    return list(groups.values())


def build() -> dict:
    """The whole vector file as a JSON-ready dict."""
    vectors = [_vector(**case) for case in itertools.chain(_cases(), _standard_fit_cases(), _weighted_cases())]
    ids = [v["id"] for v in vectors]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise RuntimeError(f"duplicate vector ids {dup}")
    for k, v in enumerate(vectors, start=1):
        v["tcId"] = k
    vectors = [{key: v[key] for key in _ORDER if key in v} for v in vectors]
    used = sorted({f for v in vectors for f in v["flags"]})
    return {
        "schema": SCHEMA_NAME,
        "version": FORMAT_VERSION,
        "generator": f"rotref {__version__} (rotref.highprec, mpmath {mpmath.__version__}, "
                     f"{highprec.DIGITS} significant digits)",
        "header": HEADER,
        "numberOfVectors": len(vectors),
        "notes": {f: NOTES[f] for f in used},
        "testGroups": test_groups(vectors),
        "vectors": vectors,
    }


def template(vectors_path) -> dict:
    """A results skeleton for a vector file: every valid or acceptable vector's expected shape filled
    with the string "NaN" (which fails until replaced), every invalid vector an empty entry (to be
    replaced by numbers or {"error": "<message>"})."""
    from rotref import check

    out = {}
    for v in check.load_vectors(str(vectors_path)):
        if v["result"] == "invalid":
            out[v["id"]] = {}
        else:
            out[v["id"]] = {f: _nan_like(t) for f, t in v["expected"].items()}
    return {"results": out}


def _nan_like(tree):
    return [_nan_like(t) for t in tree] if isinstance(tree, list) else "NaN"


def _write_stdout(text: str):
    """Write to standard output; a reader that went away (``vectors | head``) is not an error."""
    import os

    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass


def parse_args(argv: list[str]):
    """The command line of ``python -m rotref vectors`` (every option is defined here)."""
    from rotref._cli import add_quiet

    parser = ArgumentParser(
        prog="python -m rotref vectors",
        description="Write the oracle's JSON test vectors: inputs, certified expected values (computed with\n"
                    "mpmath at high precision), tolerances and the functional model of every test group;\n"
                    "or, with --template, a results skeleton for them.",
        examples=("python -m rotref vectors --out data/vectors.json   # the committed file (make vectors)",
                  "python -m rotref vectors | head                    # to standard output",
                  "python -m rotref vectors --template --out results.json   # a skeleton to fill in"),
        exit_codes={0: "written", 2: "bad option or unwritable file (one line on stderr)"})
    parser.add_argument("--out", default="-", help="output file (default: standard output)")
    parser.add_argument("--template", action="store_true",
                        help="write a results skeleton for the vector file instead (see --vectors)")
    parser.add_argument("--vectors", default=None,
                        help="vector file the template is for (default: rotref's data/vectors.json)")
    add_quiet(parser)
    return parser.parse_args(argv)


def dumps(doc: dict) -> str:
    """Deterministic JSON text of a vector file (ends with a newline)."""
    return json.dumps(doc, indent=1, ensure_ascii=False, allow_nan=False) + "\n"


def main(argv: list[str]) -> int:
    """``python -m rotref vectors [--out FILE] [--template [--vectors FILE]] [--quiet]``: write the test
    vectors or a results skeleton (to stdout by default)."""
    from rotref._cli import Progress

    args = parse_args(argv)
    if args.template:
        from rotref.paper import DATA_DIR

        text = dumps(template(args.vectors or DATA_DIR / "vectors.json"))
        if args.out == "-":
            _write_stdout(text)
        else:
            Path(args.out).write_text(text, encoding="utf-8")
        return 0
    elif args.vectors is not None:
        raise ValueError("--vectors goes with --template")
    with Progress("rotref vectors", quiet=args.quiet).task("computing the vectors at high precision"):
        text = dumps(build())
    if args.out == "-":
        _write_stdout(text)
    else:
        Path(args.out).write_text(text, encoding="utf-8")
        doc = json.loads(text)
        count = {r: sum(v["result"] == r for v in doc["vectors"]) for r in ("valid", "invalid", "acceptable")}
        if not args.quiet:
            print(f"wrote {args.out}: {len(doc['vectors'])} vectors ({count['valid']} valid, {count['invalid']} "
                  f"invalid, {count['acceptable']} acceptable)", file=sys.stderr)
    return 0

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
    ``max(1e-12 * max(1, |expected|), 2e4 * B, 4 * S)`` rounded up to two significant digits, where
    ``B = 2^-53 * sum_i |d expected / d input_i| * |input_i|`` is the first-order change caused by
    rounding every input to double precision (``sensitivity.rounding_bound``); the factor 2e4 leaves
    room for float algorithms about four digits less accurate than a backward-stable one; ``S``
    (intersection, resection and the geometric circle fits only) is the shift of the least-squares
    minimum that a standard solver with a forward-difference Jacobian reaches (:func:`stopping_bound`,
    derived in the comment of the tolerance section); each test group's ``minimumLre`` is the digits
    agreed that every answer within tolerance reaches (:func:`minimum_lre`);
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
``certified``
    (every group that minimises something) ``objective``, the certified value of what the group
    minimises at ``expected``, and for least squares ``dof`` and ``residual_sd`` = sqrt(objective / dof)
    (:data:`CERTIFIED_RULE`);
``start``
    (the iteratively solved groups, :data:`rotref.highprec.ITERATIVE_GROUPS`) ``near`` and ``far``
    starting values of the iterated output fields, from both of which the reference reaches
    ``expected`` (:data:`START_RULE`);
``difficulty``
    (every vector) ``lower``, ``average`` or ``higher``, the NIST StRD grades: the graded data sets by
    construction (arc length, noise, distance from the origin), the others by :data:`DIFFICULTY_RULE`;
``flags``, ``comment``
    why the vector exists; every flag is explained in the file's ``notes``, an object per flag with
    its ``bugType`` (Wycheproof's vocabulary), ``description`` and ``effect``.

Test groups
-----------
``testGroups`` lists one group per stage and variant, in order of first appearance, with its
``type`` (one per stage, :data:`rotref.spec.GROUP_TYPES`), the ``source`` of its certified values, the
functional model of :func:`rotref.spec.group_model` (words, formula, what is minimised, units,
conventions, refusals with their numeric thresholds), the ``tcIds`` of its vectors and the vectors
themselves (``tests``, Wycheproof's layout); the flat ``vectors`` list stays as it was in version 1
(with the new fields added), so a client of version 1 keeps working. Every refusal rule of every
group has an invalid vector (:data:`REFUSAL_CASES`; :data:`UNEXERCISED_RULES`, now empty, would name any
rule without one), and every least-squares point fit an acceptable vector with a repeated point
(:data:`REPEATS_COUNTED`).

Output is deterministic: the same rotref and mpmath give the same file, byte for byte.

Certify once
------------
The certified values are data: ``data/certified/<stage>.json`` holds them per test group under a
content hash of the group's inputs, its model text and the code that computes them
(:func:`group_hash`). ``python -m rotref vectors`` recomputes only the groups whose hash changed (and
rewrites their cache entries); ``--recertify`` recomputes all.

Adding vectors
--------------
* more vectors of an existing stage and variant: the stage's function here (``@cases_of(stage)``),
  and a new flag, if any, in :data:`rotref.spec.FLAGS`;
* a new variant or stage: its functional model in :data:`rotref.spec.STAGES` (inputs, outputs,
  refusals), its 50-digit evaluator in :data:`rotref.highprec.STAGES`, and its vectors here (a new
  stage's vectors in a new section after the last). Then ``python -m rotref vectors --schemas``
  (the schemas' enumerations follow the registry; a new input name needs its type in
  ``data/vectors.schema.json``) and ``python -m rotref vectors --out data/vectors.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence


from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, SupportsFloat

import mpmath

from rotref import __version__, _tree, highprec, paper, spec
from rotref._cli import ArgumentParser

__all__ = ["FORMAT_VERSION", "SCHEMA_NAME", "NOTES", "DIFFICULTIES", "HEADER", "CASES", "cases_of", "cases",
           "noisy_arc", "noisy_arc_2d", "GRADES", "test_groups", "build", "template", "parse_args", "dumps", "main",
           "encode_number", "decode_inputs", "ALGORITHM", "DIFFICULTY_RULE", "START_RULE", "CERTIFIED_RULE", "CERTIFIED_DIR", "CACHE_FORMAT", "group_hash", "load_certified",
           "certify_groups", "write_certified", "stopping_bound", "field_tolerance", "minimum_lre", "STOPPING_NOTES",
           "REFUSAL_CASES", "UNEXERCISED_RULES", "REPEATS_COUNTED"]

FORMAT_VERSION = "2.1"
ALGORITHM = "rotref circle-section estimation (Lu et al. 2021)"
SCHEMA_NAME = spec.SCHEMA_FILES["vectors"]
ACCURACY_CAP = 15
MIN_ACCURACY = 14
TOLERANCE_FACTOR = 2e4
RELATIVE_FLOOR = 1e-12
SENSITIVITY_DIGITS = 60
CHECK_DIGITS = 70
UNIT_ROUNDOFF = 2.0 ** -53
ILL_CONDITIONED = 1e6
DIFFICULTIES = spec.DIFFICULTIES

NOTES = spec.FLAGS
"""Every flag a vector can carry, and what it means (the registry's :data:`rotref.spec.FLAGS`)."""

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
    "A field's tolerance is the largest of 1e-12 max(1, |expected|), 2e4 times sensitivity.rounding_bound (the "
    "change of the value when the inputs are rounded to double) and, for the stages solved by nonlinear least "
    "squares (intersection, resection, geometric circle fits), 4 times the shift of the minimum that a solver "
    "with a forward-difference Jacobian (step sqrt(eps) max(1, |x|)) reaches when the residual is not zero: "
    "a correct double implementation with a standard solver passes. Each test group's minimumLre is the digits "
    "agreed (log relative error, NIST StRD) that every answer within tolerance reaches.",
]


START_RULE = (
    "start (vectors of the iteratively solved groups, beside inputs): {\"near\": {...}, \"far\": {...}}, each shaped "
    "like the iterated output fields: two starting values as NIST StRD gives them (Start 1 far, Start 2 near); a solver "
    "must reach expected from both. " + highprec.START_RULE
)
CERTIFIED_RULE = (
    "certified (vectors of every group that minimises something): objective = the certified value of what the "
    "group minimises at expected (sum of squares for least squares, sum of distances otherwise), and for least "
    "squares dof = residual count - parameter count (plane n-3; sphere of eq. 2 n-4; circle in its plane n-3; "
    "meeting point of m lines in space 2m-3; equal weight and the weighted iteration, on m = n-1 lines in "
    "the plane, m-2; intersection 2p-3; resection 2n-6) and residual_sd = sqrt(objective / dof) when "
    "dof > 0. The constrained algebraic circle fits' objective is the algebraic distance under their "
    "normalisation: Pratt sum (|q-c|^2-R^2)^2 / (4R^2), Taubin ... / (4 mean |q-c|^2), Hyper ... / "
    "(4 (2 mean |q-c|^2 - R^2))."
)

# ----------------------------------------------------------------------------------------------
# encoding

def encode_number(x: float) -> float | str:
    """A float for JSON: finite numbers as floats, NaN and infinities as strings (:data:`rotref.spec.NON_FINITE`)."""
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Infinity" if x > 0 else "-Infinity"
    return x


def _encode(tree: Any) -> Any:
    return _tree.map_leaves(lambda x: x if isinstance(x, str) else encode_number(x), tree)


def decode_inputs(tree: Any) -> Any:
    """Inverse of the encoding: strings 'NaN', 'Infinity', '-Infinity' back to floats."""
    return _tree.map_leaves(lambda x: spec.NON_FINITE[x] if isinstance(x, str) and x in spec.NON_FINITE else x,
                            tree)


def _to_float(tree: Any) -> Any:
    """The tree with every leaf a float (mpf, int or numpy numbers in; Python floats out)."""
    return _tree.map_leaves(float, tree)


def _round_up(x: float, digits: int = 2) -> float:
    if x <= 0:
        return 0.0
    e = math.floor(math.log10(x)) - (digits - 1)
    m = math.ceil(x / 10.0 ** e - 1e-9)
    return float(f"{m}e{e}")


def _sig(x: SupportsFloat, digits: int = 3) -> float:
    return float(f"{float(x):.{digits}g}")


# ----------------------------------------------------------------------------------------------
# certification of one vector


def _numeric_paths(inputs: Any) -> list[_tree.TreePath]:
    return [p for p, v in _tree.leaves(inputs) if isinstance(v, (int, float)) and not isinstance(v, bool)]


# ----------------------------------------------------------------------------------------------
# tolerances: two bounds (issue 18)
#
# A field's tolerance is the largest of three terms, each an error a correct double-precision
# implementation can make:
#   floor     RELATIVE_FLOOR * max(1, |expected|);
#   rounding  ROUNDING_FACTOR * B, B the first-order change of the certified value when every input is
#             rounded to double (sensitivity.rounding_bound), the factor for algorithms some four
#             digits less accurate than a backward-stable one;
#   stopping  STOPPING_FACTOR * S for the stages solved by iterative nonlinear least squares
#             (intersection, resection, the geometric circle fits). S bounds how far the minimum of a
#             standard solver moves because its Jacobian is a forward difference: the solver stops where
#             (J + dJ)^T r = 0, so it lands at dx = -(J^T J)^-1 dJ^T r, which is not zero when the
#             residual r is not. For the difference quotient with step h_j the column error is
#             dJ_j = (h_j / 2) r''_j (truncation) plus the rounding errors of the two residual
#             values over h_j, so dx = -(J^T J)^-1 (t + e) with t_j = (h_j / 2) r . r''_j and e_j = sum_i
#             r_i d_ij, d_ij rounding errors of size (u / h_j) m_i (u = 2^-53, m_i the size of the
#             rounding error of residual i in units of u), taken as independent: e_j ~ (u / h_j) |m r|
#             root-sum-square, and through (J^T J)^-1 likewise (the worst case, every sign aligned,
#             overstates the observed shifts some 100-fold). S = |(J^T J)^-1 t| + that rounding part,
#             at the certified solution, with scipy's step h_j = sqrt(eps) max(1, |x_j|) (MINPACK's
#             sqrt(eps) |x_j| is the same for |x_j| >= 1). The parameters are the output's own (the
#             point; position and angles; centre and radius, in the plane for 3D points, origin the
#             centroid as the model says). With zero residual S is 0: only rounding remains.
# minimumLre (per test group): the digits agreed (NIST StRD's log relative error) that an answer within
# tolerance is sure to reach on every vector of the group (see minimum_lre).
# The certified values are computed at 50 digits; these terms bound what a double implementation
# reaches, never the distance to the certified value itself. The upper bound (a different reading of
# the same stage must fail) is tested in tests/test_spec.py; a vector where the two cannot both hold
# says so in STOPPING_NOTES.

ROUNDING_FACTOR = TOLERANCE_FACTOR
STOPPING_FACTOR = 4.0
"""Factor on S: its rounding part is the root-sum-square (the standard deviation) of independent
rounding errors, so 4 covers a realisation four standard deviations out, and with it the second-order
terms and the solver's own stopping rule (ftol = xtol = gtol of 1e-15)."""
FD_STEP = 2.0 ** -26
"""sqrt(eps): the relative step of a forward-difference Jacobian (scipy's '2-point', MINPACK's lmdif)."""
LRE_CAP = ACCURACY_CAP

STOPPING_NOTES: dict[str, str] = {}
"""Per vector id, the note when a correct double implementation and a different reading cannot both be
told apart by the tolerance (empty: none on the current file)."""


def _fd_shift(residuals: Callable[[Any], Any], magnitudes: Callable[[Any], Any], x0: Sequence[float]) -> Any:
    """S of the section comment, per parameter, for residuals(x) at the certified solution x."""
    import numpy as np

    x = np.asarray(x0, dtype=float)
    r = np.asarray(residuals(x), dtype=float)
    mag = np.asarray(magnitudes(x), dtype=float)
    n = len(x)
    jac, curv = np.empty((len(r), n)), np.empty(n)
    for j in range(n):
        scale = max(1.0, abs(x[j]))
        e = np.zeros(n)
        e[j] = 1e-6 * scale
        jac[:, j] = (np.asarray(residuals(x + e)) - np.asarray(residuals(x - e))) / (2 * e[j])
        e[j] = 1e-4 * scale
        curv[j] = r @ (np.asarray(residuals(x + e)) - 2 * r + np.asarray(residuals(x - e))) / e[j] ** 2
    inv = np.linalg.inv(jac.T @ jac)
    steps = FD_STEP * np.maximum(1.0, np.abs(x))
    truncation = np.abs(inv @ (steps / 2 * curv))  # signed: the shift itself
    # rounding: independent errors of size u m_i in each residual, combined root-sum-square
    rounding = np.sqrt((inv ** 2) @ ((UNIT_ROUNDOFF / steps) ** 2 * float(((mag * r) ** 2).sum())))
    return truncation + rounding


def _rotation(angles: Any) -> Any:
    """R = R_y(phi) R_x(omega) R_z(kappa) (the specification's rotation convention), in floats."""
    import numpy as np

    phi, omega, kappa = (float(t) for t in angles)
    cp, sp, co, so, ck, sk = (math.cos(phi), math.sin(phi), math.cos(omega), math.sin(omega), math.cos(kappa),
                              math.sin(kappa))
    ry = np.array([[cp, 0, -sp], [0, 1, 0], [sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, co, -so], [0, so, co]])
    rz = np.array([[ck, -sk, 0], [sk, ck, 0], [0, 0, 1]])
    return ry @ rx @ rz


def _uvw(points: Any, position: Any, angles: Any) -> Any:
    import numpy as np

    return (np.asarray(points, dtype=float) - np.asarray(position, dtype=float)) @ _rotation(angles)


def _project_float(points: Any, position: Any, angles: Any, f: float, pp: Any, variant: str) -> Any:
    """Eq. 9 in floats, for the stopping term only (the expected values never come from floats)."""
    import numpy as np

    uvw = _uvw(points, position, angles)
    sign = {"minus": -1.0, "plus": 1.0, "none": 0.0}[variant]
    return -f * uvw[..., :2] / uvw[..., 2:3] + sign * np.asarray(pp, dtype=float)


def _projection_magnitudes(points: Any, position: Any, angles: Any, f: float) -> Any:
    """Per image coordinate, the size m of the rounding error of x = -f u / w (in units of the unit
    roundoff): u, v, w are sums of three products, each in error by about |X - X_S| (root-sum-square
    of the products), so x is in error by about f |X - X_S| sqrt(1 / w^2 + u^2 / w^4)."""
    import numpy as np

    uvw = _uvw(points, position, angles)
    size = np.linalg.norm(np.asarray(points, dtype=float) - np.asarray(position, dtype=float), axis=-1)
    w = uvw[..., 2]
    per = [f * size * np.sqrt(1 / w ** 2 + uvw[..., k] ** 2 / w ** 4) for k in (0, 1)]
    return np.stack(per, axis=-1).ravel()


def stopping_bound(stage: str, variant: str, inputs: dict[str, Any], expected: dict[str, Any]) -> dict[str, float]:
    """Per field, S of the section comment (0 for the stages solved in closed form)."""
    import numpy as np

    if stage == "intersection":
        images = np.asarray(inputs["image_points"], dtype=float)
        cams = inputs["cameras"]

        def model(x: Any) -> Any:
            return np.concatenate([_project_float(x, c["position"], c["angles"], c["focal_length"],
                                                  c["principal_point"], variant) for c in cams])

        def mags(x: Any) -> Any:
            return np.concatenate([_projection_magnitudes(x, c["position"], c["angles"], c["focal_length"])
                                   for c in cams])

        s = _fd_shift(lambda x: model(x) - images.ravel(), mags, expected["point"])
        return {"point": float(s.max())}
    if stage == "resection":
        obj = np.asarray(inputs["object_points"], dtype=float)
        img = np.asarray(inputs["image_points"], dtype=float).ravel()
        f, pp = inputs["focal_length"], inputs["principal_point"]

        def model6(t: Any) -> Any:
            return _project_float(obj, t[:3], t[3:], f, pp, variant).ravel()

        s = _fd_shift(lambda t: model6(t) - img, lambda t: _projection_magnitudes(obj, t[:3], t[3:], f),
                      list(expected["position"]) + list(expected["angles"]))
        return {"position": float(s[:3].max()), "angles": float(s[3:].max())}
    geometric = variant in ("geometric", "geometric_plane") and stage in ("circle_fit", "circle_fit_2d",
                                                                            "classical_circle")
    if not geometric:
        return {}
    p = np.asarray(inputs["points"], dtype=float)
    center = np.asarray(expected["center"], dtype=float)
    if p.shape[1] == 3:  # in the TLS plane, origin the centroid (the model's own frame)
        origin = p.mean(axis=0)
        basis = np.linalg.svd(p - origin)[2][:2]
        q, c2 = (p - origin) @ basis.T, (center - origin) @ basis.T
    else:
        q, c2 = p, center

    def res(t: Any) -> Any:
        return np.hypot(q[:, 0] - t[0], q[:, 1] - t[1]) - t[2]

    s = _fd_shift(res, lambda t: 2 * np.hypot(q[:, 0] - t[0], q[:, 1] - t[1]),  # q - c, then the root
                  [c2[0], c2[1], float(expected["radius"])])
    return {"center": float(s[0] + s[1]), "radius": float(s[2])}


def field_tolerance(magnitude: float, rounding: float, stopping: float = 0.0) -> float:
    """The tolerance of one field: the largest of the floor, the rounding term and the stopping term
    (see the section comment), rounded up to two significant digits."""
    return _round_up(max(RELATIVE_FLOOR * max(1.0, magnitude), ROUNDING_FACTOR * rounding,
                         STOPPING_FACTOR * stopping))


def minimum_lre(vectors: Sequence[dict[str, Any]]) -> int:
    """A group's minimumLre: the digits agreed (NIST StRD's log relative error, as the checker reports
    them) that every answer within tolerance is sure to reach, min over the group's numbers of
    floor(-log10(tolerance / |expected|)), capped at 15. Numbers no larger than their tolerance (zeros,
    near-zero components) are left out: they are judged by the absolute tolerance alone."""
    lre = LRE_CAP
    for v in vectors:
        for f, tol in v.get("tolerance", {}).items():
            for _, x in _tree.leaves(v["expected"][f]):
                if abs(float(x)) > tol > 0:
                    lre = min(lre, math.floor(-math.log10(tol / abs(float(x)))))
    return lre


def _certify(stage: str, variant: str, inputs: dict[str, Any]
             ) -> tuple[dict[str, Any], dict[str, float], dict[str, int], dict[str, dict[str, float]], list[str]]:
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
        per_leaf: dict[tuple[str, _tree.TreePath], mpmath.mpf] = {}
        for path in paths:
            x = mpmath.mpf(_tree.get(inputs, path))
            h = mpmath.mpf(10) ** -25 * max(1, abs(x))
            up = highprec.evaluate(stage, variant, _tree.replace(inputs, path, x + h), dps=SENSITIVITY_DIGITS)
            dn = highprec.evaluate(stage, variant, _tree.replace(inputs, path, x - h), dps=SENSITIVITY_DIGITS)
            for f in fields:
                for (lp, a), (_, b) in zip(_tree.leaves(up[f]), _tree.leaves(dn[f])):
                    d = abs((a - b) / (2 * h))
                    max_partial[f] = max(max_partial[f], d)
                    key = (f, lp)
                    per_leaf[key] = per_leaf.get(key, mpmath.mpf(0)) + d * abs(x)
        for (f, _), s in per_leaf.items():
            bound[f] = max(bound[f], s * UNIT_ROUNDOFF)
    tolerance, accuracy, sensitivity, flags = {}, {}, {}, []
    stopping = stopping_bound(stage, variant, inputs, expected)
    scale = max([abs(float(_tree.get(inputs, p))) for p in paths] + [1.0])
    for f in fields:
        vals = [abs(v) for _, v in _tree.leaves(expected[f])]
        mag = max(vals) if vals else 0.0
        tolerance[f] = field_tolerance(mag, float(bound[f]), stopping.get(f, 0.0))
        digits = ACCURACY_CAP
        for (_, e), (_, c) in zip(_tree.leaves(expected[f]), _tree.leaves(check[f])):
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


def _certified(stage: str, variant: str, inputs: dict[str, Any]) -> dict[str, Any]:
    """Everything the 50-digit code certifies about one vector's inputs (the expensive part, cached by
    :func:`certify_groups`): whether it refuses them (``found``, ``reason``) and, for an answered input,
    what :func:`_certify` returns and the objective. JSON-ready (floats round-trip exactly)."""
    inputs = _to_float(inputs)
    try:
        highprec.evaluate(stage, variant, inputs)
    except ValueError as exc:
        return {"found": "invalid", "reason": str(exc)}
    out: dict[str, Any] = {"found": "valid", "certify": list(_certify(stage, variant, inputs))}
    rss = highprec.objective(stage, variant, inputs)
    out["objective"] = None if rss is None else float(rss)
    cert = highprec.certified_objective(stage, variant, inputs)
    if cert is not None:
        out["certified"] = {k: (cert[k] if k == "dof" else float(cert[k])) for k in _CERTIFIED_ORDER if k in cert}
    start = highprec.start_values(stage, variant, inputs)
    if start is not None:
        out["start"] = {k: _to_float(start[k]) for k in ("near", "far")}
    return out


_CERTIFIED_ORDER = ("objective", "residual_sd", "dof")


def _vector(vid: str, stage: str, variant: str, inputs: dict[str, Any], flags: Sequence[str], comment: str,
            result: str = "valid", exact: dict[str, Any] | None = None, difficulty: str | None = None,
            certified: dict[str, Any] | None = None) -> dict[str, Any]:
    """Build one vector; ``result`` is what the generator asserts the 50-digit code finds (an
    ``acceptable`` vector is one it answers); ``certified`` is :func:`_certified` of its inputs (computed
    here when not given)."""
    inputs = _to_float(inputs)
    if certified is None:
        certified = _certified(stage, variant, inputs)
    found, reason = certified["found"], certified.get("reason", "")
    if found != ("valid" if result == "acceptable" else result):
        raise RuntimeError(f"vector {vid}: expected {result}, the 50-digit code says {found}")
    if (result == "acceptable") != (spec.REFUSAL_ALLOWED in flags):
        raise RuntimeError(f"vector {vid}: an acceptable vector, and only one, carries the flag "
                           f"{spec.REFUSAL_ALLOWED}")
    vec = {"id": vid, "stage": stage, "variant": variant, "inputs": _integers(_encode(inputs))}
    if result != "invalid":
        expected, tol, acc, sens, auto = certified["certify"]
        if exact is not None:
            _assert_exact(vid, expected, exact, tol)
        vec.update(expected=_integers(expected), tolerance=tol, accuracy=acc, sensitivity=sens)
        if certified.get("objective") is not None:
            vec["objective"] = certified["objective"]
        for key in ("certified", "start"):
            if key in certified:
                vec[key] = certified[key]
        flags = list(flags) + [f for f in auto if f not in flags]
    else:
        comment = f"{comment} (refused by rotref.highprec: {reason})"
    unknown = [f for f in flags if f not in NOTES]
    if unknown:
        raise RuntimeError(f"vector {vid}: undocumented flags {unknown}")
    if difficulty is None:
        difficulty = _difficulty(vec, result, flags)
    if difficulty not in DIFFICULTIES:
        raise RuntimeError(f"vector {vid}: difficulty must be one of {DIFFICULTIES}")
    vec.update(difficulty=difficulty, result=result, flags=list(flags), comment=comment)
    return vec


def _integers(tree: dict[str, Any]) -> dict[str, Any]:
    """The fields that are integers (:data:`rotref.spec.INTEGER_FIELDS`) written as JSON integers."""
    out = dict(tree)
    for k in spec.INTEGER_FIELDS:
        if k in out and isinstance(out[k], float) and out[k].is_integer():
            out[k] = int(out[k])
    return out


DIFFICULTY_RULE = (
    "difficulty (every vector; NIST StRD's grades lower / average / higher): a Graded data set keeps the grade it "
    "was built for (arc, noise, offset); an invalid vector is 'lower' when the refusal follows from counting or "
    "finiteness alone (TooFewPoints, TooFewPhotos, NonFinite) and 'average' when it needs a numerical degeneracy "
    "test; an acceptable vector is 'higher'; any other valid vector is graded by its relative condition number "
    "kappa = max over fields of rounding_bound / (2^-53 * max(1, largest |expected| of the field)): 'lower' for "
    f"kappa < {1e2:g}, 'average' for kappa < {1e5:g}, 'higher' above."
)
_COUNTED_REFUSALS = ("TooFewPoints", "TooFewPhotos", "NonFinite")


def _difficulty(vec: dict[str, Any], result: str, flags: Sequence[str]) -> str:
    """The difficulty of a vector by :data:`DIFFICULTY_RULE` (Graded data sets give theirs explicitly)."""
    if result == "invalid":
        return "lower" if any(f in _COUNTED_REFUSALS for f in flags) else "average"
    if result == "acceptable":
        return "higher"
    kappa = 0.0
    for f, sens in vec["sensitivity"].items():
        mag = max([abs(x) for _, x in _tree.leaves(vec["expected"][f]) if isinstance(x, (int, float))] + [1.0])
        kappa = max(kappa, sens["rounding_bound"] / (UNIT_ROUNDOFF * mag))
    return "lower" if kappa < 1e2 else "average" if kappa < 1e5 else "higher"


def _assert_exact(vid: str, expected: dict[str, Any], exact: dict[str, Any], tol: dict[str, float]) -> None:
    for f, val in exact.items():
        for (p, e), (_, x) in zip(_tree.leaves(expected[f]), _tree.leaves(val)):
            if abs(e - x) > 1e-12 * max(1.0, abs(x)):
                raise RuntimeError(f"vector {vid}: {f}{list(p)} = {e!r}, exact answer {x!r}")


# ----------------------------------------------------------------------------------------------
# certify once: the certified values are data (data/certified/<stage>.json), recomputed per group
#
# A test group (stage, variant) is recertified only when its content hash changes. The hash covers
# the group's vectors (ids, asserted results, inputs), its functional model (rotref.spec.group_model),
# the source of the rotref.highprec functions its stage evaluation reaches (an AST closure from the
# stage's entry in highprec.STAGES and highprec.objective), the source of the functions of this module
# that turn 50-digit values into a vector's certified fields (a closure from _certified: tolerance,
# accuracy, sensitivity) with the constants they read, and the mpmath version.

CERTIFIED_DIR = paper.DATA_DIR / "certified"
"""Where the certified values live, one JSON file per stage."""

CACHE_FORMAT = 1
"""Version of the cache files' layout (part of every group hash)."""

_HASH_ROOTS = {"highprec": ("objective", "evaluate", "certified_objective", "start_values"),
               "vectors": ("_certified",)}
"""The functions whose closures a group's hash covers (besides the stage's own highprec entry)."""


@lru_cache(maxsize=None)
def _top_level(module_name: str) -> tuple[dict[str, str], dict[str, frozenset[str]]]:
    """The top-level definitions of a rotref module: name -> source text, name -> names it uses."""
    import ast
    import importlib

    module = importlib.import_module(f"rotref.{module_name}")
    text = Path(str(module.__file__)).read_text(encoding="utf-8")
    tree = ast.parse(text)
    source: dict[str, str] = {}
    uses: dict[str, frozenset[str]] = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names = [node.name]
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names = [t.id for t in targets if isinstance(t, ast.Name)]
        else:
            continue
        seg = ast.get_source_segment(text, node) or ""
        used = frozenset(n.id for n in ast.walk(node) if isinstance(n, ast.Name))
        for name in names:
            source[name] = source.get(name, "") + seg
            uses[name] = uses.get(name, frozenset()) | used
    return source, uses


def _closure_source(module_name: str, roots: Iterable[str], exclude: Iterable[str] = ()) -> str:
    """The source of ``roots`` and of every top-level definition of the module they reach by name."""
    source, uses = _top_level(module_name)
    skip = set(exclude)
    seen: set[str] = set()
    todo = [r for r in roots if r in source]
    while todo:
        name = todo.pop()
        if name in seen or name in skip:
            continue
        seen.add(name)
        todo.extend(n for n in uses[name] if n in source and n not in seen)
    return "\n".join(f"# {name}\n{source[name]}" for name in sorted(seen))


def _group_key(stage: str, variant: str) -> str:
    return f"{stage}/{variant}"


def group_hash(stage: str, variant: str, group_cases: Sequence[Case]) -> str:
    """The content hash of one test group (see the comment above :data:`CERTIFIED_DIR`)."""
    import hashlib

    entry = highprec.STAGES[stage].__name__
    parts = {
        "format": CACHE_FORMAT,
        "mpmath": mpmath.__version__,
        "model": spec.group_model(stage, variant),
        "highprec": _closure_source("highprec", (entry,) + _HASH_ROOTS["highprec"], exclude=("STAGES",)),
        "vectors": _closure_source("vectors", _HASH_ROOTS["vectors"]),
        "cases": [[c["vid"], c.get("result", "valid"), _encode(_to_float(c["inputs"]))] for c in group_cases],
    }
    text = json.dumps(parts, sort_keys=True, ensure_ascii=False, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _cache_path(folder: Path, stage: str) -> Path:
    return Path(folder) / f"{stage}.json"


def load_certified(folder: str | Path = CERTIFIED_DIR) -> dict[str, dict]:
    """The committed certified values: ``{"stage/variant": {"hash": str, "vectors": {id: entry}}}``
    (empty when the folder or a file is missing)."""
    out: dict[str, dict] = {}
    for stage in spec.stages():
        path = _cache_path(Path(folder), stage)
        if path.is_file():
            doc = json.loads(path.read_text(encoding="utf-8"))
            if doc.get("format") == CACHE_FORMAT:
                for variant, group in doc["groups"].items():
                    out[_group_key(stage, variant)] = group
    return out


def certify_groups(all_cases: Sequence[Case], recertify: bool = False, folder: str | Path = CERTIFIED_DIR,
                   log: Callable[[str], None] | None = None) -> tuple[dict[str, dict], dict[str, dict], list[str]]:
    """The certified values of every case, from the cache where a group's hash matches.

    Returns ``(entries by vector id, the cache as it now is, the groups recomputed)``; ``recertify``
    recomputes every group."""
    cache = {} if recertify else load_certified(folder)
    grouped: dict[str, list[Case]] = {}
    for c in all_cases:
        grouped.setdefault(_group_key(c["stage"], c["variant"]), []).append(c)
    entries: dict[str, dict] = {}
    fresh: dict[str, dict] = {}
    changed: list[str] = []
    for key, group in grouped.items():
        stage, variant = key.split("/", 1)
        h = group_hash(stage, variant, group)
        cached = cache.get(key)
        if cached is not None and cached.get("hash") == h and all(c["vid"] in cached["vectors"] for c in group):
            fresh[key] = {"hash": h, "vectors": {c["vid"]: cached["vectors"][c["vid"]] for c in group}}
        else:
            if log is not None:
                log(f"certifying {key} ({len(group)} vectors)")
            fresh[key] = {"hash": h, "vectors": {c["vid"]: _certified(stage, variant, c["inputs"]) for c in group}}
            changed.append(key)
        entries.update(fresh[key]["vectors"])
    return entries, fresh, changed


def write_certified(cache: dict[str, dict], folder: str | Path = CERTIFIED_DIR) -> list[Path]:
    """Write the cache, one file per stage (groups in file order); returns the paths whose text changed."""
    by_stage: dict[str, dict[str, dict]] = {}
    for key, group in cache.items():
        stage, variant = key.split("/", 1)
        by_stage.setdefault(stage, {})[variant] = group
    written = []
    Path(folder).mkdir(parents=True, exist_ok=True)
    for stage, groups in by_stage.items():
        path = _cache_path(Path(folder), stage)
        text = dumps({"format": CACHE_FORMAT, "stage": stage,
                      "comment": "certified values of rotref.highprec, reused while each group's hash matches "
                                 "(python -m rotref vectors --recertify recomputes all)",
                      "groups": groups})
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
            written.append(path)
    return written


# ----------------------------------------------------------------------------------------------
# the registry of vector cases: one function per stage
#
# A case is the keyword arguments of :func:`_vector`. Each stage's function yields ``(place, case)``;
# the file lists the cases sorted by place (ties in the order the function yields them), so the
# vectors of one kind of input (the paper's numbers, noise-free circles, ...) stay together across
# stages. A place is ``(section, item, ...)``; the sections, in file order:

PAPER, NOISEFREE, NOISY, DEGENERATE, CAMERA, INTERSECTION, RESECTION, INVALID, STANDARD, WEIGHTED = range(10)
"""Sections of the file. A new stage's vectors go in a new section after the last, so nothing moves."""
REFUSALS = 10
"""The section of the refusal vectors :func:`cases` adds for every refusal rule a group has no vector of
(:data:`REFUSAL_CASES`), and of the non-unit directions."""

Place = tuple[int, ...]
Case = dict[str, Any]
CaseFunction = Callable[[], Iterator[tuple[Place, Case]]]

CASES: dict[str, CaseFunction] = {}
"""stage -> the function yielding its ``(place, case)`` pairs (registered with :func:`cases_of`)."""


def cases_of(stage: str) -> Callable[[CaseFunction], CaseFunction]:
    """Register the function yielding the vectors of ``stage`` (a stage of :data:`rotref.spec.STAGES`)."""
    if stage not in spec.STAGES:
        raise ValueError(f"no specification for stage {stage!r} (add it to rotref.spec.STAGES first)")

    def register(fn: CaseFunction) -> CaseFunction:
        if stage in CASES:
            raise ValueError(f"the vectors of stage {stage!r} are registered twice")
        CASES[stage] = fn
        return fn

    return register


def cases() -> list[Case]:
    """Every case of every registered stage, in file order (each with its ``stage``)."""
    placed: list[tuple[Place, Case]] = []
    owner: dict[Place, str] = {}
    for stage, fn in CASES.items():
        for place, case in fn():
            if owner.setdefault(place, stage) != stage:
                raise RuntimeError(f"stages {owner[place]!r} and {stage!r} both place vectors at {place}")
            placed.append((place, dict(case, stage=stage)))
    for k, stage in enumerate(CASES):
        mine = [c for _, c in placed if c["stage"] == stage]
        for place, case in _refusal_cases(stage, k, mine):
            placed.append((place, dict(case, stage=stage)))
    placed.sort(key=lambda pc: pc[0])
    return [case for _, case in placed]


def _case(vid: str, variant: str, inputs: dict, flags: list[str], comment: str, **extra: Any) -> Case:
    return dict(vid=vid, variant=variant, inputs=inputs, flags=flags, comment=comment, **extra)


def _refused(vid: str, variant: str, inputs: dict, flags: list[str], comment: str) -> Case:
    return _case(vid, variant, inputs, flags, comment, result="invalid")


# ----------------------------------------------------------------------------------------------
# one invalid vector for every refusal rule of every group


def _pv() -> list[list[float]]:
    return _points("verification")


def _iteration_inputs(points: list) -> dict:
    given, _ = _weighted_inputs("verification")
    return {"points": points, **given, "threshold": float(paper.fact("termination_threshold")),
            "max_iterations": int(paper.fact("max_iterations"))}


def _point_inputs(stage: str, kind: str) -> dict | None:
    """The inputs of a point-set stage for one kind of bad point set (None: the stage takes no such set)."""
    pv = _pv()
    two_d = stage in spec.POINTS_2D_STAGES
    sets: dict[str, list] = {
        "too-few": [[0.0, 0.0], [30.0, 40.0]] if two_d else pv[:2],
        "too-few-distinct": [[0.0, 0.0], [30.0, 40.0], [30.0, 40.0]] if two_d else [pv[0], pv[1], pv[1]],
        "three": pv[:3],
        "repeated": [[0.0, 0.0], [30.0, 40.0], [30.0, 40.0], [50.0, 0.0]] if two_d else [pv[0], pv[1], pv[1], pv[3]],
        "repeated-counted": [pv[0], pv[1], pv[1], pv[2], pv[3]],
        "collinear": [[0.0, 0.0], [1.0, 2.0], [2.0, 4.0], [5.0, 10.0]] if two_d else [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0],
                                                                                     [2.0, 4.0, 6.0], [3.0, 6.0, 9.0]],
        "nan": [[0.0, 0.0], [30.0, math.nan], [50.0, 0.0]] if two_d else [pv[0], [pv[1][0], math.nan, pv[1][2]],
                                                                          pv[2], pv[3]],
        "coplanar": FLAT,
        "origin": ORIGIN_PLANE,
    }
    pts = sets[kind]
    if stage == "iteration":
        return _iteration_inputs(pts)
    if stage in ("plane", "classical_circle", "equal_weight", "circle_fit", "circle_fit_2d"):
        return {"points": pts}
    return None


def _lines(exp: str = "verification") -> dict:
    _, lines = _paper_lines(exp)
    return {"line_points": lines["points"], "directions": lines["directions"]}


def _camera_plane_inputs() -> dict:
    return {"points": [[1, 2, 10], [3, 4, 0]], "position": [0, 0, 0], "angles": [0, 0, 0], "focal_length": 50,
            "principal_point": [0, 0]}


def _zero_offset_inputs() -> dict:
    """Image inputs whose every chord has zero offset DOO_gt (eq. 14) in both photos, exactly: both photos at
    the origin looking along -Z (angles 0, f = 50 mm, no principal-point offset), so the centre (0, 0, -100)
    is imaged at the origin; the only distortion term is s1, so every offset delta (eq. 10) points along +x;
    every image point lies on the negative x axis, so the centre's image lies beyond each measured chord
    midpoint h1 on the ray from the ideal midpoint H1 through h1, and theta = 0 (all in exact arithmetic:
    every cross product is 0)."""
    camera = {"position": [0.0, 0.0, 0.0], "angles": [0.0, 0.0, 0.0], "focal_length": 50.0,
              "principal_point": [0.0, 0.0]}
    images = [[[-1.0, 0.0], [-2.0, 0.0], [-3.0, 0.0], [-4.0, 0.0]],
              [[-1.5, 0.0], [-2.5, 0.0], [-3.5, 0.0], [-5.0, 0.0]]]
    return {"images": images, "cameras": [camera, dict(camera)],
            "coefficients": {"k1": 0.0, "k2": 0.0, "q1": 0.0, "q2": 0.0, "s1": 1e-3, "s2": 0.0},
            "center": [0.0, 0.0, -100.0]}


def _other_inputs(stage: str, rule: str) -> dict | None:
    """The inputs of the refusal rules of the stages that do not take a bare point set."""
    pv = _pv()
    if stage == "classical_circle" and rule == "a sphere that does not reach the plane":
        return {"points": [[4, -0.5, 0.5], [-4, 3.5, 0.5], [-1, -3.5, 4.5], [-1, -0.5, -4.5], [3, -0.5, 3.5],
                           [-1, 2.5, -3.5]]}
    if stage == "bisectors":
        normal, _ = _paper_lines("verification")
        if rule == "two adjacent points equal":
            return {"points": [pv[0], pv[0], pv[2]], "normal": normal}
        if rule == "a chord parallel to the normal":
            return {"points": [[0, 0, 0], [0, 0, 5], [3, 4, 5]], "normal": [0, 0, 1]}
    if stage == "meeting_point":
        if rule == "fewer than 2 lines":
            return {"line_points": [[0, 0, 0]], "directions": [[1, 0, 0]]}
        if rule == "parallel lines":
            return {"line_points": [[0, 0, 0], [0, 1, 0], [0, 0, 1]], "directions": [[1, 0, 0], [2, 0, 0], [-3, 0, 0]]}
        if rule == "negative or all-zero weights":
            return dict(_lines(), weights=[0.5, -0.2, 0.7])
    if stage == "weighted_radius":
        centre = _to_float(highprec.evaluate("meeting_point", "squared", _lines())["center"])
        if rule == "a weight count other than n - 1":
            return {"points": pv, "center": centre, "weights": [0.5, 0.5]}
        if rule == "negative or all-zero weights":
            return {"points": pv, "center": centre, "weights": [0.0, 0.0, 0.0]}
    if stage == "projection":
        if rule.startswith("a point with w = 0"):
            return _camera_plane_inputs()
        if rule == "f <= 0":
            return dict(_camera_plane_inputs(), points=[[1, 2, 10], [3, 4, 20]], focal_length=0)
    if stage == "intersection":
        cams = _cameras("verification")
        obs = [_image("verification", "A", side) for side in _SIDES]
        if rule == "fewer than 2 photos":
            return {"image_points": obs[:1], "cameras": cams[:1]}
        if rule == "non-finite image points":
            return {"image_points": [obs[0], [obs[1][0], math.nan]], "cameras": cams}
    if stage == "resection":
        e = _exp("verification")
        base = {"object_points": e.control_points().tolist(), "image_points": e.control_image_points()[:, 0].tolist(),
                "focal_length": _focal("verification"), "principal_point": _principal_point(),
                "initial": e.cameras[0].position.tolist() + e.cameras[0].angles.tolist()}
        if rule == "fewer than 3 control points":
            return dict(base, object_points=base["object_points"][:2], image_points=base["image_points"][:2])
        if rule == "image and object point counts differ":
            return dict(base, image_points=base["image_points"][:-1])
    if rule == "a chord with zero offset in every photo":
        zero = _zero_offset_inputs()
        return zero if stage == "weighting" else {"points": pv, **zero, "threshold": 1.0, "max_iterations": 10}
    if stage == "weighting":
        given, _ = _weighted_inputs("verification")
        if rule == "fewer than 3 points":
            return dict(given, images=[img[:2] for img in given["images"]])
        if rule == "coincident image points":
            return dict(given, coefficients={k: 0.0 for k in given["coefficients"]})
    return None


REFUSAL_CASES: dict[str, tuple[str, str, list[str], str]] = {
    # rule text (rotref.spec refusals) -> (case name, point-set kind or "", flags, comment)
    "fewer than 3 points": ("too-few", "too-few", ["TooFewPoints"], "two points"),
    "fewer than 3 distinct points": ("too-few-distinct", "too-few-distinct", ["TooFewPoints", "RepeatedPoints"],
                                     "three points, two of them equal"),
    "two points equal": ("repeated", "repeated", ["RepeatedPoints"], "the second point twice"),
    "all points on one line": ("collinear", "collinear", ["CollinearPoints"], "4 points on one line"),
    "a NaN or infinite coordinate": ("nan", "nan", ["NonFinite"], "a NaN coordinate"),
    "fewer than 4 points": ("three", "three", ["TooFewPoints"], "three points of Table 9 for the sphere of eq. 2"),
    "coplanar points (the sphere is not determined)": ("coplanar", "coplanar", ["CoplanarPoints"],
                                                       "the 4 coplanar points of noisefree-flat4"),
    "a plane through the origin (D = 1 cannot represent it)": ("origin", "origin", ["PlaneThroughOrigin"],
                                                               "4 points of the plane X + Y + Z = 0"),
    "a plane through the origin": ("origin", "origin", ["PlaneThroughOrigin"], "4 points of the plane X + Y + Z = 0"),
    "two adjacent points equal": ("repeated", "", ["RepeatedPoints"], "A, A, C of Table 9"),
    "a chord parallel to the normal": ("chord-along-normal", "", ["ChordAlongNormal"],
                                       "the first chord along the given normal (0, 0, 1)"),
    "fewer than 2 lines": ("one-line", "", ["TooFewLines"], "a single line"),
    "parallel lines": ("parallel", "", ["ParallelLines", "NonUnitDirections"],
                       "three parallel lines (directions of lengths 1, 2, 3)"),
    "negative or all-zero weights": ("bad-weights", "", ["BadWeights"], "a negative (or every) weight zero"),
    "a weight count other than n - 1": ("weight-count", "", ["CountMismatch"], "two weights for four points"),
    "a point with w = 0 (in the plane through X_S parallel to the image)": (
        "camera-plane", "", ["PointInCameraPlane"], "camera at the origin looking along -Z; the second point has Z = 0"),
    "f <= 0": ("zero-focal", "", ["NonPositiveFocalLength"], "focal length 0"),
    "fewer than 2 photos": ("one-photo", "", ["TooFewPhotos", "PaperVerification"], "point A in the left photo only"),
    "non-finite image points": ("nan", "", ["NonFinite", "PaperVerification"], "point A with a NaN image y"),
    "fewer than 3 control points": ("too-few", "", ["TooFewPoints", "PaperVerification"],
                                    "two control points of Table 1"),
    "image and object point counts differ": ("count-mismatch", "", ["CountMismatch", "PaperVerification"],
                                             "six control points, five image points"),
    "a sphere that does not reach the plane": (
        "misses-plane", "", ["SphereMissesPlane"], "6 points of the sphere of radius 5 about (-1, -0.5, 0.5); their "
                                                   "sum is nearly 0, so the eq. 1 plane lies far outside the sphere"),
    "coincident image points": ("no-distortion", "", ["CoincidentImagePoints", "PaperVerification"],
                                "all distortion coefficients 0: ideal and measured midpoints coincide"),
    "a chord with zero offset in every photo": (
        "zero-offset", "", ["ZeroOffset"], "two photos at the origin looking along -Z, every image point on the "
                                           "negative x axis, distortion s1 = 1e-3 only, centre imaged at the "
                                           "origin: every chord's offset is exactly 0 in both photos"),
}
"""How :func:`cases` builds the invalid vector of each refusal rule (keyed by the rule's words in
:mod:`rotref.spec`); the rules in :data:`UNEXERCISED_RULES` (none) have none."""

ANSWERED_RULES: dict[tuple[str, str, str], str] = {
    ("classical_circle", "sphere_plane_eq1", "a plane through the origin"): (
        "the points are exactly coplanar, so every sphere of eq. 2 that fits them cuts their plane in the same "
        "circle (the Kasa circle in the plane), which the reference returns without needing eq. 1; refusing, "
        "because eq. 1 cannot represent the plane, is as defensible"),
}
"""Refusal rules whose input the reference answers: (stage, variant, rule) -> why (an 'acceptable' vector)."""

UNEXERCISED_RULES: dict[str, str] = {}
"""Refusal rules without a vector, and why: none (the last, a chord with zero offset in every photo, has the
constructed inputs of :func:`_zero_offset_inputs`)."""

REPEATS_COUNTED = ("repeated", "repeated-counted", ["RepeatedPoints"],
                   "points A, B, B, C, D of Table 9 (B twice): least squares counts B twice and is well defined, "
                   "and refusing repeated points is as defensible")
"""The acceptable vector of every least-squares point fit outside the standard fits' own cases
(:data:`rotref.spec.LSQ_REPEATS`): (case name, point-set kind, flags, comment). Four distinct points, so that
counting the duplicate twice and dropping it give different answers."""


def _refusal_cases(stage: str, k: int, mine: Sequence[Case]) -> Iterator[tuple[Place, Case]]:
    """An invalid vector for every refusal rule of every variant of ``stage`` that no vector of that
    variant exercises (by the rule's first flag), placed in section :data:`REFUSALS`."""
    have = {(c["variant"], f) for c in mine if c.get("result") == "invalid" for f in c["flags"]}
    ids = {c["vid"] for c in mine}
    for j, variant in enumerate(spec.variants(stage)):
        for r, rule in enumerate(spec.refusals(stage, variant)):
            if rule in UNEXERCISED_RULES:
                continue
            if rule not in REFUSAL_CASES:
                raise RuntimeError(f"{stage}/{variant}: refusal rule {rule!r} has no case in REFUSAL_CASES")
            name, kind, flags, text = REFUSAL_CASES[rule]
            if (variant, flags[0]) in have:
                continue
            inputs = (_point_inputs(stage, kind) if kind else None) or _other_inputs(stage, rule)
            if inputs is None:
                raise RuntimeError(f"{stage}/{variant}: no inputs for refusal rule {rule!r}")
            vid = f"{stage}-{name}-{variant}"
            if vid in ids:
                vid = f"{stage}-refuse-{name}-{variant}"
            extra = ["Synthetic"] if not any(f.startswith("Paper") for f in flags) else []
            have.add((variant, flags[0]))
            why = ANSWERED_RULES.get((stage, variant, rule))
            if why is not None:
                yield (REFUSALS, k, j, r), _case(vid, variant, inputs, flags + extra + [spec.REFUSAL_ALLOWED],
                                                 f"{text}: the rule '{rule}'; {why}", result="acceptable")
                continue
            yield (REFUSALS, k, j, r), _refused(vid, variant, inputs, flags + extra,
                                                f"{text}: the rule '{rule}'")
        if variant in spec.LSQ_REPEATS.get(stage, ()) and stage not in ("circle_fit", "circle_fit_2d"):
            name, kind, flags, text = REPEATS_COUNTED
            inputs = _point_inputs(stage, kind)
            vid = f"{stage}-{name}-{variant}"
            if inputs is None or vid in ids:
                raise RuntimeError(f"{stage}/{variant}: no repeated-point vector")
            yield (REFUSALS, k, j, len(spec.refusals(stage, variant))), _case(
                vid, variant, inputs, flags + ["Synthetic", spec.REFUSAL_ALLOWED], text, result="acceptable")


# ----------------------------------------------------------------------------------------------
# inputs: the paper's printed numbers (through rotref.paper) and constructed ones

_FLAGS = {"verification": "PaperVerification", "engineering": "PaperEngineering"}
"""The flag that marks the vectors built from each of the paper's experiments (:func:`rotref.paper.experiment`)."""

_SIDES = ("left", "right")


@lru_cache(maxsize=None)
def _exp(name: str) -> paper.Experiment:
    """The paper's experiment ``name``: its tables, cameras and points (the one home of these facts)."""
    return paper.experiment(name)


def _points(exp: str) -> list[list[float]]:
    """The test points of an experiment (Table 9 or 12)."""
    return _exp(exp).test_points.values.tolist()


def _where(exp: str) -> str:
    return f"Table {_exp(exp).tables.points}"


def _focal(exp: str) -> float:
    """The experiment's focal length as Table 5 states it (mm)."""
    return float(_exp(exp).focal_length.values)


def _principal_point() -> list[float]:
    """Table 4's principal point offset (the same for both experiments), mm."""
    return _exp("verification").principal_point.values[:, 0].tolist()


def _coefficients() -> dict[str, float]:
    """The distortion coefficients of Table 4, keyed as the ``coefficients`` input."""
    return _exp("verification").distortion_coefficients()


def _photo_names(exp: str) -> list[str]:
    """The printed names of the experiment's two photos (the columns of Table 8 or 11)."""
    return list(paper.printed(_exp(exp).tables.orientation).columns)


def _cameras(exp: str) -> list[dict]:
    """The photos of an experiment (Table 8 or 11) as ``cameras`` inputs, f of Table 5, offset of Table 4."""
    return [{"position": c.position.tolist(), "angles": c.angles.tolist(), "focal_length": _focal(exp),
             "principal_point": _principal_point()} for c in _exp(exp).cameras]


def _image(exp: str, label: str, side: str) -> list[float]:
    """The image point (mm) of test point ``label`` in photo ``side`` (Table 6 or 7)."""
    e = _exp(exp)
    return e.test_images.values[e.test_labels.index(label), _SIDES.index(side)].tolist()


@lru_cache(maxsize=None)
def _paper_lines(exp: str) -> tuple[list, dict]:
    """The svd normal of an experiment's test points and their midpoint bisectors (50 digits, rounded)."""
    pts = _points(exp)
    normal = _to_float(highprec.evaluate("plane", "svd", {"points": pts})["normal"])
    return normal, _to_float(highprec.evaluate("bisectors", "midpoint", {"points": pts, "normal": normal}))


def _loop1_weights(exp: str) -> tuple[int, list[float]]:
    t = _exp(exp).tables.weights
    return t, paper.table(t).iloc[0].to_list()


def _circle(center: Sequence[float], u: Sequence[float], v: Sequence[float], pairs: Iterable[tuple[int, int]],
            scale: float = 1) -> list[list[float]]:
    """Points ``center + (a u + b v) * scale`` for integer ``(a, b)`` on a circle, ``|u| = |v|``."""
    return [[c + scale * (a * ui + b * vi) for c, ui, vi in zip(center, u, v)] for a, b in pairs]


def _unit3(v: Sequence[float]) -> list[float]:
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def _cross3(a: Sequence[float], b: Sequence[float]) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def noisy_arc(seed: int, n: int, radius: float, span_deg: float, sigma: float,
              offset: tuple[float, float, float] = (0.0, 0.0, 0.0), decimals: int = 4) -> list[list[float]]:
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


def noisy_arc_2d(seed: int, n: int, radius: float, span_deg: float, sigma: float,
                 offset: tuple[float, float] = (0.0, 0.0), decimals: int = 4) -> list[list[float]]:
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


# Pythagorean pairs on the circle of radius 5 (in units of |u| = |v| = 3)
PAIRS5 = [(5, 0), (3, 4), (0, 5), (-3, 4), (-4, -3), (4, -3)]
U_TILT, V_TILT = (1, 2, 2), (2, 1, -2)  # orthogonal, both of length 3; normal along (-2, 2, -1)

FLAT = _circle((10, 20, 30), (1, 0, 0), (0, 1, 0), PAIRS5[:4])
TILTED = _circle((7, -4, 12), U_TILT, V_TILT, PAIRS5)
EXACT_SETS: tuple[tuple[str, list, list[int], int, list[str], str], ...] = (
    ("noisefree-flat4", FLAT, [10, 20, 30], 5, [], "4 points of the circle centre (10, 20, 30), radius 5, "
                                                   "in the plane Z = 30"),
    ("noisefree-tilted6", TILTED, [7, -4, 12], 15, [], "6 points of the circle centre (7, -4, 12), radius "
                                                      "15, in the plane with normal (-2, 2, -1)/3"),
    ("noisefree-offset5", _circle((10000, -10000, 5000), U_TILT, V_TILT, PAIRS5[:5], scale=4),
     [10000, -10000, 5000], 60, ["LargeOffset"], "5 points of the circle centre (1e4, -1e4, 5e3), radius 60, "
                                                 "tilted plane"),
)
"""Noise-free circles with exact answers: (case, points, centre, radius, extra flags, comment)."""

# 3 exact points of the circle centre (0, 1000001, 0), radius 1000001 (from the triple 2000, 999999,
# 1000001): chord 4000 mm, sagitta 2 mm
FAR = [[-2000, 2, 0], [0, 0, 0], [2000, 2, 0]]
ORIGIN_PLANE = [[1, 2, -3], [4, -1, -3], [-2, 5, -3], [3, 3, -6]]
ARCS = range(3, 11)
"""Point counts of the noisy short arcs."""


def _arc(n: int) -> tuple[list[list[float]], str]:
    """The noisy short arc of ``n`` points and its comment."""
    seed, radius, span = 100 + n, 250.0 + 50 * n, 40.0 + 8 * n
    return noisy_arc(seed, n, radius, span, 0.1), (f"seed {seed}: {n} points on a {span:g} degree arc of radius "
                                                   f"{radius:g} mm, noise sigma 0.1 mm, rounded to 1e-4 mm")


def _big_arc() -> list[list[float]]:
    return noisy_arc(7, 6, 400.0, 50.0, 0.05, offset=(12000.0, -8000.0, 3000.0))


#: StRD-style grades of the standard-fit data sets: (points, radius mm, arc degrees, noise mm, offset mm)
GRADES = {
    "lower": (10, 100.0, 300.0, 0.01, 0.0),
    "average": (8, 500.0, 90.0, 0.1, 1e3),
    "higher": (6, 1000.0, 20.0, 0.2, 1e4),
}


# ----------------------------------------------------------------------------------------------
# the stages' vectors


@cases_of("plane")
def _plane_cases() -> Iterator[tuple[Place, Case]]:
    for e, exp in enumerate(paper.EXPERIMENTS):
        for variant in ("svd", "eq1"):
            yield (PAPER, e, 0), _case(f"plane-paper-{exp}-{variant}", variant, {"points": _points(exp)},
                                       [_FLAGS[exp]],
                                       f"plane of the test points A-D of {_where(exp)}")
    for s, (case, pts, c, r, extra, text) in enumerate(EXACT_SETS):
        yield (NOISEFREE, s, 3), _case(f"plane-{case}-svd", "svd", {"points": pts},
                                       ["NoiseFree", "Synthetic"] + extra, text)
    # plane coefficients known exactly: Z = 30 -> (0, 0, -1/30) is not a double; use Z = 32 instead
    yield (NOISEFREE, 3), _case("plane-noisefree-z32-eq1", "eq1",
                                {"points": _circle((10, 20, 32), (1, 0, 0), (0, 1, 0), PAIRS5[:4])},
                                ["NoiseFree", "Synthetic"], "plane Z = 32: eq. 1 coefficients (0, 0, -1/32)",
                                exact={"coefficients": [0, 0, -1 / 32]})
    for variant in ("svd", "eq1"):
        yield (NOISY, max(ARCS) + 1, 1), _case(f"plane-offset-arc6-{variant}", variant, {"points": _big_arc()},
                                               ["LargeOffset", "NoisyShortArc", "Synthetic"],
                                               "seed 7: 6 points about 1.4e4 mm from the origin")
    yield (DEGENERATE, 3), _case("plane-origin-svd", "svd", {"points": ORIGIN_PLANE},
                                 ["PlaneThroughOrigin", "Synthetic"], "4 points of the plane X + Y + Z = 0",
                                 exact={"normal": [-(3 ** -0.5)] * 3, "offset": 0})
    yield (DEGENERATE, 3), _case("plane-near-origin-eq1", "eq1",
                                 {"points": [[x, y, z + 1 / 64] for x, y, z in ORIGIN_PLANE]},
                                 ["NearOrigin", "Synthetic"], "4 points of the plane X + Y + Z = 1/64",
                                 exact={"coefficients": [-64, -64, -64]})
    pv = _points("verification")
    yield (INVALID, 2), _refused("plane-too-few-svd", "svd", {"points": pv[:2]}, ["TooFewPoints"], "two points")
    yield (INVALID, 7), _refused("plane-collinear-svd", "svd", {"points": [[0, 0, 0], [1, 1, 1], [2, 2, 2]]},
                                 ["CollinearPoints", "Synthetic"], "3 points on a line")
    yield (INVALID, 9), _refused("plane-origin-eq1", "eq1", {"points": ORIGIN_PLANE},
                                 ["PlaneThroughOrigin", "Synthetic"], "4 points of the plane X + Y + Z = 0")


@cases_of("classical_circle")
def _classical_cases() -> Iterator[tuple[Place, Case]]:
    for e, exp in enumerate(paper.EXPERIMENTS):
        for variant in highprec.CLASSICAL_VARIANTS:
            yield (PAPER, e, 1), _case(f"classical_circle-paper-{exp}-{variant}", variant, {"points": _points(exp)},
                                       [_FLAGS[exp]],
                                       f"classical space circle of {_where(exp)}, reading {variant}")
    for s, (case, pts, c, r, extra, text) in enumerate(EXACT_SETS):
        ex = {"center": c, "radius": r}
        for variant in ("circumcircle_first3", "kasa_plane", "geometric_plane"):
            yield (NOISEFREE, s, 0), _case(f"classical_circle-{case}-{variant}", variant, {"points": pts},
                                           ["NoiseFree", "Synthetic"] + extra, text, exact=ex)
        for variant in ("sphere_plane_svd", "sphere_plane_eq1"):
            yield (NOISEFREE, s, 2), _case(
                f"classical_circle-{case}-{variant}", variant, {"points": pts},
                ["NoiseFree", "CoplanarPoints", "Synthetic"] + extra,
                text + "; the sphere of eq. 2 is not determined but its cut with the plane is", exact=ex)
    for n in ARCS:
        pts, text = _arc(n)
        for variant in ("kasa_plane", "geometric_plane") + (("sphere_plane_svd",) if n >= 4 else ()):
            yield (NOISY, n, 1), _case(f"classical_circle-arc{n}-{variant}", variant, {"points": pts},
                                       ["NoisyShortArc", "Synthetic"]
                                       + (["NearlyCoplanar"] if variant.startswith("sphere") else []), text)
    yield (DEGENERATE, 0), _case("classical_circle-nearly-collinear-circumcircle_first3", "circumcircle_first3",
                                 {"points": FAR}, ["NearlyCollinear", "Synthetic"],
                                 "3 exact points of a circle of radius 1000001 mm on a chord of 4000 mm (sagitta "
                                 "2 mm)", exact={"center": [0, 1000001, 0], "radius": 1000001})
    lift = [[x, y, z + dz] for (x, y, z), dz in zip(FLAT, (0.0, 1e-6, -1e-6, 2e-6))]
    for variant in ("sphere_center", "sphere_plane_svd"):
        acceptable = variant == "sphere_center"
        yield (DEGENERATE, 2), _case(
            f"classical_circle-nearly-coplanar-{variant}", variant, {"points": lift},
            ["NearlyCoplanar", "Synthetic"] + ([spec.REFUSAL_ALLOWED] if acceptable else []),
            "the 4 points of noisefree-flat4 moved off their plane by at most 2e-6 mm"
            + ("; the sphere's centre is about 1e6 times as sensitive as the points, so refusing is as "
               "defensible as answering" if acceptable else ""),
            result="acceptable" if acceptable else "valid")
    pv = _points("verification")
    yield (INVALID, 1), _refused("classical_circle-too-few-sphere_center", "sphere_center", {"points": pv[:3]},
                                 ["TooFewPoints"], "three points of Table 9 for the 4-parameter sphere of eq. 2")
    yield (INVALID, 4), _refused("classical_circle-repeated-circumcircle_first3", "circumcircle_first3",
                                 {"points": [pv[0], pv[0], pv[2]]}, ["RepeatedPoints"], "A, A, C of Table 9")
    yield (INVALID, 6), _refused("classical_circle-collinear-kasa_plane", "kasa_plane",
                                 {"points": [[10, 0, 0], [20, 0, 0], [35, 0, 0]]}, ["CollinearPoints", "Synthetic"],
                                 "3 points on the X axis")
    yield (INVALID, 8), _refused("classical_circle-coplanar-sphere_center", "sphere_center", {"points": FLAT},
                                 ["CoplanarPoints", "Synthetic"], "the 4 coplanar points of noisefree-flat4")
    yield (INVALID, 12), _refused("classical_circle-inf-circumcircle_first3", "circumcircle_first3",
                                  {"points": [pv[0], [pv[1][0], pv[1][1], -math.inf], pv[2]]}, ["NonFinite"],
                                  "Table 9 with Z_B = -inf")


@cases_of("bisectors")
def _bisector_cases() -> Iterator[tuple[Place, Case]]:
    for e, exp in enumerate(paper.EXPERIMENTS):
        normal, _ = _paper_lines(exp)
        for variant in ("midpoint", "first_point"):
            yield (PAPER, e, 2), _case(f"bisectors-paper-{exp}-{variant}", variant,
                                       {"points": _points(exp), "normal": normal}, [_FLAGS[exp]],
                                       f"bisectors of the chords AB, BC, CD of {_where(exp)} in the svd plane")
    yield (NOISEFREE, 4), _case("bisectors-noisefree-tilted6-midpoint", "midpoint",
                                {"points": TILTED, "normal": [-2 / 3, 2 / 3, -1 / 3]}, ["NoiseFree", "Synthetic"],
                                "bisectors of a tilted noise-free circle; every line passes through (7, -4, 12)")


@cases_of("meeting_point")
def _meeting_point_cases() -> Iterator[tuple[Place, Case]]:
    for e, exp in enumerate(paper.EXPERIMENTS):
        _, lines = _paper_lines(exp)
        wtable, weights = _loop1_weights(exp)
        flags = [_FLAGS[exp]]
        given = {"line_points": lines["points"], "directions": lines["directions"]}
        yield (PAPER, e, 4), _case(f"meeting_point-paper-{exp}-equal", "squared", given, flags,
                                   f"squared meeting point of the midpoint bisectors of {_where(exp)}, equal "
                                   f"weights (eq. 4)")
        yield (PAPER, e, 4), _case(f"meeting_point-paper-{exp}-table{wtable}", "squared",
                                   dict(given, weights=weights), flags,
                                   f"squared meeting point (eq. 8) with the loop-1 weights of Table {wtable}")
        yield (PAPER, e, 4), _case(f"meeting_point-paper-{exp}-table{wtable}-sum", "sum",
                                   dict(given, weights=weights), flags,
                                   f"sum-of-distances meeting point (eq. 8 as printed) with the loop-1 weights of "
                                   f"Table {wtable}")


    scale = (2.5, 0.4, 8.0)
    for e, exp in enumerate(paper.EXPERIMENTS[:1]):
        _, lines = _paper_lines(exp)
        wtable, weights = _loop1_weights(exp)
        dirs = [[s_ * x for x in d] for s_, d in zip(scale, lines["directions"])]
        given = {"line_points": lines["points"], "directions": dirs}
        yield (REFUSALS, 99, 0), _case(f"meeting_point-paper-{exp}-equal-nonunit", "squared", given,
                                       [_FLAGS[exp], "NonUnitDirections"],
                                       f"as meeting_point-paper-{exp}-equal with the directions scaled by {scale}")
        yield (REFUSALS, 99, 0), _case(f"meeting_point-paper-{exp}-table{wtable}-sum-nonunit", "sum",
                                       dict(given, weights=weights), [_FLAGS[exp], "NonUnitDirections"],
                                       f"as meeting_point-paper-{exp}-table{wtable}-sum with the directions scaled by "
                                       f"{scale}")


@cases_of("weighted_radius")
def _weighted_radius_cases() -> Iterator[tuple[Place, Case]]:
    for e, exp in enumerate(paper.EXPERIMENTS):
        _, lines = _paper_lines(exp)
        wtable, weights = _loop1_weights(exp)
        centre = highprec.evaluate("meeting_point", "squared",
                                   {"line_points": lines["points"], "directions": lines["directions"]})
        yield (PAPER, e, 5), _case(f"weighted_radius-paper-{exp}-table{wtable}", "eq7",
                                   {"points": _points(exp), "center": _to_float(centre["center"]),
                                    "weights": weights}, [_FLAGS[exp]],
                                   f"eq. 7 radius about the equal-weight centre with the loop-1 weights of Table "
                                   f"{wtable}")


@cases_of("equal_weight")
def _equal_weight_cases() -> Iterator[tuple[Place, Case]]:
    equal = tuple(highprec.EQUAL_WEIGHT_VARIANTS)
    for e, exp in enumerate(paper.EXPERIMENTS):
        for variant in equal:
            yield (PAPER, e, 3), _case(f"equal_weight-paper-{exp}-{variant}", variant, {"points": _points(exp)},
                                       [_FLAGS[exp]],
                                       f"equal-weight method on {_where(exp)}, reading {variant}")
    for s, (case, pts, c, r, extra, text) in enumerate(EXACT_SETS):
        for variant in equal:
            if variant == "midpoint_squared_eq6_feet":
                # the lines meet, so eq. 6's weights are 0/0, and unlike the point radius the foot radius
                # depends on them (the chords differ): no certified value, so no vector
                continue
            if variant == "as_printed":
                # lines through X_g miss the centre; on these symmetric exact sets the sum of distances has
                # no unique minimiser (the generator refuses uncertified values), so no vector
                continue
            fl = ["NoiseFree", "Synthetic"] + extra + (["LinesMeet"] if variant == "midpoint_squared_eq6" else [])
            yield (NOISEFREE, s, 1), _case(f"equal_weight-{case}-{variant}", variant, {"points": pts}, fl, text,
                                           exact={"center": c, "radius": r})
    for n in ARCS:
        pts, text = _arc(n)
        for variant in ("midpoint_squared_eq6", "geometric"):
            yield (NOISY, n, 0), _case(f"equal_weight-arc{n}-{variant}", variant, {"points": pts},
                                       ["NoisyShortArc", "Synthetic"], text)
    for variant in equal:
        yield (NOISY, max(ARCS) + 1, 0), _case(
            f"equal_weight-offset-arc6-{variant}", variant, {"points": _big_arc()},
            ["LargeOffset", "NoisyShortArc", "Synthetic"],
            "seed 7: 6 points on a 50 degree arc of radius 400 mm about 1.4e4 mm from the origin")
    yield (DEGENERATE, 1), _case("equal_weight-nearly-collinear-geometric", "geometric", {"points": FAR},
                                 ["NearlyCollinear", "NoiseFree", "Synthetic"],
                                 "the same 3 points: two bisectors crossing at a very small angle",
                                 exact={"center": [0, 1000001, 0], "radius": 1000001})
    pv = _points("verification")
    for k, vid, variant, pts, flags, text in (
            (0, "too-few-geometric", "geometric", pv[:2], ["TooFewPoints"], "two points of Table 9"),
            (3, "repeated-midpoint_squared_eq6", "midpoint_squared_eq6", [pv[0], pv[1], pv[1], pv[3]],
             ["RepeatedPoints"], "Table 9 with B given twice"),
            (5, "collinear-geometric", "geometric", [[0, 0, 0], [1, 2, 3], [2, 4, 6], [3, 6, 9]],
             ["CollinearPoints", "Synthetic"], "4 points on the line through the origin with direction (1, 2, 3)"),
            (10, "nan-geometric", "geometric", [pv[0], [pv[1][0], math.nan, pv[1][2]], pv[2], pv[3]],
             ["NonFinite"], "Table 9 with Y_B NaN"),
            (11, "inf-midpoint_squared_eq6", "midpoint_squared_eq6", [pv[0], pv[1], pv[2], [math.inf, pv[3][1],
                                                                                               pv[3][2]]],
             ["NonFinite"], "Table 9 with X_D infinite")):
        yield (INVALID, k), _refused(f"equal_weight-{vid}", variant, {"points": pts}, flags, text)


@cases_of("distortion")
def _distortion_cases() -> Iterator[tuple[Place, Case]]:
    left = [_image("verification", label, "left") for label in _exp("verification").test_labels]
    for variant in ("printed", "brown"):
        yield (CAMERA, 0), _case(f"distortion-paper-verification-left-{variant}", variant,
                                 {"xy": left, "coefficients": _coefficients()},
                                 ["PaperVerification", "PaperCalibration"],
                                 "Table 6 left-photo image points of A-D with the Table 4 coefficients")
    synth = {"k1": 2e-5, "k2": -3e-5, "q1": 1e-5, "q2": -2e-5, "s1": 5e-6, "s2": -4e-6}
    grid = [[-12.0, 8.5], [0.0, 0.0], [3.25, -7.75], [17.9, 11.9]]
    for variant in ("printed", "brown"):
        yield (CAMERA, 0), _case(f"distortion-synthetic-{variant}", variant, {"xy": grid, "coefficients": synth},
                                 ["Synthetic"],
                                 "small synthetic coefficients on four image points (mm) of a full-frame sensor")


@cases_of("projection")
def _projection_cases() -> Iterator[tuple[Place, Case]]:
    for exp, variants, text in (
            ("verification", ("minus", "plus", "none"),
             "Table 9 points through the left photo of Table 8 (f_1 of Table 5, offset of Table 4), principal-point "
             "sign {variant}"),
            ("engineering", ("minus",),
             "Table 12 points through the left photo of Table 11 (angles as printed, not reduced)")):
        left = dict(_cameras(exp)[0])
        for variant in variants:
            yield (CAMERA, 1), _case(f"projection-paper-{exp}-left-{variant}", variant,
                                     {"points": _points(exp), **left}, [_FLAGS[exp]],
                                     text.format(variant=variant))
    yield (INVALID, 14), _refused("projection-camera-plane-minus", "minus",
                                  {"points": [[1, 2, 10], [3, 4, 0]], "position": [0, 0, 0], "angles": [0, 0, 0],
                                   "focal_length": 50, "principal_point": [0, 0]},
                                  ["PointInCameraPlane", "Synthetic"],
                                  "camera at the origin looking along -Z; the second point has Z = 0")


@cases_of("intersection")
def _intersection_cases() -> Iterator[tuple[Place, Case]]:
    for exp in paper.EXPERIMENTS:
        e = _exp(exp)
        cams = _cameras(exp)
        variants = ("minus", "plus", "none") if exp == "verification" else ("minus",)
        for label in e.test_labels:
            obs = [_image(exp, label, side) for side in _SIDES]
            for variant in (variants if label == e.test_labels[0] else ("minus",)):
                yield (INTERSECTION,), _case(
                    f"intersection-paper-{exp}-{label.lower()}-{variant}", variant,
                    {"image_points": obs, "cameras": cams}, [_FLAGS[exp]],
                    f"point {label}: image coordinates of Table {e.tables.images}, photos of Table "
                    f"{e.tables.orientation}, f of "
                    f"Table 5, principal point of Table 4 (sign {variant}), no distortion correction")
    yield (INVALID, 13), _refused("intersection-one-photo-minus", "minus",
                                  {"image_points": [[0.704, -0.711]],
                                   "cameras": [{"position": [3597.183, 958.45, 1146.403],
                                                "angles": [-1.277, -0.196, 0.066],
                                                "focal_length": 57.3, "principal_point": [0, 0]}]},
                                  ["TooFewPhotos", "PaperVerification"], "point A seen in the left photo only")


@cases_of("resection")
def _resection_cases() -> Iterator[tuple[Place, Case]]:
    texts = {"verification": "control points 1-4, a, b of Table 1 with their Table 6 image points, f_1",
             "engineering": "control points of Table 2 with their Table 7 image points, f_2"}
    for exp, place, extra in (("verification", (RESECTION,), []),
                              ("engineering", (WEIGHTED, 2), ["PointsBehindCamera"])):
        e = _exp(exp)
        for side, (col, cam) in enumerate(zip(_photo_names(exp), e.cameras)):
            yield place, _case(
                f"resection-paper-{exp}-{col.split()[0].lower()}-minus", "minus",
                {"object_points": e.control_points().tolist(),
                 "image_points": e.control_image_points()[:, side].tolist(),
                 "focal_length": _focal(exp), "principal_point": _principal_point(),
                 "initial": cam.position.tolist() + cam.angles.tolist()},
                [_FLAGS[exp]] + extra,
                f"{col}: {texts[exp]}, principal point of Table 4 (sign minus), no distortion correction; "
                f"Gauss-Newton from the printed orientation of Table {e.tables.orientation} (input 'initial', not "
                f"differentiated)")


def _standard_sets(stage: str) -> Iterator[tuple[Place, tuple]]:
    """The data sets of the standard fits for ``circle_fit_2d`` (2D) or ``circle_fit`` (3D, tilted)."""
    flat = stage == "circle_fit_2d"
    for k, (grade, (n, radius, span, sigma, off)) in enumerate(GRADES.items()):
        extra = (["LargeOffset"] if off else []) + (["NoisyShortArc"] if span <= 90 else [])
        seed = (200 if flat else 300) + k
        text = (f"seed {seed}: {n} points on a {span:g} degree arc of radius {radius:g} mm, noise sigma {sigma:g} "
                f"mm, rounded to 1e-4 mm, about {off:g} mm from the origin" + ("" if flat else ", tilted plane"))
        pts = (noisy_arc_2d(seed, n, radius, span, sigma, (off, -off)) if flat
               else noisy_arc(seed, n, radius, span, sigma, (off, -off, off / 2)))
        yield (STANDARD, k), (grade, pts, ["Graded"] + extra, text, None, grade)
    if flat:
        yield (STANDARD, 3), ("three", [[8, -2], [6, 2], [-1, 1]], ["ExactlyThreePoints", "NoiseFree"],
                              "3 points of the circle centre (3, -2), radius 5", {"center": [3, -2], "radius": 5},
                              None)
        yield (STANDARD, 4), ("noisefree6", [[1000 + 8 * a, -2000 + 8 * b] for a, b in PAIRS5],
                              ["NoiseFree", "LargeOffset"], "6 points of the circle centre (1000, -2000), radius 40",
                              {"center": [1000, -2000], "radius": 40}, None)
    else:
        yield (STANDARD, 3), ("three", _circle((10, 20, 30), U_TILT, V_TILT, PAIRS5[:3]),
                              ["ExactlyThreePoints", "NoiseFree"],
                              "3 points of the circle centre (10, 20, 30), radius 15, tilted plane",
                              {"center": [10, 20, 30], "radius": 15}, None)
        yield (STANDARD, 4), ("noisefree6", TILTED, ["NoiseFree"],
                              "6 points of the circle centre (7, -4, 12), radius 15, normal (-2, 2, -1)/3",
                              {"center": [7, -4, 12], "radius": 15}, None)


def _standard_cases(stage: str, refused: dict) -> Iterator[tuple[Place, Case]]:
    """The vectors of the field's standard fits (rotref.estimators.kasa ... geometric) for one stage."""
    methods = spec.variants(stage)
    for (section, k), (case, pts, flags, text, exact, grade) in _standard_sets(stage):
        for m in methods:
            yield (section, k, int(stage == "circle_fit")), _case(
                f"{stage}-{case}-{m}", m, {"points": pts}, ["StandardFit"] + flags + ["Synthetic"], text,
                exact=exact, difficulty=grade)
    for case, (pts, flags, text) in refused.items():
        for m in methods:
            if case == "repeated":  # least squares is defined with a point counted twice: answer or refuse
                yield (STANDARD, 5 + int(stage == "circle_fit")), _case(
                    f"{stage}-{case}-{m}", m, {"points": pts},
                    ["StandardFit"] + flags + ["Synthetic", spec.REFUSAL_ALLOWED],
                    text + "; least squares counts it twice and is well defined, and refusing repeated points is "
                           "as defensible", result="acceptable")
                continue
            yield (STANDARD, 5 + int(stage == "circle_fit")), _refused(
                f"{stage}-{case}-{m}", m, {"points": pts}, ["StandardFit"] + flags + ["Synthetic"], text)


@cases_of("circle_fit")
def _circle_fit_cases() -> Iterator[tuple[Place, Case]]:
    rep3 = [[0, 0, 0], [30, 40, 0], [30, 40, 0], [50, 0, 0]]
    yield from _standard_cases("circle_fit", {"repeated": (rep3, ["RepeatedPoints"], "the second point twice")})


@cases_of("circle_fit_2d")
def _circle_fit_2d_cases() -> Iterator[tuple[Place, Case]]:
    yield from _standard_cases("circle_fit_2d", {
        "repeated": ([[0, 0], [30, 40], [30, 40], [50, 0]], ["RepeatedPoints"], "the second point twice"),
        "collinear": ([[0, 0], [1, 2], [2, 4], [5, 10]], ["CollinearPoints"],
                      "4 points on the line y = 2x; the reference refuses them: no circle is determined (Kasa's "
                      "normal equations are singular, the constrained fits degenerate to the line, the geometric "
                      "fit has no minimum), so an answer of NaN numbers fails as any other answer does"),
        "nan": ([[0, 0], [30, math.nan], [50, 0]], ["NonFinite"], "a NaN coordinate"),
        "too-few": ([[0, 0], [30, 40]], ["TooFewPoints"], "two points")})


def _weighted_inputs(exp: str) -> tuple[dict, str]:
    """The printed inputs of the weighted stages (image points, photos, distortion, start) and where the
    start comes from."""
    e = _exp(exp)
    images = [[_image(exp, label, side) for label in e.test_labels] for side in _SIDES]
    if e.tables.start is not None:
        start = paper.table(e.tables.start).iloc[0, :3].to_numpy().tolist()
        where = f"the equal-weight centre of Table {e.tables.start}"
    else:
        start = _to_float(highprec.evaluate("equal_weight", "geometric", {"points": _points(exp)})["center"])
        where = "the 50-digit equal-weight centre (squared meeting point of the midpoint bisectors), rounded"
    return {"images": images, "cameras": _cameras(exp), "coefficients": _coefficients(), "center": start}, where


@cases_of("weighting")
def _weighting_cases() -> Iterator[tuple[Place, Case]]:
    for e, exp in enumerate(paper.EXPERIMENTS):
        given, where = _weighted_inputs(exp)
        yield (WEIGHTED, e, 0), _case(f"weighting-paper-{exp}-as_printed", "as_printed", given,
                                      [_FLAGS[exp], "PaperWeighting", "PaperCalibration"],
                                      f"loop-1 weights of the {exp} test from {where}")


@cases_of("iteration")
def _iteration_cases() -> Iterator[tuple[Place, Case]]:
    for e, exp in enumerate(paper.EXPERIMENTS):
        given, where = _weighted_inputs(exp)
        yield (WEIGHTED, e, 1), _case(
            f"iteration-paper-{exp}-record", "record",
            {"points": _points(exp), **given, "threshold": float(paper.fact("termination_threshold")),
             "max_iterations": int(paper.fact("max_iterations"))},
            [_FLAGS[exp], "PaperWeighting", "PaperCalibration"],
            f"Fig. 9 on the {exp} test from {where}, threshold and cap of Section II-D")


_ORDER = ("id", "tcId", "stage", "variant", "inputs", "start", "expected", "tolerance", "accuracy", "sensitivity",
          "objective", "certified", "difficulty", "result", "flags", "comment")


def test_groups(vectors: list[dict]) -> list[dict]:
    """One group per (stage, variant), in order of first appearance: its ``type`` (one per stage), the
    ``source`` of its certified values, the model, the group's tcIds and its vectors nested (``tests``, the
    same objects as in the flat list)."""
    groups: dict = {}
    source = {"name": "rotref.highprec", "version": __version__, "digits": highprec.DIGITS}
    for v in vectors:
        key = (v["stage"], v["variant"])
        if key not in groups:
            groups[key] = {"type": spec.GROUP_TYPES[v["stage"]], "stage": v["stage"], "variant": v["variant"],
                           "source": dict(source), "model": spec.group_model(v["stage"], v["variant"]),
                           "tcIds": [], "tests": []}
        groups[key]["tcIds"].append(v["tcId"])
        groups[key]["tests"].append(v)
    by_tc = {v["tcId"]: v for v in vectors}
    for g in groups.values():  # issue 18: the digits every answer within tolerance agrees to
        g["minimumLre"] = minimum_lre([by_tc[t] for t in g["tcIds"]])
    return list(groups.values())


def build(recertify: bool = False, folder: str | Path = CERTIFIED_DIR, write_cache: bool = False,
          log: Callable[[str], None] | None = None) -> dict:
    """The whole vector file as a JSON-ready dict.

    The certified values come from the cache in ``folder`` for every group whose hash matches
    (:func:`certify_groups`); the others, or all with ``recertify``, are computed at 50 digits.
    ``write_cache`` writes the updated cache back."""
    all_cases = cases()
    entries, cache, changed = certify_groups(all_cases, recertify=recertify, folder=folder, log=log)
    if write_cache and (changed or recertify):
        write_certified(cache, folder)
    vectors = [_vector(**case, certified=entries[case["vid"]]) for case in all_cases]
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
        "algorithm": ALGORITHM,
        "header": HEADER + [DIFFICULTY_RULE, START_RULE, CERTIFIED_RULE],
        "numberOfVectors": len(vectors),
        "notes": {f: spec.note(f) for f in used},
        "testGroups": test_groups(vectors),
        "vectors": vectors,
    }


def template(vectors_path: str | Path) -> dict:
    """A results skeleton for a vector file: every valid or acceptable vector's expected shape filled
    with the string "NaN" (which fails until replaced), every invalid vector an empty entry (to be
    replaced by numbers or {"error": "<message>"})."""
    from rotref import check

    out: dict[str, dict] = {}
    for v in check.load_vectors(str(vectors_path)):
        if v["result"] == "invalid":
            out[v["id"]] = {}
        else:
            out[v["id"]] = {f: _nan_like(t) for f, t in v["expected"].items()}
    return {"results": out}


def _nan_like(tree: Any) -> Any:
    return _tree.map_leaves(lambda _: "NaN", tree)


def _write_stdout(text: str) -> None:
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


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The command line of ``python -m rotref vectors`` (every option is defined here)."""
    from rotref._cli import add_quiet

    parser = ArgumentParser(
        prog="python -m rotref vectors",
        description="Write the oracle's JSON test vectors: inputs, certified expected values (computed with\n"
                    "mpmath at high precision), tolerances and the functional model of every test group;\n"
                    "or, with --template, a results skeleton for them.",
        examples=("python -m rotref vectors --out data/vectors.json   # the committed file (make vectors)",
                  "python -m rotref vectors | head                    # to standard output",
                  "python -m rotref vectors --template --out results.json   # a skeleton to fill in",
                  "python -m rotref vectors --schemas                 # rewrite data/*.schema.json from rotref.spec"),
        exit_codes={0: "written", 2: "bad option or unwritable file (one line on stderr)"})
    parser.add_argument("--out", default="-", help="output file (default: standard output)")
    parser.add_argument("--template", action="store_true",
                        help="write a results skeleton for the vector file instead (see --vectors)")
    parser.add_argument("--schemas", action="store_true",
                        help="rewrite data/vectors.schema.json and data/check-report.schema.json from the registry "
                             "(rotref.spec) instead")
    parser.add_argument("--recertify", action="store_true",
                        help="recompute every group's certified values at high precision (default: reuse those in "
                             "data/certified/ for every group whose inputs and definitions are unchanged)")
    parser.add_argument("--vectors", default=None,
                        help="vector file the template is for (default: rotref's data/vectors.json)")
    add_quiet(parser)
    return parser.parse_args(argv)


def dumps(doc: dict) -> str:
    """Deterministic JSON text of a vector file (ends with a newline)."""
    return json.dumps(doc, indent=1, ensure_ascii=False, allow_nan=False) + "\n"


def main(argv: list[str]) -> int:
    """``python -m rotref vectors [--out FILE] [--template [--vectors FILE]] [--schemas] [--quiet]``: write the
    test vectors or a results skeleton (to stdout by default), or rewrite the schema files from the registry."""
    from rotref._cli import Progress

    args = parse_args(argv)
    if args.schemas:
        for path in spec.write_schemas(paper.DATA_DIR):
            if not args.quiet:
                print(f"wrote {path}", file=sys.stderr)
        return 0
    if args.template:
        text = dumps(template(args.vectors or paper.DATA_DIR / "vectors.json"))
        if args.out == "-":
            _write_stdout(text)
        else:
            Path(args.out).write_text(text, encoding="utf-8")
        return 0
    elif args.vectors is not None:
        raise ValueError("--vectors goes with --template")
    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr)

    with Progress("rotref vectors", quiet=args.quiet).task("computing the vectors (certified values cached)"):
        text = dumps(build(recertify=args.recertify, write_cache=True, log=log))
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

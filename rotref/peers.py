"""Third-party circle fits run through the oracle's checker: scikit-image and circle-fit.

Each *peer* is one library function, paired with the test groups (stage, variant) whose functional
model it claims to implement (:data:`PEERS`). :func:`run_peer` feeds it the inputs of those vectors
(3D vectors are projected on their total-least-squares plane, as the vectors' model says, fitted in
2D and mapped back), writes what it returns, or the exception it raises as a refusal, into a results
dict and lets :func:`rotref.check.compare` judge it. Nothing here is tuned: each function is called
as its documentation says, with its default options unless the peer's name says otherwise.

Pinned versions (``environment.txt``): scikit-image 0.26.0, circle-fit 0.2.1. :data:`EXPECTED` holds
the vectors seen failing with them. Only verdicts decided with margin are compared with it
(:func:`margin_verdict`: worst error / tolerance below :data:`CLEAR_PASS_BELOW` or above
:data:`CLEAR_FAIL_ABOVE`; a refusal or an accepted invalid input is decided by what happened). A
verdict inside that band is ``borderline``: it may change with the CPU, the BLAS kernel or the
Python, so it is shown with its ratio and never asserted. :func:`record_mismatches` lists the
margin-decided verdicts that differ from the record; the peers chapter and ``tests/test_peers.py``
assert that there are none, so a release that changes one is noticed.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any


import numpy as np
from numpy.typing import ArrayLike

from rotref import check, spec, vectors

__all__ = ["PEERS", "EXPECTED", "REASONS", "CLEAR_PASS_BELOW", "CLEAR_FAIL_ABOVE", "MARGINS", "Peer",
           "captured_stderr", "project_to_plane", "run_peer", "run_all", "verdicts", "margin_verdict",
           "outcome_margin", "margin_counts", "record_mismatches", "reason", "objective_relation",
           "fit_function", "origin_shift", "versions"]

CLEAR_PASS_BELOW = 0.1
"""Worst error / tolerance below this: a pass with a factor of 10 to spare (a clear pass)."""
CLEAR_FAIL_ABOVE = 10.0
"""Worst error / tolerance above this: a fail by more than a factor of 10 (a clear fail)."""
MARGINS = ("clear pass", "borderline", "clear fail")
"""The verdicts with their margin, as :func:`margin_verdict` names them."""


@contextlib.contextmanager
def captured_stderr(sink: list[str]) -> Iterator[list[str]]:
    """Capture what C or Fortran code writes to file descriptors 1 and 2 (LAPACK's ``xerbla`` messages)
    into ``sink``, so that it neither litters a notebook nor goes unseen."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        for fd in saved:
            os.dup2(tmp.fileno(), fd)
        try:
            yield sink
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            for fd, copy in saved.items():
                os.dup2(copy, fd)
                os.close(copy)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
            if text:
                sink.append(text)


def project_to_plane(points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centroid, in-plane basis (e1, e2) and 2D coordinates of 3D points on their TLS plane."""
    p = np.asarray(points, dtype=float)
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c)
    e1, e2 = vt[0], vt[1]
    return c, e1, e2, np.stack([(p - c) @ e1, (p - c) @ e2], axis=-1)


# ----------------------------------------------------------------------------------------------
# the library calls (each returns centre (2,), radius or raises)


def _skimage(xy: ArrayLike) -> tuple[np.ndarray, float]:
    from skimage.measure import CircleModel

    model = CircleModel.from_estimate(np.asarray(xy, dtype=float))
    if not model:
        raise ValueError(f"CircleModel: {model}")
    return np.asarray(model.center, dtype=float), float(model.radius)


def _circle_fit(name: str, **options: Any) -> Callable[[ArrayLike], tuple[np.ndarray, float]]:
    def fit(xy: ArrayLike) -> tuple[np.ndarray, float]:
        import circle_fit

        out = getattr(circle_fit, name)(np.asarray(xy, dtype=float), **options)
        return np.array(out[:2], dtype=float), float(out[2])

    return fit


def _circle_fit_lm(**options: Any) -> Callable[[ArrayLike], tuple[np.ndarray, float]]:
    def fit(xy: ArrayLike) -> tuple[np.ndarray, float]:

        import circle_fit

        xy = np.asarray(xy, dtype=float)
        start = circle_fit.hyperLSQ(xy)[:3]  # the start its documentation suggests (an algebraic fit)
        out = circle_fit.lm(xy, np.array(start, dtype=float), **options)
        return np.array(out[:2], dtype=float), float(out[2])

    return fit


@dataclass(frozen=True)
class Peer:
    """A library function and the (stage, variant) groups whose model it implements."""

    name: str
    library: str
    fit: Callable[[np.ndarray], tuple[np.ndarray, float]]
    groups: tuple
    note: str


_FITS = lambda method: (("circle_fit_2d", method), ("circle_fit", method))  # noqa: E731
_NOISEFREE = ("noisefree6", "three")

PEERS = [
    Peer("skimage CircleModel.from_estimate", "scikit-image", _skimage,
         _FITS("kasa") + (("classical_circle", "kasa_plane"),),
         "documented as total least squares; the algorithm is the algebraic (Kasa) fit"),
    Peer("skimage CircleModel vs geometric", "scikit-image", _skimage, _FITS("geometric"),
         "the same call judged against the geometric fit its docstring names: a different objective"),
    Peer("circle_fit.standardLSQ", "circle-fit", _circle_fit("standardLSQ"), _FITS("geometric"),
         "geometric fit: scipy.optimize.leastsq over the centre from the centroid, radius = mean distance"),
    Peer("circle_fit.prattSVD", "circle-fit", _circle_fit("prattSVD"), _FITS("pratt"), "Pratt by SVD"),
    Peer("circle_fit.taubinSVD", "circle-fit", _circle_fit("taubinSVD"), _FITS("taubin"), "Taubin by SVD"),
    Peer("circle_fit.hyperSVD", "circle-fit", _circle_fit("hyperSVD"), _FITS("hyper"), "Hyper by SVD"),
    Peer("circle_fit.hyperLSQ", "circle-fit", _circle_fit("hyperLSQ"), _FITS("hyper"),
         "Hyper by Newton on its characteristic polynomial"),
    Peer("circle_fit.least_squares_circle", "circle-fit", _circle_fit("least_squares_circle"), _FITS("geometric"),
         "deprecated alias of standardLSQ"),
    Peer("circle_fit.lm (defaults)", "circle-fit", _circle_fit_lm(), _FITS("geometric"),
         "Levenberg-Marquardt from hyperLSQ with its default epsilon = 1e-5"),
    Peer("circle_fit.lm (epsilon 1e-15)", "circle-fit", _circle_fit_lm(epsilon=1e-15, iter_max=500),
         _FITS("geometric"), "the same with a tight stopping rule"),
    Peer("circle_fit.kmh", "circle-fit", _circle_fit("kmh"), _FITS("kasa"),
         "a consistent algebraic fit (its own objective): judged on the noise-free vectors only, where every "
         "fit must give the exact circle"),
]
"""Every peer function checked, with the test groups it is judged on."""


def _inputs_2d(vec: Mapping[str, Any]) -> tuple[np.ndarray, Callable[[np.ndarray, float], dict[str, Any]]]:
    """2D points for the peer and a function mapping its 2D answer back to the vector's space."""
    pts = vectors.decode_inputs(vec["inputs"])["points"]
    if vec["stage"] == "circle_fit_2d":
        return np.asarray(pts, dtype=float), lambda c, r: {"center": list(map(float, c)), "radius": r}
    arr = np.asarray(pts, dtype=float)
    if not np.all(np.isfinite(arr)):
        return arr[:, :2], lambda c, r: {"center": [float(c[0]), float(c[1]), 0.0], "radius": r}
    c0, e1, e2, uv = project_to_plane(arr)
    return uv, lambda c, r: {"center": (c0 + c[0] * e1 + c[1] * e2).tolist(), "radius": r}


def _selected(peer: Peer, vecs: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    out = [v for v in vecs if (v["stage"], v["variant"]) in peer.groups]
    if peer.name.startswith("circle_fit.kmh"):
        out = [v for v in out if v["result"] != "valid" or v["id"].split("-")[1] in _NOISEFREE]
    return out


def run_peer(peer: Peer, doc: dict, vecs: list[dict]) -> tuple[list[check.Outcome], str, dict]:
    """``(outcomes, stderr text)`` of one peer on its vectors (``doc``: the vector file, ``vecs``:
    :func:`rotref.check.load_vectors` of it)."""
    chosen = {v["id"] for v in _selected(peer, vecs)}
    results: dict[str, dict] = {}
    noise: list[str] = []
    with captured_stderr(noise), np.errstate(all="ignore"):
        for vec in doc["vectors"]:
            if vec["id"] not in chosen:
                continue
            xy, back = _inputs_2d(vec)
            try:
                centre, radius = peer.fit(xy)
                if not (np.all(np.isfinite(centre)) and math.isfinite(radius)):
                    raise ValueError("non-finite answer")
                results[vec["id"]] = back(centre, radius)
            except Exception as exc:  # noqa: BLE001 - any exception of a library is its refusal
                results[vec["id"]] = {"error": f"{type(exc).__name__}: {exc}"[:200]}
    leaves = check.results_from_dict({"results": results}, vecs, f"{peer.name} results")
    outcomes = check.compare(vecs, leaves, ids=chosen)
    return [o for o in outcomes if o.selected], "".join(noise), results


def run_all(doc: dict, vecs: list[dict]) -> dict:
    """``{peer name: (outcomes, stderr text, results)}`` for every peer of :data:`PEERS`."""
    return {p.name: run_peer(p, doc, vecs) for p in PEERS}


def verdicts(outcomes: Iterable[check.Outcome]) -> dict:
    """Compact summary: counts per verdict and the ids that failed."""
    outcomes = list(outcomes)
    count = {s: sum(o.status == s for o in outcomes) for s in spec.VERDICTS}
    return {"pass": count["pass"], "fail": count["fail"],
            "failed": sorted(o.id for o in outcomes if o.status == "fail")}


def margin_verdict(ratio: float) -> str:
    """The verdict on a worst error / tolerance, with its margin.

    Parameters
    ----------
    ratio : float
        The worst error over its tolerance (:attr:`rotref.check.Outcome.ratio`): 0 or more, ``inf``
        for an answer that is not finite.

    Returns
    -------
    str
        ``"clear pass"`` below :data:`CLEAR_PASS_BELOW`, ``"clear fail"`` above
        :data:`CLEAR_FAIL_ABOVE`, ``"borderline"`` from one to the other, both included. A borderline
        verdict may come out either way on another machine (CPU, BLAS kernel, Python), so it is shown,
        never asserted.

    Raises
    ------
    ValueError
        If ``ratio`` is not a real number, is NaN or is negative.
    """
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float, np.integer, np.floating)):
        raise ValueError(f"margin_verdict needs a real number (error / tolerance), got {type(ratio).__name__}")
    ratio = float(ratio)
    if math.isnan(ratio) or ratio < 0:
        raise ValueError(f"margin_verdict needs an error / tolerance of 0 or more, got {ratio!r}")
    if ratio < CLEAR_PASS_BELOW:
        return "clear pass"
    if ratio > CLEAR_FAIL_ABOVE:
        return "clear fail"
    return "borderline"


def outcome_margin(outcome: check.Outcome) -> str:
    """:func:`margin_verdict` of one checker outcome.

    Parameters
    ----------
    outcome : rotref.check.Outcome
        A verdict of :func:`rotref.check.compare` (status ``pass``, ``fail`` or ``missing``).

    Returns
    -------
    str
        One of :data:`MARGINS`. An outcome that compared no number (a refusal, an accepted invalid
        input, a missing entry: its ratio is NaN) is decided by what happened, not by a number: a
        clear pass or a clear fail, as its status says.

    Raises
    ------
    ValueError
        If the outcome was skipped (not judged) or its status is unknown.
    """
    if outcome.status not in ("pass", "fail", "missing"):
        raise ValueError(f"{outcome.id}: a {outcome.status!r} outcome has no verdict to classify")
    if math.isnan(outcome.ratio):
        return "clear pass" if outcome.status == "pass" else "clear fail"
    return margin_verdict(outcome.ratio)


def margin_counts(outcomes: Iterable[check.Outcome]) -> dict[str, int]:
    """How many of ``outcomes`` (checker outcomes) are of each kind of :data:`MARGINS`.

    Parameters
    ----------
    outcomes : iterable of rotref.check.Outcome
        Judged outcomes (none skipped).

    Returns
    -------
    dict
        ``{"clear pass": int, "borderline": int, "clear fail": int}``.
    """
    kinds = [outcome_margin(o) for o in outcomes]
    return {m: kinds.count(m) for m in MARGINS}


def record_mismatches(runs: dict) -> list[str]:
    """The verdicts decided with margin that differ from :data:`EXPECTED`.

    Parameters
    ----------
    runs : dict
        :func:`run_all`'s ``{peer name: (outcomes, stderr text, results)}``.

    Returns
    -------
    list of str
        One line per disagreement ("peer: vector is a clear pass, recorded failing", or a peer that
        has no record, or a recorded vector the peer was not judged on); empty when every clear pass
        and every clear fail agrees with the record. Borderline verdicts are never compared.
    """
    out = [f"{name}: no recorded verdicts" for name in runs if name not in EXPECTED]
    out += [f"{name}: recorded, but not run" for name in EXPECTED if name not in runs]
    for name, (outcomes, _, _) in runs.items():
        failing = set(EXPECTED.get(name, ()))
        judged = {o.id for o in outcomes}
        out += [f"{name}: {vid} is recorded failing but was not judged" for vid in sorted(failing - judged)]
        for o in outcomes:
            kind = outcome_margin(o)
            if kind == "clear pass" and o.id in failing:
                out.append(f"{name}: {o.id} is a clear pass (error / tolerance {o.ratio:.3g}), recorded failing")
            elif kind == "clear fail" and o.id not in failing:
                out.append(f"{name}: {o.id} is a clear fail ({o.detail[:80]}), recorded passing")
    return out


REASONS = {
    "objective": "minimises another objective (the Kasa fit, judged as the geometric one)",
    "three": "raises an exception on exactly three points",
    "degenerate": "accepts degenerate input (repeated, collinear or too few points)",
    "origin": "its result depends on where the origin is (data centred at the origin)",
    "stopping": "its iteration stops too early (a loose stopping rule): its objective is higher",
    "flat": "off by a few tolerances where the objective is flat: equal to the certified one to rounding",
    "radius": "its radius is off: Taubin's formula sqrt(xc^2 + yc^2 + mean z) with the Hyper centre",
}
"""Why a peer fails a vector (the kinds of :func:`reason`)."""


def reason(peer: Peer, outcome: check.Outcome) -> str:
    """Why ``peer`` failed ``outcome`` (one of :data:`REASONS`), from the checker's verdict."""
    if outcome.detail.startswith("accepted an invalid input"):
        return REASONS["degenerate"]
    if outcome.detail.startswith("refused a valid input") and "IndexError" in outcome.detail:
        return REASONS["three"]
    if peer.name.endswith("vs geometric"):
        return REASONS["objective"]
    if peer.name in ("circle_fit.standardLSQ", "circle_fit.least_squares_circle"):
        return REASONS["origin"]
    if peer.name == "circle_fit.hyperLSQ" and outcome.worst_field == "radius":
        return REASONS["radius"]
    if peer.name.startswith(("circle_fit.lm", "circle_fit.kmh")):
        obj = outcome.objective
        if obj is not None and obj[1] - obj[0] <= obj[2]:
            return REASONS["flat"]
        return REASONS["stopping"]
    raise ValueError(f"no reason known for {peer.name} failing {outcome.id}: {outcome.detail[:80]}")


def objective_relation(outcome: check.Outcome) -> str:
    """``higher``, ``equal to rounding`` or ``-``: the peer's objective against the certified one."""
    if outcome.objective is None:
        return "-"
    certified, computed, rounding = outcome.objective
    return "higher" if computed - certified > rounding else "equal to rounding"


def fit_function(name: str) -> Callable[[np.ndarray], tuple[np.ndarray, float]]:
    """The call of one library function on (n, 2) points -> (centre, radius): ``'skimage'`` or a
    ``circle_fit`` function name."""
    return _skimage if name == "skimage" else _circle_fit(name)


def origin_shift(fit: Callable[[np.ndarray], tuple[np.ndarray, float]], xy: ArrayLike) -> float:
    """How far (mm) a fit's centre moves, relative to the points, when they are moved so that their
    centroid is at the origin: 0 up to rounding for a translation-invariant fit."""
    xy = np.asarray(xy, dtype=float)
    shift = xy.mean(axis=0)
    c1, _ = fit(xy)
    c2, _ = fit(xy - shift)
    return float(np.linalg.norm((c2 + shift) - c1))


def versions() -> dict:
    from importlib.metadata import version

    return {"scikit-image": version("scikit-image"), "circle-fit": version("circle-fit")}


EXPECTED = {  # seen with scikit-image 0.26.0 and circle-fit 0.2.1
    "skimage CircleModel.from_estimate": [
        "circle_fit-repeated-kasa",
        "circle_fit_2d-repeated-kasa",
    ],
    "skimage CircleModel vs geometric": [
        "circle_fit-average-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit-repeated-geometric",
        "circle_fit_2d-average-geometric",
        "circle_fit_2d-higher-geometric",
        "circle_fit_2d-lower-geometric",
        "circle_fit_2d-repeated-geometric",
    ],
    "circle_fit.standardLSQ": [
        "circle_fit-average-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit-noisefree6-geometric",
        "circle_fit-repeated-geometric",
        "circle_fit-three-geometric",
        "circle_fit_2d-collinear-geometric",
        "circle_fit_2d-repeated-geometric",
        "circle_fit_2d-too-few-geometric",
    ],
    "circle_fit.prattSVD": [
        "circle_fit-repeated-pratt",
        "circle_fit-three-pratt",
        "circle_fit_2d-repeated-pratt",
        "circle_fit_2d-three-pratt",
    ],
    "circle_fit.taubinSVD": [
        "circle_fit-repeated-taubin",
        "circle_fit_2d-repeated-taubin",
    ],
    "circle_fit.hyperSVD": [
        "circle_fit-repeated-hyper",
        "circle_fit-three-hyper",
        "circle_fit_2d-repeated-hyper",
        "circle_fit_2d-three-hyper",
    ],
    "circle_fit.hyperLSQ": [
        "circle_fit-average-hyper",
        "circle_fit-higher-hyper",
        "circle_fit-lower-hyper",
        "circle_fit-repeated-hyper",
        "circle_fit_2d-average-hyper",
        "circle_fit_2d-higher-hyper",
        "circle_fit_2d-lower-hyper",
        "circle_fit_2d-repeated-hyper",
    ],
    "circle_fit.least_squares_circle": [
        "circle_fit-average-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit-noisefree6-geometric",
        "circle_fit-repeated-geometric",
        "circle_fit-three-geometric",
        "circle_fit_2d-collinear-geometric",
        "circle_fit_2d-repeated-geometric",
        "circle_fit_2d-too-few-geometric",
    ],
    "circle_fit.lm (defaults)": [
        "circle_fit-average-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit-repeated-geometric",
        "circle_fit_2d-average-geometric",
        "circle_fit_2d-higher-geometric",
        "circle_fit_2d-lower-geometric",
        "circle_fit_2d-repeated-geometric",
    ],
    "circle_fit.lm (epsilon 1e-15)": [
        "circle_fit-repeated-geometric",
        "circle_fit_2d-repeated-geometric",
    ],
    "circle_fit.kmh": [
        "circle_fit-noisefree6-kasa",
        "circle_fit-repeated-kasa",
        "circle_fit-three-kasa",
        "circle_fit_2d-collinear-kasa",
        "circle_fit_2d-noisefree6-kasa",
        "circle_fit_2d-repeated-kasa",
        "circle_fit_2d-three-kasa",
        "circle_fit_2d-too-few-kasa",
    ],
}
"""Peer name -> the ids of the vectors it was seen failing with the pinned versions. Only the verdicts
decided with margin are compared with it (:func:`record_mismatches`); a borderline one is listed as it
came out when the record was made."""

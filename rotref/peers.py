"""Third-party circle, sphere and plane fits run through the oracle's checker: scikit-image, circle-fit,
scikit-spatial and pyransac3d.

Each *peer* is one library function, paired with the test groups (stage, variant) whose functional
model it claims to implement (:data:`PEERS`). :func:`run_peer` feeds it the inputs of those vectors,
mapped to what the function takes (:attr:`Peer.kind`: a 2D circle fit gets 3D vectors projected on
their total-least-squares plane, as the vectors' model says, and its centre mapped back; a 3D circle
fit gets 2D vectors in the plane z = 0; a plane fit's normal is signed by the vectors' sign rule),
writes what it returns, or the exception it raises as a refusal, into a results dict and lets
:func:`rotref.check.compare` judge it. Nothing here is tuned: each function is called as its
documentation says, with its default options unless the peer's name says otherwise. pyransac3d's
RANSAC fits are seeded (:func:`seeded_random`) and given every point as an inlier
(:data:`RANSAC_THRESHOLD`); a RANSAC verdict is also judged over every minimal sample the fit could
keep with another seed (:func:`sample_margins`).

Pinned versions (``environment.txt``): scikit-image 0.26.0, circle-fit 0.2.1, scikit-spatial 10.0.0,
pyransac3d 0.7.0. :data:`EXPECTED` holds the vectors seen failing with them. Only verdicts decided with
margin are compared with it (:func:`margin_verdict`: worst error / tolerance below
:data:`CLEAR_PASS_BELOW` or above :data:`CLEAR_FAIL_ABOVE`; a refusal or an accepted invalid input is
decided by what happened; for a RANSAC peer, the same clear verdict for every sample it could keep).
A verdict inside that band is ``borderline``: it may change with the CPU, the BLAS kernel, the Python
or the seed, so it is shown with its ratio and never asserted. :func:`record_mismatches` lists the
margin-decided verdicts that differ from the record; the peers chapter and ``tests/test_peers.py``
assert that there are none, so a release that changes one is noticed.
"""

from __future__ import annotations

import contextlib
import itertools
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
from rotref.fits.frame import orient

__all__ = ["PEERS", "EXPECTED", "PLATFORM_DEPENDENT", "REASONS", "CLEAR_PASS_BELOW", "CLEAR_FAIL_ABOVE", "MARGINS", "Peer",
           "RANSAC_SEED", "RANSAC_ITERATIONS", "RANSAC_THRESHOLD", "NON_FINITE",
           "DEGENERATE_FLAGS", "KINDS", "mapping_rows", "captured_stderr", "project_to_plane", "seeded_random", "ransac_run",
           "library_input", "to_entry", "answer", "sample_margins", "sample_orders", "run_peer", "run_all", "verdicts",
           "margin_verdict", "outcome_margin", "margin_counts", "record_mismatches", "reason",
           "failure_rows", "failing_ids", "worst_pass", "seed_dependent", "borderline_rows", "reaction", "degenerate_rows", "sign_agreement", "objective_relation",
           "fit_function", "origin_shift", "centred", "versions"]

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
# the library calls (each returns (centre, radius), for a plane (unit normal, a point of it), or raises)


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


def _skspatial_circle(xy: ArrayLike) -> tuple[np.ndarray, float]:
    from skspatial.objects import Circle

    circle = Circle.best_fit(np.asarray(xy, dtype=float))
    return np.asarray(circle.point, dtype=float), float(circle.radius)


def _skspatial_sphere(points: ArrayLike) -> tuple[np.ndarray, float]:
    from skspatial.objects import Sphere

    sphere = Sphere.best_fit(np.asarray(points, dtype=float))
    return np.asarray(sphere.point, dtype=float), float(sphere.radius)


def _skspatial_plane(points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(unit normal as returned, a point of the plane: the centroid)."""
    from skspatial.objects import Plane

    plane = Plane.best_fit(np.asarray(points, dtype=float))
    assert isinstance(plane, Plane)  # without return_error it returns the plane alone
    return np.asarray(plane.normal, dtype=float), np.asarray(plane.point, dtype=float)


RANSAC_SEED = 0
"""The seed of Python's :mod:`random` for every pyransac3d call (its only source of randomness)."""
RANSAC_ITERATIONS = 1000
"""pyransac3d's own default number of samples."""
RANSAC_THRESHOLD = math.inf
"""The inlier threshold given to pyransac3d: every point with a finite distance is an inlier."""


@contextlib.contextmanager
def seeded_random(seed: int = RANSAC_SEED) -> Iterator[None]:
    """Seed Python's :mod:`random` (which pyransac3d samples with) and restore its state afterwards, so
    that a run is deterministic and leaves no trace in the caller's random stream."""
    import random

    state = random.getstate()
    random.seed(seed)
    try:
        yield
    finally:
        random.setstate(state)


def ransac_run(shape: str, points: ArrayLike, iterations: int = RANSAC_ITERATIONS,
               log: list[dict] | None = None, stop_early: bool = True) -> Any:
    """One seeded pyransac3d fit of ``shape`` ('Circle', 'Sphere' or 'Plane') to (n, 3) ``points``, with
    every point an inlier (:data:`RANSAC_THRESHOLD`) and ``iterations`` samples (pyransac3d's default).

    With that threshold every sample whose model is finite makes every finite point an inlier, the most
    any sample can have; pyransac3d keeps the first sample with the most inliers (a later one must have
    strictly more). So the answer is the exact fit through the first minimal sample (3 points for a
    circle or a plane, 4 for a sphere) whose model is finite, not a least-squares fit of all the points,
    and ``stop_early`` (pyransac3d's callback stops the loop once a sample reaches every finite point)
    changes nothing but the time taken. ``log`` (a list) receives, for every sample drawn, its indices,
    its model and how many inliers it has."""
    import pyransac3d

    pts = np.asarray(points, dtype=float)
    finite = int(np.all(np.isfinite(pts), axis=-1).sum()) if pts.ndim == 2 else 0

    def record(state: Any) -> bool:
        if log is not None:
            log.append({"sample": tuple(int(i) for i in state["sample_indices"]), "model": state["model"],
                        "inliers": len(state["inliers"])})
        return stop_early and len(state["inliers"]) == finite > 0

    with seeded_random():
        return getattr(pyransac3d, shape)().fit(pts, thresh=RANSAC_THRESHOLD, maxIteration=iterations,
                                                 callback=record)


def _ransac_model(shape: str, model: Any) -> tuple[np.ndarray, Any]:
    """pyransac3d's model -> (centre, radius) or, for a plane, (unit normal, a point of the plane);
    ValueError for the empty model it returns when no sample gave one."""
    if shape == "Plane":
        eq = np.asarray(model["equation"] if isinstance(model, dict) else model, dtype=float)
        if eq.shape != (4,):
            raise ValueError("pyransac3d found no plane (empty model)")
        return eq[:3], -eq[3] * eq[:3]
    centre = np.asarray(model["center"], dtype=float)
    if centre.shape != (3,):
        raise ValueError(f"pyransac3d found no {shape.lower()} (empty model)")
    return centre, float(model["radius"])


def _ransac_answer(shape: str, out: Any) -> tuple[np.ndarray, Any]:
    if shape == "Plane":
        return _ransac_model(shape, {"equation": list(out.equation)})
    return _ransac_model(shape, {"center": list(out.center), "radius": out.radius})


def _ransac(shape: str) -> Callable[[ArrayLike], tuple[np.ndarray, Any]]:
    def fit(points: ArrayLike) -> tuple[np.ndarray, Any]:
        return _ransac_answer(shape, ransac_run(shape, points))

    return fit


@dataclass(frozen=True)
class Peer:
    """A library function and the (stage, variant) groups whose model it implements.

    ``kind`` says what the function takes and returns, and so how the harness maps it to the vectors
    (:func:`answer`): ``"circle"`` a 2D circle fit, (n, 2) points -> (centre (2,), radius), 3D vectors
    projected on their total-least-squares plane and the centre mapped back; ``"circle3d"`` a 3D circle,
    (n, 3) -> (centre (3,), radius), 2D vectors embedded in the plane z = 0 and the centre's z dropped;
    ``"sphere"`` (n, 3) -> (centre (3,), radius); ``"plane"`` (n, 3) -> (unit normal, a point of the
    plane), the normal signed by the vectors' plane-normal sign rule and ``offset = -normal . point``.
    ``ransac`` names the pyransac3d shape of a RANSAC peer (its verdicts are also judged over every sample
    it could have kept, :func:`sample_margins`); ``noise_free_only`` judges the peer on the noise-free
    valid vectors only (where every consistent fit must give the exact circle) and on every invalid one.
    """

    name: str
    library: str
    fit: Callable[[np.ndarray], tuple[np.ndarray, Any]]
    groups: tuple
    note: str
    kind: str = "circle"
    ransac: str = ""
    noise_free_only: bool = False


_FITS = lambda method: (("circle_fit_2d", method), ("circle_fit", method))  # noqa: E731
_NOISEFREE = ("noisefree6", "three")
_SPHERE = (("classical_circle", "sphere_center"),)
_PLANE = (("plane", "svd"),)
_RANSAC_CIRCLE = (("circle_fit_2d", "geometric"), ("circle_fit", "geometric"),
                  ("classical_circle", "circumcircle_first3"), ("classical_circle", "geometric_plane"))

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
         "fit must give the exact circle", noise_free_only=True),
    Peer("circle_fit.riemannSWFLa", "circle-fit", _circle_fit("riemannSWFLa"), _FITS("kasa"),
         "the Riemann-sphere fit (its own objective): judged, like kmh, on the noise-free vectors only",
         noise_free_only=True),
    Peer("skspatial Circle.best_fit", "scikit-spatial", _skspatial_circle,
         _FITS("kasa") + (("classical_circle", "kasa_plane"),),
         "Kasa fit by numpy.linalg.lstsq on the coordinates as given (not centred); 2D points only"),
    Peer("skspatial Sphere.best_fit", "scikit-spatial", _skspatial_sphere, _SPHERE,
         "linear sphere fit (eq. 2) by numpy.linalg.lstsq on the coordinates as given", kind="sphere"),
    Peer("skspatial Plane.best_fit", "scikit-spatial", _skspatial_plane, _PLANE,
         "total-least-squares plane by SVD of the centred points; its normal's sign is the SVD's", kind="plane"),
    Peer("pyransac3d Circle", "pyransac3d", _ransac("Circle"), _RANSAC_CIRCLE,
         "RANSAC, every point an inlier: the circle through the first 3-point sample", kind="circle3d",
         ransac="Circle"),
    Peer("pyransac3d Sphere", "pyransac3d", _ransac("Sphere"), _SPHERE,
         "RANSAC, every point an inlier: the sphere through the first 4-point sample", kind="sphere",
         ransac="Sphere"),
    Peer("pyransac3d Plane", "pyransac3d", _ransac("Plane"), _PLANE,
         "RANSAC, every point an inlier: the plane through the first 3-point sample", kind="plane",
         ransac="Plane"),
]
"""Every peer function checked, with the test groups it is judged on."""

KINDS = {
    "circle": ("(n, 2) points -> centre (2,), radius",
               "2D vectors as given; 3D vectors projected on their total-least-squares plane (origin at the "
               "centroid), the centre mapped back into 3D"),
    "circle3d": ("(n, 3) points -> centre (3,), radius (and an axis, not judged)",
                 "3D vectors as given; 2D vectors embedded in the plane z = 0, the centre's z dropped"),
    "sphere": ("(n, 3) points -> centre (3,), radius", "the sphere's centre and radius as the vector's fields"),
    "plane": ("(n, 3) points -> unit normal, a point of the plane",
              "normal signed by the vectors' plane-normal sign rule; offset = -normal . point"),
}
"""Peer kind -> (what the function takes and returns, how the harness maps it to the vector fields)."""


def mapping_rows() -> list[dict[str, str]]:
    """One row per peer: function, library, what it takes and returns, how it is mapped to the vector
    fields (:data:`KINDS`), the groups it is judged on and which."""
    return [{"function": p.name, "library": p.library, "takes -> returns": KINDS[p.kind][0],
             "mapped to the vectors": KINDS[p.kind][1],
             "judged on": ", ".join(f"{s}/{x}" for s, x in p.groups)
             + (" (noise-free valid vectors and every invalid one)" if p.noise_free_only else "")}
            for p in PEERS]


NON_FINITE = "non-finite answer (returned, not raised)"
"""The refusal the harness writes for a function that returns NaN or infinity instead of raising."""


def _points(vec: Mapping[str, Any]) -> np.ndarray:
    return np.asarray(vectors.decode_inputs(vec["inputs"])["points"], dtype=float)


def _inputs_2d(vec: Mapping[str, Any]) -> tuple[np.ndarray, Callable[[np.ndarray, float], dict[str, Any]]]:
    """2D points for the peer and a function mapping its 2D answer back to the vector's space."""
    arr = _points(vec)
    if vec["stage"] == "circle_fit_2d":
        return arr, lambda c, r: {"center": list(map(float, c)), "radius": r}
    if not np.all(np.isfinite(arr)):
        return arr[:, :2], lambda c, r: {"center": [float(c[0]), float(c[1]), 0.0], "radius": r}
    c0, e1, e2, uv = project_to_plane(arr)
    return uv, lambda c, r: {"center": (c0 + c[0] * e1 + c[1] * e2).tolist(), "radius": r}


def library_input(peer: Peer, vec: Mapping[str, Any]) -> np.ndarray:
    """The points ``peer``'s function is given for vector ``vec`` (see :class:`Peer` for each kind)."""
    if peer.kind == "circle":
        return _inputs_2d(vec)[0]
    pts = _points(vec)
    if peer.kind == "circle3d" and pts.ndim == 2 and pts.shape[1] == 2:
        return np.hstack([pts, np.zeros((len(pts), 1))])
    return pts


def to_entry(peer: Peer, vec: Mapping[str, Any], out: tuple[np.ndarray, Any]) -> dict[str, Any]:
    """The results entry (the vector's output fields) of ``peer``'s answer ``out`` to ``vec``.

    Raises
    ------
    ValueError
        If the answer is not finite (:data:`NON_FINITE`): such an answer counts as a refusal.
    """
    first, second = np.asarray(out[0], dtype=float), np.asarray(out[1], dtype=float)
    if not (np.all(np.isfinite(first)) and np.all(np.isfinite(second))):
        raise ValueError(NON_FINITE)
    if peer.kind == "circle":
        return _inputs_2d(vec)[1](first, float(second))
    if peer.kind == "plane":
        pts = _points(vec)
        normal = orient(first / np.linalg.norm(first), pts) if np.all(np.isfinite(pts)) else first
        return {"normal": normal.tolist(), "offset": float(-normal @ second)}
    centre = first[:2] if peer.kind == "circle3d" and vec["stage"] == "circle_fit_2d" else first
    return {"center": centre.tolist(), "radius": float(second)}


def answer(peer: Peer, vec: Mapping[str, Any]) -> dict[str, Any]:
    """``peer``'s results entry for ``vec``: its output fields, or ``{"error": ...}`` when the function
    raises (any exception is its refusal) or returns a non-finite answer."""
    try:
        return to_entry(peer, vec, peer.fit(library_input(peer, vec)))
    except Exception as exc:  # noqa: BLE001 - any exception of a library is its refusal
        return {"error": f"{type(exc).__name__}: {exc}"[:200]}


def _selected(peer: Peer, vecs: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    out = [v for v in vecs if (v["stage"], v["variant"]) in peer.groups]
    if peer.noise_free_only:
        out = [v for v in out if v["result"] != "valid" or v["id"].split("-")[1] in _NOISEFREE]
    return out


def _judge(vec: dict, entry: dict[str, Any], where: str) -> check.Outcome:
    leaves = check.results_from_dict({"results": {vec["id"]: entry}}, [vec], where)
    return check.compare([vec], leaves, ids={vec["id"]})[0]


def sample_margins(peer: Peer, doc: dict, vecs: list[dict]) -> dict[str, dict[str, int]]:
    """For a RANSAC peer: ``{vector id: margin counts}`` over every sample it can draw and keep.

    pyransac3d draws an ordered sample of k distinct points (k = 3 for a circle or a plane, 4 for a
    sphere; the order matters to its formulas). Each ordered k-tuple of the vector's points is given to
    the library alone for one iteration: its own sampling permutes the k points by a fixed permutation
    (the seed is fixed), so over all k! orders of a subset it computes the model of every ordered
    sample of it. A sample whose model is finite is one a run on all the points may keep
    (:func:`ransac_run`: with every point an inlier, the first finite sample is kept), and another seed
    keeps another of them. So a verdict holds for every seed only when these counts have one kind,
    clear pass or clear fail. Empty counts: no sample gives a model, and the function refuses the
    vector whatever the seed. Empty for a peer that is not RANSAC."""
    if not peer.ransac:
        return {}
    k = 4 if peer.ransac == "Sphere" else 3
    by_id = {v["id"]: v for v in vecs}
    chosen = {v["id"] for v in _selected(peer, vecs)}
    out: dict[str, dict[str, int]] = {}
    with np.errstate(all="ignore"):
        for vec in doc["vectors"]:
            if vec["id"] not in chosen:
                continue
            pts = library_input(peer, vec)
            kinds = []
            for order in itertools.permutations(range(len(pts)), k):
                try:
                    fitted = ransac_run(peer.ransac, pts[list(order)], iterations=1)
                    entry = to_entry(peer, vec, _ransac_answer(peer.ransac, fitted))
                except ValueError:
                    continue  # no finite model from this sample: never kept
                kinds.append(outcome_margin(_judge(by_id[vec["id"]], entry, f"{peer.name} samples")))
            out[vec["id"]] = {m: kinds.count(m) for m in MARGINS if kinds.count(m)}
    return out


def sample_orders(shape: str, points: ArrayLike) -> list[tuple[np.ndarray, Any] | None]:
    """pyransac3d's model of ``shape`` through exactly the given k points, for each of their k! orders
    (one iteration each, see :func:`sample_margins`): (centre, radius) or (normal, point), ``None``
    where that order gives no finite model."""
    pts = np.asarray(points, dtype=float)
    out: list[tuple[np.ndarray, Any] | None] = []
    with np.errstate(all="ignore"):
        for order in itertools.permutations(range(len(pts))):
            try:
                model = _ransac_answer(shape, ransac_run(shape, pts[list(order)], iterations=1))
                finite = np.all(np.isfinite(model[0])) and np.all(np.isfinite(model[1]))
                out.append(model if finite else None)
            except ValueError:
                out.append(None)
    return out


def run_peer(peer: Peer, doc: dict, vecs: list[dict]) -> tuple[list[check.Outcome], str, dict, dict]:
    """``(outcomes, stderr text, results, sample margins)`` of one peer on its vectors (``doc``: the
    vector file, ``vecs``: :func:`rotref.check.load_vectors` of it; sample margins:
    :func:`sample_margins`, empty unless the peer is RANSAC)."""
    chosen = {v["id"] for v in _selected(peer, vecs)}
    results: dict[str, dict] = {}
    noise: list[str] = []
    with captured_stderr(noise), np.errstate(all="ignore"):
        for vec in doc["vectors"]:
            if vec["id"] in chosen:
                results[vec["id"]] = answer(peer, vec)
        samples = sample_margins(peer, doc, vecs)
    leaves = check.results_from_dict({"results": results}, vecs, f"{peer.name} results")
    outcomes = check.compare(vecs, leaves, ids=chosen)
    return [o for o in outcomes if o.selected], "".join(noise), results, samples


def run_all(doc: dict, vecs: list[dict]) -> dict:
    """``{peer name: (outcomes, stderr text, results, sample margins)}`` for every peer of :data:`PEERS`."""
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


def outcome_margin(outcome: check.Outcome, spread: Mapping[str, int] | None = None) -> str:
    """:func:`margin_verdict` of one checker outcome.

    Parameters
    ----------
    outcome : rotref.check.Outcome
        A verdict of :func:`rotref.check.compare` (status ``pass``, ``fail`` or ``missing``).
    spread : mapping, optional
        For a RANSAC peer, the margin counts over every sample it could have kept
        (:func:`sample_margins`). When they hold another kind than the outcome's, another seed could
        give another verdict: the outcome is then ``borderline`` whatever its ratio.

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
        kind = "clear pass" if outcome.status == "pass" else "clear fail"
    else:
        kind = margin_verdict(outcome.ratio)
    if spread and set(spread) != {kind}:
        return "borderline"
    return kind


def margin_counts(outcomes: Iterable[check.Outcome], samples: Mapping[str, Mapping[str, int]] | None = None
                  ) -> dict[str, int]:
    """How many of ``outcomes`` (checker outcomes) are of each kind of :data:`MARGINS`.

    Parameters
    ----------
    outcomes : iterable of rotref.check.Outcome
        Judged outcomes (none skipped).
    samples : mapping, optional
        A RANSAC peer's :func:`sample_margins` (see :func:`outcome_margin`).

    Returns
    -------
    dict
        ``{"clear pass": int, "borderline": int, "clear fail": int}``.
    """
    kinds = [outcome_margin(o, (samples or {}).get(o.id)) for o in outcomes]
    return {m: kinds.count(m) for m in MARGINS}


PLATFORM_DEPENDENT = {
    ("circle_fit.riemannSWFLa", "circle_fit-collinear-kasa"):
        "answers collinear points with finite numbers under OpenBLAS's Haswell kernel and with NaN (which "
        "the harness turns into a refusal) under Prescott: its verdict follows the BLAS kernel, not the library",
}
"""Verdicts seen to change with the BLAS kernel (``OPENBLAS_CORETYPE``), ``{(peer, vector id): why}``:
shown in the chapter, never compared with :data:`EXPECTED` (as borderline ones are not)."""


def record_mismatches(runs: dict) -> list[str]:
    """The verdicts decided with margin that differ from :data:`EXPECTED`.

    Parameters
    ----------
    runs : dict
        :func:`run_all`'s ``{peer name: (outcomes, stderr text, results, sample margins)}``.

    Returns
    -------
    list of str
        One line per disagreement ("peer: vector is a clear pass, recorded failing", or a peer that
        has no record, or a recorded vector the peer was not judged on); empty when every clear pass
        and every clear fail agrees with the record. Borderline verdicts (near the tolerance, or for
        a RANSAC peer depending on the seed) are never compared.
    """
    out = [f"{name}: no recorded verdicts" for name in runs if name not in EXPECTED]
    out += [f"{name}: recorded, but not run" for name in EXPECTED if name not in runs]
    for name, (outcomes, *rest) in runs.items():
        samples = rest[2] if len(rest) > 2 else {}
        failing = set(EXPECTED.get(name, ()))
        judged = {o.id for o in outcomes}
        out += [f"{name}: {vid} is recorded failing but was not judged" for vid in sorted(failing - judged)]
        for o in outcomes:
            if (name, o.id) in PLATFORM_DEPENDENT:
                continue
            kind = outcome_margin(o, samples.get(o.id))
            if kind == "clear pass" and o.id in failing:
                out.append(f"{name}: {o.id} is a clear pass (error / tolerance {o.ratio:.3g}), recorded failing")
            elif kind == "clear fail" and o.id not in failing:
                out.append(f"{name}: {o.id} is a clear fail ({o.detail[:80]}), recorded passing")
    return out


REASONS = {
    "objective": "minimises another objective (the Kasa fit, judged as the geometric one)",
    "three": "raises an exception on exactly three points",
    "degenerate": "accepts degenerate input (repeated, collinear, coplanar or too few points)",
    "origin": "its result depends on where the origin is (data centred at the origin)",
    "stopping": "its iteration stops too early (a loose stopping rule): its objective is higher",
    "flat": "off by a few tolerances where the objective is flat: equal to the certified one to rounding",
    "radius": "its radius is off: Taubin's formula sqrt(xc^2 + yc^2 + mean z) with the Hyper centre",
    "minimal": "RANSAC: the exact fit through a minimal sample of the points, not least squares over all",
    "accuracy": "the exact fit through the only sample there is, but inaccurate: its determinant formula "
                "on uncentred coordinates loses the digits an ill-conditioned input needs",
}
"""Why a peer fails a vector (the kinds of :func:`reason`)."""


def reason(peer: Peer, outcome: check.Outcome, n_points: int | None = None) -> str:
    """Why ``peer`` failed ``outcome`` (one of :data:`REASONS`), from the checker's verdict
    (``n_points``: how many points the vector has, needed for a RANSAC peer)."""
    if outcome.detail.startswith("accepted an invalid input"):
        return REASONS["degenerate"]
    if outcome.detail.startswith("refused a valid input") and "IndexError" in outcome.detail:
        return REASONS["three"]
    if peer.ransac and n_points is not None:
        return REASONS["accuracy" if n_points == (4 if peer.ransac == "Sphere" else 3) else "minimal"]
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


def _n_points(vecs: Iterable[dict]) -> dict[str, int]:
    return {v["id"]: len(v["inputs"]["points"]) for v in vecs if "points" in v.get("inputs", {})}


def failure_rows(runs: dict, doc: dict) -> list[dict[str, Any]]:
    """One row per failing vector of every peer: function, vector, reason (:func:`reason`), margin
    (:func:`outcome_margin`, with the RANSAC sample spread), worst error / tolerance and the objective
    against the certified one (:func:`objective_relation`).

    Parameters
    ----------
    runs : dict
        :func:`run_all`'s result.
    doc : dict
        The vector file (its ``vectors`` list gives each vector's number of points).
    """
    count = _n_points(doc["vectors"])
    return [{"function": p.name, "vector": o.id, "reason": reason(p, o, count.get(o.id)),
             "margin": outcome_margin(o, runs[p.name][3].get(o.id)),
             "worst error / tolerance": "-" if o.ratio != o.ratio else f"{o.ratio:.3g}",
             "objective vs certified": objective_relation(o)}
            for p in PEERS for o in runs[p.name][0] if o.status == "fail"]


def failing_ids(runs: dict) -> dict[str, list[str]]:
    """``{peer name: sorted ids of the vectors it failed}``: what :data:`EXPECTED` records, for
    re-recording it after a change of the vector file or of a pinned version."""
    return {name: sorted(o.id for o in run[0] if o.status == "fail") for name, run in runs.items()}


def worst_pass(outcomes: Iterable[check.Outcome]) -> tuple[str, float]:
    """``(vector id, worst error / tolerance)`` of the passing outcome closest to its tolerance
    (``("", nan)`` when none compared a number)."""
    scored = [(o.ratio, o.id) for o in outcomes if o.status == "pass" and not math.isnan(o.ratio)]
    if not scored:
        return "", math.nan
    ratio, vid = max(scored)
    return vid, float(ratio)


def seed_dependent(runs: dict) -> list[tuple[str, str]]:
    """``(peer name, vector id)`` of every RANSAC verdict that another seed could change: the samples
    the peer could keep (:func:`sample_margins`) give more than one kind of verdict."""
    return [(p.name, o.id) for p in PEERS if p.ransac for o in runs[p.name][0]
            if len(runs[p.name][3].get(o.id) or {}) > 1]


def borderline_rows(runs: dict) -> list[dict[str, Any]]:
    """One row per borderline verdict (:func:`outcome_margin`): function, vector, the verdict on this
    run, worst error / tolerance and why it is borderline (an error near the tolerance, or a RANSAC
    verdict that depends on the seed, with the spread over the samples)."""
    rows = []
    for p in PEERS:
        outcomes, _, _, samples = runs[p.name]
        for o in outcomes:
            spread = samples.get(o.id)
            if outcome_margin(o, spread) != "borderline":
                continue
            why = "error near the tolerance"
            if spread and len(spread) > 1:
                why = ("depends on the seed: " + ", ".join(f"{n} {kind}" for kind, n in spread.items())
                       + f" of {sum(spread.values())} samples")
            rows.append({"function": p.name, "vector": o.id, "verdict on this run": o.status,
                         "worst error / tolerance": float(o.ratio), "why borderline": why})
    return rows


def reaction(entry: Mapping[str, Any]) -> str:
    """How a function met an input, from its results entry: ``"raised <exception>"``, ``"returned NaN or
    inf"`` (the harness counts it as a refusal, :data:`NON_FINITE`), ``"returned an empty model"``
    (pyransac3d's way of saying no sample gave one) or ``"answered"``."""
    error = entry.get("error")
    if error is None:
        return "answered"
    if NON_FINITE in error:
        return "returned NaN or inf"
    if "empty model" in error:
        return "returned an empty model"
    return "raised " + error.split(":", 1)[0]


DEGENERATE_FLAGS = ("TooFewPoints", "RepeatedPoints", "CollinearPoints", "CoplanarPoints", "NonFinite")
"""The flags of the invalid vectors the peers meet, in the order the degenerate-input table shows them."""


def degenerate_rows(runs: dict, doc: dict) -> list[dict[str, str]]:
    """One row per peer function (the first row of a function judged twice): how it met each kind of
    invalid input (:data:`DEGENERATE_FLAGS`), as :func:`reaction` names it; kinds met in several
    vectors that it met differently are joined with " / "; ``-`` where it met none."""
    flags = {v["id"]: v.get("flags", []) for v in doc["vectors"] if v.get("result") == "invalid"}
    rows, seen = [], set()
    for p in PEERS:
        key = (p.library, p.fit)
        if key in seen:
            continue
        seen.add(key)
        results = runs[p.name][2]
        row = {"function": p.name}
        for flag in DEGENERATE_FLAGS:
            met = sorted({reaction(results[vid]) for vid in results if flag in flags.get(vid, ())})
            row[flag] = " / ".join(met) if met else "-"
        rows.append(row)
    return rows


def sign_agreement(peer: Peer, doc: dict, vecs: list[dict]) -> tuple[int, int]:
    """For a plane peer: ``(how many, of how many)`` valid vectors its normal, as returned, already
    satisfies the vectors' plane-normal sign rule. The harness applies the rule (:func:`to_entry`);
    without it, every other vector would fail on the sign alone. The count depends on the SVD's
    LAPACK kernel (scikit-spatial) or the sample's point order (pyransac3d): shown, never asserted."""
    ids = {v["id"] for v in _selected(peer, vecs) if v["result"] == "valid"}
    agree = total = 0
    with np.errstate(all="ignore"):
        for vec in doc["vectors"]:
            if vec["id"] not in ids:
                continue
            normal = np.asarray(peer.fit(library_input(peer, vec))[0], dtype=float)
            total += 1
            agree += bool(orient(normal, _points(vec)) @ normal > 0)
    return agree, total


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


def centred(fit: Callable[[np.ndarray], tuple[np.ndarray, Any]], points: ArrayLike) -> tuple[np.ndarray, Any]:
    """``fit`` (a centre-and-radius function) on ``points`` moved so that their centroid is at the origin,
    its centre moved back: what the function gives when the caller centres the data for it."""
    pts = np.asarray(points, dtype=float)
    shift = pts.mean(axis=0)
    centre, radius = fit(pts - shift)
    return np.asarray(centre, dtype=float) + shift, radius


def versions() -> dict:
    """The installed version of each library checked (pinned in ``environment.txt``)."""
    from importlib.metadata import version

    return {name: version(name) for name in ("scikit-image", "circle-fit", "scikit-spatial", "pyransac3d")}


EXPECTED = {  # seen with scikit-image 0.26.0, circle-fit 0.2.1, scikit-spatial 10.0.0, pyransac3d 0.7.0
    "skimage CircleModel.from_estimate": [
    ],
    "skimage CircleModel vs geometric": [
        "circle_fit-average-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit_2d-average-geometric",
        "circle_fit_2d-higher-geometric",
        "circle_fit_2d-lower-geometric",
    ],
    "circle_fit.standardLSQ": [
        "circle_fit-average-geometric",
        "circle_fit-collinear-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit-noisefree6-geometric",
        "circle_fit-repeated-geometric",
        "circle_fit-three-geometric",
        "circle_fit-too-few-distinct-geometric",
        "circle_fit_2d-collinear-geometric",
        "circle_fit_2d-too-few-geometric",
    ],
    "circle_fit.prattSVD": [
        "circle_fit-three-pratt",
        "circle_fit_2d-three-pratt",
    ],
    "circle_fit.taubinSVD": [
    ],
    "circle_fit.hyperSVD": [
        "circle_fit-three-hyper",
        "circle_fit_2d-three-hyper",
    ],
    "circle_fit.hyperLSQ": [
        "circle_fit-average-hyper",
        "circle_fit-higher-hyper",
        "circle_fit-lower-hyper",
        "circle_fit-too-few-distinct-hyper",
        "circle_fit_2d-average-hyper",
        "circle_fit_2d-higher-hyper",
        "circle_fit_2d-lower-hyper",
    ],
    "circle_fit.least_squares_circle": [
        "circle_fit-average-geometric",
        "circle_fit-collinear-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit-noisefree6-geometric",
        "circle_fit-repeated-geometric",
        "circle_fit-three-geometric",
        "circle_fit-too-few-distinct-geometric",
        "circle_fit_2d-collinear-geometric",
        "circle_fit_2d-too-few-geometric",
    ],
    "circle_fit.lm (defaults)": [
        "circle_fit-average-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit-too-few-distinct-geometric",
        "circle_fit_2d-average-geometric",
        "circle_fit_2d-higher-geometric",
        "circle_fit_2d-lower-geometric",
    ],
    "circle_fit.lm (epsilon 1e-15)": [
        "circle_fit-too-few-distinct-geometric",
    ],
    "circle_fit.kmh": [
        "circle_fit-noisefree6-kasa",
        "circle_fit-repeated-kasa",
        "circle_fit-three-kasa",
        "circle_fit-too-few-distinct-kasa",
        "circle_fit_2d-collinear-kasa",
        "circle_fit_2d-noisefree6-kasa",
        "circle_fit_2d-repeated-kasa",
        "circle_fit_2d-three-kasa",
        "circle_fit_2d-too-few-kasa",
    ],
    "circle_fit.riemannSWFLa": [
        "circle_fit-collinear-kasa",
        "circle_fit-too-few-distinct-kasa",
        "circle_fit_2d-collinear-kasa",
    ],
    "skspatial Circle.best_fit": [
    ],
    "skspatial Sphere.best_fit": [
    ],
    "skspatial Plane.best_fit": [
        "plane-too-few-svd",
    ],
    "pyransac3d Circle": [
        "circle_fit-average-geometric",
        "circle_fit-higher-geometric",
        "circle_fit-lower-geometric",
        "circle_fit-nan-geometric",
        "circle_fit_2d-average-geometric",
        "circle_fit_2d-higher-geometric",
        "circle_fit_2d-lower-geometric",
        "classical_circle-arc10-geometric_plane",
        "classical_circle-arc4-geometric_plane",
        "classical_circle-arc5-geometric_plane",
        "classical_circle-arc6-geometric_plane",
        "classical_circle-arc7-geometric_plane",
        "classical_circle-arc8-geometric_plane",
        "classical_circle-arc9-geometric_plane",
        "classical_circle-nan-geometric_plane",
        "classical_circle-paper-engineering-circumcircle_first3",
        "classical_circle-paper-engineering-geometric_plane",
        "classical_circle-paper-verification-circumcircle_first3",
        "classical_circle-paper-verification-geometric_plane",
        "classical_circle-repeated-geometric_plane",
    ],
    "pyransac3d Sphere": [
        "classical_circle-coplanar-sphere_center",
        "classical_circle-nearly-coplanar-sphere_center",
    ],
    "pyransac3d Plane": [
        "plane-nan-svd",
        "plane-offset-arc6-svd",
        "plane-paper-engineering-svd",
        "plane-paper-verification-svd",
        "plane-repeated-svd",
    ],
}
"""Peer name -> the ids of the vectors it was seen failing with the pinned versions. Only the verdicts
decided with margin are compared with it (:func:`record_mismatches`); a borderline one is listed as it
came out when the record was made."""

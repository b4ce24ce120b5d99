"""One home per fit: each circle fit's functional model, objective, residuals and code, stated once.

Every fit lives in one module, batch-first (``points`` of shape ``(..., n, 3)``, mm), with its model
text (``MODELS``, imported by :mod:`rotref.spec` for the vectors and the book, and by
:mod:`rotref.highprec` for its docstring) and, where it has one, its objective:

========================================  ===============================================================
module                                    fits
========================================  ===============================================================
:mod:`rotref.fits.frame`                  the shared core (plane frame, degeneracy verdicts) and the
                                          boundary (validation once; :data:`REASONS`; strict/flagging)
:mod:`rotref.fits.plane`                  the plane of eq. 1 (``svd``, ``eq1``), plane coordinates
:mod:`rotref.fits.circumcircle`           the circle through three points (``paper_classical``)
:mod:`rotref.fits.sphere`                 the sphere of eq. 2 and its cut with the plane
                                          (``paper_sphere_plane``)
:mod:`rotref.fits.inplane`                Kasa, Pratt, Taubin, Hyper, geometric least squares in the plane
:mod:`rotref.fits.bisector`               bisectors (eq. 3), meeting point (eqs. 4, 8), radius (eqs. 5-7)
:mod:`rotref.fits.classical`              the classical fit's readings (names over the kernels above)
:mod:`rotref.fits.equal_weight`           the equal-weight method's readings (``paper_equal_weight``)
========================================  ===============================================================

Each fit has two faces over the same kernel: a **strict** one (the reference API, re-exported by
:mod:`rotref.circle`; raises ``ValueError`` naming the reason) and a **flagging** one (the batch API,
re-exported by :mod:`rotref.estimators`; returns ``(centres, radii, reasons)`` with a reason of
:data:`REASONS` per member and never fails the batch). Inputs are validated once, at the face.

Adding an estimator: its kernel and faces in the module of its kind (or a new module here), with its
``MODELS`` entry; then its key in :data:`ESTIMATORS` below. That is all the batch API, the benchmark
(:mod:`rotref.bench`) and the Monte Carlo study (:mod:`rotref.crb`, :mod:`rotref.study`) need. Test
vectors for it (optional) also need an independent implementation in :mod:`rotref.highprec` and the
oracle's variant lists.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from rotref.fits import bisector, circumcircle, classical, equal_weight, frame, inplane, plane, sphere
from rotref.fits.circumcircle import paper_classical
from rotref.fits.equal_weight import paper_equal_weight, paper_equal_weight_eq6
from rotref.fits.frame import REASONS
from rotref.fits.inplane import geometric, hyper, kasa, objective, pratt, taubin
from rotref.fits.sphere import paper_sphere_plane

__all__ = ["ESTIMATORS", "PAPER_ESTIMATORS", "REASONS", "MODELS", "Estimator", "objective", "models_text",
           "bisector", "circumcircle",
           "classical", "equal_weight", "frame", "inplane", "plane", "sphere"]

Estimator = Callable[[np.ndarray], "tuple[np.ndarray, np.ndarray, np.ndarray]"]
"""A flagging face: ``f(points (batch, n, 3)) -> (centres (batch, 3), radii (batch,), reasons (batch,))``."""

ESTIMATORS: dict[str, Estimator] = {
    "paper_classical": paper_classical,
    "paper_sphere_plane": paper_sphere_plane,
    "paper_equal_weight": paper_equal_weight,
    "paper_equal_weight_eq6": paper_equal_weight_eq6,
    "kasa": kasa,
    "pratt": pratt,
    "taubin": taubin,
    "hyper": hyper,
    "geometric": geometric,
}
"""Name -> flagging face (the batch estimators)."""

PAPER_ESTIMATORS = ("paper_classical", "paper_sphere_plane", "paper_equal_weight", "paper_equal_weight_eq6")
"""The keys of :data:`ESTIMATORS` that implement the paper's own constructions."""

MODELS: dict[str, dict[str, dict]] = {
    "plane": plane.MODELS,
    "classical_circle": classical.MODELS,
    "bisectors": bisector.BISECTOR_MODELS,
    "meeting_point": bisector.MEETING_MODELS,
    "weighted_radius": bisector.RADIUS_MODELS,
    "equal_weight": equal_weight.MODELS,
    "circle_fit": inplane.MODELS,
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

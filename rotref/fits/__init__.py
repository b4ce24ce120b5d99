"""One home per fit: each circle fit's functional model, objective, residuals and code, stated once.

Every fit lives in one module, batch-first (``points`` of shape ``(..., n, 3)``, mm), whose docstring
states its functional model, objective and residuals; the texts the oracle carries are in
:mod:`rotref.fits.models` (no NumPy; imported by :mod:`rotref.spec` for the vectors and the book,
and by :mod:`rotref.highprec` for its docstring), the objectives in :func:`rotref.fits.inplane.objective`
(imported by the checker):

========================================  ===============================================================
module                                    fits
========================================  ===============================================================
:mod:`rotref.fits.models`                 the model texts of every fit below (no NumPy)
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

Adding an estimator touches two files: its kernel and faces in the module of its kind (or a new
module here), and one line in the registry ``_ESTIMATORS`` below (read as :data:`ESTIMATORS`). That
is all the batch API, the benchmark (:mod:`rotref.bench`) and the Monte Carlo study
(:mod:`rotref.crb`, :mod:`rotref.study`) need. Giving it test vectors (optional) adds its text to
:mod:`rotref.fits.models` (the specification then lists it) and an independent implementation in
:mod:`rotref.highprec`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any, Callable

from rotref.fits.models import MODELS, REASONS, models_text

if TYPE_CHECKING:
    import numpy as np

__all__ = ["ESTIMATORS", "PAPER_ESTIMATORS", "REASONS", "MODELS", "Estimator", "objective", "models_text",
           "bisector", "circumcircle", "classical", "equal_weight", "frame", "inplane", "models", "plane", "sphere"]

_SUBMODULES = ("bisector", "circumcircle", "classical", "equal_weight", "frame", "inplane", "models", "plane",
               "sphere")

Estimator = Callable[["np.ndarray"], "tuple[np.ndarray, np.ndarray, np.ndarray]"]
"""A flagging face: ``f(points (batch, n, 3)) -> (centres (batch, 3), radii (batch,), reasons (batch,))``."""

PAPER_ESTIMATORS = ("paper_classical", "paper_sphere_plane", "paper_equal_weight", "paper_equal_weight_eq6")
"""The keys of :data:`ESTIMATORS` that implement the paper's own constructions."""

_ESTIMATORS = {
    "paper_classical": ("circumcircle", "paper_classical"),
    "paper_sphere_plane": ("sphere", "paper_sphere_plane"),
    "paper_equal_weight": ("equal_weight", "paper_equal_weight"),
    "paper_equal_weight_eq6": ("equal_weight", "paper_equal_weight_eq6"),
    "kasa": ("inplane", "kasa"),
    "pratt": ("inplane", "pratt"),
    "taubin": ("inplane", "taubin"),
    "hyper": ("inplane", "hyper"),
    "geometric": ("inplane", "geometric"),
}
"""The registry of the batch estimators: name -> (module of :mod:`rotref.fits`, flagging face). Adding
an estimator adds one line here."""


def __getattr__(name: str) -> Any:
    """The float code is imported on first use (the model texts of :mod:`rotref.fits.models` need no
    NumPy, so that the oracle's :mod:`rotref.spec` and :mod:`rotref.highprec` import them alone)."""
    if name in _SUBMODULES:
        return importlib.import_module(f"rotref.fits.{name}")
    if name == "ESTIMATORS":
        table = {key: getattr(importlib.import_module(f"rotref.fits.{mod}"), fn)
                 for key, (mod, fn) in _ESTIMATORS.items()}
        globals()["ESTIMATORS"] = table
        return table
    if name == "objective":
        return importlib.import_module("rotref.fits.inplane").objective
    raise AttributeError(f"module 'rotref.fits' has no attribute {name!r}")

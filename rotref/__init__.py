"""rotref: reproduction and reference implementation of Lu et al., IEEE Access 9 (2021).

The paper estimates the centre and radius of a circular section (a crane's slewing ring) from a few
photogrammetric 3D points: a classical space-circle fit (Section II-B, eqs. 1-2), the least-squares
meeting point of the chords' perpendicular bisectors ("equal weight", eqs. 3-7), and bisectors weighted
by a lens-distortion model and iterated ("weighted", eqs. 8-16).

Importing :mod:`rotref` loads numpy (and pandas for :mod:`rotref.paper`) only; SymPy is used by
:mod:`rotref.symbolic` and :mod:`rotref.codegen` alone.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"

"""Shared records of the symbolic core: one :class:`Equation` per paper equation, one
:class:`GeneratedFunction` per function that :mod:`rotref.codegen` writes into ``rotref/_generated.py``.

Everything here is SymPy-side; the runtime never imports this package.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import sympy as sp

__all__ = ["VERDICTS", "Finding", "Equation", "GeneratedFunction", "fmt", "fmt_vec", "cross", "factor"]

VERDICTS = ("identical", "equivalent", "differs", "unreadable")


def factor(expr: sp.Expr) -> sp.Expr:
    """``sympy.factor`` with SymPy's random source seeded (0) for the call and restored after.

    SymPy factors multivariate polynomials by Wang's algorithm, which draws random evaluation points
    from ``sympy.core.random.rng``, seeded from the system at import. Its result is unique, but its time
    is not: with an unlucky draw the factorisation of eqs. 12-13's leading term ran for over 7 minutes
    instead of 0.12 s in one test worker. A fixed seed makes the time the same in every process.
    """
    from sympy.core import random as sympy_random

    state = sympy_random.rng.getstate()
    sympy_random.seed(0)
    try:
        return sp.factor(expr)
    finally:
        sympy_random.rng.setstate(state)


@dataclass(frozen=True)
class Finding:
    """One equation-level inconsistency (a row of ``data/inconsistencies/equations.csv``).

    ``key`` is a stable short name; the ``E..`` id is assigned in registry order.
    ``test`` is the pytest node id that asserts the finding.
    """

    key: str
    where: str
    kind: str
    severity: int
    finding: str
    evidence: str
    test: str


@dataclass
class Equation:
    """Printed reading, derived form and verdict of one numbered equation of the paper.

    Attributes
    ----------
    eq, name : equation number (1-16) and a short name.
    printed : SymPy object (expression, Matrix, Eq, Relational or tuple of them) as the print reads.
    derived : SymPy object derived from first principles.
    verdict : one of ``identical | equivalent | differs | unreadable``.
    printed_reading, derived_summary, counterexample, notes : prose for the records (own words).
    garbled : the parts of the print that cannot be taken literally.
    findings : equation-level inconsistencies found while deriving.
    values : named numbers computed by the derivation (used by tests and the notebook).
    """

    eq: int
    name: str
    printed: object
    derived: object
    verdict: str
    printed_reading: str
    derived_summary: str
    counterexample: str
    notes: str = ""
    garbled: tuple = ()
    findings: list = field(default_factory=list)
    values: dict = field(default_factory=dict)
    printed_latex: str | None = None
    derived_latex: str | None = None

    def __post_init__(self) -> None:

        if self.verdict not in VERDICTS:
            raise ValueError(f"eq {self.eq}: verdict {self.verdict!r} not in {VERDICTS}")

    def latex(self, which: str) -> str:
        """LaTeX of the printed (``which='printed'``) or derived form."""
        override = self.printed_latex if which == "printed" else self.derived_latex
        if override is not None:
            return override
        obj = self.printed if which == "printed" else self.derived
        if isinstance(obj, (tuple, list)):
            return r",\quad ".join(sp.latex(o) for o in obj)
        return sp.latex(obj)


@dataclass(frozen=True)
class GeneratedFunction:
    """Specification of one generated numpy function.

    ``outputs`` is a list of SymPy expressions; ``kind`` is ``"scalar"`` (one array), ``"tuple"``
    (a tuple of arrays) or ``"array"`` (stacked into trailing axes of shape ``shape``, row-major).
    """

    name: str
    args: tuple
    outputs: tuple
    kind: str
    doc: str
    equation: str
    module: str
    shape: tuple = ()
    returns: str = ""


def fmt(x: float | sp.Basic, digits: int = 6) -> str:
    """Deterministic short decimal text of a number (SymPy, mpmath or float)."""
    v = float(sp.N(x, 30)) if isinstance(x, sp.Basic) else float(x)
    if v == 0.0:
        return "0"
    return f"{v:.{digits}g}"


def fmt_vec(xs: Iterable[float | sp.Basic], digits: int = 6) -> str:
    return "(" + ", ".join(fmt(x, digits) for x in xs) + ")"


def cross(u: Sequence[sp.Expr] | sp.Matrix, v: Sequence[sp.Expr] | sp.Matrix) -> sp.Matrix:
    """Cross product of two 3-sequences of SymPy expressions, as a 3x1 Matrix."""
    return sp.Matrix(u).cross(sp.Matrix(v))

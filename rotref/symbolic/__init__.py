"""Symbolic core of rotref: equations 1-16 of Lu et al. (2021), Section II, derived in SymPy.

For every equation the registry holds the printed reading (garbled parts named), the form derived
from first principles and a verdict (identical | equivalent | differs | unreadable) with a concrete
counterexample; see :func:`equation` and :func:`equations`. :func:`codegen_specs` lists the derived
expressions that :mod:`rotref.codegen` turns into ``rotref/_generated.py``.

``python -m rotref.symbolic --write-verdicts`` writes ``data/equations.csv`` and
``data/inconsistencies/equations.csv`` from the derivations; ``--check`` exits 1 if they are out of step.

This package imports SymPy; the runtime (``import rotref``) never imports it.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

from . import bisector, camera, distance, distortion, eq14, plane, sphere, weights
from ._core import VERDICTS, Equation, Finding, GeneratedFunction

#: equation number -> builder of its :class:`Equation` record
REGISTRY = {
    1: plane.equation,
    2: sphere.equation,
    3: bisector.equation,
    4: distance.equation_4,
    5: distance.equation_5,
    6: weights.equation_6,
    7: weights.equation_7,
    8: distance.equation_8,
    9: camera.equation,
    10: lambda: distortion.equation_10_11(10),
    11: lambda: distortion.equation_10_11(11),
    12: lambda: distortion.equation_12_13(12),
    13: lambda: distortion.equation_12_13(13),
    14: eq14.equation,
    15: weights.equation_15,
    16: distance.equation_16,
}

ROOT = Path(__file__).resolve().parents[2]
EQUATIONS_CSV = ROOT / "data" / "equations.csv"
INCONSISTENCIES_CSV = ROOT / "data" / "inconsistencies" / "equations.csv"
EQUATION_COLUMNS = ["eq", "name", "verdict", "printed_reading", "derived_summary", "counterexample", "notes"]
INCONSISTENCY_COLUMNS = ["id", "where", "kind", "severity", "finding", "evidence", "test"]


@lru_cache(maxsize=None)
def equation(n: int) -> Equation:
    """The derivation record of equation ``n`` (1-16)."""
    if n not in REGISTRY:
        raise ValueError(f"no equation {n}: the paper's Section II numbers equations 1-16")
    return REGISTRY[n]()


def equations() -> list[Equation]:
    return [equation(n) for n in sorted(REGISTRY)]


def findings() -> list[tuple[str, Finding]]:
    """All equation-level inconsistencies with their ids E01, E02, ... in equation order."""
    out: list[tuple[str, Finding]] = []
    for e in equations():
        for f in e.findings:
            out.append((f"E{len(out) + 1:02d}", f))
    return out


def codegen_specs() -> list[GeneratedFunction]:
    """Specifications of every generated function, sorted by name (looked up at call time)."""
    specs = camera.codegen_specs() + distortion.codegen_specs()
    return sorted(specs, key=lambda s: s.name)


def _csv_text(columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    return buf.getvalue()


def equations_csv_text() -> str:
    rows = [{"eq": e.eq, "name": e.name, "verdict": e.verdict, "printed_reading": e.printed_reading,
             "derived_summary": e.derived_summary, "counterexample": e.counterexample, "notes": e.notes}
            for e in equations()]
    return _csv_text(EQUATION_COLUMNS, rows)


def inconsistencies_csv_text() -> str:
    rows = [{"id": fid, "where": f.where, "kind": f.kind, "severity": f.severity, "finding": f.finding,
             "evidence": f.evidence, "test": f.test} for fid, f in findings()]
    return _csv_text(INCONSISTENCY_COLUMNS, rows)


def outputs() -> dict[Path, str]:
    return {EQUATIONS_CSV: equations_csv_text(), INCONSISTENCIES_CSV: inconsistencies_csv_text()}


def main(argv: list[str] | None = None) -> int:
    """``--write-verdicts`` writes the two CSV files; ``--check`` returns 1 if they are out of step."""
    import sys
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv not in (["--write-verdicts"], ["--check"]):
        raise ValueError("usage: python -m rotref.symbolic --write-verdicts | --check")
    stale = []
    for path, text in outputs().items():
        if argv == ["--write-verdicts"]:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}")
        elif not path.exists() or path.read_text(encoding="utf-8") != text:
            stale.append(str(path.relative_to(ROOT)))
    if stale:
        print("out of step (run python -m rotref.symbolic --write-verdicts): " + ", ".join(stale))
        return 1
    return 0


__all__ = ["VERDICTS", "Equation", "Finding", "GeneratedFunction", "REGISTRY", "equation", "equations",
           "findings", "codegen_specs", "main"]

"""Layering: the library never imports the reproduction record (rotref.reproduce sits on top of it)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "rotref"


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_no_library_module_imports_the_record():
    offenders = {}
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        if rel.parts[0] == "reproduce":
            continue
        bad = sorted(n for n in _imports(path) if n == "rotref.reproduce" or n.startswith("rotref.reproduce."))
        if bad:
            offenders[str(rel)] = bad
    # report.py lays out the record for the book: it sits above the record, not under it
    offenders.pop("report.py", None)
    assert not offenders, f"library modules import rotref.reproduce: {offenders}"


def test_record_takes_the_chosen_readings_from_their_stages():
    from rotref import iteration, weighting
    from rotref.reproduce import weighted

    assert weighted.WEIGHTING is weighting.WEIGHTING
    assert weighted.MEETING is iteration.MEETING
    assert weighted.printed_inputs is weighting.printed_inputs

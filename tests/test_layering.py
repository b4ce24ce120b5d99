"""Layering: rotref's modules stand on floors, computed from their imports; nothing imports upwards.

The unit is a top-level module of ``rotref`` or a subpackage taken whole (``rotref.reproduce``,
``rotref.symbolic``), as in the import graph of issue 20. Every import counts, those inside functions
included (they are read from the source with :mod:`ast`). A unit's floor is 0 when it imports no other
unit and one above the highest unit it imports otherwise, so a graph with no cycle has floors and an
import from a lower floor to a higher one cannot happen; a cycle leaves its units without a floor,
which the test reports. Inside a subpackage its modules (its ``__init__`` aside, which assembles them)
import each other without a cycle too.

Fixed by design: the reproduction record (``rotref.reproduce``) is the top, imported by nothing but the
command line's dispatcher; the data, the generated code, the specification texts, the high-precision
reference, the SymPy derivations and the command-line helpers are the bottom: they import nothing of
rotref but each other and the fits' model texts (``rotref.fits.models``, which imports nothing).
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "rotref"

TOP = "rotref.reproduce"
BOTTOM = ("rotref._cli", "rotref._validate", "rotref.paper", "rotref._generated", "rotref.spec",
          "rotref.highprec", "rotref.symbolic")
PACKAGE = "rotref"  # the package's own __init__ (the version string) is below every floor


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in ROOT.rglob("*.py")}


def _imported(path: Path, name: str) -> set[str]:
    """The rotref modules ``path`` (module ``name``) imports: ``from a import b`` names ``a.b`` when
    that is a module, else ``a``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(up + ([node.module] if node.module else []))
            for a in node.names:
                found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base)
    out = set()
    for target in found:
        while target and target not in MODULES:
            target = target.rpartition(".")[0]
        if target and target != name:
            out.add(target)
    return out


def _unit(name: str) -> str:
    """The unit of a module: ``rotref.x`` for ``rotref.x`` and everything under it."""
    return ".".join(name.split(".")[:2])


def unit_graph() -> dict[str, set[str]]:
    """``unit -> units it imports`` (the package's own ``__init__`` left out: it imports nothing)."""
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        if name == PACKAGE:
            continue
        unit = _unit(name)
        graph.setdefault(unit, set()).update(
            _unit(t) for t in _imported(path, name) if t != PACKAGE and _unit(t) != unit)
    return graph


def floors(graph: dict[str, set[str]]) -> tuple[dict[str, int], set[str]]:
    """``(floor of each unit, units left without one)``: the latter are on or above an import cycle."""
    floor: dict[str, int] = {}
    while True:
        ready = {u: 1 + max((floor[d] for d in deps), default=-1)
                 for u, deps in graph.items() if u not in floor and deps <= floor.keys()}
        if not ready:
            return floor, set(graph) - floor.keys()
        floor.update(ready)


def _cycle(graph: dict[str, set[str]], among: set[str]) -> list[str]:
    """One import cycle among ``among`` (each of which lies on or above one)."""
    start = sorted(among)[0]
    path, seen = [start], {start}
    while True:
        nxt = sorted(d for d in graph[path[-1]] if d in among)[0]
        if nxt in seen:
            return path[path.index(nxt):] + [nxt]
        path.append(nxt)
        seen.add(nxt)


def test_floors_exist_no_cycle():
    graph = unit_graph()
    floor, stuck = floors(graph)
    assert not stuck, f"import cycle: {' -> '.join(_cycle(graph, stuck))}"
    for unit, deps in graph.items():  # holds by construction; says which import would break it
        assert all(floor[d] < floor[unit] for d in deps), unit


def test_nothing_imports_the_record():
    graph = unit_graph()
    importers = sorted(u for u, deps in graph.items() if TOP in deps and u != "rotref.__main__")
    assert not importers, f"modules below the record import {TOP}: {importers}"


# the fits' model texts (no NumPy, no rotref import): the one home of each fit's model, which the
# specification and the high-precision reference at the bottom read
MODEL_TEXTS = "rotref.fits.models"


def test_the_bottom_imports_nothing_of_rotref():
    graph = unit_graph()
    bottom = {u: sorted(graph[u]) for u in BOTTOM if graph[u] - {"rotref.fits"} - set(BOTTOM)}
    assert bottom == {}
    for unit in BOTTOM:  # of the fits, only the model texts
        for name in (n for n in MODULES if _unit(n) == unit):
            fits = {t for t in _imported(MODULES[name], name) if _unit(t) == "rotref.fits"}
            assert fits <= {MODEL_TEXTS, "rotref.fits"} and (fits != {"rotref.fits"}), (name, fits)
    assert not (_imported(MODULES[MODEL_TEXTS], MODEL_TEXTS) - {PACKAGE})


def test_no_cycle_inside_a_subpackage():
    for package in sorted({_unit(n) for n in MODULES if n.count(".") >= 2}):
        inside = {n: {t for t in _imported(MODULES[n], n) if t.startswith(package + ".")}
                  for n in MODULES if n.startswith(package + ".")}
        _, stuck = floors(inside)
        assert not stuck, f"import cycle in {package}: {' -> '.join(_cycle(inside, stuck))}"


def test_the_graph_sees_lazy_and_relative_imports(tmp_path):
    # the graph is only as good as its reading of imports: one inside a function and a relative one count
    module = tmp_path / "probe.py"
    module.write_text("def f():\n    from rotref.circle import fit_plane\n    from . import paper\n"
                      "    import rotref.reproduce.record\n", encoding="utf-8")
    assert _imported(module, "rotref.probe") == {"rotref.circle", "rotref.paper", "rotref.reproduce.record"}
    assert floors({"a": {"b"}, "b": {"a"}, "c": set()}) == ({"c": 0}, {"a", "b"})
    assert _cycle({"a": {"b"}, "b": {"a"}}, {"a", "b"}) == ["a", "b", "a"]


def test_record_takes_the_chosen_readings_from_their_stages():
    from rotref import iteration, weighting
    from rotref.reproduce import weighted

    assert weighted.WEIGHTING is weighting.WEIGHTING
    assert weighted.MEETING is iteration.MEETING
    assert weighted.printed_inputs is weighting.printed_inputs

"""Generate ``rotref/_generated.py`` from the derived expressions of :mod:`rotref.symbolic`.

``python -m rotref.codegen`` writes the file; ``python -m rotref.codegen --check`` regenerates it in
memory and exits 1 naming every function whose text differs from the committed file (0 when in step).

Each derived expression is reduced by common-subexpression elimination (``sympy.cse`` with canonical
ordering, temporaries numbered in order of appearance) and printed with SymPy's ``NumPyPrinter``.
The generated functions take array_like arguments, broadcast them against each other (leading batch
axes) and return float arrays; the generated module imports numpy only.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from pathlib import Path

from typing import TYPE_CHECKING

import sympy as sp
from sympy.printing.numpy import NumPyPrinter

if TYPE_CHECKING:
    from rotref.symbolic import GeneratedFunction

__all__ = ["TARGET", "MARK", "HELPERS", "function_source", "header", "generate_blocks", "render", "split_blocks",
           "out_of_step", "main"]

TARGET = Path(__file__).resolve().parent / "_generated.py"
MARK = "# --- generated function: "


class _Printer(NumPyPrinter):
    """NumPy printer that writes ``numpy.abs`` for Abs (not the builtin)."""

    def _print_Abs(self, expr: sp.Abs) -> str:
        return f"numpy.abs({self._print(expr.args[0])})"


def _printer() -> _Printer:
    return _Printer({"fully_qualified_modules": True, "allow_unknown_functions": False})


HELPERS = '''

def _full(value: numpy.typing.ArrayLike, shape: tuple[int, ...]) -> numpy.ndarray:
    """``value`` as a float array broadcast to ``shape`` (a fresh, writeable array)."""
    return numpy.array(numpy.broadcast_to(numpy.asarray(value, dtype=float), shape))


def _stack(values: tuple, shape: tuple[int, ...], trailing: tuple[int, ...]) -> numpy.ndarray:
    """Stack entries (row-major) into an array of shape ``shape + trailing``."""
    out = numpy.stack([numpy.broadcast_to(numpy.asarray(v, dtype=float), shape) for v in values], axis=-1)
    return out.reshape(tuple(shape) + tuple(trailing))
'''


def _docstring(spec: GeneratedFunction) -> str:
    names = ", ".join(a.name for a in spec.args)
    if spec.kind == "array":
        ret = f"out : ndarray, shape (...,) + {tuple(spec.shape)}"
    elif spec.kind == "tuple":
        ret = f"tuple of {len(spec.outputs)} ndarray, each of the broadcast shape of the arguments"
    else:
        ret = "out : ndarray, the broadcast shape of the arguments"
    lines = spec.doc.rstrip().splitlines()
    lines += ["", "Parameters", "----------", f"{names} : array_like",
              "    Floats, broadcast against each other (leading batch axes).",
              "", "Returns", "-------", ret]
    if spec.returns:
        lines.append("    " + spec.returns)
    lines += ["", "Notes", "-----",
              f"Generated from ``{spec.module}`` (paper eq. {spec.equation}); do not edit.",
              "A numerical kernel without input checks: degenerate inputs give inf or nan; the stage",
              "modules validate their inputs (rotref._validate) before calling it."]
    body = "\n".join(("    " + ln).rstrip() for ln in lines)
    return '    """' + body.lstrip() + '\n    """'


def _canonical_cse(exprs: Iterable[sp.Expr]) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """CSE with deterministic temporaries: canonical order, then renumbered by first use."""
    tmp = sp.numbered_symbols("_cse_tmp")
    repl, reduced = sp.cse(list(exprs), symbols=tmp, order="canonical")
    names: dict[sp.Symbol, sp.Symbol] = {}
    out_repl = []
    for j, (s, e) in enumerate(repl):
        new = sp.Symbol(f"_c{j}", real=True)
        names[s] = new
        out_repl.append((new, e.xreplace(names)))
    return out_repl, [e.xreplace(names) for e in reduced]


def _returns(spec: GeneratedFunction) -> str:
    """The return annotation of a generated function."""
    if spec.kind == "tuple":
        return "tuple[" + ", ".join(["numpy.ndarray"] * len(spec.outputs)) + "]"
    return "numpy.ndarray"


def function_source(spec: GeneratedFunction) -> str:
    """Python source of one generated function (deterministic)."""
    pr = _printer()
    repl, reduced = _canonical_cse(spec.outputs)
    args = [a.name for a in spec.args]
    lines = [f"{MARK}{spec.name} (from {spec.module}, eq. {spec.equation})",
             f"def {spec.name}(", *(f"    {a}: numpy.typing.ArrayLike," for a in args), f") -> {_returns(spec)}:",
             _docstring(spec)]
    for a in args:
        lines.append(f"    {a} = numpy.asarray({a}, dtype=float)")
    lines.append(f"    _shape = numpy.broadcast_shapes({', '.join(a + '.shape' for a in args)})")
    for s, e in repl:
        lines.append(f"    {s.name} = {pr.doprint(e)}")
    outs = [pr.doprint(e) for e in reduced]
    if spec.kind == "scalar":
        lines.append(f"    return _full({outs[0]}, _shape)")
    elif spec.kind == "tuple":
        lines.append("    return (")
        lines += [f"        _full({o}, _shape)," for o in outs]
        lines.append("    )")
    elif spec.kind == "array":
        lines.append("    return _stack((")
        lines += [f"        {o}," for o in outs]
        lines.append(f"    ), _shape, {tuple(spec.shape)})")
    else:
        raise ValueError(f"unknown output kind {spec.kind!r} for {spec.name}")
    return "\n".join(lines) + "\n"


def header(specs: list[GeneratedFunction]) -> str:
    modules = sorted({s.module for s in specs})
    names = ", ".join(s.name for s in specs)
    return (
        '"""GENERATED FILE - DO NOT EDIT. Regenerate with ``python -m rotref.codegen``.\n\n'
        f"Generated by rotref.codegen from rotref.symbolic ({', '.join(modules)})\n"
        f"with SymPy {sp.__version__}. Functions: {names}.\n\n"
        "Each function is vectorised with numpy over leading batch axes and imports nothing but numpy.\n"
        '"""\n\n'
        "import numpy\nimport numpy.typing\n\n"
        f"__all__ = [{', '.join(repr(s.name) for s in specs)}]\n"
    )


def generate_blocks() -> dict[str, str]:
    """``{'header': ..., name: source, ...}`` in file order."""
    from . import symbolic
    specs = symbolic.codegen_specs()
    blocks = {"header": header(specs) + HELPERS}
    for spec in specs:
        blocks[spec.name] = function_source(spec)
    return blocks


def render(blocks: dict[str, str]) -> str:
    return "\n\n\n".join(v.rstrip("\n") for v in blocks.values()) + "\n"


def split_blocks(text: str) -> dict[str, str]:
    """Inverse of :func:`render`: blocks keyed by function name (``header`` for the rest)."""
    parts = text.split("\n\n\n" + MARK)
    blocks = {"header": parts[0].rstrip("\n")}
    for part in parts[1:]:
        name = part.split(" ", 1)[0]
        blocks[name] = (MARK + part).rstrip("\n")
    return blocks


def out_of_step(path: Path = TARGET) -> list[str]:
    """Names of the generated blocks that differ from (or are missing in) the file at ``path``."""
    fresh = {k: v.rstrip("\n") for k, v in split_blocks(render(generate_blocks())).items()}
    if not path.exists():
        return list(fresh)
    old = split_blocks(path.read_text(encoding="utf-8"))
    return sorted(k for k in set(fresh) | set(old) if fresh.get(k) != old.get(k))


def main(argv: list[str] | None = None) -> int:
    """``python -m rotref.codegen [--check]``: write ``rotref/_generated.py``, or check it is in step."""
    from rotref._cli import ArgumentParser

    parser = ArgumentParser(
        prog="python -m rotref.codegen",
        description="Regenerate rotref/_generated.py from the SymPy derivations in rotref.symbolic\n"
                    "(eqs. 1-16; common subexpressions eliminated, printed for NumPy).",
        examples=("python -m rotref.codegen --check   # is the committed file in step with its derivation?",
                  "python -m rotref.codegen           # rewrite rotref/_generated.py"),
        exit_codes={0: "written, or (--check) in step",
                    1: "--check: the committed file differs; the differing functions are named",
                    2: "bad option (one line on stderr)"})
    parser.add_argument("--check", action="store_true",
                        help="regenerate in memory and compare with the committed file; write nothing")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.check:
        stale = out_of_step()
        if stale:
            print("rotref/_generated.py is out of step with rotref.symbolic; functions: " + ", ".join(stale)
                  + " (run python -m rotref.codegen)")
            return 1
        print("rotref/_generated.py is in step with rotref.symbolic")
        return 0
    TARGET.write_text(render(generate_blocks()), encoding="utf-8")
    print(f"wrote {TARGET}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ValueError as exc:
        print(f"rotref.codegen: error: {' '.join(str(exc).split())}", file=sys.stderr)
        sys.exit(2)

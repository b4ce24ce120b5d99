"""Types: every public function of rotref carries full annotations, and mypy finds no error (settings:
``[tool.mypy]`` in pyproject.toml; run here as a test so that it shares the CPUs with the others).

A function is public when neither it nor its class starts with an underscore and it is defined at a
module's top level or in a top-level class. "Fully annotated": every parameter except ``self``/``cls``,
``*args`` and ``**kwargs`` included, and the return.
"""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "rotref"


def _unannotated(fn: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> list[str]:
    a = fn.args
    params = a.posonlyargs + a.args + a.kwonlyargs
    if method and params and params[0].arg in ("self", "cls"):
        params = params[1:]
    missing = [p.arg for p in params if p.annotation is None]
    missing += [f"*{v.arg}" for v in (a.vararg, a.kwarg) if v is not None and v.annotation is None]
    if fn.returns is None:
        missing.append("return")
    return missing


def _public_functions(tree: ast.Module):
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not node.name.startswith("_"):
            yield node.name, node, False
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)) and not item.name.startswith("_"):
                    yield f"{node.name}.{item.name}", item, True


def test_every_public_function_is_fully_annotated():
    offenders = []
    for path in sorted(ROOT.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for name, fn, method in _public_functions(tree):
            missing = _unannotated(fn, method)
            if missing:
                offenders.append(f"{path.relative_to(ROOT.parent)}:{fn.lineno} {name} ({', '.join(missing)})")
    assert not offenders, f"{len(offenders)} public functions lack annotations:\n" + "\n".join(offenders)


def test_the_check_sees_a_missing_annotation():
    tree = ast.parse("def f(x, y: int) -> int: ...\nclass A:\n    def g(self, z: int): ...\n")
    found = {name: _unannotated(fn, m) for name, fn, m in _public_functions(tree)}
    assert found == {"f": ["x"], "A.g": ["return"]}


def test_mypy_is_clean():
    out = subprocess.run([sys.executable, "-m", "mypy"], cwd=ROOT.parent, capture_output=True, text=True)
    assert out.returncode == 0, (out.stdout + out.stderr)[-4000:]

"""No sentence of the paper is copied into the project (a run of 6 or more words of three letters or more in common is flagged).

The paper's text is looked for in ``../shared/paper/`` beside the clone; the test is skipped where it is
not there.
"""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT.parent / "shared" / "paper"
N = 6
TEXT_SUFFIXES = {".py", ".md", ".ipynb", ".csv", ".yml", ".json", ".txt", ".toml"}
SKIP_DIRS = {".venv", ".cache", "_build", ".git", "__pycache__", ".pytest_cache", ".hypothesis", ".jupyter_cache"}


LATEX = {"frac", "cdot", "sum", "sqrt", "left", "right", "begin", "end", "bmatrix", "matrix", "aligned",
         "mathrm", "vec", "sin", "cos", "arccos", "quad", "tag", "otimes", "varphi", "varepsilon", "delta",
         "kappa", "omega", "dots", "leq", "text", "limits"}


def words(text):
    """Words of three or more letters, without LaTeX commands (equations and table labels are facts)."""
    return [w for w in re.findall(r"[a-z]+", text.lower()) if len(w) >= 3 and w not in LATEX]


def shingles(ws):
    return {" ".join(ws[i:i + N]) for i in range(len(ws) - N + 1)}


def project_text(path):
    text = path.read_text(encoding="utf-8", errors="replace")
    if path.suffix == ".ipynb":
        nb = json.loads(text)
        text = "\n".join("".join(c.get("source", "")) for c in nb.get("cells", []))
    return text


@pytest.mark.skipif(not PAPER.is_dir(), reason="the paper's text is not beside this clone")
def test_no_copied_wording():
    paper = " ".join(p.read_text(encoding="utf-8", errors="replace") for p in PAPER.glob("*.txt"))
    paper_shingles = shingles(words(paper))
    hits = []
    for path in ROOT.rglob("*"):
        if path.suffix not in TEXT_SUFFIXES or not path.is_file() or SKIP_DIRS & set(path.parts):
            continue
        if path.name == "vectors.json" or path.parent == ROOT / "data" / "paper" and path.name.startswith("table"):
            continue
        common = shingles(words(project_text(path))) & paper_shingles
        if common:
            hits.append(f"{path.relative_to(ROOT)}: {sorted(common)[0]!r}")
    assert hits == [], "wording copied from the paper:\n" + "\n".join(hits)

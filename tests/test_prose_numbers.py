"""Every number the book's prose states is glued from the record or the erratum, never typed.

Scans the prose of ``notebooks/*.md`` and ``book/*.md`` (outside code cells and other fenced blocks,
maths, inline code, roles such as ``{glue:text}`` and link targets) for a typed decimal number
(``d.d``), and fails on any that :data:`ALLOWED` does not explain. Integers are not checked: they are
counts, section, equation, table and figure numbers, years and the paper's bibliographic data.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted((ROOT / "notebooks").glob("*.md")) + sorted((ROOT / "book").glob("*.md"))

ALLOWED: dict[tuple[str, str], str] = {
    ("intro.md", "10.1109"): "the paper's DOI (bibliographic data)",
    ("reproduce.md", "3.11"): "supported Python versions, not a result",
    ("reproduce.md", "3.12"): "supported Python versions, not a result",
    ("reproduce.md", "3.13"): "supported Python versions, not a result",
    ("record.md", "0.01"): "the joint verdict's significance level, a rule fixed before computing",
    ("monte_carlo.md", "0.1"): "a design value of the simulation (noise levels, arc spans), not a result",
    ("monte_carlo.md", "0.5"): "a design value of the simulation grid (noise levels), not a result",
    ("monte_carlo.md", "0.25"): "a design value of the simulation (noise range), not a result",
    ("monte_carlo.md", "0.6745"): "the normal quantile that scales a median absolute error, a constant",
    ("monte_carlo.md", "0.87"): "a property of the trimmed RMSE of a Gaussian (by construction), a constant",
    ("monte_carlo.md", "1.6"): "the Monte Carlo standard error of a ratio for a draw count, a design note",
    ("classical_fit.md", "0.001"): "the printed resolution of Tables 9 and 12 (one unit of their last digit)",
    ("inputs.md", "2.575"): "a printed input of Table 7 quoted as printed (chapter owned elsewhere; to glue)",
    ("inputs.md", "4.14"): "the printed pixel size of Table 3 quoted as printed (chapter owned elsewhere; to glue)",
}
"""Typed decimals allowed in the prose, by (file name, number as typed), each with its reason: facts that
are not results (bibliographic data, versions, design values of a simulation, constants)."""

_FENCE = re.compile(r"^(`{3,}|~{3,}).*?^\1[ \t]*$", re.S | re.M)
_MATH_BLOCK = re.compile(r"\$\$.*?\$\$", re.S)
_MATH = re.compile(r"(?<!\\)\$[^$\n]+?\$")
_ROLE = re.compile(r"\{[\w:-]+\}`[^`]*`")
_CODE = re.compile(r"`[^`\n]*`")
_LINK_TARGET = re.compile(r"\]\([^)]*\)")
_COMMENT = re.compile(r"<!--.*?-->", re.S)
_FRONT = re.compile(r"\A---\n.*?\n---\n", re.S)
_DECIMAL = re.compile(r"(?<![\w.\-/])\d+\.\d+(?![\w.]*\d)")


def prose(text: str) -> str:
    """The prose of a MyST text notebook or page: what a reader reads as sentences."""
    for pattern in (_FRONT, _COMMENT, _FENCE, _MATH_BLOCK, _MATH, _ROLE, _CODE, _LINK_TARGET):
        text = pattern.sub(" ", text)
    return text


def typed_decimals(text: str, name: str = "") -> list[tuple[int, str, str]]:
    """(line, number, line text) of every typed decimal of the prose of file ``name`` not in :data:`ALLOWED`."""
    out = []
    for k, line in enumerate(prose(text).splitlines(), 1):
        for m in _DECIMAL.finditer(line):
            if (name, m.group()) not in ALLOWED:
                out.append((k, m.group(), line.strip()))
    return out


def test_the_scanner_sees_typed_numbers_and_ignores_glued_ones():
    text = ("---\nx: 1.5\n---\nThe radius is 127.72 mm, glued {glue:text}`r:.3f` mm, in code `1.25`, "
            "maths $f = 52.6$, a link [DOI](https://doi.org/10.1109/ACCESS.2021.3117079).\n"
            "```{code-cell} ipython3\nx = 3.14\n```\nSection II-B-2, eq. 7, Table 17.\n")
    assert [n for _, n, _ in typed_decimals(text)] == ["127.72"]


def test_every_allowed_number_is_still_typed_somewhere():
    texts = {p.name: prose(p.read_text(encoding="utf-8")) for p in FILES}
    stale = [k for k in ALLOWED if k[1] not in texts.get(k[0], "")]
    assert not stale, f"allow-list entries no longer needed: {stale}"


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_every_number_in_prose_is_glued(path):
    found = typed_decimals(path.read_text(encoding="utf-8"), path.name)
    assert not found, "typed numbers in the prose (glue them from the record, or allow them with a reason):\n" + \
        "\n".join(f"  {path.name}: {n!r} in: {line[:140]}" for _, n, line in found)

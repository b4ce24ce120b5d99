"""Check another implementation's results against the test vectors: ``python -m rotref check VECTORS RESULTS``.

RESULTS is either JSON::

    {"results": {"<vector id>": {"center": [x, y, z], "radius": r}, "<invalid id>": {"error": "why"}}}

with each entry shaped like that vector's ``expected``, or CSV with the header ``id,field,value`` and
one row per number, ``field`` being a path into ``expected`` (``radius``, ``center.0``,
``directions.1.2``); a refusal is the row ``<id>,error,<message>``.

Rules
-----
* a valid vector passes when every number of every expected field is within that field's absolute
  tolerance; it fails when a number is outside, NaN, missing, or when the entry is a refusal;
* an invalid vector passes when its entry is a refusal (``{"error": "..."}``) and fails when the entry
  gives numbers; an invalid vector without an entry is reported as ``skipped`` and does not fail;
* a valid vector without an entry fails (``missing``); entries for unknown ids are ignored (counted);
* fields of an entry that ``expected`` does not have are ignored; a known field of the wrong shape
  (a list where a number is expected, a list of the wrong length, ...) is a malformed file.

Exit status: 0 when every valid vector passes and no invalid vector is accepted, 1 otherwise (each
failing vector is named), 2 with one line on stderr when a file is missing, too large (more than
:data:`MAX_BYTES`), not UTF-8, truncated or malformed JSON/CSV, or of the wrong shape or type.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
from dataclasses import dataclass

from rotref._cli import ArgumentParser

__all__ = ["MAX_BYTES", "Outcome", "load_vectors", "load_results", "compare", "format_table", "main"]

MAX_BYTES = 50 * 1024 * 1024
"""Largest vector or results file accepted (bytes)."""


@dataclass(frozen=True)
class Outcome:
    """The verdict on one vector."""

    id: str
    stage: str
    status: str  # 'pass', 'fail', 'missing', 'skipped'
    worst_error: float  # largest absolute error (nan when not applicable)
    worst_tolerance: float  # the tolerance of that error's field
    detail: str = ""

    @property
    def failed(self) -> bool:
        return self.status in ("fail", "missing")


# ----------------------------------------------------------------------------------------------
# reading


def _read_text(path: str, what: str) -> str:
    try:
        size = os.stat(path).st_size
    except OSError as exc:
        raise ValueError(f"{what} file {path!r}: cannot read ({exc.strerror or exc})") from None
    if size > MAX_BYTES:
        raise ValueError(f"{what} file {path!r} is too large ({size} bytes; the limit is {MAX_BYTES})")
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"{what} file {path!r}: cannot read ({exc.strerror or exc})") from None
    if len(data) > MAX_BYTES:
        raise ValueError(f"{what} file {path!r} is too large (more than {MAX_BYTES} bytes)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} file {path!r} is not UTF-8 text (byte {exc.start})") from None


def _no_duplicates(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}")
        out[key] = value
    return out


def _parse_json(text: str, path: str, what: str):
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} file {path!r} is not valid JSON ({exc.msg} at line {exc.lineno} column "
                         f"{exc.colno}; truncated?)") from None
    except ValueError as exc:
        raise ValueError(f"{what} file {path!r}: {exc}") from None
    except RecursionError:
        raise ValueError(f"{what} file {path!r}: nested too deeply") from None


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _flatten(tree, prefix: str, where: str) -> dict:
    """``{path: number}`` of a tree of lists of numbers; ValueError on any other type."""
    if _is_number(tree):
        return {prefix: float(tree)}
    if isinstance(tree, list):
        out = {}
        for j, v in enumerate(tree):
            out.update(_flatten(v, f"{prefix}.{j}", where))
        return out
    raise ValueError(f"{where}: {prefix} must be a number or a list of numbers, got {type(tree).__name__}")


def load_vectors(path: str) -> list[dict]:
    """The vectors of a vector file, checked for the structure the checker relies on.

    Returns a list of dicts with ``id``, ``stage``, ``result``, and for valid vectors ``expected``
    (``{field: {path: number}}``) and ``tolerance`` (``{field: number}``).
    """
    doc = _parse_json(_read_text(path, "vectors"), path, "vectors")
    where = f"vectors file {path!r}"
    if not isinstance(doc, dict) or not isinstance(doc.get("vectors"), list):
        raise ValueError(f"{where}: expected an object with a list 'vectors'")
    out, seen = [], set()
    for k, vec in enumerate(doc["vectors"]):
        if not isinstance(vec, dict):
            raise ValueError(f"{where}: vectors[{k}] is not an object")
        vid = vec.get("id")
        if not isinstance(vid, str) or not vid:
            raise ValueError(f"{where}: vectors[{k}] has no string 'id'")
        if vid in seen:
            raise ValueError(f"{where}: duplicate vector id {vid!r}")
        seen.add(vid)
        stage, result = vec.get("stage"), vec.get("result")
        if not isinstance(stage, str):
            raise ValueError(f"{where}: vector {vid!r} has no string 'stage'")
        if result not in ("valid", "invalid"):
            raise ValueError(f"{where}: vector {vid!r}: 'result' must be 'valid' or 'invalid'")
        item = {"id": vid, "stage": stage, "result": result}
        if result == "valid":
            expected, tolerance = vec.get("expected"), vec.get("tolerance")
            if not isinstance(expected, dict) or not expected:
                raise ValueError(f"{where}: valid vector {vid!r} has no 'expected' object")
            if not isinstance(tolerance, dict):
                raise ValueError(f"{where}: valid vector {vid!r} has no 'tolerance' object")
            item["expected"] = {}
            item["tolerance"] = {}
            for field, value in expected.items():
                leaves = _flatten(value, field, f"{where}: vector {vid!r} expected")
                if not all(math.isfinite(x) for x in leaves.values()):
                    raise ValueError(f"{where}: vector {vid!r}: expected {field} is not finite")
                tol = tolerance.get(field)
                if not _is_number(tol) or not math.isfinite(tol) or tol < 0:
                    raise ValueError(f"{where}: vector {vid!r}: tolerance of {field!r} must be a "
                                     f"non-negative number")
                item["expected"][field] = leaves
                item["tolerance"][field] = float(tol)
        out.append(item)
    return out


def _results_from_json(doc, path: str) -> dict:
    where = f"results file {path!r}"
    if not isinstance(doc, dict) or not isinstance(doc.get("results"), dict):
        raise ValueError(f"{where}: expected an object {{\"results\": {{\"<vector id>\": {{...}}}}}}")
    out = {}
    for vid, entry in doc["results"].items():
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: results[{vid!r}] must be an object, got {type(entry).__name__}")
        if "error" in entry:
            if not isinstance(entry["error"], str):
                raise ValueError(f"{where}: results[{vid!r}].error must be a string")
            out[vid] = {"error": entry["error"]}
            continue
        leaves = {}
        for field, value in entry.items():
            leaves.update(_flatten(value, field, f"{where}: results[{vid!r}]"))
        out[vid] = leaves
    return out


def _results_from_csv(text: str, path: str) -> dict:
    where = f"results file {path!r}"
    if "\x00" in text:
        raise ValueError(f"{where}: contains NUL bytes (not a CSV text file)")
    rows = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(rows)
    except StopIteration:
        raise ValueError(f"{where}: empty (expected the header id,field,value)") from None
    except csv.Error as exc:
        raise ValueError(f"{where}: malformed CSV ({exc})") from None
    if [h.strip() for h in header] != ["id", "field", "value"]:
        raise ValueError(f"{where}: the header must be id,field,value, got {','.join(header)[:60]!r}")
    out: dict[str, dict] = {}
    try:
        for line, row in enumerate(rows, start=2):
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != 3:
                raise ValueError(f"{where}: line {line} has {len(row)} cells, expected 3 (id,field,value)")
            vid, field, value = (c.strip() for c in row)
            if not vid or not field:
                raise ValueError(f"{where}: line {line}: empty id or field")
            entry = out.setdefault(vid, {})
            if field in entry:
                raise ValueError(f"{where}: line {line}: {vid},{field} given twice")
            if field == "error":
                entry[field] = value
                continue
            try:
                entry[field] = float(value)
            except ValueError:
                raise ValueError(f"{where}: line {line}: value {value[:30]!r} of {vid},{field} is not a "
                                 f"number") from None
    except csv.Error as exc:
        raise ValueError(f"{where}: malformed CSV ({exc})") from None
    for vid, entry in out.items():
        if "error" in entry and len(entry) > 1:
            raise ValueError(f"{where}: {vid} has both an error row and numbers")
    return out


def load_results(path: str) -> dict:
    """``{vector id: {"error": message} or {field path: number}}`` from a JSON or CSV results file."""
    text = _read_text(path, "results")
    lower = path.lower()
    if lower.endswith(".csv"):
        as_json = False
    elif lower.endswith(".json"):
        as_json = True
    else:
        as_json = text.lstrip()[:1] == "{"
    if as_json:
        return _results_from_json(_parse_json(text, path, "results"), path)
    return _results_from_csv(text, path)


# ----------------------------------------------------------------------------------------------
# comparing


def _shape_check(vid, field, expected_leaves, given, path):
    """ValueError when a known field has leaves ``expected`` does not (wrong shape)."""
    extra = sorted(k for k in given if (k == field or k.startswith(field + ".")) and k not in expected_leaves)
    if extra:
        raise ValueError(f"results file {path!r}: results[{vid!r}].{field} has the wrong shape "
                         f"(unexpected {extra[0]}; expected {len(expected_leaves)} number(s))")


def compare(vectors: list[dict], results: dict, results_path: str = "results") -> list[Outcome]:
    """One :class:`Outcome` per vector, in file order."""
    out = []
    for vec in vectors:
        vid, stage = vec["id"], vec["stage"]
        entry = results.get(vid)
        if vec["result"] == "invalid":
            if entry is None:
                out.append(Outcome(vid, stage, "skipped", math.nan, math.nan, "invalid vector, no entry"))
            elif "error" in entry:
                out.append(Outcome(vid, stage, "pass", math.nan, math.nan, "refused as required"))
            else:
                out.append(Outcome(vid, stage, "fail", math.nan, math.nan,
                                   "accepted an invalid input (expected an error entry)"))
            continue
        if entry is None:
            out.append(Outcome(vid, stage, "missing", math.nan, math.nan, "no result"))
            continue
        if "error" in entry:
            out.append(Outcome(vid, stage, "fail", math.nan, math.nan, f"refused a valid input: {entry['error'][:80]}"))
            continue
        worst = (-1.0, math.nan, math.nan)  # ratio, error, tolerance
        problems = []
        for field, leaves in vec["expected"].items():
            tol = vec["tolerance"][field]
            _shape_check(vid, field, leaves, entry, results_path)
            for key, want in leaves.items():
                if key not in entry:
                    problems.append(f"{key} missing")
                    worst = (math.inf, math.inf, tol)
                    continue
                got = entry[key]
                err = abs(got - want) if math.isfinite(got) else math.inf
                ratio = err / tol if tol > 0 else (0.0 if err == 0 else math.inf)
                if ratio > 1:
                    problems.append(f"{key} = {got!r}, expected {want!r} +- {tol:g}")
                if ratio > worst[0]:
                    worst = (ratio, err, tol)
        status = "fail" if problems else "pass"
        detail = "; ".join(problems[:3]) + (f"; ... ({len(problems)} in all)" if len(problems) > 3 else "")
        out.append(Outcome(vid, stage, status, worst[1], worst[2], detail))
    return out


def format_table(outcomes: list[Outcome], failures_only: bool = False) -> str:
    """The per-vector table: id, stage, status, worst error / tolerance, detail."""
    rows = [o for o in outcomes if o.failed or not failures_only]
    width = max([len(o.id) for o in rows] + [2])
    swidth = max([len(o.stage) for o in rows] + [5])
    lines = [f"{'id':<{width}}  {'stage':<{swidth}}  {'status':<7}  worst error / tolerance"]
    for o in rows:
        if math.isnan(o.worst_error):
            err = "-"
        else:
            err = f"{o.worst_error:.2e} / {o.worst_tolerance:.2e}"
        detail = f"  {o.detail}" if o.detail and o.status != "pass" else ""
        lines.append(f"{o.id:<{width}}  {o.stage:<{swidth}}  {o.status.upper():<7}  {err}{detail}")
    return "\n".join(lines)


def summary(outcomes: list[Outcome], unknown: int = 0) -> str:
    """One summary line."""
    count = {s: sum(o.status == s for o in outcomes) for s in ("pass", "fail", "missing", "skipped")}
    text = (f"{len(outcomes)} vectors: {count['pass']} passed, {count['fail']} failed, {count['missing']} missing, "
            f"{count['skipped']} skipped (invalid vectors without an entry)")
    if unknown:
        text += f"; {unknown} result(s) for unknown ids ignored"
    return text


def main(argv: list[str]) -> int:
    """``python -m rotref check VECTORS RESULTS [--failures-only]``; exit 0 pass, 1 fail, 2 bad input."""
    parser = ArgumentParser(prog="python -m rotref check",
                            description="Compare an implementation's results with the test vectors; one line per "
                                        "vector\n(see the module docstring of rotref.check for the rules).",
                            examples=("python -m rotref check data/vectors.json results.json",
                                      "python -m rotref check data/vectors.json results.csv --failures-only"),
                            exit_codes={0: "every valid vector passes and no invalid vector is accepted",
                                        1: "some vector fails (each failing vector is named)",
                                        2: "a file is missing, too large, not UTF-8 or malformed "
                                           "(one line on stderr)"})
    parser.add_argument("vectors", help="vector file written by 'python -m rotref vectors'")
    parser.add_argument("results", help="results file: JSON {\"results\": {...}} or CSV id,field,value")
    parser.add_argument("--failures-only", action="store_true", help="list only failing or missing vectors")
    args = parser.parse_args(argv)
    vectors = load_vectors(args.vectors)
    results = load_results(args.results)
    outcomes = compare(vectors, results, args.results)
    known = {v["id"] for v in vectors}
    unknown = sum(1 for vid in results if vid not in known)
    print(format_table(outcomes, args.failures_only))
    print(summary(outcomes, unknown))
    bad = [o.id for o in outcomes if o.failed]
    if bad:
        print(f"FAILED: {', '.join(bad)}")
        return 1
    return 0

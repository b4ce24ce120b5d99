"""Check another implementation's results against the test vectors: ``python -m rotref check VECTORS RESULTS``.

RESULTS is either JSON::

    {"results": {"<vector id>": {"center": [x, y, z], "radius": r}, "<invalid id>": {"error": "why"}}}

with each entry shaped like that vector's ``expected``, or CSV with the header ``id,field,value`` and
one row per number, ``field`` being a path into ``expected`` (``radius``, ``center.0``,
``directions.1.2``); a refusal is the row ``<id>,error,<message>``. ``python -m rotref vectors
--template`` writes a skeleton to fill in.

Rules
-----
* a ``valid`` vector passes when every number of every expected field is within that field's absolute
  tolerance; it fails when a number is outside, non-finite, when a whole field is missing, or when the
  entry is a refusal; a valid vector without an entry fails (``missing``);
* an ``invalid`` vector passes when its entry is a refusal (``{"error": "..."}``) and fails when the
  entry gives numbers; without an entry it is ``skipped`` and does not fail;
* an ``acceptable`` vector (either answer is defensible; its flags say why) passes when refused and
  when answered within tolerance, fails when answered outside it, and is ``skipped`` without an entry;
* vectors left out by ``--stage``, ``--variant`` or ``--id`` are ``skipped`` (not failures);
* entries for unknown ids are ignored (counted); fields of an entry that ``expected`` does not have
  (``"converged": true``, ``"iterations": 7``, ...) are ignored whatever their type;
* an entry with ``error`` and an expected field at once is a malformed file, in JSON as in CSV;
* a known field of the wrong shape (a list where a number is expected, a list too long or too short,
  in CSV some but not all numbers of a field, a field nested deeper than the vectors ever are) is a
  malformed file;
* numbers: JSON numbers of any length (an integer of 400 digits is the double it rounds to, here
  infinity), the strings ``"NaN"``, ``"Infinity"``, ``"-Infinity"`` as in the vector file, and also
  the bare tokens ``NaN``, ``Infinity``, ``-Infinity`` that Python's ``json`` writes: all are numbers,
  and a non-finite number fails its vector (exit 1), never a malformed file. The vector file itself
  must be strict JSON (no bare tokens) and valid against its JSON Schema.

Digits agreed are the log relative error of NIST StRD, ``min(15, -log10(|got - want| / |want|))``
(``-log10 |got|`` when ``want`` is 0), the smallest over a vector's numbers, 0 when negative.

Exit status (see :data:`EXIT_CODES`): 0 every selected valid vector passes and no invalid vector is
accepted; 1 otherwise (each failing vector is named); 2 with one line on stderr when a file is
missing, too large (more than :data:`MAX_BYTES`), not UTF-8, truncated or malformed JSON/CSV, of the
wrong shape or type, or a vector file that breaks its schema. A closed standard output (``check ... |
head -1``) does not change the status.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import math
import os
import sys
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn, TypeGuard

from rotref import _tree, spec
from rotref._cli import ArgumentParser

__all__ = ["MAX_BYTES", "MAX_DEPTH", "EXIT_CODES", "Outcome", "load_vectors", "load_results", "compare",
           "format_table", "summary", "report", "digits_agreed", "parse_args", "main", "results_from_dict"]

MAX_BYTES = 50 * 1024 * 1024
"""Largest vector or results file accepted (bytes)."""

MAX_DEPTH = 8
"""Deepest nesting of lists accepted in a field (the vectors' deepest is 3)."""

LRE_CAP = 15
"""Digits agreed are capped at 15, as in NIST StRD."""

REPORT_SCHEMA = spec.SCHEMA_FILES["report"]
REPORT_VERSION = "1.0"

EXIT_CODES = {
    0: "every selected valid vector passed and no invalid vector was accepted",
    1: "some vector failed or is missing (named on the last line)",
    2: "bad input: a file missing, too large, not UTF-8, malformed JSON/CSV, of the wrong shape, a vector "
       "file breaking its schema, or a usage error (one line on stderr)",
}

_DATA_DIR = Path(__file__).resolve().parent.parent / "data"
RESULTS = spec.RESULTS
"""What a vector may require (the registry's :data:`rotref.spec.RESULTS`)."""


@dataclass(frozen=True)
class Outcome:
    """The verdict on one vector."""

    id: str
    stage: str
    status: str  # one of rotref.spec.VERDICTS: 'pass', 'fail', 'missing', 'skipped'
    worst_error: float  # absolute error of the number with the largest error / tolerance (nan: none compared)
    worst_tolerance: float  # the tolerance of that number's field
    detail: str = ""
    variant: str = ""
    result: str = "valid"
    tc_id: int | None = None
    worst_field: str | None = None
    digits: float = math.nan  # digits agreed (LRE), smallest over the numbers
    objective: tuple | None = None  # (certified, computed from the entry, its rounding bound) for fits
    selected: bool = True

    @property
    def failed(self) -> bool:
        return self.status in ("fail", "missing")

    @property
    def ratio(self) -> float:
        if math.isnan(self.worst_error):
            return math.nan
        if self.worst_tolerance > 0:
            return self.worst_error / self.worst_tolerance
        return 0.0 if self.worst_error == 0 else math.inf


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


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key[:40]!r}")
        out[key] = value
    return out


def _parse_int(text: str) -> int | float:
    """JSON integers: exact when short, else the double they round to (inf beyond 1.8e308)."""
    return int(text) if len(text) < 19 else float(text)


def _no_constant(name: str) -> NoReturn:
    raise ValueError(f"{name} is not JSON (write non-finite numbers as the string \"{name}\")")


def _parse_json(text: str, path: str, what: str, strict: bool = False) -> Any:
    kwargs: dict[str, Any] = {"parse_constant": _no_constant} if strict else {}
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates, parse_int=_parse_int, **kwargs)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} file {path!r} is not valid JSON ({exc.msg} at line {exc.lineno} column "
                         f"{exc.colno}; truncated?)") from None
    except RecursionError:
        raise ValueError(f"{what} file {path!r}: nested too deeply") from None
    except ValueError as exc:
        raise ValueError(f"{what} file {path!r}: {exc}") from None


def _text(s: str, where: str, what: str) -> str:
    """``s`` if it can be written as UTF-8 (no lone surrogate), else ValueError naming the file."""
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        raise ValueError(f"{where}: {what} holds a lone surrogate (\\ud800-\\udfff escape), not text") from None
    return s


def _is_number(x: object) -> TypeGuard[int | float]:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _number(x: object) -> float | None:
    """The float of a JSON number or of a 'NaN' / 'Infinity' / '-Infinity' string; None otherwise."""
    if isinstance(x, bool):
        return None
    if isinstance(x, (int, float)):
        try:
            return float(x)
        except OverflowError:
            return math.inf if x > 0 else -math.inf
    if isinstance(x, str) and x in spec.NON_FINITE:
        return spec.NON_FINITE[x]
    return None


def _flatten(tree: Any, prefix: str, where: str) -> dict[str, float]:
    """``{path: number}`` of a tree of lists of numbers (iterative, depth at most :data:`MAX_DEPTH`)."""
    out: dict[str, float] = {}
    try:
        for path, node in _tree.leaves(tree, containers=(list,), max_depth=MAX_DEPTH):
            x = _number(node)
            if x is None:
                raise ValueError(f"{where}: {prefix} must be a number or a list of numbers, got "
                                 f"{type(node).__name__}")
            out["".join([prefix] + [f".{j}" for j in path])] = x
    except _tree.TooDeep:
        raise ValueError(f"{where}: {prefix} is nested deeper than {MAX_DEPTH} lists") from None
    return out


def _match(shape: Any, given: Any, prefix: str, where: str) -> dict[str, float]:
    """``{path: number}`` of ``given``, which must have the nesting of ``shape`` (the expected tree).

    Linear in the size of ``shape``: a list too long, too short or too deep is refused at once.
    """
    out: dict[str, float] = {}
    stack = [(shape, given, prefix)]
    while stack:
        want, got, path = stack.pop()
        if isinstance(want, list):
            if not isinstance(got, list):
                raise ValueError(f"{where}: {path} has the wrong shape (expected a list of {len(want)}, got "
                                 f"{type(got).__name__})")
            if len(got) != len(want):
                raise ValueError(f"{where}: {path} has the wrong shape ({len(got)} items, expected {len(want)})")
            stack.extend((w, g, f"{path}.{j}") for j, (w, g) in reversed(list(enumerate(zip(want, got)))))
            continue
        x = _number(got)
        if x is None:
            raise ValueError(f"{where}: {path} must be a number, got {type(got).__name__}")
        out[path] = x
    return out


def _find_schema(path: str, name: str) -> Path | None:
    for folder in (Path(path).resolve().parent, _DATA_DIR):
        candidate = folder / name
        if candidate.is_file():
            return candidate
    return None


_VALIDATED: set[str] = set()  # digests of (schema, vector file) pairs already validated in this process


def _validate_schema(doc: Mapping[str, Any], path: str, text: str) -> None:
    """ValueError naming the first place where ``doc`` breaks ``data/vectors.schema.json``."""
    try:
        import jsonschema
    except ImportError:  # pragma: no cover - jsonschema is a dependency
        raise ValueError("cannot validate the vector file: the jsonschema package is not installed") from None
    given = doc.get("schema")
    name = Path(given if isinstance(given, str) else spec.SCHEMA_FILES["vectors"]).name
    where = _find_schema(path, name)
    if where is None:
        raise ValueError(f"vectors file {path!r}: schema {name!r} not found next to it nor in rotref's data/")
    schema_text = where.read_text(encoding="utf-8")
    digest = hashlib.sha256((schema_text + "\0" + text).encode("utf-8", "surrogatepass")).hexdigest()
    if digest in _VALIDATED:
        return
    schema = json.loads(schema_text)
    error = jsonschema.exceptions.best_match(jsonschema.Draft7Validator(schema).iter_errors(doc))
    if error is not None:
        place = "/".join(str(p) for p in error.absolute_path) or "top level"
        raise ValueError(f"vectors file {path!r} breaks {name} at {place}: {error.message[:160]}")
    _VALIDATED.add(digest)


def _group_vectors(doc: Mapping[str, Any]) -> list[Any]:
    """The vector list: the flat ``vectors`` list, or the tests of ``testGroups`` (Wycheproof layout)."""
    if isinstance(doc.get("vectors"), list):
        return doc["vectors"]
    out = []
    for group in doc.get("testGroups") or []:
        for test in group.get("tests", []) if isinstance(group, dict) else []:
            if isinstance(test, dict):
                out.append({"stage": group.get("stage"), "variant": group.get("variant"), **test})
    return out


def load_vectors(path: str, validate: bool = True) -> list[dict]:
    """The vectors of a vector file, checked against its schema and for what the checker relies on.

    Returns a list of dicts with ``id``, ``tcId``, ``stage``, ``variant``, ``result``, ``flags``, and
    for valid and acceptable vectors ``expected`` (the trees), ``leaves`` (``{field: {path:
    number}}``) and ``tolerance`` (``{field: number}``).
    """
    text = _read_text(path, "vectors")
    doc = _parse_json(text, path, "vectors", strict=True)
    where = f"vectors file {path!r}"
    if not isinstance(doc, dict) or not (isinstance(doc.get("vectors"), list)
                                         or isinstance(doc.get("testGroups"), list)):
        raise ValueError(f"{where}: expected an object with a list 'vectors' (or 'testGroups')")
    items = _group_vectors(doc)
    if not items:
        raise ValueError(f"{where}: holds no vectors (an empty file checks nothing)")
    if validate:
        if not isinstance(doc.get("vectors"), list):  # Wycheproof layout: validate its flat equivalent
            groups = [{k: v for k, v in g.items() if k != "tests"} for g in doc["testGroups"] if isinstance(g, dict)]
            for g, full in zip(groups, doc["testGroups"]):
                g.setdefault("tcIds", [t.get("tcId") for t in full.get("tests", []) if isinstance(t, dict)])
            doc = dict(doc, testGroups=groups, vectors=items)
            text = json.dumps(doc, sort_keys=True)
        _validate_schema(doc, path, text)
    count = doc.get("numberOfVectors")
    if count is not None and count != len(items):
        raise ValueError(f"{where}: numberOfVectors is {count} but the file holds {len(items)} vectors")
    out, seen = [], set()
    for k, vec in enumerate(items):
        if not isinstance(vec, dict):
            raise ValueError(f"{where}: vectors[{k}] is not an object")
        vid = vec.get("id")
        if not isinstance(vid, str) or not vid:
            raise ValueError(f"{where}: vectors[{k}] has no string 'id'")
        _text(vid, where, f"vectors[{k}].id")
        if vid in seen:
            raise ValueError(f"{where}: duplicate vector id {vid!r}")
        seen.add(vid)
        stage, result = vec.get("stage"), vec.get("result")
        if not isinstance(stage, str):
            raise ValueError(f"{where}: vector {vid!r} has no string 'stage'")
        if result not in RESULTS:
            raise ValueError(f"{where}: vector {vid!r}: 'result' must be one of {', '.join(RESULTS)}")
        tc = vec.get("tcId")
        item = {"id": vid, "stage": stage, "variant": str(vec.get("variant", "")), "result": result,
                "tcId": tc if isinstance(tc, int) and not isinstance(tc, bool) else None,
                "flags": list(vec.get("flags") or []), "objective": vec.get("objective")}
        if _is_number(vec.get("objective")) and stage in _OBJECTIVE_STAGES:
            item["points"] = vec.get("inputs", {}).get("points")
        if result != "invalid":
            expected, tolerance = vec.get("expected"), vec.get("tolerance")
            if not isinstance(expected, dict) or not expected:
                raise ValueError(f"{where}: {result} vector {vid!r} has no 'expected' object")
            if not isinstance(tolerance, dict):
                raise ValueError(f"{where}: {result} vector {vid!r} has no 'tolerance' object")
            item["expected"], item["leaves"], item["tolerance"] = {}, {}, {}
            for name, value in expected.items():
                leaves = _flatten(value, name, f"{where}: vector {vid!r} expected")
                if not all(math.isfinite(x) for x in leaves.values()):
                    raise ValueError(f"{where}: vector {vid!r}: expected {name} is not finite")
                tol = tolerance.get(name)
                if not _is_number(tol) or not math.isfinite(tol) or tol < 0:
                    raise ValueError(f"{where}: vector {vid!r}: tolerance of {name!r} must be a "
                                     f"non-negative number")
                item["expected"][name] = value
                item["leaves"][name] = leaves
                item["tolerance"][name] = float(tol)
        out.append(item)
    return out


_Shapes = Mapping[str, Mapping[str, Any]]
"""``{vector id: {field: expected tree or None}}``, what the results readers check an entry against."""


class Results(dict[str, dict[str, Any]]):
    """``{vector id: entry}`` read from a results file; ``unknown`` counts entries for unknown ids."""

    unknown: int = 0


def _results_from_json(doc: Any, path: str, shapes: _Shapes | None) -> Results:
    where = f"results file {path!r}"
    if not isinstance(doc, dict) or not isinstance(doc.get("results"), dict):
        raise ValueError(f"{where}: expected an object {{\"results\": {{\"<vector id>\": {{...}}}}}}")
    out = Results()
    for vid, entry in doc["results"].items():
        _text(vid, where, "an id")
        if shapes is not None and vid not in shapes:
            out.unknown += 1
            continue
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: results[{vid!r}] must be an object, got {type(entry).__name__}")
        known = shapes[vid] if shapes is not None else None
        fields = [f for f in entry if f != "error" and (known is None or f in known)]
        if "error" in entry:
            if not isinstance(entry["error"], str):
                raise ValueError(f"{where}: results[{vid!r}].error must be a string")
            _text(entry["error"], where, f"results[{vid!r}].error")
            if fields:
                raise ValueError(f"{where}: results[{vid!r}] has both an error and numbers ({fields[0]})")
            out[vid] = {"error": entry["error"]}
            continue
        leaves = {}
        for name in fields:
            _text(name, where, f"a field name of results[{vid!r}]")
            if known is not None and known[name] is not None:
                leaves.update(_match(known[name], entry[name], name, f"{where}: results[{vid!r}]"))
            else:
                leaves.update(_flatten(entry[name], name, f"{where}: results[{vid!r}]"))
        out[vid] = leaves
    return out


def _expected_paths(shape: Any, prefix: str) -> set[str]:
    return set(_flatten(shape, prefix, "").keys())


def _results_from_csv(text: str, path: str, shapes: _Shapes | None) -> Results:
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
    out = Results()
    unknown_ids: set[str] = set()
    paths: dict[str, set[str]] = {}  # "vid\0field" -> expected leaf paths (cached)
    try:
        for line, row in enumerate(rows, start=2):
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != 3:
                raise ValueError(f"{where}: line {line} has {len(row)} cells, expected 3 (id,field,value)")
            vid, name, value = (c.strip() for c in row)
            if not vid or not name:
                raise ValueError(f"{where}: line {line}: empty id or field")
            if shapes is not None and vid not in shapes:
                unknown_ids.add(vid)
                continue
            root = name.split(".", 1)[0]
            known = shapes[vid] if shapes is not None else None
            if known is not None and name != "error" and root not in known:
                continue  # a field the vector does not have: ignored
            entry = out.setdefault(vid, {})
            if name in entry:
                raise ValueError(f"{where}: line {line}: {vid},{name} given twice")
            if name == "error":
                entry[name] = value
                continue
            if known is not None and known[root] is not None:
                key = vid + "\0" + root
                if key not in paths:
                    paths[key] = _expected_paths(known[root], root)
                if name not in paths[key]:
                    raise ValueError(f"{where}: line {line}: {vid},{name} has the wrong shape (expected one of "
                                     f"{len(paths[key])} path(s) such as {min(paths[key])})")
            try:
                entry[name] = float(value)
            except ValueError:
                raise ValueError(f"{where}: line {line}: value {value[:30]!r} of {vid},{name} is not a "
                                 f"number") from None
    except csv.Error as exc:
        raise ValueError(f"{where}: malformed CSV ({exc})") from None
    for vid, entry in out.items():
        if "error" in entry and len(entry) > 1:
            raise ValueError(f"{where}: {vid} has both an error and numbers")
        _text(vid, where, "an id")
        if "error" in entry:
            _text(entry["error"], where, f"the error of {vid}")
            continue
        if shapes is not None:
            for root, shape in shapes[vid].items():
                if shape is None:
                    continue
                key = vid + "\0" + root
                given = [k for k in entry if k == root or k.startswith(root + ".")]
                if given and len(given) != len(paths[key]):
                    missing = min(paths[key] - set(given))
                    raise ValueError(f"{where}: {vid},{root} has the wrong shape ({len(given)} of "
                                     f"{len(paths[key])} numbers; no row for {missing})")
    out.unknown = len(unknown_ids)
    return out


def _shapes(vectors: Sequence[Mapping[str, Any]] | None) -> dict[str, dict[str, Any]] | None:
    """``{id: {field: expected tree or None}}`` for the reader (None: any shape, an invalid vector)."""
    if vectors is None:
        return None
    return {v["id"]: dict(v.get("expected", {})) for v in vectors}


def results_from_dict(doc: dict, vectors: list[dict] | None = None, where: str = "results") -> Results:
    """As :func:`load_results`, for a results object already in memory (``{"results": {...}}``)."""
    return _results_from_json(doc, where, _shapes(vectors))


def load_results(path: str, vectors: list[dict] | None = None) -> Results:
    """``{vector id: {"error": message} or {field path: number}}`` from a JSON or CSV results file.

    With ``vectors`` (from :func:`load_vectors`), only their ids and expected fields are read, each
    checked against its expected shape; other ids are counted in ``.unknown``, other fields ignored.
    """
    text = _read_text(path, "results")
    lower = path.lower()
    if lower.endswith(".csv"):
        as_json = False
    elif lower.endswith(".json"):
        as_json = True
    else:
        as_json = text.lstrip()[:1] == "{"
    shapes = _shapes(vectors)
    if as_json:
        return _results_from_json(_parse_json(text, path, "results"), path, shapes)
    return _results_from_csv(text, path, shapes)


# ----------------------------------------------------------------------------------------------
# comparing


def digits_agreed(got: float, want: float) -> float:
    """Log relative error as NIST StRD: ``min(15, -log10(|got - want| / |want|))``, at least 0."""
    if not math.isfinite(got):
        return 0.0
    err = abs(got - want)
    if err == 0:
        return float(LRE_CAP)
    rel = err / abs(want) if want != 0 else err
    return max(0.0, min(float(LRE_CAP), -math.log10(rel)))


def _legacy_shape_check(vid: str, field: str, expected_leaves: Mapping[str, float], given: Mapping[str, Any],
                        path: str) -> None:
    extra = sorted(k for k in given if (k == field or k.startswith(field + ".")) and k not in expected_leaves)
    if extra:
        raise ValueError(f"results file {path!r}: results[{vid!r}].{field} has the wrong shape "
                         f"(unexpected {extra[0]}; expected {len(expected_leaves)} number(s))")
    given_here = [k for k in given if k == field or k.startswith(field + ".")]
    if given_here and len(given_here) != len(expected_leaves):
        raise ValueError(f"results file {path!r}: results[{vid!r}].{field} has the wrong shape "
                         f"({len(given_here)} of {len(expected_leaves)} numbers)")


_OBJECTIVE_STAGES = ("classical_circle", "circle_fit", "circle_fit_2d")


def _entry_objective(vec, entry):
    """(certified objective, the same objective at the entry's centre and radius, a bound of the
    rounding error of the latter) or None.

    The objective is the fit's own (:func:`rotref.fits.inplane.objective`: Kasa or geometric); for 3D
    points ``q`` and ``c`` are taken in the total-least-squares plane of the points (as the vectors'
    model says).
    """
    pts, cert = vec.get("points"), vec.get("objective")
    if pts is None or not _is_number(cert):
        return None
    try:
        import numpy as np

        p = np.array([[_number(x) for x in row] for row in pts], dtype=float)
        dim = p.shape[1]
        c = np.array([entry[f"center.{j}"] for j in range(dim)], dtype=float)
        r = float(entry["radius"])
    except (KeyError, TypeError, ValueError):
        return None
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(c)) and math.isfinite(r)):
        return None
    if dim == 3:
        mean = p.mean(axis=0)
        basis = np.linalg.svd(p - mean)[2][:2]
        p, c = (p - mean) @ basis.T, (c - mean) @ basis.T
    from rotref.fits.inplane import objective, objective_rounding

    method = "kasa" if vec["variant"] in ("kasa", "kasa_plane") else "geometric"
    return float(cert), float(objective(method, p, c, r)), float(objective_rounding(method, p, c, r))


def _select(vec: Mapping[str, Any], stages: Collection[str], variants: Collection[str],
            ids: Collection[str]) -> bool:
    return ((not stages or vec["stage"] in stages) and (not variants or vec["variant"] in variants)
            and (not ids or vec["id"] in ids or str(vec.get("tcId")) in ids))


def compare(vectors: list[dict], results: dict, results_path: str = "results", stages: Collection[str] = (),
            variants: Collection[str] = (), ids: Collection[str] = ()) -> list[Outcome]:
    """One :class:`Outcome` per vector, in file order; vectors not selected by the filters are skipped."""
    out = []
    for vec in vectors:
        vid, stage = vec["id"], vec["stage"]
        base = dict(variant=vec.get("variant", ""), result=vec["result"], tc_id=vec.get("tcId"))
        if not _select(vec, stages, variants, ids):
            out.append(Outcome(vid, stage, "skipped", math.nan, math.nan, "filtered out", selected=False, **base))
            continue
        entry = results.get(vid)
        refused = entry is not None and "error" in entry
        if vec["result"] == "invalid" or (vec["result"] == "acceptable" and (entry is None or refused)):
            why = "either answer is acceptable" if vec["result"] == "acceptable" else "refused as required"
            if entry is None:
                out.append(Outcome(vid, stage, "skipped", math.nan, math.nan, f"{vec['result']} vector, no entry",
                                   **base))
            elif refused:
                out.append(Outcome(vid, stage, "pass", math.nan, math.nan, why, **base))
            else:
                out.append(Outcome(vid, stage, "fail", math.nan, math.nan,
                                   "accepted an invalid input (expected an error entry)", **base))
            continue
        if entry is None:
            out.append(Outcome(vid, stage, "missing", math.nan, math.nan, "no result", **base))
            continue
        if refused:
            out.append(Outcome(vid, stage, "fail", math.nan, math.nan,
                               f"refused a valid input: {entry['error'][:80]}", **base))
            continue
        worst = (-1.0, math.nan, math.nan, None)  # ratio, error, tolerance, field
        digits = math.inf
        problems = []
        leaves_of = vec.get("leaves") or {f: _flatten(t, f, "") for f, t in vec["expected"].items()}
        for name, leaves in leaves_of.items():
            tol = vec["tolerance"][name]
            _legacy_shape_check(vid, name, leaves, entry, results_path)
            if not any(k in entry for k in leaves):
                problems.append(f"{name} missing")
                worst = (math.inf, math.inf, tol, name)
                digits = 0.0
                continue
            for key, want in leaves.items():
                got = entry[key]
                err = abs(got - want) if math.isfinite(got) else math.inf
                ratio = err / tol if tol > 0 else (0.0 if err == 0 else math.inf)
                digits = min(digits, digits_agreed(got, want))
                if ratio > 1:
                    problems.append(f"{key} = {got!r}, expected {want!r} +- {tol:g}")
                if ratio > worst[0]:
                    worst = (ratio, err, tol, name)
        status = "fail" if problems else "pass"
        detail = "; ".join(problems[:3]) + (f"; ... ({len(problems)} in all)" if len(problems) > 3 else "")
        objective = _entry_objective(vec, entry)
        if problems and objective is not None:
            cert, mine, rounding = objective
            relation = ("higher: the solver stopped early or found another minimum" if mine - cert > rounding
                        else "not higher, to rounding: the objective is flat there")
            detail += f" (objective {mine:.10g}, certified {cert:.10g}; {relation})"
        out.append(Outcome(vid, stage, status, worst[1], worst[2], detail, worst_field=worst[3],
                           digits=digits if math.isfinite(digits) else math.nan, objective=objective, **base))
    return out


def format_table(outcomes: list[Outcome], failures_only: bool = False) -> str:
    """The per-vector table of the selected vectors: id, stage, status, worst error / tolerance, digits."""
    rows = [o for o in outcomes if o.selected and (o.failed or not failures_only)]
    width = max([len(o.id) for o in rows] + [2])
    swidth = max([len(o.stage) for o in rows] + [5])
    lines = [f"{'id':<{width}}  {'stage':<{swidth}}  {'status':<7}  worst error / tolerance  digits"]
    for o in rows:
        err = "-" if math.isnan(o.worst_error) else f"{o.worst_error:.2e} / {o.worst_tolerance:.2e}"
        dig = "-" if math.isnan(o.digits) else f"{o.digits:.1f}"
        detail = f"  {o.detail}" if o.detail and o.status != "pass" else ""
        lines.append(f"{o.id:<{width}}  {o.stage:<{swidth}}  {o.status.upper():<7}  {err:<23}  {dig}{detail}")
    return "\n".join(lines)


def _counts(outcomes: Sequence[Outcome]) -> dict[str, int]:
    return {s: sum(o.status == s for o in outcomes) for s in spec.VERDICTS}


def summary(outcomes: list[Outcome], unknown: int = 0) -> str:
    """One summary line."""
    count = _counts(outcomes)
    filtered = sum(not o.selected for o in outcomes)
    text = (f"{len(outcomes)} vectors: {count['pass']} passed, {count['fail']} failed, {count['missing']} missing, "
            f"{count['skipped']} skipped (")
    text += (f"{filtered} filtered out, {count['skipped'] - filtered} invalid or acceptable without an entry)"
             if filtered else "invalid vectors without an entry)")
    if unknown:
        text += f"; {unknown} result(s) for unknown ids ignored"
    return text


def _num(x: float | None) -> float | None:
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def report(outcomes: list[Outcome], vectors_path: str, results_path: str, unknown: int = 0,
           filters: Mapping[str, Collection[str]] | None = None) -> dict[str, Any]:

    """The machine-readable report (``--json``), valid against ``data/check-report.schema.json``."""
    count = _counts(outcomes)
    code = 1 if any(o.failed for o in outcomes) else 0
    return {
        "schema": REPORT_SCHEMA,
        "version": REPORT_VERSION,
        "vectors": str(vectors_path),
        "results": str(results_path),
        "filters": {k: sorted(v) for k, v in (filters or {}).items()},
        "summary": {"vectors": len(outcomes), "passed": count["pass"], "failed": count["fail"],
                    "missing": count["missing"], "skipped": count["skipped"],
                    "filteredOut": sum(not o.selected for o in outcomes), "unknownResults": unknown,
                    "exitCode": code},
        "outcomes": [{"id": o.id, "tcId": o.tc_id, "stage": o.stage, "variant": o.variant, "result": o.result,
                      "verdict": o.status, "worstField": o.worst_field,
                      "worstError": None if math.isnan(o.worst_error) else
                      (o.worst_error if math.isfinite(o.worst_error) else "Infinity"),
                      "tolerance": _num(o.worst_tolerance),
                      "errorOverTolerance": None if math.isnan(o.ratio) else
                      (o.ratio if math.isfinite(o.ratio) else "Infinity"),
                      "digitsAgreed": _num(o.digits),
                      "objective": None if o.objective is None else
                      {"certified": o.objective[0], "computed": o.objective[1]},
                      "detail": o.detail}
                     for o in outcomes],
    }


def _split(values: Iterable[str] | None) -> set[str]:
    return {x.strip() for v in values or () for x in v.split(",") if x.strip()}


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The command line of ``python -m rotref check`` (every option is defined here)."""
    epilog = ("exit status:\n" + "\n".join(f"  {k}  {v}" for k, v in EXIT_CODES.items())
              + "\n\nnumbers in RESULTS: JSON numbers of any length, the strings \"NaN\", \"Infinity\", "
                "\"-Infinity\" or the bare\ntokens NaN, Infinity, -Infinity; a non-finite number fails its vector "
                "(status 1).\nfields a vector does not expect are ignored; an entry with \"error\" and numbers is "
                "malformed (2).")
    parser = ArgumentParser(prog="python -m rotref check",
                            description="Compare an implementation's results with the test vectors; one line per "
                                        "vector\n(see the module docstring of rotref.check for the rules).",
                            epilog="examples:\n  python -m rotref check data/vectors.json results.json\n"
                                   "  python -m rotref check --stage plane --json report.json data/vectors.json "
                                   "results.json\n  python -m rotref check data/vectors.json results.csv "
                                   "--failures-only\n\n" + epilog)
    parser.add_argument("vectors", help="vector file written by 'python -m rotref vectors'")
    parser.add_argument("results", help="results file: JSON {\"results\": {...}} or CSV id,field,value")
    parser.add_argument("--failures-only", action="store_true", help="list only failing or missing vectors")
    parser.add_argument("--stage", action="append", metavar="STAGE",
                        help="check only this stage (repeat or comma-separate for several); others are skipped")
    parser.add_argument("--variant", action="append", metavar="VARIANT", help="check only this variant")
    parser.add_argument("--id", action="append", metavar="ID", help="check only this vector id or tcId")
    parser.add_argument("--json", nargs="?", const="-", metavar="FILE",
                        help="write the report as JSON (data/check-report.schema.json) to FILE, or to standard "
                             "output instead of the table when FILE is omitted")
    return parser.parse_args(argv)


def _print(text: str) -> None:

    sys.stdout.write(text + "\n")


def main(argv: list[str]) -> int:
    """``python -m rotref check VECTORS RESULTS [options]``; exit 0 pass, 1 fail, 2 bad input."""
    args = parse_args(argv)
    vectors = load_vectors(args.vectors)
    filters = {"stage": _split(args.stage), "variant": _split(args.variant), "id": _split(args.id)}
    known = {v["stage"] for v in vectors}, {v["variant"] for v in vectors}
    for name, have in (("stage", known[0]), ("variant", known[1])):
        unknown_names = sorted(filters[name] - have)
        if unknown_names:
            raise ValueError(f"--{name} {unknown_names[0]!r} matches no vector (the file has "
                             f"{', '.join(sorted(have))})")
    results = load_results(args.results, vectors)
    outcomes = compare(vectors, results, args.results, filters["stage"], filters["variant"], filters["id"])
    if filters["id"] and not any(o.selected for o in outcomes):
        raise ValueError(f"--id {sorted(filters['id'])[0]!r} matches no vector")
    code = 1 if any(o.failed for o in outcomes) else 0
    try:
        if args.json is not None:
            text = json.dumps(report(outcomes, args.vectors, args.results, results.unknown,
                                     {k: v for k, v in filters.items() if v}), indent=1, ensure_ascii=False)
            if args.json == "-":
                _print(text)
                return code
            Path(args.json).write_text(text + "\n", encoding="utf-8")
        _print(format_table(outcomes, args.failures_only))
        _print(summary(outcomes, results.unknown))
        bad = [o.id for o in outcomes if o.failed]
        if bad:
            _print(f"FAILED: {', '.join(bad)}")
        sys.stdout.flush()
    except BrokenPipeError:
        # the reader went away (check ... | head -1): the verdict stands; silence the final flush
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError, io.UnsupportedOperation):
            pass
    return code

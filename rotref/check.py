"""Check another implementation's results against the test vectors: ``python -m rotref check VECTORS RESULTS``.

The rules, stages and formats are set out for implementers in the book's Specification chapter
(``book/_build/html/notebooks/specification.html``); the JSON Schemas of the vector file, the results
file and the report are in rotref's ``data/`` (``python -m rotref vectors --schemas`` rewrites them from
the registry :mod:`rotref.spec`). Either argument may be ``-``, standard input.

RESULTS (``data/results.schema.json``) is either JSON::

    {"results": {"<vector id>": {"center": [x, y, z], "radius": r}, "<invalid id>": {"error": "why"}}}

with each entry shaped like that vector's ``expected``, or CSV with the header ``id,field,value`` and
one row per number, ``field`` being a path into ``expected`` (``radius``, ``center.0``,
``directions.1.2``); a refusal is the row ``<id>,error,<message>``. ``python -m rotref vectors
--template`` writes a skeleton to fill in.

The vector file
---------------
Formats 2.0 and 2.1 are read, each validated against the checker's own schema only
(:data:`VECTOR_SCHEMAS`, found from the rotref package; a schema named by the file or lying beside it is
never read). Then: ids and tcIds are unique; every tcId a group lists exists, every vector is in exactly
one group, of its own stage and variant; every group is a stage and variant of the registry and every
stage and variant of the registry has a group (a removed or relabelled group is caught; format 2.0:
:data:`GROUPS_2_0`); 2.1's nested ``tests`` are the flat list's vectors; every flag used has a note.
Only regular files are read (a named pipe, device or directory is refused without blocking).

Rules
-----
* a ``valid`` vector passes when every number of every expected field is within that field's absolute
  tolerance; it fails when a number is outside, non-finite, when a whole field is missing, or when the
  entry is a refusal; a valid vector without an entry fails (``missing``);
* an ``invalid`` vector passes when its entry is a refusal (``{"error": "..."}``) and fails when the
  entry gives numbers; without an entry it is a *refusal untested*: reported (skipped), and with
  ``--strict`` a failure (``missing``), so that a harness that crashes on bad input cannot pass;
* an ``acceptable`` vector (either answer is defensible; its flags say why) passes when refused and
  when answered within tolerance, fails when answered outside it, and without an entry is untested
  as an invalid one;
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
  must be strict JSON (no bare tokens).

Digits agreed, beside each verdict, are NIST StRD's log relative error ``-log10(|got - want| /
|want|)`` (the absolute error's digits ``-log10 |got - want|`` when ``want`` is 0), capped at the
field's certified accuracy (its ``accuracy``, at most 15) and at least 0, the smallest over a vector's
numbers. A group's ``minimumLre`` (format 2.1), when given, is reported against; the verdict is the
tolerance's.

Exit status (see :data:`EXIT_CODES`): 0 every selected valid vector passes and no invalid vector is
accepted (with ``--strict``: and every one refused); 1 otherwise (each failing vector is named); 2 with
one line on stderr when a file is missing, not a regular file, too large (more than :data:`MAX_BYTES`),
not UTF-8, truncated or malformed JSON/CSV, of the wrong shape or type, or a vector file that breaks
its schema or whose groups do not match its vectors or the registry. A closed standard output
(``check ... | head -1``) does not change the status.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
import os
import stat
import sys
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn, TypeGuard

from rotref import _jsonschema, _tree, spec
from rotref._cli import ArgumentParser

__all__ = ["MAX_BYTES", "MAX_DEPTH", "EXIT_CODES", "Outcome", "load_vectors", "load_results", "compare",
           "format_table", "summary", "report", "digits_agreed", "parse_args", "main", "results_from_dict",
           "VECTOR_SCHEMAS", "RESULTS_SCHEMA", "GROUPS_2_0", "SPEC_PAGE", "SEE_SPEC", "LRE_CAP", "spec_section"]

MAX_BYTES = 50 * 1024 * 1024
"""Largest vector or results file accepted (bytes)."""

MAX_DEPTH = 8
"""Deepest nesting of lists accepted in a field (the vectors' deepest is 3)."""

LRE_CAP = 15
"""Digits agreed are capped at 15, as in NIST StRD."""

REPORT_SCHEMA = spec.SCHEMA_FILES["report"]
REPORT_VERSION = "1.1"

EXIT_CODES = {
    0: "every selected valid vector passed and no invalid vector was accepted",
    1: "some vector failed or is missing (named on the last line)",
    2: "bad input: a file missing, too large, not UTF-8, malformed JSON/CSV, of the wrong shape, a vector "
       "file breaking its schema, or a usage error (one line on stderr)",
}

_DATA_DIR = Path(__file__).resolve().parent.parent / "data"
"""rotref's data folder, found from the package itself: the checker's schemas live there and only there."""

VECTOR_SCHEMAS: dict[str, str] = {"2.0": "vectors-2.0.schema.json", "2.1": spec.SCHEMA_FILES["vectors"]}
"""Vector file format version -> the checker's own schema for it (in rotref's ``data/``; 2.0 frozen)."""

RESULTS_SCHEMA = "results.schema.json"
"""The results file's schema (in rotref's ``data/``): the JSON form, and the CSV header in ``x-csv``."""

SPEC_PAGE = "book/_build/html/notebooks/specification.html"
"""The book's Specification chapter (its path in the built book): the stages, the rules, the formats."""

SEE_SPEC = (f"see the Specification chapter ({SPEC_PAGE}) and the schemas "
            "('python -m rotref vectors --schemas')")


def spec_section(stage: str) -> str:
    """The Specification chapter's section of one stage (its anchor ``spec-STAGE`` in the built book)."""
    return f"{SPEC_PAGE}#spec-{stage}"

_GROUPS_2_0 = {
    "plane": "svd eq1",
    "classical_circle": "sphere_plane_eq1 sphere_plane_svd sphere_center kasa_plane geometric_plane "
                        "circumcircle_first3 circumcircle_last3",
    "bisectors": "midpoint first_point",
    "equal_weight": "geometric midpoint_squared_eq6 as_printed midpoint_squared_eq6_feet",
    "meeting_point": "squared sum", "weighted_radius": "eq7", "distortion": "printed brown",
    "projection": "minus plus none", "intersection": "minus plus none", "resection": "minus",
    "circle_fit_2d": "kasa pratt taubin hyper geometric", "circle_fit": "kasa pratt taubin hyper geometric",
    "weighting": "as_printed", "iteration": "record"}
GROUPS_2_0: frozenset[tuple[str, str]] = frozenset((st, va) for st, names in _GROUPS_2_0.items()
                                                   for va in names.split())
"""The test groups (stage, variant) every format-2.0 file has: its 39 groups (none for resection
plus/none). From format 2.1 on, every stage and variant of the registry has a group."""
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
    digits: float = math.nan  # digits agreed (LRE), smallest over the numbers, capped at their accuracy
    objective: tuple | None = None  # (certified, computed from the entry, its rounding bound) for fits
    selected: bool = True
    untested: bool = False  # an invalid or acceptable vector without an entry (a refusal untested)
    digits_cap: float = math.nan  # the certified accuracy (digits) that capped ``digits``
    minimum_digits: float | None = None  # the group's minimumLre, when the vector file gives one

    @property
    def below_minimum(self) -> bool:
        """Digits agreed below the group's documented minimum (reported; the verdict is the tolerance's)."""
        return self.minimum_digits is not None and not math.isnan(self.digits) and self.digits < self.minimum_digits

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


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe"), (stat.S_ISCHR, "a device"),
                       (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a file"


def _read_bytes(path: str, what: str) -> bytes:
    """The bytes of ``path`` (``-``: standard input), refusing anything but a regular file without blocking.

    The file is stat'ed before it is opened and opened with ``O_NONBLOCK``, so that a named pipe with
    no writer, a device or a directory is refused at once instead of hanging the checker.
    """
    if path == "-":
        stream = getattr(sys.stdin, "buffer", None)
        if stream is None:
            raise ValueError(f"{what} from standard input: no standard input")
        data = stream.read(MAX_BYTES + 1)
    else:
        try:
            mode = os.stat(path).st_mode
            if not stat.S_ISREG(mode):
                raise ValueError(f"{what} file {path!r} is not a regular file ({_kind(mode)})")
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
        except OSError as exc:
            raise ValueError(f"{what} file {path!r}: cannot read ({exc.strerror or exc})") from None
        try:
            info = os.fstat(fd)  # the file opened may not be the one stat'ed (replaced in between)
            if not stat.S_ISREG(info.st_mode):
                raise ValueError(f"{what} file {path!r} is not a regular file ({_kind(info.st_mode)})")
            if info.st_size > MAX_BYTES:
                raise ValueError(f"{what} file {path!r} is too large ({info.st_size} bytes; the limit is "
                                 f"{MAX_BYTES})")
            with os.fdopen(fd, "rb") as fh:
                fd = -1
                data = fh.read(MAX_BYTES + 1)
        except OSError as exc:
            raise ValueError(f"{what} file {path!r}: cannot read ({exc.strerror or exc})") from None
        finally:
            if fd >= 0:
                os.close(fd)
    if len(data) > MAX_BYTES:
        raise ValueError(f"{what} file {path!r} is too large (more than {MAX_BYTES} bytes)")
    return data


def _read_text(path: str, what: str) -> str:
    data = _read_bytes(path, what)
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


def _schema(name: str) -> Any:
    """A schema of the checker's own package (``data/NAME`` beside the rotref package), compiled."""
    path = _DATA_DIR / name
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"the checker's own schema {str(path)!r} cannot be read ({exc}); reinstall rotref") from None
    return _jsonschema.compile_schema(doc)


def _place(path: tuple) -> str:
    return "/".join(str(p) for p in path) or "top level"


def _validate_vectors(doc: Mapping[str, Any], path: str, version: str) -> None:
    """ValueError naming the first place where ``doc`` breaks the checker's schema for ``version``.

    The schema is the checker's own (:data:`VECTOR_SCHEMAS`, in rotref's ``data/``): a ``schema`` named
    by the vector file, or a schema file beside it, is never read.
    """
    name = VECTOR_SCHEMAS[version]
    error = _schema(name).error(doc)
    if error is not None:
        raise ValueError(f"vectors file {path!r} breaks {Path(name).name} (format {version}) at "
                         f"{_place(error.path)}: {error.message[:160]}; {SEE_SPEC}")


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


def _duplicates(items: Iterable[tuple[Any, str]]) -> dict[Any, list[str]]:
    """``{key: [ids]}`` of the keys that occur more than once."""
    seen: dict[Any, list[str]] = {}
    for key, vid in items:
        seen.setdefault(key, []).append(vid)
    return {k: v for k, v in seen.items() if len(v) > 1}


def _unique_ids(items: Sequence[Mapping[str, Any]], where: str) -> None:
    """ValueError naming every duplicate id and tcId (``--id`` would select two vectors)."""
    problems = []
    for name in ("id", "tcId"):
        dups = _duplicates((v.get(name), str(v.get("id"))) for v in items if name in v)
        problems += [f"duplicate {name} {key!r} ({', '.join(ids[:3])})" for key, ids in list(dups.items())[:3]]
    if problems:
        raise ValueError(f"{where}: {'; '.join(problems)}")


def _check_groups(doc: Mapping[str, Any], items: Sequence[Mapping[str, Any]], version: str, where: str) -> None:
    """The test groups against the vectors and the checker's registry (:mod:`rotref.spec`).

    Every tcId a group lists exists and every vector is in exactly one group, of its own stage and
    variant; every group's stage and variant is one the registry knows and every stage and variant the
    registry knows has a group (:data:`GROUPS_2_0` for format 2.0 files, which had none for two); a
    group's nested ``tests`` (format 2.1) are the flat list's vectors; every flag used has a note.
    """
    by_tc = {v["tcId"]: v for v in items if "tcId" in v}
    group_of: dict[Any, int] = {}
    known = {(st, va) for st in spec.stages() for va in spec.variants(st)}
    present = set()
    flat = isinstance(doc.get("vectors"), list)
    for k, group in enumerate(doc.get("testGroups") or []):
        pair = (group.get("stage"), group.get("variant"))
        label = f"{pair[0]}/{pair[1]}"
        if pair not in known:
            raise ValueError(f"{where}: testGroups[{k}] is {label}, a stage/variant the checker's registry "
                             f"(rotref.spec) does not have; {SEE_SPEC}")
        present.add(pair)
        tcs = group.get("tcIds")
        if tcs is None and not flat:
            tcs = [t.get("tcId") for t in group.get("tests", []) if isinstance(t, dict)]
        for tc in tcs or []:
            if tc not in by_tc:
                raise ValueError(f"{where}: testGroups[{k}] ({label}) lists tcId {tc!r}, which no vector has")
            if tc in group_of:
                other = group_of[tc]
                raise ValueError(f"{where}: tcId {tc} ({by_tc[tc]['id']}) is in "
                                 + (f"testGroups[{k}] twice" if other == k else
                                    f"testGroups[{other}] and testGroups[{k}]") + " (each vector is in one group)")
            group_of[tc] = k
            vec = by_tc[tc]
            if (vec.get("stage"), vec.get("variant")) != pair:
                raise ValueError(f"{where}: vector {vec['id']!r} is {vec.get('stage')}/{vec.get('variant')} but "
                                 f"its group testGroups[{k}] is {label}")
        tests = group.get("tests")
        if flat and tests is not None:
            if [t.get("tcId") if isinstance(t, dict) else None for t in tests] != list(tcs or []):
                raise ValueError(f"{where}: testGroups[{k}] ({label}): its tests are not the vectors its tcIds "
                                 f"list, in that order")
            for t in tests:
                if t != by_tc[t["tcId"]]:
                    raise ValueError(f"{where}: testGroups[{k}] ({label}): its tests differ from the flat "
                                     f"'vectors' list at tcId {t['tcId']} (a 2.0 and a 2.1 reader would check "
                                     f"different vectors)")
    loose = [v for v in items if v.get("tcId") not in group_of]
    if loose:
        raise ValueError(f"{where}: vector {loose[0].get('id')!r} (tcId {loose[0].get('tcId')}) is in no group"
                         + (f" ({len(loose)} vectors in all)" if len(loose) > 1 else ""))
    required = GROUPS_2_0 if version == "2.0" else known
    missing = sorted(required - present)
    if missing:
        raise ValueError(f"{where}: no test group for {', '.join(f'{a}/{b}' for a, b in missing[:4])}, which the "
                         f"checker's registry (rotref.spec) has: a group removed or relabelled? (see "
                         f"{spec_section(missing[0][0])})")
    notes = doc.get("notes") or {}
    for vec in items:
        for flag in vec.get("flags") or []:
            if flag not in notes:
                raise ValueError(f"{where}: flag {flag!r} of vector {vec['id']!r} has no note in 'notes'")


def load_vectors(path: str) -> list[dict]:
    """The vectors of a vector file (format 2.0 or 2.1), checked against the checker's own schema, for
    unique ids and tcIds, and for groups that match the vectors and the registry.

    Returns a list of dicts with ``id``, ``tcId``, ``stage``, ``variant``, ``result``, ``flags``, and
    for valid and acceptable vectors ``expected`` (the trees), ``leaves`` (``{field: {path:
    number}}``), ``tolerance`` and ``accuracy`` (``{field: number}``) and ``minimum_lre`` (the group's
    ``minimumLre`` or None).
    """
    text = _read_text(path, "vectors")
    doc = _parse_json(text, path, "vectors", strict=True)
    where = f"vectors file {path!r}"
    if not isinstance(doc, dict) or not (isinstance(doc.get("vectors"), list)
                                         or isinstance(doc.get("testGroups"), list)):
        raise ValueError(f"{where}: expected an object with a list 'vectors' (or 'testGroups'); {SEE_SPEC}")
    version = doc.get("version")
    if version not in VECTOR_SCHEMAS:
        raise ValueError(f"{where}: format version {str(version)[:20]!r} is not one this checker reads "
                         f"({', '.join(VECTOR_SCHEMAS)}); {SEE_SPEC}")
    items = _group_vectors(doc)
    if not items:
        raise ValueError(f"{where}: holds no vectors (an empty file checks nothing)")
    if not isinstance(doc.get("vectors"), list):  # Wycheproof layout: validate its flat equivalent
        groups = [g if version != "2.0" else {k: v for k, v in g.items() if k != "tests"}
                  for g in doc["testGroups"] if isinstance(g, dict)]
        for g, full in zip(groups, doc["testGroups"]):
            g.setdefault("tcIds", [t.get("tcId") for t in full.get("tests", []) if isinstance(t, dict)])
        _validate_vectors(dict(doc, testGroups=groups, vectors=items), path, version)
    else:
        _validate_vectors(doc, path, version)
    count = doc.get("numberOfVectors")
    if count is not None and count != len(items):
        raise ValueError(f"{where}: numberOfVectors is {count} but the file holds {len(items)} vectors")
    for k, vec in enumerate(items):
        if not isinstance(vec, dict):
            raise ValueError(f"{where}: vectors[{k}] is not an object")
        vid = vec.get("id")
        if not isinstance(vid, str) or not vid:
            raise ValueError(f"{where}: vectors[{k}] has no string 'id'")
        _text(vid, where, f"vectors[{k}].id")
    _unique_ids(items, where)
    _check_groups(doc, items, version, where)
    minimum = {}
    for group in doc.get("testGroups") or []:
        for tc in group.get("tcIds") or [t.get("tcId") for t in group.get("tests", [])]:
            minimum[tc] = group.get("minimumLre")
    out = []
    for vec in items:
        vid = vec["id"]
        stage, result = vec.get("stage"), vec.get("result")
        if not isinstance(stage, str):
            raise ValueError(f"{where}: vector {vid!r} has no string 'stage'")
        if result not in RESULTS:
            raise ValueError(f"{where}: vector {vid!r}: 'result' must be one of {', '.join(RESULTS)}")
        tc = vec.get("tcId")
        item = {"id": vid, "stage": stage, "variant": str(vec.get("variant", "")), "result": result,
                "tcId": tc if isinstance(tc, int) and not isinstance(tc, bool) else None,
                "flags": list(vec.get("flags") or []), "objective": vec.get("objective"),
                "minimum_lre": minimum.get(tc)}
        if _is_number(vec.get("objective")) and stage in _OBJECTIVE_STAGES:
            item["points"] = vec.get("inputs", {}).get("points")
        if result != "invalid":
            expected, tolerance = vec.get("expected"), vec.get("tolerance")
            if not isinstance(expected, dict) or not expected:
                raise ValueError(f"{where}: {result} vector {vid!r} has no 'expected' object")
            if not isinstance(tolerance, dict):
                raise ValueError(f"{where}: {result} vector {vid!r} has no 'tolerance' object")
            accuracy = vec.get("accuracy") if isinstance(vec.get("accuracy"), dict) else {}
            item["expected"], item["leaves"], item["tolerance"], item["accuracy"] = {}, {}, {}, {}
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
                acc = accuracy.get(name)
                item["accuracy"][name] = float(min(acc, LRE_CAP)) if _is_number(acc) and acc >= 0 else float(LRE_CAP)
        out.append(item)
    return out


_Shapes = Mapping[str, Mapping[str, Any]]
"""``{vector id: {field: expected tree or None}}``, what the results readers check an entry against."""


class Results(dict[str, dict[str, Any]]):
    """``{vector id: entry}`` read from a results file; ``unknown`` counts entries for unknown ids."""

    unknown: int = 0


def _results_schema() -> dict[str, Any]:
    """The checker's results schema (``data/results.schema.json``), as JSON and compiled."""
    path = _DATA_DIR / RESULTS_SCHEMA
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"the checker's own schema {str(path)!r} cannot be read ({exc}); reinstall rotref") from None
    return {"json": doc, "validator": _jsonschema.compile_schema(doc)}


def _results_from_json(doc: Any, path: str, shapes: _Shapes | None) -> Results:
    where = f"results file {path!r}"
    if not isinstance(doc, dict) or not isinstance(doc.get("results"), dict):
        raise ValueError(f"{where}: expected an object {{\"results\": {{\"<vector id>\": {{...}}}}}} "
                         f"(data/{RESULTS_SCHEMA})")
    out = _results_entries(doc, where, shapes)
    error = _results_schema()["validator"].error(doc)
    if error is not None:
        raise ValueError(f"{where} breaks {RESULTS_SCHEMA} at {_place(error.path)}: {error.message[:160]}")
    return out


def _results_entries(doc: dict, where: str, shapes: _Shapes | None) -> Results:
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
    want = _results_schema()["json"]["x-csv"]["header"]
    if [h.strip() for h in header] != want:
        raise ValueError(f"{where}: the header must be {','.join(want)} (data/{RESULTS_SCHEMA}), got "
                         f"{','.join(header)[:60]!r}")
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


def digits_agreed(got: float, want: float, cap: float = LRE_CAP) -> float:
    """Digits agreed, the log relative error of NIST StRD: ``-log10(|got - want| / |want|)``.

    When ``want`` is 0 the absolute error's digits, ``-log10 |got|``. Capped at ``cap``, the certified
    accuracy of the value (digits; at most :data:`LRE_CAP`), and at least 0; a non-finite ``got`` agrees
    in no digit.
    """
    cap = min(float(cap), float(LRE_CAP))
    if not math.isfinite(got):
        return 0.0
    err = abs(got - want)
    if err == 0:
        return cap
    rel = err / abs(want) if want != 0 else err
    if rel == 0:  # the relative error underflowed: agreement beyond any cap
        return cap
    return max(0.0, min(cap, -math.log10(rel)))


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
            variants: Collection[str] = (), ids: Collection[str] = (), strict: bool = False) -> list[Outcome]:
    """One :class:`Outcome` per vector, in file order; vectors not selected by the filters are skipped.

    An invalid or acceptable vector without an entry is a refusal untested (``untested``): skipped, or
    with ``strict`` missing (a failure), so that a harness that crashes on bad input cannot pass.
    """
    out = []
    for vec in vectors:
        vid, stage = vec["id"], vec["stage"]
        minimum = vec.get("minimum_lre")
        base = dict(variant=vec.get("variant", ""), result=vec["result"], tc_id=vec.get("tcId"),
                    minimum_digits=float(minimum) if _is_number(minimum) else None)
        if not _select(vec, stages, variants, ids):
            out.append(Outcome(vid, stage, "skipped", math.nan, math.nan, "filtered out", selected=False, **base))
            continue
        entry = results.get(vid)
        refused = entry is not None and "error" in entry
        if vec["result"] == "invalid" or (vec["result"] == "acceptable" and (entry is None or refused)):
            why = "either answer is acceptable" if vec["result"] == "acceptable" else "refused as required"
            if entry is None:
                what = "refusal untested" if vec["result"] == "invalid" else "untested (a refusal or an answer passes)"
                out.append(Outcome(vid, stage, "missing" if strict else "skipped", math.nan, math.nan,
                                   f"{what}: no entry" + (" (--strict)" if strict else ""), untested=True, **base))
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
        digits, cap = math.inf, math.nan
        problems = []
        leaves_of = vec.get("leaves") or {f: _flatten(t, f, "") for f, t in vec["expected"].items()}
        accuracy = vec.get("accuracy") or {}
        for name, leaves in leaves_of.items():
            tol = vec["tolerance"][name]
            field_cap = float(accuracy.get(name, LRE_CAP))
            _legacy_shape_check(vid, name, leaves, entry, results_path)
            if not any(k in entry for k in leaves):
                problems.append(f"{name} missing")
                worst = (math.inf, math.inf, tol, name)
                digits, cap = 0.0, field_cap
                continue
            for key, want in leaves.items():
                got = entry[key]
                err = abs(got - want) if math.isfinite(got) else math.inf
                ratio = err / tol if tol > 0 else (0.0 if err == 0 else math.inf)
                d = digits_agreed(got, want, field_cap)
                if d < digits:
                    digits, cap = d, field_cap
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
        outcome = Outcome(vid, stage, status, worst[1], worst[2], detail, worst_field=worst[3],
                          digits=digits if math.isfinite(digits) else math.nan, objective=objective,
                          digits_cap=cap, **base)
        if outcome.below_minimum:
            note = f"{outcome.digits:.1f} digits agreed, below the group's minimum {outcome.minimum_digits:g}"
            outcome = dataclasses.replace(outcome, detail=f"{detail}; {note}" if detail else note)
        out.append(outcome)
    return out


def _digits_text(o: Outcome) -> str:
    if math.isnan(o.digits):
        return "-"
    text = f"{o.digits:.1f}/{o.digits_cap:.0f}" if math.isfinite(o.digits_cap) else f"{o.digits:.1f}"
    if o.minimum_digits is not None:
        text += f" {'<' if o.below_minimum else '>='} {o.minimum_digits:g}"
    return text


def format_table(outcomes: list[Outcome], failures_only: bool = False) -> str:
    """The per-vector table of the selected vectors: id, stage, verdict, worst error / tolerance, and the
    digits agreed beside the verdict (LRE / the certified accuracy, and the group's minimum if given)."""
    rows = [o for o in outcomes if o.selected and (o.failed or not failures_only)]
    width = max([len(o.id) for o in rows] + [2])
    swidth = max([len(o.stage) for o in rows] + [5])
    lines = [f"{'id':<{width}}  {'stage':<{swidth}}  {'status':<7}  {'digits':<11}  worst error / tolerance"]
    for o in rows:
        err = "-" if math.isnan(o.worst_error) else f"{o.worst_error:.2e} / {o.worst_tolerance:.2e}"
        status = "UNTESTED" if o.untested and o.status == "skipped" else o.status.upper()
        detail = f"  {o.detail}" if o.detail and (o.status != "pass" or o.below_minimum) else ""
        lines.append(f"{o.id:<{width}}  {o.stage:<{swidth}}  {status:<7}  {_digits_text(o):<11}  {err:<23}{detail}")
    return "\n".join(lines)


def _counts(outcomes: Sequence[Outcome]) -> dict[str, int]:
    return {s: sum(o.status == s for o in outcomes) for s in spec.VERDICTS}


def _untested(outcomes: Sequence[Outcome]) -> list[Outcome]:
    return [o for o in outcomes if o.untested and o.result == "invalid"]


def summary(outcomes: list[Outcome], unknown: int = 0) -> str:
    """One summary line."""
    count = _counts(outcomes)
    filtered = sum(not o.selected for o in outcomes)
    untested = len(_untested(outcomes))
    others = sum(o.untested for o in outcomes) - untested
    text = (f"{len(outcomes)} vectors: {count['pass']} passed, {count['fail']} failed, {count['missing']} missing, "
            f"{count['skipped']} skipped")
    parts = [f"{filtered} filtered out"] if filtered else []
    parts.append(f"{untested} refusal untested" + (" (no entry for an invalid vector)" if untested else ""))
    if others:
        parts.append(f"{others} acceptable without an entry")
    text += f" ({', '.join(parts)})"
    if unknown:
        text += f"; {unknown} result(s) for unknown ids ignored"
    return text


def _num(x: float | None) -> float | None:
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def report(outcomes: list[Outcome], vectors_path: str, results_path: str, unknown: int = 0,
           filters: Mapping[str, Collection[str]] | None = None, strict: bool = False) -> dict[str, Any]:
    """The machine-readable report (``--json``), valid against ``data/check-report.schema.json``."""
    count = _counts(outcomes)
    code = 1 if any(o.failed for o in outcomes) else 0
    return {
        "schema": REPORT_SCHEMA,
        "version": REPORT_VERSION,
        "vectors": str(vectors_path),
        "results": str(results_path),
        "filters": {k: sorted(v) for k, v in (filters or {}).items()},
        "strict": strict,
        "summary": {"vectors": len(outcomes), "passed": count["pass"], "failed": count["fail"],
                    "missing": count["missing"], "skipped": count["skipped"],
                    "filteredOut": sum(not o.selected for o in outcomes), "unknownResults": unknown,
                    "refusalUntested": len(_untested(outcomes)), "untested": sum(o.untested for o in outcomes),
                    "belowMinimumDigits": sum(o.below_minimum for o in outcomes), "exitCode": code},
        "outcomes": [{"id": o.id, "tcId": o.tc_id, "stage": o.stage, "variant": o.variant, "result": o.result,
                      "verdict": o.status, "untested": o.untested, "worstField": o.worst_field,
                      "worstError": None if math.isnan(o.worst_error) else
                      (o.worst_error if math.isfinite(o.worst_error) else "Infinity"),
                      "tolerance": _num(o.worst_tolerance),
                      "errorOverTolerance": None if math.isnan(o.ratio) else
                      (o.ratio if math.isfinite(o.ratio) else "Infinity"),
                      "digitsAgreed": _num(o.digits), "digitsCap": _num(o.digits_cap),
                      "minimumDigits": o.minimum_digits, "belowMinimum": o.below_minimum,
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
                "malformed (2).\nan invalid vector without an entry is reported as 'refusal untested' (a failure "
                "under --strict).\ndigits: the digits agreed (NIST StRD's LRE) / the certified accuracy, and the "
                "group's minimum.\n\n"
                f"the rules, the stages and the formats: the book's Specification chapter,\n  {SPEC_PAGE}\n"
                f"  one section a stage, #spec-STAGE: {spec_section('plane')}, ...\n"
                "the JSON Schemas (vector file, results file, this report): data/vectors.schema.json,\n"
                f"  data/{RESULTS_SCHEMA}, data/{REPORT_SCHEMA} (rewrite: python -m rotref vectors --schemas)")
    parser = ArgumentParser(prog="python -m rotref check",
                            description="Compare an implementation's results with the test vectors; one line per "
                                        "vector with its verdict\nand the digits agreed (rules: the Specification "
                                        f"chapter, {SPEC_PAGE}).",
                            epilog="examples:\n  python -m rotref check data/vectors.json results.json\n"
                                   "  python -m rotref check --stage plane --json report.json data/vectors.json "
                                   "results.json\n  my_harness | python -m rotref check data/vectors.json - "
                                   "--strict\n  python -m rotref check data/vectors.json results.csv "
                                   "--failures-only\n\n" + epilog)
    parser.add_argument("vectors", help="vector file written by 'python -m rotref vectors' (format 2.0 or 2.1; "
                                        "'-': standard input)")
    parser.add_argument("results", help="results file: JSON {\"results\": {...}} or CSV id,field,value "
                                        f"(data/{RESULTS_SCHEMA}; '-': standard input)")
    parser.add_argument("--failures-only", action="store_true", help="list only failing or missing vectors")
    parser.add_argument("--strict", action="store_true",
                        help="fail invalid (and acceptable) vectors that have no entry: every refusal tested")
    parser.add_argument("--stage", action="append", metavar="STAGE",
                        help="check only this stage (repeat or comma-separate for several); others are skipped")
    parser.add_argument("--variant", action="append", metavar="VARIANT", help="check only this variant")
    parser.add_argument("--id", action="append", metavar="ID", help="check only this vector id or tcId")
    parser.add_argument("--json", nargs="?", const="-", metavar="FILE",
                        help=f"write the report as JSON (data/{REPORT_SCHEMA}) to FILE, or to standard "
                             "output instead of the table when FILE is omitted")
    return parser.parse_args(argv)


def _print(text: str) -> None:

    sys.stdout.write(text + "\n")


def main(argv: list[str]) -> int:
    """``python -m rotref check VECTORS RESULTS [options]``; exit 0 pass, 1 fail, 2 bad input."""
    args = parse_args(argv)
    if args.vectors == args.results == "-":
        raise ValueError("only one of VECTORS and RESULTS can be '-' (standard input)")
    vectors = load_vectors(args.vectors)
    filters = {"stage": _split(args.stage), "variant": _split(args.variant), "id": _split(args.id)}
    known = {v["stage"] for v in vectors}, {v["variant"] for v in vectors}
    for name, have in (("stage", known[0]), ("variant", known[1])):
        unknown_names = sorted(filters[name] - have)
        if unknown_names:
            raise ValueError(f"--{name} {unknown_names[0]!r} matches no vector (the file has "
                             f"{', '.join(sorted(have))})")
    results = load_results(args.results, vectors)
    outcomes = compare(vectors, results, args.results, filters["stage"], filters["variant"], filters["id"],
                       strict=args.strict)
    if filters["id"] and not any(o.selected for o in outcomes):
        raise ValueError(f"--id {sorted(filters['id'])[0]!r} matches no vector")
    code = 1 if any(o.failed for o in outcomes) else 0
    try:
        if args.json is not None:
            text = json.dumps(report(outcomes, args.vectors, args.results, results.unknown,
                                     {k: v for k, v in filters.items() if v}, args.strict), indent=1,
                              ensure_ascii=False)
            if args.json == "-":
                _print(text)
                return code
            Path(args.json).write_text(text + "\n", encoding="utf-8")
        _print(format_table(outcomes, args.failures_only))
        _print(summary(outcomes, results.unknown))
        untested = _untested(outcomes)
        if untested and not args.strict:
            _print(f"REFUSAL UNTESTED: {len(untested)} invalid vector(s) have no entry (a harness that fails on bad "
                   f"input would pass unseen; --strict fails them)")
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

"""Hand-made vector files for the checker's tests, built from the committed ``data/vectors.json``.

Whatever the committed file's version, :func:`as_20` and :func:`as_21` give a consistent file of format
2.0 and of format 2.1 (``/work/helpers/format21.md``; the book's Specification chapter): a 2.1 file made
from a 2.0 one gets objects for notes, a group ``type``, ``source`` and nested ``tests``, a difficulty
for every vector, and a group for every stage and variant of the registry (a copy of a sibling
variant's vectors where the committed file has none: the checker judges the file's structure, not the
numbers). While the packaged schema is still the 2.0 one, :func:`schema_21` widens it to accept 2.1,
and the tests point the checker at that widened copy; once the packaged schema knows 2.1 it is used.

Run as a script it writes a large vector file, the committed groups repeated with new ids and tcIds::

    python tests/check_files.py /tmp/big.json --megabytes 45 [--version 2.0|2.1]
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "data" / "vectors.json"
SCHEMA = ROOT / "data" / "vectors.schema.json"
SCHEMA_20 = ROOT / "data" / "vectors-2.0.schema.json"

BUG_TYPES = ["BASIC", "EDGE_CASE", "MODIFIED_PARAMETER", "MISSING_STEP", "KNOWN_BUG", "FUNCTIONALITY",
             "WRONG_PRIMITIVE", "DEFINED", "PAPER"]


def committed() -> dict:
    """The committed vector file (a fresh copy)."""
    return json.loads(VECTORS.read_text(encoding="utf-8"))


def packaged_knows_21() -> bool:
    """Whether the packaged vector schema already describes format 2.1 (its top level has 'algorithm')."""
    return "algorithm" in json.loads(SCHEMA.read_text(encoding="utf-8"))["properties"]


def consistent(doc: dict) -> dict:
    """``doc`` made consistent with its flat list: numberOfVectors, every group's tcIds (those of
    vectors still there) and nested tests (the flat list's objects themselves, so that a test changing
    a vector changes it for 2.0 and 2.1 readers alike)."""
    by_tc = {v["tcId"]: v for v in doc["vectors"]}
    for g in doc["testGroups"]:
        g["tcIds"] = [t for t in g["tcIds"] if t in by_tc]
        if "tests" in g:
            g["tests"] = [by_tc[t] for t in g["tcIds"]]
    doc["testGroups"] = [g for g in doc["testGroups"] if g["tcIds"]]
    doc["numberOfVectors"] = len(doc["vectors"])
    return doc


def as_20(doc: dict) -> dict:
    """A consistent format-2.0 file from ``doc`` (2.0 or 2.1)."""
    doc = copy.deepcopy(doc)
    if doc.get("version") == "2.0":
        return doc
    schema = json.loads(SCHEMA_20.read_text(encoding="utf-8"))
    d = schema["definitions"]
    top = set(schema["properties"])
    vec_keys, in_keys, group_keys = set(d["vector"]["properties"]), set(d["inputs"]["properties"]), \
        set(d["testGroup"]["properties"])
    stage_names = set(d["stageName"]["enum"])
    out = {k: v for k, v in doc.items() if k in top}
    out["version"] = "2.0"
    out["notes"] = {k: (v["description"] if isinstance(v, dict) else v) for k, v in doc["notes"].items()}
    vectors = []
    for v in doc["vectors"]:
        if v["stage"] not in stage_names:
            continue
        v = {k: x for k, x in v.items() if k in vec_keys}
        v["inputs"] = {k: x for k, x in v["inputs"].items() if k in in_keys}
        vectors.append(v)
    out["vectors"] = vectors
    out["testGroups"] = [{k: x for k, x in g.items() if k in group_keys} for g in doc["testGroups"]
                         if g["stage"] in stage_names]
    used = {f for v in vectors for f in v["flags"]}
    out["notes"] = {k: v for k, v in out["notes"].items() if k in used}
    return consistent(out)


def _clone_missing_groups(doc: dict) -> None:
    """A group for every registry stage/variant the file lacks: a copy of a sibling variant's group."""
    from rotref import spec

    have = {(g["stage"], g["variant"]) for g in doc["testGroups"]}
    by_tc = {v["tcId"]: v for v in doc["vectors"]}
    next_tc = max(by_tc) + 1
    for stage in spec.stages():
        for variant in spec.variants(stage):
            if (stage, variant) in have:
                continue
            sibling = next(g for g in doc["testGroups"] if g["stage"] == stage)
            group = copy.deepcopy(sibling)
            group["variant"] = variant
            group["model"] = spec.group_model(stage, variant)
            group["tcIds"] = []
            for tc in sibling["tcIds"]:
                v = copy.deepcopy(by_tc[tc])
                v["variant"], v["tcId"] = variant, next_tc
                v["id"] = f"{v['id']}-as-{variant}"
                group["tcIds"].append(next_tc)
                doc["vectors"].append(v)
                next_tc += 1
            doc["testGroups"].append(group)


def as_21(doc: dict) -> dict:
    """A consistent format-2.1 file from ``doc`` (2.0 or 2.1)."""
    doc = copy.deepcopy(doc)
    if doc.get("version") == "2.1":
        return consistent(doc)
    _clone_missing_groups(doc)
    out = {"schema": doc["schema"], "version": "2.1",
           "algorithm": "rotref circle-section estimation (Lu et al. 2021)"}
    out.update({k: v for k, v in doc.items() if k not in out})
    out["notes"] = {k: {"bugType": "PAPER" if k.startswith("Paper") else "EDGE_CASE", "description": v,
                        "effect": "an implementation that mishandles this case gets a wrong answer"}
                    for k, v in doc["notes"].items()}
    for v in out["vectors"]:
        v.setdefault("difficulty", "average")
    for g in out["testGroups"]:
        g["type"] = "".join(p.capitalize() for p in g["stage"].split("_")) + "Test"
        g["source"] = {"name": "rotref.highprec", "version": "0.1.0", "digits": 50}
    return consistent(_with_tests(out))


def _with_tests(doc: dict) -> dict:
    for g in doc["testGroups"]:
        g["tests"] = []
    return doc


def schema_21(schema: dict) -> dict:
    """The 2.0 schema widened to accept the 2.1 additions (for tests run before the packaged schema has them)."""
    s = copy.deepcopy(schema)
    s["properties"]["algorithm"] = {"type": "string", "minLength": 1}
    s["required"] = s["required"] + ["algorithm"]
    s["properties"]["notes"]["additionalProperties"] = {
        "type": "object", "additionalProperties": False, "required": ["bugType", "description", "effect"],
        "properties": {"bugType": {"enum": BUG_TYPES}, "description": {"type": "string", "minLength": 1},
                       "effect": {"type": "string", "minLength": 1},
                       "links": {"type": "array", "items": {"type": "string"}}}}
    d = s["definitions"]
    d["testGroup"]["properties"].update({
        "type": {"type": "string", "pattern": "^[A-Z][A-Za-z0-9]*Test$"},
        "source": {"type": "object", "required": ["name", "version", "digits"],
                   "properties": {"name": {"type": "string"}, "version": {"type": "string"},
                                  "digits": {"type": "integer", "minimum": 1}}},
        "tests": {"type": "array", "items": {"$ref": "#/definitions/vector"}},
        "minimumLre": {"type": "number", "minimum": 0}})
    d["testGroup"]["required"] = d["testGroup"]["required"] + ["type", "source", "tests"]
    d["vector"]["properties"]["certified"] = {"type": "object"}
    d["vector"]["required"] = d["vector"]["required"] + ["difficulty"]
    d["inputs"]["properties"]["start"] = {"type": "object"}
    return s


def subset(doc: dict, per_group: int = 1) -> dict:
    """A consistent smaller file: the first ``per_group`` vectors of every group."""
    doc = copy.deepcopy(doc)
    keep = {t for g in doc["testGroups"] for t in g["tcIds"][:per_group]}
    doc["vectors"] = [v for v in doc["vectors"] if v["tcId"] in keep]
    used = {f for v in doc["vectors"] for f in v["flags"]}
    doc["notes"] = {k: v for k, v in doc["notes"].items() if k in used}
    return consistent(doc)


def repeated(doc: dict, copies: int) -> dict:
    """``doc`` with every group repeated ``copies`` times in all, the copies' ids and tcIds new."""
    doc = copy.deepcopy(doc)
    by_tc = {v["tcId"]: v for v in doc["vectors"]}
    step = max(by_tc)
    groups, vectors = list(doc["testGroups"]), list(doc["vectors"])
    for k in range(1, copies):
        for g in doc["testGroups"]:
            new = {key: x for key, x in g.items() if key != "tests"}
            new["tcIds"] = [t + k * step for t in g["tcIds"]]
            if "tests" in g:
                new["tests"] = []
            groups.append(new)
            for t in g["tcIds"]:
                v = dict(by_tc[t], tcId=t + k * step, id=f"{by_tc[t]['id']}-copy{k}")
                vectors.append(v)
    doc["testGroups"], doc["vectors"] = groups, vectors
    return consistent(doc)


def megabytes(doc: dict, size: float) -> dict:
    """``doc`` repeated to about ``size`` MB of JSON."""
    one = len(json.dumps(doc))
    return repeated(doc, max(1, int(size * 1e6 / one)))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="write a large vector file for the checker")
    parser.add_argument("out")
    parser.add_argument("--megabytes", type=float, default=45.0)
    parser.add_argument("--version", choices=["2.0", "2.1"], default="2.0")
    args = parser.parse_args(argv)
    base = as_20(committed()) if args.version == "2.0" else as_21(committed())
    Path(args.out).write_text(json.dumps(megabytes(base, args.megabytes)), encoding="utf-8")
    if args.version == "2.1" and not packaged_knows_21():
        path = Path(args.out).with_suffix(".schema.json")
        path.write_text(json.dumps(schema_21(json.loads(SCHEMA.read_text(encoding="utf-8")))), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

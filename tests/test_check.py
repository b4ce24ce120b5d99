"""``python -m rotref check``: pass, fail (naming the vector), and clean refusal of malformed files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rotref import __main__ as cli
from rotref import check

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "data" / "vectors.json"


@pytest.fixture(scope="module")
def doc():
    return json.loads(VECTORS.read_text(encoding="utf-8"))


def own_expected(doc):
    """Every valid vector's own expected values, every invalid vector refused."""
    res = {}
    for v in doc["vectors"]:
        res[v["id"]] = v["expected"] if v["result"] == "valid" else {"error": "refused"}
    return json.loads(json.dumps(res))  # a copy: tests modify it


def write(tmp_path, name, obj):
    p = tmp_path / name
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj), encoding="utf-8")
    return str(p)


def run(capsys, *args):
    code = cli.main(["check", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def first_valid(doc, stage=None):
    return next(v for v in doc["vectors"] if v["result"] == "valid" and (stage is None or v["stage"] == stage))


def test_acceptance_subprocess(doc, tmp_path):
    """The issue's acceptance: own expected -> 0; one value off -> 1 naming it; truncated -> 2, one line."""
    res = own_expected(doc)
    good = write(tmp_path, "r.json", {"results": res})
    p = subprocess.run([sys.executable, "-m", "rotref", "check", str(VECTORS), good], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    assert " 0 failed, 0 missing" in p.stdout

    v = first_valid(doc, "equal_weight")
    bad = json.loads(json.dumps(res))
    bad[v["id"]]["radius"] += 10 * v["tolerance"]["radius"]
    badf = write(tmp_path, "bad.json", {"results": bad})
    p = subprocess.run([sys.executable, "-m", "rotref", "check", str(VECTORS), badf], capture_output=True, text=True)
    assert p.returncode == 1
    assert f"FAILED: {v['id']}" in p.stdout

    text = Path(good).read_text()
    trunc = write(tmp_path, "trunc.json", text[: len(text) // 2])
    p = subprocess.run([sys.executable, "-m", "rotref", "check", str(VECTORS), trunc], capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "not valid JSON" in p.stderr


def test_pass_only_valid_entries(doc, tmp_path, capsys):
    """Results for the valid vectors only: invalid vectors are skipped, exit 0."""
    res = {v["id"]: v["expected"] for v in doc["vectors"] if v["result"] == "valid"}
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 0
    n_invalid = sum(v["result"] == "invalid" for v in doc["vectors"])
    assert f"{n_invalid} skipped" in out


def test_within_tolerance_passes(doc, tmp_path, capsys):
    res = own_expected(doc)
    v = first_valid(doc, "classical_circle")
    res[v["id"]]["center"][1] += 0.5 * v["tolerance"]["center"]
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 0, out


def test_missing_vector_named(doc, tmp_path, capsys):
    res = own_expected(doc)
    v = first_valid(doc, "plane")
    del res[v["id"]]
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 1 and v["id"] in out.splitlines()[-1] and "MISSING" in out


def test_missing_field_and_nan_fail(doc, tmp_path, capsys):
    res = own_expected(doc)
    v = first_valid(doc, "equal_weight")
    del res[v["id"]]["radius"]
    w = first_valid(doc, "classical_circle")
    res[w["id"]]["radius"] = float("nan")
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", json.dumps({"results": res})))
    assert code == 1
    last = out.splitlines()[-1]
    assert v["id"] in last and w["id"] in last


def test_invalid_vector_accepted_fails(doc, tmp_path, capsys):
    res = own_expected(doc)
    v = next(v for v in doc["vectors"] if v["result"] == "invalid")
    res[v["id"]] = {"center": [0, 0, 0], "radius": 1}
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 1 and v["id"] in out.splitlines()[-1]


def test_valid_vector_refused_fails(doc, tmp_path, capsys):
    res = own_expected(doc)
    v = first_valid(doc)
    res[v["id"]] = {"error": "cannot"}
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 1 and v["id"] in out.splitlines()[-1]


def _csv(doc, mutate=None):
    lines = ["id,field,value"]
    for v in doc["vectors"]:
        if v["result"] == "invalid":
            lines.append(f"{v['id']},error,\"refused, as required\"")
            continue
        for field, value in v["expected"].items():
            for path, x in check._flatten(value, field, "").items():
                if mutate and mutate(v, path):
                    x = x + 1.0
                lines.append(f"{v['id']},{path},{x!r}")
    return "\n".join(lines) + "\n"


def test_csv_pass_and_fail(doc, tmp_path, capsys):
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.csv", _csv(doc)))
    assert code == 0, out
    target = first_valid(doc, "bisectors")["id"]
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "bad.csv", _csv(doc, lambda v, p: v["id"] == target
                                                                            and p == "directions.1.0")))
    assert code == 1 and target in out.splitlines()[-1]


def test_table_has_every_vector(doc, tmp_path, capsys):
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": own_expected(doc)}))
    body = out.splitlines()
    assert body[0].split()[:3] == ["id", "stage", "status"]
    assert len(body) == 1 + len(doc["vectors"]) + 1
    assert body[-1].startswith(f"{len(doc['vectors'])} vectors:")


MALFORMED_JSON = {
    "truncated": '{"results": {"a": {"radius": 1',
    "empty": "",
    "not_object": "[1, 2, 3]",
    "no_results": '{"answers": {}}',
    "results_list": '{"results": [1, 2]}',
    "entry_not_object": '{"results": {"plane-paper-verification-svd": [1, 2, 3]}}',
    "leaf_string": '{"results": {"plane-paper-verification-svd": {"offset": "12.5"}}}',
    "leaf_null": '{"results": {"plane-paper-verification-svd": {"offset": null}}}',
    "leaf_bool": '{"results": {"plane-paper-verification-svd": {"offset": true}}}',
    "nested_object": '{"results": {"plane-paper-verification-svd": {"normal": {"x": 1}}}}',
    "error_not_string": '{"results": {"plane-paper-verification-svd": {"error": 3}}}',
    "duplicate_key": '{"results": {"a": {"error": "x"}, "a": {"error": "y"}}}',
    "wrong_shape_long": '{"results": {"plane-paper-verification-svd": {"normal": [1, 2, 3, 4], "offset": 1}}}',
    "wrong_shape_scalar_list": '{"results": {"plane-paper-verification-svd": {"normal": [1, 2, 3], "offset": [1]}}}',
    "deep": '{"results": ' + "[" * 100000 + "]" * 100000 + "}",
}


@pytest.mark.parametrize("name", sorted(MALFORMED_JSON))
def test_malformed_results_json_exit_2(name, tmp_path, capsys):
    code, out, err = run(capsys, VECTORS, write(tmp_path, f"{name}.json", MALFORMED_JSON[name]))
    assert code == 2, (out, err)
    assert err.count("\n") == 1 and err.startswith("rotref check: error:") and "Traceback" not in err


MALFORMED_CSV = {
    "bad_header": "vector,field,value\nx,radius,1\n",
    "cells": "id,field,value\nplane-paper-verification-svd,offset\n",
    "not_number": "id,field,value\nplane-paper-verification-svd,offset,twelve\n",
    "duplicate": "id,field,value\nplane-paper-verification-svd,offset,1\nplane-paper-verification-svd,offset,2\n",
    "error_and_numbers": "id,field,value\nplane-paper-verification-svd,offset,1\nplane-paper-verification-svd,error,no\n",
    "nul": "id,field,value\na,radius,1\x00\n",
    "empty_id": "id,field,value\n,radius,1\n",
}


@pytest.mark.parametrize("name", sorted(MALFORMED_CSV))
def test_malformed_results_csv_exit_2(name, tmp_path, capsys):
    code, out, err = run(capsys, VECTORS, write(tmp_path, f"{name}.csv", MALFORMED_CSV[name]))
    assert code == 2, (out, err)
    assert err.count("\n") == 1 and "Traceback" not in err


def test_not_utf8_missing_and_too_large(doc, tmp_path, capsys, monkeypatch):
    p = tmp_path / "bin.json"
    p.write_bytes(b'{"results": {"\xff\xfe": 1}}')
    code, _, err = run(capsys, VECTORS, p)
    assert code == 2 and "UTF-8" in err
    code, _, err = run(capsys, VECTORS, tmp_path / "nope.json")
    assert code == 2 and err.count("\n") == 1
    good = write(tmp_path, "r.json", {"results": own_expected(doc)})
    monkeypatch.setattr(check, "MAX_BYTES", 1000)
    code, _, err = run(capsys, VECTORS, good)
    assert code == 2 and "too large" in err


def test_malformed_vectors_file_exit_2(doc, tmp_path, capsys):
    res = write(tmp_path, "r.json", {"results": {}})
    broken = json.loads(json.dumps(doc))
    del broken["vectors"][0]["tolerance"]
    for name, text in (("trunc", VECTORS.read_text()[:5000]), ("no_tol", json.dumps(broken)),
                       ("list", "[]"), ("dup", json.dumps({"vectors": [doc["vectors"][0]] * 2}))):
        code, _, err = run(capsys, write(tmp_path, f"v_{name}.json", text), res)
        assert code == 2 and err.count("\n") == 1, name


def test_usage_error_exit_2(capsys):
    code, _, err = run(capsys, VECTORS)
    assert code == 2 and err.count("\n") == 1

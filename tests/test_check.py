"""``python -m rotref check``: pass, fail (naming the vector), and clean refusal of malformed files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rotref import __main__ as cli
from rotref import check
from tests import check_files

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "data" / "vectors.json"


@pytest.fixture(scope="module")
def doc():
    return json.loads(VECTORS.read_text(encoding="utf-8"))


def own_expected(doc):
    """Every valid vector's own expected values, every invalid vector refused."""
    res = {}
    for v in doc["vectors"]:
        res[v["id"]] = v["expected"] if v["result"] != "invalid" else {"error": "refused"}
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
    n_invalid = sum(v["result"] != "valid" for v in doc["vectors"])  # invalid and acceptable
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


# ----------------------------------------------------------------------------------------------
# filters, the JSON report, digits agreed, acceptable vectors, the template, --help


def test_stage_filter_checks_only_that_stage(doc, tmp_path, capsys):
    res = {v["id"]: v["expected"] for v in doc["vectors"] if v["stage"] == "plane" and v["result"] == "valid"}
    res.update({v["id"]: {"error": "no"} for v in doc["vectors"] if v["stage"] == "plane" and v["result"] == "invalid"})
    path = write(tmp_path, "r.json", {"results": res})
    code, out, _ = run(capsys, VECTORS, path)
    assert code == 1  # unfiltered, every other valid vector is missing
    code, out, _ = run(capsys, VECTORS, path, "--stage", "plane")
    assert code == 0, out
    n_plane = sum(v["stage"] == "plane" for v in doc["vectors"])
    body = out.splitlines()
    assert len(body) == 1 + n_plane + 1 and all(" plane " in line for line in body[1:-1])
    assert f"{len(doc['vectors']) - n_plane} filtered out" in body[-1]


def test_variant_and_id_filters(doc, tmp_path, capsys):
    v = first_valid(doc, "equal_weight")
    path = write(tmp_path, "r.json", {"results": {v["id"]: v["expected"]}})
    code, out, _ = run(capsys, VECTORS, path, "--id", v["id"])
    assert code == 0 and out.count("PASS") == 1
    code, out, _ = run(capsys, VECTORS, path, "--id", str(v["tcId"]))
    assert code == 0 and out.count("PASS") == 1
    code, out, _ = run(capsys, VECTORS, path, "--stage", "equal_weight", "--variant", v["variant"])
    assert code == 1 and "MISSING" in out and v["id"] not in out.splitlines()[-1]
    for bad in (["--stage", "no_such_stage"], ["--variant", "nope"], ["--id", "nothing-here"]):
        code, _, err = run(capsys, VECTORS, path, *bad)
        assert code == 2 and err.count("\n") == 1, bad


def test_json_report_validates(doc, tmp_path, capsys):
    import jsonschema

    schema = json.loads((ROOT / "data" / "check-report.schema.json").read_text(encoding="utf-8"))
    jsonschema.Draft7Validator.check_schema(schema)
    res = own_expected(doc)
    v = first_valid(doc, "classical_circle")
    res[v["id"]]["radius"] = v["expected"]["radius"] * (1 + 1e-7)
    w = first_valid(doc, "plane")
    del res[w["id"]]
    path = write(tmp_path, "r.json", {"results": res})
    code, out, _ = run(capsys, VECTORS, path, "--json")
    report = json.loads(out)
    jsonschema.validate(report, schema, cls=jsonschema.Draft7Validator)
    assert code == 1 and report["summary"]["exitCode"] == 1
    by_id = {o["id"]: o for o in report["outcomes"]}
    assert by_id[v["id"]]["verdict"] == "fail" and by_id[v["id"]]["worstField"] == "radius"
    assert 6.5 < by_id[v["id"]]["digitsAgreed"] < 7.5  # a relative error of 1e-7: 7 digits
    assert by_id[w["id"]]["verdict"] == "missing"
    exact = next(o for o in report["outcomes"] if o["verdict"] == "pass" and o["worstError"] == 0)
    assert exact["digitsAgreed"] == 15
    assert all(o["tcId"] == k for k, o in enumerate(report["outcomes"], start=1))
    out_file = tmp_path / "report.json"
    code, table, _ = run(capsys, VECTORS, path, "--json", out_file, "--stage", "plane")
    filtered = json.loads(out_file.read_text())
    jsonschema.validate(filtered, schema, cls=jsonschema.Draft7Validator)
    assert filtered["filters"] == {"stage": ["plane"]} and table.splitlines()[0].startswith("id ")
    assert filtered["summary"]["filteredOut"] == len(doc["vectors"]) - sum(
        x["stage"] == "plane" for x in doc["vectors"])


def test_digits_agreed_is_strd_lre():
    assert check.digits_agreed(1.0, 1.0) == 15
    assert check.digits_agreed(1.001, 1.0) == pytest.approx(3.0, abs=1e-9)
    assert check.digits_agreed(2e-9, 0.0) == pytest.approx(-__import__("math").log10(2e-9))
    assert check.digits_agreed(5.0, 1.0) == 0.0
    assert check.digits_agreed(float("nan"), 1.0) == 0.0


def test_acceptable_rule(doc, tmp_path, capsys):
    acc = [v for v in doc["vectors"] if v["result"] == "acceptable"]
    assert acc and all("RefusalAllowed" in v["flags"] for v in acc)
    v = acc[0]
    res = own_expected(doc)
    for entry, want in (({"error": "too close to coplanar"}, 0), (v["expected"], 0), (None, 0)):
        r = json.loads(json.dumps(res))
        if entry is None:
            del r[v["id"]]
        else:
            r[v["id"]] = entry
        code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": r}))
        assert code == want, out[-400:]
    bad = json.loads(json.dumps(res))
    bad[v["id"]]["radius"] += 10 * v["tolerance"]["radius"]
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": bad}))
    assert code == 1 and v["id"] in out.splitlines()[-1]


def test_wycheproof_layout_read_the_same(doc, tmp_path, capsys):
    """testGroups[].tests[] instead of the flat list: same verdicts."""
    by_tc = {v["tcId"]: v for v in doc["vectors"]}
    groups = []
    for g in doc["testGroups"]:
        if doc["version"] == "2.0":  # tests without their stage and variant, which the group gives
            tests = [{k: x for k, x in by_tc[t].items() if k not in ("stage", "variant")} for t in g["tcIds"]]
            groups.append({"stage": g["stage"], "variant": g["variant"], "model": g["model"], "tests": tests})
        else:  # 2.1 nests the vectors themselves; the groups' tcIds are left out too
            groups.append({k: x for k, x in g.items() if k != "tcIds"})
    wyche = {k: x for k, x in doc.items() if k not in ("vectors", "testGroups")}
    wyche["testGroups"] = groups
    vfile = write(tmp_path, "wyche.json", wyche)
    res = own_expected(doc)
    v = first_valid(doc, "plane")
    res[v["id"]]["offset"] += 1
    rfile = write(tmp_path, "r.json", {"results": res})
    code1, out1, _ = run(capsys, VECTORS, rfile)
    code2, out2, _ = run(capsys, vfile, rfile)
    assert code1 == code2 == 1 and out1.splitlines()[-1] == out2.splitlines()[-1] == f"FAILED: {v['id']}"


def test_template_skeleton(doc, tmp_path, capsys):
    tfile = tmp_path / "template.json"
    assert cli.main(["vectors", "--template", "--out", str(tfile)]) == 0
    skeleton = json.loads(tfile.read_text())["results"]
    assert set(skeleton) == {v["id"] for v in doc["vectors"]}
    code, out, err = run(capsys, VECTORS, tfile)
    assert code == 1 and err == ""  # every vector fails until filled in, none is malformed
    n_pass = out.count(" PASS ")
    assert n_pass == 0, out
    for v in doc["vectors"]:  # fill it in
        skeleton[v["id"]] = v["expected"] if v["result"] != "invalid" else {"error": "refused"}
    code, _, _ = run(capsys, VECTORS, write(tmp_path, "filled.json", {"results": skeleton}))
    assert code == 0


def test_help_states_exit_codes():
    p = subprocess.run([sys.executable, "-m", "rotref", "check", "--help"], capture_output=True, text=True)
    assert p.returncode == 0
    for code, meaning in check.EXIT_CODES.items():
        assert f"  {code}  " in p.stdout and meaning.split()[0] in p.stdout
    for option in ("--stage", "--variant", "--id", "--json", "--strict"):
        assert option in p.stdout


def test_help_and_errors_point_to_the_specification_chapter(doc, tmp_path, capsys):
    """Issue 18 (point 10): the reader is sent to the book's chapter and the schemas, not to a docstring."""
    p = subprocess.run([sys.executable, "-m", "rotref", "check", "--help"], capture_output=True, text=True)
    text = " ".join(p.stdout.split())
    assert check.SPEC_PAGE in text and "python -m rotref vectors --schemas" in text
    assert "docstring" not in text and "rotref.check" not in text
    chapter = (ROOT / "notebooks" / (Path(check.SPEC_PAGE).stem + ".md")).read_text(encoding="utf-8")
    assert check.spec_section("plane") in text
    for stage in check.spec.stages():  # every stage's section anchor exists in the chapter
        assert f"({check.spec_section(stage).split('#')[1]})=" in chapter, stage
    bad = json.loads(json.dumps(doc))
    bad["vectors"][0]["surprise"] = 1
    code, _, err = run(capsys, write(tmp_path, "v.json", bad), write(tmp_path, "r.json", {"results": {}}))
    assert code == 2 and check.SPEC_PAGE in err and "vectors --schemas" in err


def test_digits_capped_at_the_certified_accuracy():
    """LRE as NIST StRD, capped at the value's certified accuracy; absolute digits when the value is 0."""
    assert check.digits_agreed(1.0, 1.0, cap=11) == 11
    assert check.digits_agreed(1.0 + 1e-13, 1.0, cap=11) == 11
    assert check.digits_agreed(1.0 + 1e-6, 1.0, cap=11) == pytest.approx(6.0, abs=1e-6)
    assert check.digits_agreed(0.0, 0.0, cap=9) == 9
    assert check.digits_agreed(1e-5, 0.0) == pytest.approx(5.0)
    assert check.digits_agreed(1.0, 1.0, cap=40) == check.LRE_CAP


def test_digits_beside_each_verdict(doc, tmp_path, capsys):
    """The table and the JSON report carry the digits agreed and their cap (the field's accuracy)."""
    vdoc = check_files.consistent(json.loads(json.dumps(doc)))
    v = first_valid(vdoc, "plane")
    v["accuracy"] = {k: 11 for k in v["accuracy"]}  # a value certified to 11 digits only
    vfile = write(tmp_path, "v.json", vdoc)
    res = own_expected(doc)
    code, out, _ = run(capsys, vfile, write(tmp_path, "r.json", {"results": res}), "--json")
    o = next(o for o in json.loads(out)["outcomes"] if o["id"] == v["id"])
    cap = 11
    assert o["verdict"] == "pass" and o["digitsAgreed"] == o["digitsCap"] == cap
    code, out, _ = run(capsys, vfile, write(tmp_path, "r.json", {"results": res}), "--id", v["id"])
    row = next(line for line in out.splitlines() if line.startswith(v["id"] + " "))
    assert f"PASS     {cap:.1f}/{cap}" in row


def test_results_schema_published_and_used(doc, tmp_path, capsys):
    """data/results.schema.json is a draft-07 schema that the committed template and own results meet,
    and the checker refuses a results file that breaks it, naming it."""
    import jsonschema

    schema = json.loads((ROOT / "data" / check.RESULTS_SCHEMA).read_text(encoding="utf-8"))
    jsonschema.Draft7Validator.check_schema(schema)
    assert schema["definitions"]["number"]["oneOf"][1]["enum"] == list(check.spec.NON_FINITE)
    jsonschema.validate({"results": own_expected(doc)}, schema, cls=jsonschema.Draft7Validator)
    for bad in ({"results": {"not-a-vector-id": 5}}, {"results": {"x": {"error": 3}}}, {"results": {"": {}}}):
        assert not jsonschema.Draft7Validator(schema).is_valid(bad)
        code, _, err = run(capsys, VECTORS, write(tmp_path, "r.json", bad))
        assert code == 2 and err.count("\n") == 1 and (check.RESULTS_SCHEMA in err or "must be" in err), err
    rows = "id;field;value\n"
    code, _, err = run(capsys, VECTORS, write(tmp_path, "r.csv", rows))
    assert code == 2 and check.RESULTS_SCHEMA in err


def test_report_counts_refusals_untested(doc, tmp_path, capsys):
    import jsonschema

    schema = json.loads((ROOT / "data" / "check-report.schema.json").read_text(encoding="utf-8"))
    res = {k: x for k, x in own_expected(doc).items() if "error" not in x}
    path = write(tmp_path, "r.json", {"results": res})
    invalid = sum(v["result"] == "invalid" for v in doc["vectors"])
    for strict in (False, True):
        code, out, _ = run(capsys, VECTORS, path, "--json", *(["--strict"] if strict else []))
        report = json.loads(out)
        jsonschema.validate(report, schema, cls=jsonschema.Draft7Validator)
        assert report["strict"] is strict and report["summary"]["refusalUntested"] == invalid
        assert code == report["summary"]["exitCode"] == int(strict)
        untested = [o for o in report["outcomes"] if o["untested"]]
        assert {o["verdict"] for o in untested} == {"missing" if strict else "skipped"}


def test_objective_tells_an_early_stop(doc, tmp_path, capsys):
    """A geometric fit off its minimum: the checker computes its objective and says it is higher."""
    v = next(x for x in doc["vectors"] if x["id"] == "circle_fit-average-geometric")
    res = own_expected(doc)
    res[v["id"]]["center"][0] += 1000 * v["tolerance"]["center"]
    path = write(tmp_path, "r.json", {"results": res})
    code, out, _ = run(capsys, VECTORS, path, "--id", v["id"])
    assert code == 1 and "higher: the solver stopped early" in out
    code, out, _ = run(capsys, VECTORS, path, "--id", v["id"], "--json")
    o = json.loads(out)["outcomes"][[x["id"] for x in doc["vectors"]].index(v["id"])]
    assert o["objective"]["certified"] == v["objective"] < o["objective"]["computed"]
    res[v["id"]] = json.loads(json.dumps(v["expected"]))
    res[v["id"]]["radius"] += 1e-3  # not a minimum either: also higher
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r2.json", {"results": res}), "--id", v["id"])
    assert code == 1 and "higher: the solver" in out
    res[v["id"]]["radius"] = v["expected"]["radius"] + 2 * v["tolerance"]["radius"]  # a hair off: flat
    code, out, _ = run(capsys, VECTORS, write(tmp_path, "r3.json", {"results": res}), "--id", v["id"])
    assert code == 1 and "not higher, to rounding" in out

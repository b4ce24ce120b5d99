"""The checker's robustness defects of issue 13, one test each: the right exit code and at most one
line on stderr (no traceback), and the verdict unchanged by where the output goes."""

from __future__ import annotations

import json
import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from rotref import __main__ as cli
from rotref import check

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "data" / "vectors.json"
PLANE = "plane-paper-verification-svd"


@pytest.fixture(scope="module")
def doc():
    return json.loads(VECTORS.read_text(encoding="utf-8"))


def own(doc):
    res = {v["id"]: (v["expected"] if v["result"] != "invalid" else {"error": "refused"}) for v in doc["vectors"]}
    return json.loads(json.dumps(res))  # a copy: tests modify it


def write(tmp_path, name, obj):
    p = tmp_path / name
    if isinstance(obj, bytes):
        p.write_bytes(obj)
    else:
        p.write_text(obj if isinstance(obj, str) else json.dumps(obj), encoding="utf-8")
    return str(p)


def run(capsys, *args):
    code = cli.main(["check", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err):
    return err.count("\n") == 1 and err.startswith("rotref check: error:") and "Traceback" not in err


def results_text(res):
    return json.dumps({"results": res})


# ----------------------------------------------------------------------------------------------
# 310+-digit integers


def test_huge_integer_in_results_is_a_number(doc, tmp_path, capsys):
    """An integer of 400 digits is the double it rounds to (infinity): the vector fails, exit 1."""
    res = own(doc)
    text = results_text(res).replace(json.dumps({"offset": doc["vectors"][0]["expected"]["offset"]})[1:-1],
                                     '"offset": ' + "9" * 400)
    assert "9" * 400 in text
    code, out, err = run(capsys, VECTORS, write(tmp_path, "r.json", text))
    assert code == 1 and err == "" and PLANE in out.splitlines()[-1]


def test_huge_integer_in_vectors_exit_2(doc, tmp_path, capsys):
    text = VECTORS.read_text(encoding="utf-8")
    tol = doc["vectors"][0]["tolerance"]["offset"]
    bad = text.replace(f'"offset": {tol!r}', '"offset": ' + "1" * 320, 1)
    assert bad != text
    code, _, err = run(capsys, write(tmp_path, "v.json", bad), write(tmp_path, "r.json", {"results": {}}))
    assert code == 2 and one_line(err) and "v.json" in err


# ----------------------------------------------------------------------------------------------
# nested single-element lists: linear time and memory


@pytest.mark.parametrize("where", ["known", "unknown"])
def test_nested_single_element_lists_fast(doc, tmp_path, capsys, where):
    """A 2 MB file of numbers wrapped in 900 single-element lists (the old flatten was quadratic)."""
    inner = ",".join(["1.5"] * 500_000)
    deep = "[" * 900 + inner + "]" * 900
    vid = PLANE if where == "known" else "no-such-vector"
    text = '{"results": {"%s": {"offset": 0, "normal": %s}}}' % (vid, deep)
    assert len(text) > 1_500_000
    path = write(tmp_path, "deep.json", text)
    tracemalloc.start()
    code, _, err = run(capsys, VECTORS, path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    if where == "known":
        assert code == 2 and one_line(err) and "wrong shape" in err
    else:
        assert code == 1 and err == ""  # every valid vector is missing
    assert peak < 200 * len(text)
    with pytest.raises(ValueError, match="nested deeper"):
        check.load_results(path)  # without the vectors: refused at depth MAX_DEPTH


# ----------------------------------------------------------------------------------------------
# extra fields, empty vectors, the schema


def test_extra_fields_ignored(doc, tmp_path, capsys):
    res = own(doc)
    for vid, entry in res.items():
        entry.update(converged=True, iterations=7, note="ok", trace=[[1], {"a": None}])
    code, out, err = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 0 and err == "", out[-300:]
    lines = ["id,field,value", f"{PLANE},converged,true"]
    code, _, err = run(capsys, VECTORS, write(tmp_path, "r.csv", "\n".join(lines) + "\n"))
    assert code == 1 and err == ""  # only missing vectors, the extra row is ignored


def test_empty_vectors_exit_2(doc, tmp_path, capsys):
    empty = dict(doc, vectors=[], numberOfVectors=0)
    code, _, err = run(capsys, write(tmp_path, "v.json", empty), write(tmp_path, "r.json", {"results": {}}))
    assert code == 2 and one_line(err) and "no vectors" in err


def test_vector_file_validated_against_schema(doc, tmp_path, capsys):
    bad = json.loads(json.dumps(doc))
    bad["vectors"][3]["weight"] = 1
    code, _, err = run(capsys, write(tmp_path, "v.json", bad), write(tmp_path, "r.json", {"results": {}}))
    assert code == 2 and one_line(err) and "vectors.schema.json" in err and "vectors/3" in err


def test_number_of_vectors_checked(doc, tmp_path, capsys):
    bad = dict(doc, numberOfVectors=doc["numberOfVectors"] + 1)
    code, _, err = run(capsys, write(tmp_path, "v.json", bad), write(tmp_path, "r.json", {"results": {}}))
    assert code == 2 and one_line(err) and "numberOfVectors" in err


# ----------------------------------------------------------------------------------------------
# lone surrogates


@pytest.mark.parametrize("where", ["error", "id", "csv"])
def test_lone_surrogate_names_file(doc, tmp_path, capsys, where):
    if where == "error":
        path = write(tmp_path, "sur.json", '{"results": {"%s": {"error": "bad \\ud800 text"}}}' % PLANE)
    elif where == "id":
        path = write(tmp_path, "sur.json", '{"results": {"x\\udc80": {"error": "no"}}}')
    else:
        path = write(tmp_path, "sur.csv", ("id,field,value\n" + PLANE + ",error,\udc80\n").encode("utf-8",
                                                                                               "surrogatepass"))
    code, _, err = run(capsys, VECTORS, path)
    assert code == 2 and one_line(err) and "sur." in err


# ----------------------------------------------------------------------------------------------
# a closed pipe keeps the verdict


def test_closed_pipe_keeps_exit_code(doc, tmp_path):
    good = write(tmp_path, "r.json", {"results": own(doc)})
    proc = subprocess.Popen([sys.executable, "-m", "rotref", "check", str(VECTORS), good],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the first write
    err = proc.stderr.read().decode()
    assert proc.wait() == 0 and err == "", err
    shell = f"{sys.executable} -m rotref check {VECTORS} {good} | head -1; exit ${{PIPESTATUS[0]}}"
    p = subprocess.run(["bash", "-c", shell], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.startswith("id ") and p.stderr == ""
    res = own(doc)
    res[PLANE]["offset"] += 1.0
    bad = write(tmp_path, "bad.json", {"results": res})
    proc = subprocess.Popen([sys.executable, "-m", "rotref", "check", str(VECTORS), bad],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    assert proc.wait() == 1 and proc.stderr.read() == b""


# ----------------------------------------------------------------------------------------------
# wrong lengths, error with numbers


def test_too_short_list_is_malformed(doc, tmp_path, capsys):
    res = own(doc)
    res[PLANE]["normal"] = res[PLANE]["normal"][:2]
    code, _, err = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 2 and one_line(err) and "wrong shape" in err
    rows = ["id,field,value", f"{PLANE},normal.0,1", f"{PLANE},normal.1,0", f"{PLANE},offset,1"]
    code, _, err = run(capsys, VECTORS, write(tmp_path, "r.csv", "\n".join(rows) + "\n"))
    assert code == 2 and one_line(err) and "wrong shape" in err and "normal.2" in err


def test_missing_field_is_a_failure_not_malformed(doc, tmp_path, capsys):
    res = own(doc)
    del res[PLANE]["normal"]
    code, out, err = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 1 and err == "" and "normal missing" in out


def test_error_with_numbers_same_in_json_and_csv(doc, tmp_path, capsys):
    res = own(doc)
    res[PLANE]["error"] = "gave up"
    code, _, err = run(capsys, VECTORS, write(tmp_path, "r.json", {"results": res}))
    assert code == 2 and one_line(err) and "both an error and numbers" in err
    rows = ["id,field,value", f"{PLANE},offset,1", f"{PLANE},error,gave up"]
    code, _, err2 = run(capsys, VECTORS, write(tmp_path, "r.csv", "\n".join(rows) + "\n"))
    assert code == 2 and one_line(err2) and "both an error and numbers" in err2


# ----------------------------------------------------------------------------------------------
# NaN: the documented string and the bare token mean the same


@pytest.mark.parametrize("token", ['"NaN"', "NaN", '"Infinity"', "-Infinity"])
def test_nan_string_and_token_fail_the_vector(doc, tmp_path, capsys, token):
    res = own(doc)
    res[PLANE]["offset"] = "@@"
    text = results_text(res).replace('"@@"', token)
    code, out, err = run(capsys, VECTORS, write(tmp_path, "r.json", text))
    assert code == 1 and err == "" and out.splitlines()[-1] == f"FAILED: {PLANE}"


def test_nan_in_csv_fails_the_vector(doc, tmp_path, capsys):
    rows = ["id,field,value"] + [f"{PLANE},normal.{j},NaN" for j in range(3)] + [f"{PLANE},offset,nan"]
    code, out, err = run(capsys, VECTORS, write(tmp_path, "r.csv", "\n".join(rows) + "\n"), "--id", PLANE)
    assert code == 1 and err == "" and out.splitlines()[-1] == f"FAILED: {PLANE}"


def test_bare_nan_in_vector_file_exit_2(tmp_path, capsys):
    text = VECTORS.read_text(encoding="utf-8").replace('"NaN"', "NaN", 1)
    code, _, err = run(capsys, write(tmp_path, "v.json", text), write(tmp_path, "r.json", {"results": {}}))
    assert code == 2 and one_line(err) and "NaN is not JSON" in err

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
from tests import check_files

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
    assert code == 2 and one_line(err) and ".schema.json" in err and "vectors/3" in err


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


# ----------------------------------------------------------------------------------------------
# issue 18, item 3: a checker that cannot be gamed. Each defect on a hand-made file of format 2.0 and
# of format 2.1 (tests/check_files.py builds both from the committed file, whatever its version).

VERSIONS = ["2.0", "2.1"]


@pytest.fixture
def schema21(monkeypatch, tmp_path):
    """Until the packaged schema describes 2.1, the checker reads 2.1 files against a widened copy of it
    (and a copy that allows a group's optional minimumLre while the packaged one does not yet)."""
    packaged = json.loads(check_files.SCHEMA.read_text(encoding="utf-8"))
    schema = packaged if check_files.packaged_knows_21() else check_files.schema_21(packaged)
    group = schema["definitions"]["testGroup"]["properties"]
    if schema is not packaged or "minimumLre" not in group:
        group.setdefault("minimumLre", {"type": "number", "minimum": 0})
        path = tmp_path / "widened-2.1.schema.json"
        path.write_text(json.dumps(schema), encoding="utf-8")
        monkeypatch.setitem(check.VECTOR_SCHEMAS, "2.1", str(path))


def made(version):
    base = check_files.committed()
    return check_files.as_20(base) if version == "2.0" else check_files.as_21(base)


def own_of(vdoc):
    return {v["id"]: (v["expected"] if v["result"] != "invalid" else {"error": "refused"}) for v in vdoc["vectors"]}


def check_file(capsys, tmp_path, vdoc, results=None, *extra):
    vfile = write(tmp_path, "v.json", vdoc)
    rfile = write(tmp_path, "r.json", {"results": own_of(vdoc) if results is None else results})
    return run(capsys, vfile, rfile, *extra)


@pytest.mark.parametrize("version", VERSIONS)
def test_made_files_pass(version, schema21, tmp_path, capsys):
    """The hand-made files themselves are consistent: own results pass (the other tests break one thing)."""
    code, out, err = check_file(capsys, tmp_path, made(version))
    assert code == 0 and err == "", err


@pytest.mark.parametrize("version", VERSIONS)
def test_duplicate_tcid_exit_2(version, schema21, tmp_path, capsys):
    vdoc = made(version)
    a, b = vdoc["vectors"][0], vdoc["vectors"][1]
    for g in vdoc["testGroups"]:  # b leaves its group for a's, so that only the tcId is wrong
        if b["tcId"] in g["tcIds"]:
            g["tcIds"].remove(b["tcId"])
            g.get("tests", [b]).remove(b) if "tests" in g else None
    b["tcId"] = a["tcId"]
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and "duplicate tcId" in err and a["id"] in err and b["id"] in err, err


@pytest.mark.parametrize("version", VERSIONS)
def test_duplicate_id_exit_2(version, schema21, tmp_path, capsys):
    vdoc = made(version)
    vdoc["vectors"][1]["id"] = vdoc["vectors"][0]["id"]
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and "duplicate" in err and vdoc["vectors"][0]["id"] in err, err


@pytest.mark.parametrize("version", VERSIONS)
def test_group_lists_unknown_tcid(version, schema21, tmp_path, capsys):
    vdoc = made(version)
    vdoc["testGroups"][0]["tcIds"].append(99999)
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and "99999" in err, err


@pytest.mark.parametrize("version", VERSIONS)
def test_vector_in_two_groups(version, schema21, tmp_path, capsys):
    vdoc = made(version)
    tc = vdoc["testGroups"][0]["tcIds"][0]
    vdoc["testGroups"][1]["tcIds"].append(tc)
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and f"tcId {tc}" in err, err


@pytest.mark.parametrize("version", VERSIONS)
def test_vector_in_no_group(version, schema21, tmp_path, capsys):
    vdoc = made(version)
    g = vdoc["testGroups"][0]
    tc = g["tcIds"].pop()
    if "tests" in g:
        g["tests"].pop()
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and "no group" in err, err


@pytest.mark.parametrize("version", VERSIONS)
def test_removed_group_caught(version, schema21, tmp_path, capsys):
    """A group taken out with all its vectors (a consistent smaller file) no longer checks its variant."""
    vdoc = made(version)
    g = vdoc["testGroups"].pop(3)
    drop = set(g["tcIds"])
    vdoc["vectors"] = [v for v in vdoc["vectors"] if v["tcId"] not in drop]
    vdoc["numberOfVectors"] = len(vdoc["vectors"])
    used = {f for v in vdoc["vectors"] for f in v["flags"]}
    vdoc["notes"] = {k: x for k, x in vdoc["notes"].items() if k in used}
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and f"{g['stage']}/{g['variant']}" in err, err


@pytest.mark.parametrize("version", VERSIONS)
def test_relabelled_group_caught(version, schema21, tmp_path, capsys):
    vdoc = made(version)
    g = next(g for g in vdoc["testGroups"] if g["stage"] == "plane")
    g["variant"] = next(v for v in ("svd", "eq1") if v != g["variant"])
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and "plane/" in err, err
    vdoc = made(version)
    for v in vdoc["vectors"]:  # the group and its vectors relabelled together: a variant goes unchecked
        if v["stage"] == "circle_fit" and v["variant"] == "pratt":
            v["variant"] = "kasa"
    for g in vdoc["testGroups"]:
        if g["stage"] == "circle_fit" and g["variant"] == "pratt":
            g["variant"] = "kasa"
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and "circle_fit/pratt" in err, err


@pytest.mark.parametrize("version", VERSIONS)
def test_flag_without_note(version, schema21, tmp_path, capsys):
    vdoc = made(version)
    flag = vdoc["vectors"][0]["flags"][0]
    del vdoc["notes"][flag]
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and flag in err and "note" in err, err


def test_nested_tests_must_equal_the_flat_list(schema21, tmp_path, capsys):
    """2.1: a group's nested tests are the flat list's vectors; a file where they differ is malformed."""
    vdoc = made("2.1")
    g = vdoc["testGroups"][0]
    g["tests"] = json.loads(json.dumps(g["tests"]))
    g["tests"][0]["comment"] = "a different vector for 2.1 readers"
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and "tests" in err, err


PERMISSIVE = {"$schema": "http://json-schema.org/draft-07/schema#", "type": "object"}


def test_own_schema_only(doc, tmp_path, capsys):
    """A vector file that names its own schema, or has a vectors.schema.json beside it, is still validated
    against the checker's packaged schema."""
    vdoc = made("2.0")
    vdoc["vectors"][0]["comment"] = 5  # the schema wants a string
    vdoc["vectors"][1]["surprise"] = True  # and no unknown fields
    (tmp_path / "vectors.schema.json").write_text(json.dumps(PERMISSIVE))
    (tmp_path / "evil.schema.json").write_text(json.dumps(PERMISSIVE))
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err) and "vectors/0" in err, err
    vdoc["schema"] = "evil.schema.json"
    code, _, err = check_file(capsys, tmp_path, vdoc)
    assert code == 2 and one_line(err), err


def _child(args, stdin=None, timeout=60):
    return subprocess.run([sys.executable, "-m", "rotref", "check", *map(str, args)], input=stdin,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("which", ["vectors", "results"])
def test_named_pipe_refused_without_blocking(doc, tmp_path, which):
    """A FIFO with no writer: exit 2 at once ('not a regular file'), never a hang (timeout fails the test)."""
    import os

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    good = write(tmp_path, "r.json", {"results": own(doc)})
    args = [fifo, good] if which == "vectors" else [VECTORS, fifo]
    p = _child(args, timeout=60)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "not a regular file" in p.stderr, p.stderr


def test_directory_and_device_refused(doc, tmp_path, capsys):
    good = write(tmp_path, "r.json", {"results": own(doc)})
    for path, kind in ((tmp_path, "directory"), ("/dev/null", "device")):
        code, _, err = run(capsys, VECTORS, path) if kind == "device" else run(capsys, path, good)
        assert code == 2 and one_line(err) and "not a regular file" in err and kind in err, err


def test_dash_reads_standard_input(doc, tmp_path):
    good = write(tmp_path, "r.json", {"results": own(doc)})
    p = _child([VECTORS, "-"], stdin=Path(good).read_text())
    assert p.returncode == 0 and p.stderr == "", p.stderr
    rows = ["id,field,value"] + [f"{PLANE},normal.{j},{x!r}" for j, x in enumerate(own(doc)[PLANE]["normal"])]
    rows.append(f"{PLANE},offset,{own(doc)[PLANE]['offset']!r}")
    p = _child([VECTORS, "-", "--id", PLANE], stdin="\n".join(rows) + "\n")
    assert p.returncode == 0 and p.stderr == "", p.stderr
    p = _child(["-", good], stdin=VECTORS.read_text())
    assert p.returncode == 0 and p.stderr == "", p.stderr
    p = _child(["-", "-"], stdin="")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "standard input" in p.stderr, p.stderr


def test_refusal_untested_reported_and_strict_fails(doc, tmp_path, capsys):
    """Leaving out every invalid vector's entry (a harness that crashes on bad input) is reported; --strict
    fails it, naming the vectors."""
    res = {k: x for k, x in own(doc).items() if "error" not in x}
    invalid = [v["id"] for v in doc["vectors"] if v["result"] == "invalid"]
    rfile = write(tmp_path, "r.json", {"results": res})
    code, out, err = run(capsys, VECTORS, rfile)
    assert code == 0 and err == "" and f"{len(invalid)} refusal untested" in out, out[-400:]
    code, out, err = run(capsys, VECTORS, rfile, "--strict")
    assert code == 1 and err == "" and all(i in out.splitlines()[-1] for i in invalid), out[-400:]
    code, out, err = run(capsys, VECTORS, write(tmp_path, "all.json", {"results": own(doc)}), "--strict")
    assert code == 0 and err == ""
    res[invalid[0]] = doc["vectors"][0]["expected"]  # an answer where a refusal is due: a failure as before
    code, out, err = run(capsys, VECTORS, write(tmp_path, "r2.json", {"results": res}))
    assert code == 1 and out.splitlines()[-1] == f"FAILED: {invalid[0]}"


def test_group_minimum_digits_reported(schema21, tmp_path, capsys):
    """A 2.1 group's minimumLre is reported beside each verdict; the verdict stays the tolerance's."""
    vdoc = made("2.1")
    g = next(g for g in vdoc["testGroups"] if g["stage"] == "plane" and g["variant"] == "svd")
    g["minimumLre"] = 12
    vid = next(v["id"] for v in vdoc["vectors"] if v["tcId"] == g["tcIds"][0])
    vec = next(v for v in vdoc["vectors"] if v["id"] == vid)
    res = own_of(vdoc)
    res[vid] = json.loads(json.dumps(res[vid]))
    res[vid]["offset"] = vec["expected"]["offset"] * (1 + 1e-13)  # 13 digits: above the minimum
    code, out, _ = check_file(capsys, tmp_path, vdoc, res, "--json")
    o = next(o for o in json.loads(out)["outcomes"] if o["id"] == vid)
    assert o["minimumDigits"] == 12 and o["belowMinimum"] is False and 12.5 < o["digitsAgreed"] < 13.5
    tol = vec["tolerance"]["offset"]
    res[vid]["offset"] = vec["expected"]["offset"] + 0.5 * tol  # within tolerance, few digits
    code, out, _ = check_file(capsys, tmp_path, vdoc, res, "--id", vid)
    row = next(line for line in out.splitlines() if line.startswith(vid + " "))
    digits = check.digits_agreed(vec["expected"]["offset"] + 0.5 * tol, vec["expected"]["offset"])
    assert digits < 12 and code == 0 and "PASS" in row and "below the group's minimum 12" in row and "< 12" in row


def _calls(fn):
    """Python-level function calls made by ``fn()`` (a count, not a time)."""
    count = [0]

    def profile(frame, event, arg):
        if event == "call":
            count[0] += 1
    sys.setprofile(profile)
    try:
        fn()
    finally:
        sys.setprofile(None)
    return count[0]


@pytest.mark.parametrize("version", VERSIONS)
def test_reading_is_linear_in_the_file(version, schema21, tmp_path):
    """Reading and validating a vector file four times as large takes about four times the calls (the
    schema validator is compiled once; nothing is quadratic). tests/check_files.py writes the 45 MB file
    the issue measures."""
    base = check_files.subset(made(version), 3)
    counts = []
    for copies in (1, 4):
        path = write(tmp_path, f"v{copies}.json", check_files.repeated(base, copies))
        check.load_vectors(path)  # warm: imports, the schema read once
        counts.append(_calls(lambda: check.load_vectors(path)))
    assert 3.0 < counts[1] / counts[0] < 4.5, counts

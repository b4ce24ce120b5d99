"""Fuzzing the checker's readers (hypothesis, derandomised in conftest.py): sizes, depth, number
formats and encodings give either the right verdict or one clean line and exit 2; and a 50 MB input
is read in bounded memory."""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rotref import __main__ as cli
from rotref import _jsonschema, check
from tests import check_files

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "data" / "vectors.json"
PLANE = "plane-paper-verification-svd"
FUZZ = settings(max_examples=30, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

VECS = check.load_vectors(str(VECTORS))
BY_ID = {v["id"]: v for v in VECS}


def run_cli(path, *extra):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(["check", str(VECTORS), str(path), "--id", PLANE, *extra])
    return code, out.getvalue(), err.getvalue()


def clean(code, err):
    if code == 2:
        assert err.count("\n") == 1 and err.startswith("rotref check: error:"), err
    else:
        assert code in (0, 1) and err == "", err


@FUZZ
@given(n=st.integers(0, 12), depth=st.integers(0, 12))
def test_sizes_and_depths(tmp_path_factory, n, depth):
    """normal given as n numbers wrapped in depth extra lists: passes only as the right shape."""
    want = BY_ID[PLANE]["expected"]
    normal = (want["normal"] + [0.0] * n)[:n]
    for _ in range(depth):
        normal = [normal]
    p = tmp_path_factory.mktemp("f") / "r.json"
    p.write_text(json.dumps({"results": {PLANE: {"normal": normal, "offset": want["offset"]}}}), encoding="utf-8")
    code, out, err = run_cli(p)
    clean(code, err)
    assert code == (0 if (n == 3 and depth == 0) else 2), (n, depth, out, err)


number_format = st.sampled_from(["repr", "e", "E+", "g17", "int_plus_fraction", "padded"])


def formatted(x: float, how: str) -> str:
    if how == "repr":
        return repr(x)
    if how == "e":
        return f"{x:.17e}"
    if how == "E+":
        return f"{x:.16E}".replace("E", "E+").replace("E+-", "E-").replace("E++", "E+")
    if how == "g17":
        return f"{x:.17g}"
    if how == "int_plus_fraction":
        return f"{x:.20f}"
    mantissa, exponent = f"{x:.17e}".split("e")
    return f"{mantissa}e{exponent[0]}00{exponent[1:]}"  # exponent with leading zeros


@FUZZ
@given(how=number_format, shift=st.sampled_from([0.0, 0.5, 0.999, 1.001, 3.0, math.nan, math.inf]),
       fmt=st.sampled_from(["json", "csv"]))
def test_number_formats(tmp_path_factory, how, shift, fmt):
    """Every way of writing a double gives the same verdict: pass within tolerance, fail outside."""
    vec = BY_ID[PLANE]
    tol = vec["tolerance"]["offset"]
    leaves = {k: x for f in vec["leaves"].values() for k, x in f.items()}
    leaves["offset"] = leaves["offset"] + shift * tol
    folder = tmp_path_factory.mktemp("f")

    def text(x):
        if math.isnan(x):
            return "NaN"
        if math.isinf(x):
            return "Infinity"
        return formatted(x, how)

    if fmt == "csv":
        p = folder / "r.csv"
        p.write_text("id,field,value\n" + "".join(f"{PLANE},{k},{text(x)}\n" for k, x in leaves.items()))
    else:
        p = folder / "r.json"
        normal = "[" + ", ".join(text(leaves[f"normal.{j}"]) for j in range(3)) + "]"
        p.write_text('{"results": {"%s": {"normal": %s, "offset": %s}}}' % (PLANE, normal, text(leaves["offset"])))
    code, out, err = run_cli(p)
    clean(code, err)
    within = math.isfinite(shift) and shift <= 0.999
    assert code == (0 if within else 1), (how, shift, fmt, out)


@FUZZ
@given(message=st.text(max_size=30), encoding=st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "latin-1",
                                                               "surrogates"]),
       fmt=st.sampled_from(["json", "csv"]))
def test_encodings(tmp_path_factory, message, encoding, fmt):
    """A refusal message in any encoding: read (UTF-8, with or without BOM) or refused in one line."""
    if fmt == "json":
        text = json.dumps({"results": {PLANE: {"error": message}}}, ensure_ascii=encoding == "surrogates")
    else:
        safe = message.replace('"', '""')
        text = f'id,field,value\n{PLANE},error,"{safe}"\n'
    if encoding == "surrogates":
        data = text.replace(PLANE, PLANE + "\ud800" if fmt == "csv" else PLANE).encode("utf-8", "surrogatepass")
        if fmt == "json":
            data = data.replace(b'"error": "', b'"error": "\\udfff')
    else:
        try:
            data = text.encode(encoding)
        except UnicodeEncodeError:
            return
    p = tmp_path_factory.mktemp("f") / f"r.{fmt}"
    p.write_bytes(data)
    code, out, err = run_cli(p)
    clean(code, err)
    ascii_only = all(ord(c) < 128 for c in text)
    if encoding in ("utf-8", "utf-8-sig") or (encoding == "latin-1" and ascii_only):
        if fmt == "csv" and ("\x00" in message or "\r" in message or message.strip() != message or "\n" in message):
            return  # CSV cells: NUL is refused, whitespace is stripped, newlines need care; not the point here
        assert code == 1 and "refused a valid input" in out, (encoding, message, out, err)
    elif encoding in ("utf-16", "surrogates"):
        assert code == 2 and ("UTF-8" in err or "surrogate" in err or "NUL" in err), err


@FUZZ
@given(blob=st.binary(max_size=400), suffix=st.sampled_from([".json", ".csv", ".txt"]))
def test_garbage_gives_one_line(tmp_path_factory, blob, suffix):
    p = tmp_path_factory.mktemp("f") / f"r{suffix}"
    p.write_bytes(blob)
    code, _, err = run_cli(p)
    clean(code, err)


def _child_check(path):
    """Run the checker on ``path`` in a child process; (exit code, peak resident memory in bytes)."""
    code = ("import resource, sys\nfrom rotref.__main__ import main\n"
            f"c = main(['check', {str(VECTORS)!r}, {str(path)!r}, '--failures-only'])\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\nsys.exit(c)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    return p.returncode, int(p.stderr.strip().splitlines()[-1]) * 1024, p.stdout


@pytest.mark.parametrize("fmt", ["json", "csv"])
def test_50_mb_input_bounded(tmp_path, fmt):
    """A JSON results file just under the 50 MB limit (20 MB of CSV; own results plus padding for unknown
    ids) is read, checked and passes; peak memory above that of a tiny results file stays below 10 times
    the file size (measured: 0.9 times for 50 MB of JSON, 2.5 times for 20 MB of CSV)."""
    doc = json.loads(VECTORS.read_text(encoding="utf-8"))
    own = {v["id"]: (v["expected"] if v["result"] != "invalid" else {"error": "refused"}) for v in doc["vectors"]}
    limit = check.MAX_BYTES - 1024 * 1024 if fmt == "json" else 20 * 1024 * 1024  # CSV rows are slower to make
    if fmt == "json":
        head = json.dumps({"results": own})[:-2]
        row = ", ".join(repr(1234.5678 + k / 7) for k in range(1000))
        pad = f', "pad-@": {{"center": [{row}], "converged": true}}'
        count = (limit - len(head)) // len(pad)
        text = head + "".join(pad.replace("@", str(k)) for k in range(count)) + "}}"
    else:
        lines = ["id,field,value"]
        for v in VECS:
            if v["result"] == "invalid":
                lines.append(f"{v['id']},error,refused")
            else:
                lines += [f"{v['id']},{k},{x!r}" for f in v["leaves"].values() for k, x in f.items()]
        head = "\n".join(lines) + "\n"
        row = "pad-{},center.0,1234.5678901234\n".format
        count = (limit - len(head)) // (len(row(0)) + 6)
        text = head + "".join(map(row, range(count)))
    p = tmp_path / f"big.{fmt}"
    p.write_text(text, encoding="utf-8")
    size = p.stat().st_size
    assert (40e6 if fmt == "json" else 16e6) < size < check.MAX_BYTES
    code, peak, out = _child_check(p)
    assert code == 0, out[-500:]
    small = tmp_path / f"small.{fmt}"
    small.write_text(head + ("}}" if fmt == "json" else ""), encoding="utf-8")
    _, base, _ = _child_check(small)  # the interpreter, numpy, jsonschema and the vectors
    assert peak - base < 10 * size, (peak, base, size)


SMALL = check_files.subset(check_files.as_20(check_files.committed()))  # one vector a group: consistent
junk = st.sampled_from([None, True, -1, 1e400, "NaN", "", "x" * 3, [], {}, [[[]]], {"a": [1]}, 2 ** 80])


@FUZZ
@given(k=st.integers(0, 5), key=st.sampled_from(["id", "tcId", "stage", "variant", "inputs", "expected",
                                                 "tolerance", "result", "flags", "comment", "accuracy"]),
       value=junk, delete=st.booleans())
def test_vector_file_mutations_clean(tmp_path_factory, k, key, value, delete):
    """A vector file with one field of one vector deleted or replaced: read, or one line and exit 2."""
    doc = json.loads(json.dumps(SMALL))
    if delete:
        doc["vectors"][k].pop(key, None)
    else:
        doc["vectors"][k][key] = value
    folder = tmp_path_factory.mktemp("v")
    p = folder / "v.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    r = folder / "r.json"
    r.write_text(json.dumps({"results": {}}), encoding="utf-8")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(["check", str(p), str(r)])
    clean(code, err.getvalue())
    if key in ("id", "stage", "result", "inputs", "tcId") or (key == "expected" and doc["vectors"][k]["result"] != "invalid"):
        assert code == 2, (key, value, delete)


def test_small_file_passes():
    """SMALL is a consistent vector file (its own expected values pass), so a mutation is all that is wrong."""
    code, out, err = _check_doc(SMALL, {v["id"]: (v["expected"] if v["result"] != "invalid" else {"error": "x"})
                                        for v in SMALL["vectors"]})
    assert code == 0 and err == "", err


def _check_doc(vdoc, results):
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        p, r = Path(folder) / "v.json", Path(folder) / "r.json"
        p.write_text(json.dumps(vdoc), encoding="utf-8")
        r.write_text(json.dumps({"results": results}), encoding="utf-8")
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli.main(["check", str(p), str(r)])
    return code, out.getvalue(), err.getvalue()


# ----------------------------------------------------------------------------------------------
# the compiled validator (rotref._jsonschema) gives jsonschema's verdicts


def _node_paths(tree, prefix=()):
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += _node_paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for j, v in enumerate(tree):
            out += _node_paths(v, prefix + (j,))
    return out


def _schemas():
    import copy

    data = ROOT / "data"
    vectors20 = json.loads((data / "vectors-2.0.schema.json").read_text(encoding="utf-8"))
    current = json.loads((data / "vectors.schema.json").read_text(encoding="utf-8"))
    widened = current if check_files.packaged_knows_21() else check_files.schema_21(current)
    tiny20 = dict(copy.deepcopy(SMALL), vectors=SMALL["vectors"][:4])
    tiny21 = check_files.as_21(check_files.committed())
    tiny21 = dict(tiny21, vectors=tiny21["vectors"][:4], testGroups=tiny21["testGroups"][:2])
    results = {"results": {v["id"]: (v["expected"] if v["result"] != "invalid" else {"error": "x"})
                           for v in SMALL["vectors"][:6]}}
    report_schema = json.loads((data / "check-report.schema.json").read_text(encoding="utf-8"))
    report = check.report(check.compare(check.load_vectors(str(VECTORS)), {}), "v", "r")
    report = dict(report, outcomes=report["outcomes"][:5])
    results_schema = json.loads((data / check.RESULTS_SCHEMA).read_text(encoding="utf-8"))
    return {"vectors-2.0": (vectors20, tiny20), "vectors-2.1": (widened, tiny21),
            "results": (results_schema, results), "report": (report_schema, report)}


SCHEMAS = _schemas()
anything = st.recursive(st.none() | st.booleans() | st.integers(-3, 3) | st.floats(allow_nan=False, width=32)
                        | st.sampled_from(["", "NaN", "Infinity", "plane", "svd", "valid", "x", "Abc", "1.0",
                                           "a-b", "EDGE_CASE"]),
                        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(
                            st.sampled_from(["id", "error", "radius", "stage", "x", "tcId"]), inner, max_size=3),
                        max_leaves=6)


@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow])
@given(which=st.sampled_from(sorted(SCHEMAS)), pick=st.integers(0, 10 ** 6), value=anything,
       how=st.sampled_from(["replace", "delete", "add"]))
def test_compiled_validator_agrees_with_jsonschema(which, pick, value, how):
    """One node of a valid document replaced, deleted or given a new key: the compiled validator and
    jsonschema's Draft7Validator give the same verdict (and the compiled one names a place when invalid)."""
    import copy

    import jsonschema

    schema, doc = SCHEMAS[which]
    doc = copy.deepcopy(doc)
    paths = _node_paths(doc)[1:]
    path = paths[pick % len(paths)]
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    if how == "replace":
        parent[path[-1]] = value
    elif how == "delete":
        del parent[path[-1]]
    else:
        node = parent[path[-1]]
        if isinstance(node, dict):
            node["zz_new"] = value
        elif isinstance(node, list):
            node.append(value)
    mine = _jsonschema.compile_schema(schema).error(doc)
    theirs = jsonschema.Draft7Validator(schema).is_valid(doc)
    assert (mine is None) == theirs, (which, path, how, value, mine and mine.message)


def test_compiled_validator_accepts_the_committed_files():
    import jsonschema

    for which, (schema, doc) in SCHEMAS.items():
        jsonschema.Draft7Validator.check_schema(schema)
        assert _jsonschema.compile_schema(schema).is_valid(doc), which
        assert jsonschema.Draft7Validator(schema).is_valid(doc), which


def test_unsupported_keyword_refused_when_compiled():
    with pytest.raises(ValueError, match="dependencies"):
        _jsonschema.compile_schema({"type": "object", "dependencies": {"a": ["b"]}})
    with pytest.raises(ValueError, match="local"):
        _jsonschema.compile_schema({"$ref": "https://example.invalid/x.json"})

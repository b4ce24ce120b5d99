"""The platform-lane driver's pure parts (``rotref._platforms``): probe parsing, the matrix, the summary.

Nothing here starts a lane; ``make test-platforms`` runs them.
"""

from __future__ import annotations

import pytest

from rotref import _platforms as pl
from rotref._platforms import Lane, Probe, Result

HASWELL = "Core: Haswell\nCore: Haswell\n"


def test_probe_native_and_forced_kernels():
    p = pl.parse_probe("native", 0, HASWELL)
    assert p.accepted and p.cores == ("Haswell",) and p.core == "Haswell" and not p.note
    # numpy's and scipy's OpenBLAS each report; Prescott's kernel table is named Katmai (an alias)
    p = pl.parse_probe("Prescott", 0, "Core: Katmai\nCore: Katmai\n")
    assert p.accepted and p.core == "Katmai"
    # two libraries that disagree are both named
    assert pl.parse_probe("native", 0, "Core: Haswell\nCore: Zen\n").core == "Haswell+Zen"


@pytest.mark.parametrize("code", [132, -4])
def test_probe_illegal_instruction(code):
    p = pl.parse_probe("SkylakeX", code, "Core: SkylakeX\nCore: SkylakeX\n")
    assert not p.accepted and "Illegal instruction" in p.note and "132" in p.note


def test_probe_unknown_name_and_other_failures():
    p = pl.parse_probe("Bogus", 0, "Core not found: Bogus\nCore: Haswell\nCore not found: Bogus\nCore: Haswell\n")
    assert not p.accepted and "Bogus" in p.note and "Haswell" in p.note
    p = pl.parse_probe("Haswell", 1, "Traceback...\nModuleNotFoundError: No module named 'scipy'\n")
    assert not p.accepted and "exited 1" in p.note and "scipy" in p.note
    # an OpenBLAS without DYNAMIC_ARCH prints nothing: accepted, kernel unknown, said so
    p = pl.parse_probe("native", 0, "")
    assert p.accepted and p.core == "?" and "no kernel" in p.note


def test_select_kernels_dedups_and_caps():
    probes = {"native": Probe("native", True, ("Haswell",)),
              "Prescott": Probe("Prescott", True, ("Katmai",)),
              "Haswell": Probe("Haswell", True, ("Haswell",)),
              "SkylakeX": Probe("SkylakeX", False, ("SkylakeX",), "Illegal instruction (exit 132): ..."),
              "Sandybridge": Probe("Sandybridge", True, ("Sandybridge",)),
              "Nehalem": Probe("Nehalem", True, ("Nehalem",))}
    order = ["Prescott", "native", "Haswell", "SkylakeX", "Sandybridge", "Nehalem"]
    kernels, notes = pl.select_kernels(order, probes, 2)
    assert kernels == ["native", "Prescott", "Sandybridge"]  # native first, whatever the order
    text = "\n".join(notes)
    assert "Haswell: skipped: it selects Haswell, already run as native" in text
    assert "SkylakeX: skipped: Illegal instruction" in text
    assert "Nehalem: accepted (Nehalem) but not run" in text
    kernels, _ = pl.select_kernels(order, probes, 0)
    assert kernels == ["native", "Prescott", "Sandybridge", "Nehalem"]
    kernels, _ = pl.select_kernels(["Prescott", "Nehalem"], probes, 1)
    assert kernels == ["Prescott"]


def test_build_lanes_default_matrix():
    lanes = pl.build_lanes(["native", "Prescott", "Sandybridge"], [1, 2], ["3.12", "3.13"])
    assert [lane.name for lane in lanes] == [
        "current:native:1", "current:native:2", "current:Prescott:1", "current:Prescott:2",
        "current:Sandybridge:1", "current:Sandybridge:2", "3.12:native:1", "3.13:native:1"]
    more = pl.build_lanes(["native"], [1, 1, 2], ["3.13", "3.13"], python_kernels=["native", "Prescott"],
                          python_threads=[2])
    assert [lane.name for lane in more] == ["current:native:1", "current:native:2", "3.13:native:2",
                                            "3.13:Prescott:2"]


def test_parse_lane_and_lists():
    assert pl.parse_lane("current:Prescott:2") == Lane("current", "Prescott", 2)
    assert pl.parse_lane("3.13::1") == Lane("3.13", "native", 1)
    for bad in ("3.13:native", "3.13:native:0", "py3:native:1", "current:native:x"):
        with pytest.raises(ValueError, match="lane"):
            pl.parse_lane(bad)
    with pytest.raises(ValueError, match="rotref needs 3.11-3.13"):
        pl.parse_lane("3.9:native:1")
    assert pl.check_version("3.11") == "3.11"
    assert pl.split_list("native, Prescott,,Haswell ") == ["native", "Prescott", "Haswell"]
    assert pl.split_list("") == []


def test_parse_args_overrides_and_errors(capsys):
    args = pl.parse_args(["--kernels", "native Prescott", "--threads", "1", "--pythons", "",
                          "--checks", "vectors,peers"])
    assert args.kernels == ["native", "Prescott"] and args.threads == [1] and args.pythons == []
    assert args.checks == ["vectors", "peers"]
    args = pl.parse_args(["--lane", "current:Prescott:2 3.13:native:1"])
    assert args.lane == [Lane("current", "Prescott", 2), Lane("3.13", "native", 1)]
    for bad in (["--checks", "nope"], ["--threads", "0"], ["--pythons", "py3"], ["--pythons", "3.14"], ["--lane", "x"],
                ["--other-kernels", "-1"]):
        with pytest.raises(ValueError):
            pl.parse_args(bad)
        assert pl.main(bad) == 2
        err = capsys.readouterr().err
        assert err.startswith("python -m rotref._platforms: error: ") and err.count("\n") == 1, err


def test_cores_in_and_excerpt():
    out = ("Core: Katmai\nout of date: reproduction.csv, table08.csv (run ...)\nCore: Katmai\n\n"
           + "\n".join(f"line {i}" for i in range(20)))
    assert pl.cores_in(out) == ("Katmai",)
    head = pl.excerpt("reproduce", out, 3)
    assert head == ["out of date: reproduction.csv, table08.csv (run ...)", "line 0", "line 1"]
    assert pl.excerpt("vectors", out + "\n=== 1 passed in 3.8s ===\n", 2) == ["line 19", "=== 1 passed in 3.8s ==="]
    failed = pl.excerpt("peers", out + "\nFAILED x - \x1b[31mAssertionError\x1b[39m: 13\n=== 1 failed ===\n"
                        "Learn more about nbmake at https://x\n", 3)
    assert failed == ["FAILED x - AssertionError: 13", "=== 1 failed ==="]


def test_child_env_sets_kernel_threads_and_caches(monkeypatch):
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    env = pl.child_env("native", 2)
    assert "OPENBLAS_CORETYPE" not in env and env["OPENBLAS_NUM_THREADS"] == "2"
    assert env["OPENBLAS_VERBOSE"] == "2"
    assert env["PYTHONPATH"].split(":")[:2] == [str(pl.ROOT), "/elsewhere"]
    env = pl.child_env("Prescott", 1, verbose=False)
    assert env["OPENBLAS_CORETYPE"] == "Prescott" and "OPENBLAS_VERBOSE" not in env
    for var in ("TMPDIR", "MPLCONFIGDIR", "IPYTHONDIR", "JUPYTER_RUNTIME_DIR", "JUPYTER_CONFIG_DIR"):
        assert var in env


def test_summary_table_failures_and_notes():
    a, b = Lane("current", "native", 1), Lane("3.13", "native", 1)
    results = [Result(a, "3.11.7", "Haswell", "vectors", 0, 12.3),
               Result(a, "3.11.7", "Haswell", "reproduce", 1, 101.0, ["out of date: reproduction.csv"]),
               Result(b, "", "-", "vectors", None, 0.0, [], "Python not found")]
    text = pl.format_summary(results, ["Python 3.13: NOT FOUND on this machine"], {"machine": "AMD EPYC"})
    lines = text.splitlines()
    assert lines[0].startswith("# Platform lanes") and "- machine: AMD EPYC" in lines
    assert "| lane | python | kernel | threads | check | exit | seconds |" in lines
    assert "| current:native:1 | 3.11.7 | Haswell | 1 | vectors | 0 ok | 12 |" in lines
    assert "| current:native:1 | 3.11.7 | Haswell | 1 | reproduce | 1 FAILED | 101 |" in lines
    assert "| 3.13:native:1 | - | - | 1 | vectors | not run (Python not found) | 0 |" in lines
    assert "2 checks ran, 1 failed, 1 not run." in lines
    assert "      out of date: reproduction.csv" in lines  # the failure's excerpt
    assert "- Python 3.13: NOT FOUND on this machine" in lines
    assert [r.failed for r in results] == [False, True, False]

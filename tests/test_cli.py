"""The command line: usage errors give one line on stderr and exit status 2; every command explains
itself (--help with examples and exit codes, --version); progress only on a terminal; every make
target the README names has a recipe."""

import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rotref.__main__ import main

ROOT = Path(__file__).resolve().parent.parent


def run(*args):
    return subprocess.run([sys.executable, "-m", "rotref", *args], capture_output=True, text=True, timeout=120)


def test_no_command_prints_the_commands_and_exits_0():
    proc = run()
    assert proc.returncode == 0 and proc.stdout.startswith("usage: python -m rotref") and proc.stderr == ""
    for command in ("reproduce", "vectors", "check", "bench"):
        assert f"  {command} " in proc.stdout


def test_unknown_command_one_line():
    proc = run("frobnicate")
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "unknown command" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_bad_option_one_line():
    proc = run("reproduce", "--nope")
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_help_exits_0(capsys):
    assert main(["--help"]) == 0
    assert "reproduce" in capsys.readouterr().out


def test_version():
    from rotref import __version__

    proc = run("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"rotref {__version__}"


@pytest.mark.parametrize("args", [["-m", "rotref", c] for c in ("reproduce", "vectors", "check", "bench")]
                         + [["-m", "rotref.codegen"], ["-m", "rotref._book"]], ids=lambda a: " ".join(a[1:]))
@pytest.mark.parametrize("flag", ["--version", "-V"])
def test_every_command_prints_the_version(args, flag):
    # before anything else: check's required arguments are not asked for, nothing is computed
    from rotref import __version__

    proc = subprocess.run([sys.executable, *args, flag], capture_output=True, text=True, timeout=120)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, f"rotref {__version__}\n", "")


def test_version_in_process_exits_0(capsys):
    from rotref import __version__

    with pytest.raises(SystemExit) as exc:
        main(["check", "--version"])
    assert exc.value.code == 0 and capsys.readouterr().out == f"rotref {__version__}\n"


def test_top_level_help_explains_itself(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "IEEE Access" in out and "examples:" in out and "exit status:" in out
    for command in ("reproduce", "vectors", "check", "bench", "rotref.codegen"):
        assert command in out


@pytest.mark.parametrize("args", [["-m", "rotref", c, "--help"] for c in ("reproduce", "vectors", "check", "bench")]
                         + [["-m", "rotref.codegen", "--help"]], ids=lambda a: " ".join(a[1:-1]))
def test_every_help_has_description_examples_and_exit_codes(args):
    proc = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert out.startswith("usage: python -m ")
    assert "examples:" in out and "exit status:" in out and "  0  " in out and "  2  " in out
    assert proc.stderr == ""


def test_codegen_bad_option_one_line():
    proc = subprocess.run([sys.executable, "-m", "rotref.codegen", "--nope"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


COLOURED = "\x1b[0;31mAssertionError\x1b[0m: \x1b[1mx\x1b[0m is not 2\x1b]0;title\x07 \x1b(B\x1b[?25hdone"


def test_strip_ansi_removes_every_escape_sequence_and_nothing_else():
    from rotref._cli import strip_ansi

    assert strip_ansi(COLOURED) == "AssertionError: x is not 2 done"
    text = "plain [ 50%] a.png: 10 % of 3 [x]\tend\n"
    assert strip_ansi(text) == text


def test_for_stream_keeps_colours_on_a_terminal_only():
    from rotref._cli import for_stream

    assert for_stream(COLOURED, FakeTerminal()) == COLOURED
    assert for_stream(COLOURED, io.StringIO()) == "AssertionError: x is not 2 done"
    assert for_stream(COLOURED, object()) == "AssertionError: x is not 2 done"  # no isatty: a file


def test_live_book_output_shortens_config_dumps_and_image_lines():
    from rotref._book import live_line

    dump = "myst v3.0.1: MdParserConfig(commonmark_only=False, gfm_only=False, " + "x=1, " * 500 + "y=2)"
    assert live_line(dump) == "myst v3.0.1: MdParserConfig(...)"
    assert live_line("myst-nb v1.4.0: NbParserConfig(custom_formats={}, metadata_key='mystnb')") == \
        "myst-nb v1.4.0: NbParserConfig(...)"
    first, second = "copying images... [ 33%] a.png", "copying images... [ 67%] b.png"
    assert live_line(first, "writing additional pages... search done") == \
        "copying images... (one line per image in the log)"
    assert live_line(second, first) is None
    for line in ("reading sources... [ 50%] notebooks/peers", "build succeeded.", "WARNING: something"):
        assert live_line(line, first) == line


@pytest.mark.parametrize("out", [io.StringIO(), FakeTerminal()], ids=["piped", "terminal"])
def test_book_build_output_filtered_live_and_kept_in_full_in_the_log(out):
    from rotref import _book

    log = io.StringIO()
    tee = _book._Tee(out, log)
    dump = "\x1b[01mmyst v3.0.1:\x1b[39;49;00m MdParserConfig(" + "a=1, " * 200 + "b=2)\n"
    tee.feed(dump)
    for i, name in enumerate("abc"):
        tee.feed(f"\x1b[01mcopying images... \x1b[39;49;00m[{i}%] \x1b[33m{name}.png\x1b[39;49;00m\n")
    tee.feed("\x1b[01mbuild succeeded.\x1b[39;49;00m\n")
    tee.close()
    assert "\x1b" not in log.getvalue() and log.getvalue().count("\n") == 5 and "a=1, " * 200 in log.getvalue()
    shown = out.getvalue().splitlines()
    assert [_book.strip_ansi(line) for line in shown] == [
        "myst v3.0.1: MdParserConfig(...)", "copying images... (one line per image in the log)",
        "build succeeded."]
    # colours stay on a terminal, never in a pipe or a file
    assert ("\x1b[01mbuild succeeded." in shown[-1]) is isinstance(out, FakeTerminal)


def test_progress_only_on_a_terminal_and_not_when_quiet():
    from rotref._cli import Progress

    for stream, quiet, shown in ((FakeTerminal(), False, True), (FakeTerminal(), True, False),
                                 (io.StringIO(), False, False)):
        progress = Progress("rotref x", quiet=quiet, stream=stream, interval=0.01)
        progress.say("step one")
        with progress.task("working"):
            pass
        text = stream.getvalue()
        assert ("rotref x: step one" in text and "working ... done" in text) is shown, (quiet, text)
        assert (text != "") is shown


def test_reproduce_check_says_what_it_checked(monkeypatch, capsys):
    import rotref.reproduce as rep

    committed = {p: p.read_text(encoding="utf-8") for p in (rep.DATA_DIR / "reproduction.csv",
                                                             rep.DATA_DIR / "inconsistencies.csv")}
    monkeypatch.setattr(rep, "outputs", lambda seed=None: dict(committed))
    assert rep.main(["--check"]) == 0
    out = capsys.readouterr()
    assert "agree" in out.out and "data/reproduction.csv" in out.out and "rows" in out.out
    assert out.err == ""  # not a terminal: no progress
    assert rep.main(["--check", "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    changed = dict(committed)
    changed[rep.DATA_DIR / "reproduction.csv"] += "x\n"
    monkeypatch.setattr(rep, "outputs", lambda seed=None: changed)
    assert rep.main(["--check", "--quiet"]) == 1


def test_vectors_quiet_writes_only_the_file(monkeypatch, tmp_path, capsys):
    import rotref.vectors as vec

    monkeypatch.setattr(vec, "build", lambda **_: {"vectors": [{"result": "valid"}]})
    out = tmp_path / "v.json"
    assert vec.main(["--out", str(out), "--quiet"]) == 0
    assert json.loads(out.read_text()) == {"vectors": [{"result": "valid"}]}
    assert capsys.readouterr() == ("", "")
    assert vec.main(["--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().err


MAKE_TARGETS = {"vectors": "rotref vectors --out data/vectors.json", "bench": "rotref bench",
                "reproduce": "rotref reproduce", "lock": "uv pip compile", "clean": "rm -rf",
                "book": "rotref._book", "test": "pytest -n", "pdf": "print_pdf.py"}


@pytest.mark.skipif(shutil.which("make") is None, reason="make not installed")
@pytest.mark.parametrize("target", sorted(MAKE_TARGETS))
def test_every_make_target_has_a_recipe(target):
    # -n: print the commands without running them; -o: take the environment as installed
    proc = subprocess.run(["make", "-n", "-o", ".venv/.rotref-installed", target], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert MAKE_TARGETS[target] in proc.stdout


@pytest.mark.skipif(shutil.which("make") is None, reason="make not installed")
def test_make_help_names_every_target():
    proc = subprocess.run(["make", "-s", "-o", ".venv/.rotref-installed", "help"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for target in MAKE_TARGETS:
        assert f"make {target} " in proc.stdout, target

"""The command line: usage errors give one line on stderr and exit status 2."""

import subprocess
import sys

import pytest

from rotref.__main__ import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "rotref", *args], capture_output=True, text=True, timeout=120)


def test_no_command_prints_usage_and_exits_2():
    proc = run()
    assert proc.returncode == 2 and "usage" in proc.stdout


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

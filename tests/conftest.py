"""Test configuration: property tests are derandomised, so that every run (and CI) tries the same
examples and a failure is reproducible; run with HYPOTHESIS_PROFILE=explore for fresh random ones."""

import os

from hypothesis import settings

settings.register_profile("reproducible", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "reproducible"))


# --- the built book, shared by the tests that need it (tests/test_browser.py) ------------------------------
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def built_book():
    """Path to book/_build/html, built once per session with the command of tests/test_book.py."""
    jb = Path(sys.executable).parent / "jupyter-book"
    cmd = [str(jb), "build", ".", "--config", "book/_config.yml", "--toc", "book/_toc.yml",
           "--path-output", "book", "-n", "-W", "--keep-going"]
    proc = subprocess.run(cmd, cwd=_ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return _ROOT / "book" / "_build" / "html"
